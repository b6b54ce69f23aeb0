//! The SIMD paths of the MLP: the single-sample kernel on every instruction set this CPU has
//! (scalar, AVX2+FMA, AVX-512), on layer widths that are and are not multiples of its blocks,
//! against the batched training-time forward pass; and the fast `exp` at the extremes.

use learn::mlp::{self, Arch, Mlp, Workspace};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every SIMD level this machine can run (always at least the scalar one).
fn arches() -> Vec<(&'static str, Arch)> {
    let mut v = vec![("scalar", Arch::Scalar)];
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(s) = pulp::x86::V3::try_new() {
            v.push(("avx2", Arch::V3(s)));
        }
        if let Some(s) = pulp::x86::V4::try_new() {
            v.push(("avx512", Arch::V4(s)));
        }
    }
    v
}

#[test]
fn single_sample_kernel_matches_the_batched_pass_on_every_simd_level_and_width() {
    // 128 and 64: whole blocks on every level; 37, 100, 9, 3: partial blocks, leftover
    // vectors and scalar columns; 1 input and 1 output: the degenerate edges.
    let shapes: [&[usize]; 5] = [
        &[5, 128, 128, 128, 3],
        &[8, 64, 64, 3],
        &[7, 37, 100, 9, 3],
        &[1, 70, 1],
        &[13, 3],
    ];
    let rows = 64;
    for sizes in shapes {
        let mut rng = ChaCha8Rng::seed_from_u64(sizes.iter().sum::<usize>() as u64);
        let mut net = Mlp::new(sizes, &mut rng);
        for p in net.params_mut() {
            *p += rng.random_range(-0.2..0.2);
        }
        let n0 = sizes[0];
        let nout = sizes[sizes.len() - 1];
        let x: Vec<f64> = (0..rows * n0)
            .map(|_| rng.random_range(-3.0..3.0))
            .collect();
        let mut ws = Workspace::new(&net, rows);
        let batch = mlp::forward(&net, &x, &mut ws).to_vec();
        let widest = *sizes.iter().max().expect("sizes");
        for (name, arch) in arches() {
            let (mut a, mut b) = (vec![0.0; widest], vec![0.0; widest]);
            let mut worst: f64 = 0.0;
            for (xr, yr) in x.chunks_exact(n0).zip(batch.chunks_exact(nout)) {
                a[..n0].copy_from_slice(xr);
                let y = mlp::forward_one(&net, arch, &mut a, &mut b);
                assert_eq!(y.len(), nout);
                for (p, q) in y.iter().zip(yr) {
                    worst = worst.max((p - q).abs());
                }
            }
            assert!(
                worst <= 1e-12,
                "{sizes:?} on {name}: max |single − batch| = {worst:e}"
            );
        }
    }
}

#[test]
fn fast_exp_is_accurate_everywhere_and_finite_at_the_extremes() {
    // Dense sweep of the whole clamped range against std, in relative terms.
    let mut worst: f64 = 0.0;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut check = |x: f64| {
        let (a, b) = (mlp::exp(x), x.exp());
        worst = worst.max(((a - b) / b).abs());
    };
    let mut x = -708.0;
    while x <= 708.0 {
        check(x);
        x += 0.003_7;
    }
    for _ in 0..200_000 {
        check(rng.random_range(-40.0..40.0));
    }
    // Around the reduction's switch points k ln 2 ± ln 2 / 2 and tiny arguments.
    for k in -1000..=1000 {
        let c = k as f64 * std::f64::consts::LN_2;
        for d in [-0.5, 0.5] {
            let p = c + d * std::f64::consts::LN_2;
            if p.abs() <= 708.0 {
                check(p.next_down());
                check(p);
                check(p.next_up());
            }
        }
    }
    for t in [1e-300, 1e-100, 1e-17, 1e-9, 2.0f64.powi(-60)] {
        check(t);
        check(-t);
    }
    check(708.0);
    check(-708.0);
    assert!(worst < 1e-15, "worst relative error {worst:e}");
    assert_eq!(mlp::exp(0.0), 1.0);
    assert_eq!(mlp::exp(-0.0), 1.0);

    // Beyond ±708 the argument is clamped: finite, positive, no NaN, monotone saturation.
    for x in [709.0, 710.0, 1e4, 1e300, f64::MAX, f64::INFINITY] {
        let e = mlp::exp(x);
        assert!(e.is_finite() && e >= mlp::exp(708.0), "exp({x}) = {e}");
        let e = mlp::exp(-x);
        assert!(
            e.is_finite() && e > 0.0 && e <= mlp::exp(-708.0),
            "exp({}) = {e}",
            -x
        );
    }
    for z in [-f64::MAX, -1e300, -1e4, -800.0, 800.0, 1e4, 1e300, f64::MAX] {
        let s = mlp::sigmoid(z);
        assert!((0.0..=1.0).contains(&s), "sigmoid({z}) = {s}");
        let silu = z * s;
        assert!(!silu.is_nan(), "silu({z}) is NaN");
    }
    assert_eq!(mlp::sigmoid(1e300), 1.0);
    assert!(mlp::sigmoid(-1e300) < 1e-300);
    assert!(mlp::exp(f64::NAN).is_nan());
}
