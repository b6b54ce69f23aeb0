//! `generated/bench/compare.sh`: the fused functions of this checkout's `generated` (new)
//! against another revision's (`gen_base`), alternating batches over the same states: the fused
//! functions, and M and C alone.
use generated::nalgebra::{Matrix3, SVector, Vector3};
use std::hint::black_box;
use std::time::Instant;

fn med(mut x: Vec<f64>) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

macro_rules! cmp {
    ($name:expr, $new:path, $old:path, $nj:expr, $nv:expr, $pool:expr) => {{
        use $new as n;
        use $old as o;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let raw: Vec<(Matrix3<f64>, SVector<f64, $nj>, SVector<f64, $nv>)> = (0..$pool)
            .map(|_| {
                let w = Vector3::new(3.0 * rnd(), 3.0 * rnd(), 3.0 * rnd());
                (
                    generated::nalgebra::Rotation3::new(w).into_inner(),
                    SVector::from_fn(|_, _| 3.14 * rnd()),
                    SVector::from_fn(|_, _| 5.0 * rnd()),
                )
            })
            .collect();
        let sn: Vec<(generated::FloatingConfig<$nj>, SVector<f64, $nv>)> = raw
            .iter()
            .map(|(r, j, v)| {
                (
                    generated::FloatingConfig {
                        rotation: *r,
                        position: Vector3::zeros(),
                        joints: *j,
                    },
                    *v,
                )
            })
            .collect();
        let so: Vec<(gen_base::FloatingConfig<$nj>, SVector<f64, $nv>)> = raw
            .iter()
            .map(|(r, j, v)| {
                (
                    gen_base::FloatingConfig {
                        rotation: *r,
                        position: Vector3::zeros(),
                        joints: *j,
                    },
                    *v,
                )
            })
            .collect();
        let len = raw.len();
        let calls = 64usize;
        for what in ["mcg", "momobs", "m", "c"] {
            let (mut tn, mut to, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
            let mut i = 0usize;
            for round in 0..1201 {
                let t = Instant::now();
                for _ in 0..calls {
                    let (q, v) = black_box(&sn[i % len]);
                    match what {
                        "mcg" => {
                            black_box(n::mass_coriolis_gravity(q, v));
                        }
                        "momobs" => {
                            black_box(n::momentum_observer_vector(q, v));
                        }
                        "m" => {
                            black_box(n::mass_matrix(q));
                        }
                        _ => {
                            black_box(n::coriolis_matrix(q, v));
                        }
                    }
                    i += 1;
                }
                let a = t.elapsed().as_secs_f64() * 1e9 / calls as f64;
                let t = Instant::now();
                for _ in 0..calls {
                    let (q, v) = black_box(&so[i % len]);
                    match what {
                        "mcg" => {
                            black_box(o::mass_coriolis_gravity(q, v));
                        }
                        "momobs" => {
                            black_box(o::momentum_observer_vector(q, v));
                        }
                        "m" => {
                            black_box(o::mass_matrix(q));
                        }
                        _ => {
                            black_box(o::coriolis_matrix(q, v));
                        }
                    }
                    i += 1;
                }
                let b = t.elapsed().as_secs_f64() * 1e9 / calls as f64;
                if round > 0 {
                    tn.push(a);
                    to.push(b);
                    ratio.push(b / a);
                }
            }
            println!(
                "{:>10} pool {:>5} {:>7}: new {:7.1} ns  base {:7.1} ns  base/new {:.3}",
                $name,
                $pool,
                what,
                med(tn),
                med(to),
                med(ratio)
            );
        }
    }};
}

fn main() {
    for pool in [64usize, 4096] {
        cmp!(
            "aerobat",
            generated::aerobat,
            gen_base::aerobat,
            8,
            14,
            pool
        );
        cmp!(
            "quadruped",
            generated::urdf_quadruped,
            gen_base::urdf_quadruped,
            12,
            18,
            pool
        );
    }
}
