//! Where the CPU runs the AVX-512 build of the generated functions (`generated::avx512`), it
//! gives the portable build's results bit for bit: the same operations in the same order, with
//! more registers. On other CPUs both calls run the portable build.

use generated::nalgebra::SVector;

fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// A deterministic state in [-3, 3] (the rotation need not be one: bits are compared).
fn state(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 6.0 - 3.0
        })
        .collect()
}

macro_rules! check_all {
    ($($m:ident)*) => {$({
        use generated::$m as m;
        for k in 0..8 {
            let q = m::config_from_slice(&state(k, m::NQ)).expect("NQ values");
            let v = SVector::<f64, { m::NV }>::from_column_slice(&state(k + 100, m::NV));
            let pairs = [
                ("mass_matrix", m::mass_matrix(&q).as_slice().to_vec(), m::mass_matrix_portable(&q).as_slice().to_vec()),
                ("coriolis_matrix", m::coriolis_matrix(&q, &v).as_slice().to_vec(), m::coriolis_matrix_portable(&q, &v).as_slice().to_vec()),
                ("gravity", m::gravity(&q).as_slice().to_vec(), m::gravity_portable(&q).as_slice().to_vec()),
                ("momentum", m::momentum(&q, &v).as_slice().to_vec(), m::momentum_portable(&q, &v).as_slice().to_vec()),
                ("observer_vector", m::observer_vector(&q, &v).as_slice().to_vec(), m::observer_vector_portable(&q, &v).as_slice().to_vec()),
                ("bias", m::bias(&q, &v).as_slice().to_vec(), m::bias_portable(&q, &v).as_slice().to_vec()),
            ];
            for (what, dispatched, portable) in pairs {
                assert!(same(&dispatched, &portable), "{}::{what}: the builds differ", stringify!($m));
            }
        }
    })*};
}

macro_rules! check_fused {
    ($(($m:ident, $nj:literal, $nv:literal))*) => {$({
        use generated::$m as m;
        for k in 0..8 {
            let q = m::config_from_slice(&state(k, m::NQ)).expect("NQ values");
            let v = SVector::<f64, $nv>::from_column_slice(&state(k + 100, $nv));
            let (a, b, c) = m::mass_coriolis_gravity(&q, &v);
            let (x, y, z) = m::mass_coriolis_gravity_portable(&q, &v);
            assert!(same(a.as_slice(), x.as_slice()) && same(b.as_slice(), y.as_slice()) && same(c.as_slice(), z.as_slice()),
                "{}::mass_coriolis_gravity: the builds differ", stringify!($m));
            let (a, b) = m::momentum_observer_vector(&q, &v);
            let (x, y) = m::momentum_observer_vector_portable(&q, &v);
            assert!(same(a.as_slice(), x.as_slice()) && same(b.as_slice(), y.as_slice()),
                "{}::momentum_observer_vector: the builds differ", stringify!($m));
        }
    })*};
}

#[test]
fn avx512_build_equals_portable_build_bit_for_bit() {
    eprintln!("instruction set: {}", generated::instruction_set());
    generated::for_each_model!(check_all);
    generated::for_each_floating_model!(check_fused);
}
