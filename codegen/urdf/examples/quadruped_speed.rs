//! Compiled M + C + G of the 12-joint floating quadruped fixture (models/urdf_quadruped.json)
//! against the numeric reference, side by side in one run.
//!
//!   cargo run --release -p urdf-io --example quadruped_speed
//!
//! 4,096 varying random states; batches of the two sides alternate, and the medians over the
//! batches are compared (the machine is shared and noisy, so the ratio of one run is what counts).

use generated::urdf_quadruped as quad;
use nalgebra::{DMatrix, DVector, SVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rbd::reference::{Data, Reference, State};
use std::hint::black_box;
use std::time::Instant;

fn median(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

fn main() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/urdf_quadruped.json");
    let model = match model::load(&path) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let r = Reference::new(&model);
    let mut d = Data::new(&r);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let states: Vec<(State, DVector<f64>)> = (0..4096)
        .map(|_| {
            let phi = Vector3::from_fn(|_, _| rng.random_range(-3.0..3.0));
            let s = State {
                rotation: rbd::kinematics::exp_so3(&phi),
                position: Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)),
                joints: DVector::from_fn(quad::NJ, |_, _| rng.random_range(-3.1..3.1)),
            };
            (
                s,
                DVector::from_fn(quad::NV, |_, _| rng.random_range(-3.0..3.0)),
            )
        })
        .collect();
    let typed: Vec<(quad::Config, SVector<f64, { quad::NV }>)> = states
        .iter()
        .map(|(s, v)| {
            let q = quad::Config {
                rotation: s.rotation,
                position: s.position,
                joints: SVector::from_iterator(s.joints.iter().copied()),
            };
            (q, SVector::from_iterator(v.iter().copied()))
        })
        .collect();
    // Same numbers on both sides (else the timing compares different things).
    let (m, c, g) = quad::mass_coriolis_gravity(&typed[0].0, &typed[0].1);
    let m_ref = r.mass_matrix(&mut d, &states[0].0);
    let c_ref = r.coriolis_matrix(&mut d, &states[0].0, &states[0].1);
    let g_ref = r.gravity(&mut d, &states[0].0);
    let err = [
        (DMatrix::from_iterator(quad::NV, quad::NV, m.iter().copied()) - &m_ref).amax()
            / m_ref.amax(),
        (DMatrix::from_iterator(quad::NV, quad::NV, c.iter().copied()) - &c_ref).amax()
            / c_ref.amax(),
        (DVector::from_iterator(quad::NV, g.iter().copied()) - &g_ref).amax() / g_ref.amax(),
    ];
    let (mut mm, mut cc, mut gg) = (
        DMatrix::zeros(quad::NV, quad::NV),
        DMatrix::zeros(quad::NV, quad::NV),
        DVector::zeros(quad::NV),
    );
    let batch = 256;
    let (mut fused, mut separate, mut reference) = (Vec::new(), Vec::new(), Vec::new());
    let n = states.len();
    let mut k = 0usize;
    for _ in 0..301 {
        let t = Instant::now();
        for i in 0..batch {
            let (q, v) = black_box(&typed[(k + i) % n]);
            black_box(quad::mass_coriolis_gravity(q, v));
        }
        fused.push(t.elapsed().as_secs_f64() * 1e9 / batch as f64);
        let t = Instant::now();
        for i in 0..batch {
            let (q, v) = black_box(&typed[(k + i) % n]);
            black_box((
                quad::mass_matrix(q),
                quad::coriolis_matrix(q, v),
                quad::gravity(q),
            ));
        }
        separate.push(t.elapsed().as_secs_f64() * 1e9 / batch as f64);
        let t = Instant::now();
        for i in 0..batch {
            let (s, v) = black_box(&states[(k + i) % n]);
            r.mass_matrix_into(&mut d, s, &mut mm);
            r.coriolis_matrix_into(&mut d, s, v, &mut cc);
            r.gravity_into(&mut d, s, &mut gg);
            black_box((&mm, &cc, &gg));
        }
        reference.push(t.elapsed().as_secs_f64() * 1e9 / batch as f64);
        k += batch;
    }
    let (f, s, r) = (median(fused), median(separate), median(reference));
    println!(
        "urdf_quadruped (nv = {}, 4096 states, median of 301 batches of {batch})",
        quad::NV
    );
    println!(
        "compiled vs reference at one state: M {:.1e}, C {:.1e}, G {:.1e} relative",
        err[0], err[1], err[2]
    );
    println!(
        "compiled fused M+C+G      {f:9.1} ns   {:5.2}x faster than the reference",
        r / f
    );
    println!(
        "compiled M, C, G (3 calls) {s:8.1} ns   {:5.2}x faster than the reference",
        r / s
    );
    println!("reference M+C+G           {r:9.1} ns");
}
