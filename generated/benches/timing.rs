//! Quick timing harness (not criterion): `cargo bench -p generated --bench timing`.
//! Prints ns per call of the aerobat functions over a set of varied states.

use generated::aerobat as m;
use generated::nalgebra::{Matrix3, SVector, Vector3};
use std::hint::black_box;
use std::time::Instant;

fn states(n: usize) -> Vec<(m::Config, SVector<f64, { m::NV }>)> {
    (0..n)
        .map(|k| {
            let a = 0.1 * k as f64;
            let (s, c) = a.sin_cos();
            let rot = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
            let joints = SVector::<f64, { m::NJ }>::from_fn(|i, _| (a + i as f64).sin());
            let v = SVector::<f64, { m::NV }>::from_fn(|i, _| (a * 1.3 + i as f64).cos());
            (
                m::Config {
                    rotation: rot,
                    position: Vector3::zeros(),
                    joints,
                },
                v,
            )
        })
        .collect()
}

/// Minimum over many short batches: on this shared 2-core machine, preemption inflates
/// averages several-fold, while a batch of 64 calls (~10–100 µs) usually runs undisturbed.
fn time<F: FnMut(usize)>(name: &str, reps: usize, n: usize, mut f: F) -> f64 {
    for k in 0..n * 10 {
        f(k % n);
    }
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    for r in 0..reps {
        let t = Instant::now();
        for k in 0..n {
            f((k + r) % n);
        }
        let dt = t.elapsed().as_secs_f64();
        total += dt;
        best = best.min(dt * 1e9 / n as f64);
    }
    let mean = total * 1e9 / (reps * n) as f64;
    println!("{name:<32} {best:8.1} ns (min batch)  {mean:8.1} ns (mean)");
    best
}

fn main() {
    let n = 64;
    let st = states(n);
    let reps = 20_000;
    let a = time("mass_matrix", reps, n, |k| {
        black_box(m::mass_matrix(black_box(&st[k].0)));
    });
    let b = time("coriolis_matrix", reps, n, |k| {
        black_box(m::coriolis_matrix(black_box(&st[k].0), black_box(&st[k].1)));
    });
    let c = time("gravity", reps, n, |k| {
        black_box(m::gravity(black_box(&st[k].0)));
    });
    let d = time("momentum", reps, n, |k| {
        black_box(m::momentum(black_box(&st[k].0), black_box(&st[k].1)));
    });
    let e = time("observer_vector", reps, n, |k| {
        black_box(m::observer_vector(black_box(&st[k].0), black_box(&st[k].1)));
    });
    time("bias", reps, n, |k| {
        black_box(m::bias(black_box(&st[k].0), black_box(&st[k].1)));
    });
    let f = time("mass_coriolis_gravity (fused)", reps, n, |k| {
        black_box(m::mass_coriolis_gravity(
            black_box(&st[k].0),
            black_box(&st[k].1),
        ));
    });
    let g = time("momentum_observer_vector (fused)", reps, n, |k| {
        black_box(m::momentum_observer_vector(
            black_box(&st[k].0),
            black_box(&st[k].1),
        ));
    });
    println!("M + C + G fused                    {f:8.1} ns (target 450)");
    println!("momentum + observer_vector fused   {g:8.1} ns (target 250)");
    println!(
        "M + C + G (sum of separate calls)  {:8.1} ns (target 450)",
        a + b + c
    );
    println!(
        "momentum + observer_vector         {:8.1} ns (target 250)",
        d + e
    );
}
