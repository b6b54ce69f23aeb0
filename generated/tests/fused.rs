//! The fused functions of every compiled floating model equal the separate ones: the same
//! matrices and vectors from differently optimized code (long fused functions are emitted in
//! chunks that store their outputs as they go, so this checks that path too).

use generated::nalgebra::{Matrix3, SVector, Vector3};

/// Largest difference relative to the largest magnitude of `a`.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(1e-300f64, |s, x| s.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / scale))
}

macro_rules! check_fused {
    ($(($m:ident, $nj:literal, $nv:literal))*) => {$({
        use generated::$m as m;
        let mut rng = codegen::check::Rng::new(0xF05E);
        for _ in 0..16 {
            let r = codegen::check::random_rotation(&mut rng);
            let q = generated::FloatingConfig::<$nj> {
                rotation: Matrix3::from_fn(|i, j| r[i][j]),
                position: Vector3::new(0.1, -0.2, 0.3),
                joints: SVector::from_fn(|_, _| rng.uniform(-3.1, 3.1)),
            };
            let v = SVector::<f64, $nv>::from_fn(|_, _| rng.uniform(-3.0, 3.0));
            let (mf, cf, gf) = m::mass_coriolis_gravity(&q, &v);
            let (pf, xf) = m::momentum_observer_vector(&q, &v);
            let pairs = [
                ("M", mf.as_slice().to_vec(), m::mass_matrix(&q).as_slice().to_vec()),
                ("C", cf.as_slice().to_vec(), m::coriolis_matrix(&q, &v).as_slice().to_vec()),
                ("G", gf.as_slice().to_vec(), m::gravity(&q).as_slice().to_vec()),
                ("Mv", pf.as_slice().to_vec(), m::momentum(&q, &v).as_slice().to_vec()),
                ("Cᵀv − G", xf.as_slice().to_vec(), m::observer_vector(&q, &v).as_slice().to_vec()),
            ];
            for (what, fused, separate) in pairs {
                let e = rel(&separate, &fused);
                assert!(e <= 1e-12, "{}: fused {what} differs from the separate function by {e:.1e}", stringify!($m));
            }
        }
    })*};
}

#[test]
fn fused_functions_equal_the_separate_ones() {
    generated::for_each_floating_model!(check_fused);
}
