//! Criterion benchmarks of the compiled Aerobat dynamics and of the numeric reference.
//!
//! Run: `cargo bench -p observer --bench dynamics`. Every iteration takes the next of 64 seeded
//! random states and passes it through `black_box`, so no input can be constant-folded.
#![forbid(unsafe_code)]

use aerobat_cli::bench::{flat_q, random_states};
use criterion::{Criterion, criterion_group, criterion_main};
use generated::aerobat as a;
use nalgebra::{DMatrix, DVector, SVector};
use rbd::reference::{Data, Reference};
use std::hint::black_box;

fn aerobat_model() -> model::Model {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/aerobat.json");
    model::load(std::path::Path::new(path)).expect("models/aerobat.json parses")
}

fn compiled(c: &mut Criterion) {
    let model = aerobat_model();
    let pool: Vec<(a::Config, SVector<f64, { a::NV }>)> = random_states(&model, 64, 7)
        .iter()
        .map(|(s, v)| {
            let q = a::config_from_slice(&flat_q(s, true)).expect("sizes match");
            (
                q,
                a::velocity_from_slice(v.as_slice()).expect("sizes match"),
            )
        })
        .collect();
    let n = pool.len();
    let mut g = c.benchmark_group("compiled");
    let mut i = 0usize;
    let mut next = move || {
        i = (i + 1) % n;
        i
    };
    g.bench_function("mass_matrix", |b| {
        b.iter(|| a::mass_matrix(black_box(&pool[next()].0)))
    });
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            a::coriolis_matrix(q, v)
        })
    });
    g.bench_function("gravity", |b| {
        b.iter(|| a::gravity(black_box(&pool[next()].0)))
    });
    g.bench_function("mass_coriolis_gravity", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            a::mass_coriolis_gravity(q, v)
        })
    });
    g.bench_function("mass_coriolis_gravity_separate", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            black_box(a::mass_matrix(q));
            black_box(a::coriolis_matrix(q, v));
            black_box(a::gravity(q));
        })
    });
    g.bench_function("momentum", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            a::momentum(q, v)
        })
    });
    g.bench_function("observer_vector", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            a::observer_vector(q, v)
        })
    });
    g.bench_function("momentum_observer_vector", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            a::momentum_observer_vector(q, v)
        })
    });
    g.bench_function("momentum_observer_vector_separate", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            black_box(a::momentum(q, v));
            black_box(a::observer_vector(q, v));
        })
    });
    g.bench_function("bias", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            a::bias(q, v)
        })
    });
    let mut obs = observer::momentum::MomentumObserver::<a::Model, { a::NV }>::uniform(
        observer::estimate::DEFAULT_GAIN,
        7000.0,
    )
    .expect("valid gain and rate");
    let tau = SVector::<f64, { a::NV }>::zeros();
    g.bench_function("observer_step", |b| {
        b.iter(|| {
            let (q, v) = black_box(&pool[next()]);
            obs.step(q, v, black_box(&tau)).map(|r| r[0])
        })
    });
    g.finish();
}

fn reference(c: &mut Criterion) {
    let model = aerobat_model();
    let r = Reference::new(&model);
    let mut d = Data::new(&r);
    let pool = random_states(&model, 64, 7);
    let n = pool.len();
    let nv = r.nv();
    let (mut m, mut cm, mut g, mut bias) = (
        DMatrix::zeros(nv, nv),
        DMatrix::zeros(nv, nv),
        DVector::zeros(nv),
        DVector::zeros(nv),
    );
    let mut i = 0usize;
    let mut next = move || {
        i = (i + 1) % n;
        i
    };
    let mut grp = c.benchmark_group("reference");
    grp.bench_function("mass_matrix", |b| {
        b.iter(|| {
            r.mass_matrix_into(&mut d, black_box(&pool[next()].0), &mut m);
            black_box(&m);
        })
    });
    grp.bench_function("bias_cv_plus_g", |b| {
        b.iter(|| {
            let (s, v) = black_box(&pool[next()]);
            r.bias_into(&mut d, s, v, &mut bias);
            black_box(&bias);
        })
    });
    grp.bench_function("mass_coriolis_gravity", |b| {
        b.iter(|| {
            let (s, v) = black_box(&pool[next()]);
            r.mass_matrix_into(&mut d, s, &mut m);
            r.coriolis_matrix_into(&mut d, s, v, &mut cm);
            r.gravity_into(&mut d, s, &mut g);
            black_box((&m, &cm, &g));
        })
    });
    grp.finish();
}

criterion_group!(benches, compiled, reference);
criterion_main!(benches);
