//! Compiled dynamics of every model in `models/`, generated at build time by `codegen`.
//!
//! Each model is a module (`generated::aerobat`, …) with free functions and a unit type
//! implementing [`Dynamics`], so that downstream code can be generic over models.
//!
//! On x86-64 every straight-line function is compiled twice, for the build target and for
//! AVX-512F + AVX-512VL, and the CPU picks at run time ([`instruction_set`]): the second build
//! has 32 vector registers instead of 16, so the long functions spill less. Both give the same
//! bits (`tests/dispatch.rs`).
#![cfg_attr(not(feature = "std"), no_std)]
// One kind of unsafe code, emitted by the generator: the call of a function's AVX-512 build
// after the CPU's features were checked (`avx512`). It spills less and is measured faster
// (README, "Benchmarks"); everything else is safe.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub use nalgebra;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Configuration of a floating-base model: `(R_B, p_B, θ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloatingConfig<const NJ: usize> {
    /// R_B: maps body-frame vectors to the world frame.
    pub rotation: Matrix3<f64>,
    /// p_B: world position of the root body's frame origin.
    pub position: Vector3<f64>,
    /// θ: joint angles in the model's coordinate order.
    pub joints: SVector<f64, NJ>,
}

/// Configuration of a fixed-base model: the joint angles only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedConfig<const NJ: usize> {
    /// θ: joint angles in the model's coordinate order.
    pub joints: SVector<f64, NJ>,
}

/// The compiled equations of motion `M(q) v̇ + C(q, v) v + G(q) = τ` of one model.
///
/// `NV` is the number of generalized velocities. Every method is allocation-free.
pub trait Dynamics<const NV: usize> {
    /// `FloatingConfig<NJ>` or `FixedConfig<NJ>`.
    type Config;
    /// The model's name, as in its file.
    const NAME: &'static str;
    /// Joint coordinate names, in the order of θ.
    const COORDINATES: &'static [&'static str];
    /// True for a floating base (`v = [ω_B, ṗ_B, θ̇]`).
    const FLOATING: bool;
    /// Mass matrix M(q).
    fn mass_matrix(q: &Self::Config) -> SMatrix<f64, NV, NV>;
    /// Coriolis matrix C(q, v), with Ṁ = C + Cᵀ.
    fn coriolis_matrix(q: &Self::Config, v: &SVector<f64, NV>) -> SMatrix<f64, NV, NV>;
    /// Generalized gravity G(q).
    fn gravity(q: &Self::Config) -> SVector<f64, NV>;
    /// Generalized momentum M(q) v.
    fn momentum(q: &Self::Config, v: &SVector<f64, NV>) -> SVector<f64, NV>;
    /// The observer's drift term Cᵀ(q, v) v − G(q).
    fn observer_vector(q: &Self::Config, v: &SVector<f64, NV>) -> SVector<f64, NV>;
    /// Bias forces C(q, v) v + G(q).
    fn bias(q: &Self::Config, v: &SVector<f64, NV>) -> SVector<f64, NV>;
    /// `(M, C, G)` in one pass, sharing the kinematics the three have in common.
    fn mass_coriolis_gravity(
        q: &Self::Config,
        v: &SVector<f64, NV>,
    ) -> (SMatrix<f64, NV, NV>, SMatrix<f64, NV, NV>, SVector<f64, NV>) {
        (
            Self::mass_matrix(q),
            Self::coriolis_matrix(q, v),
            Self::gravity(q),
        )
    }
    /// `(M v, Cᵀ v − G)` in one pass: the observer's per-sample work.
    fn momentum_observer_vector(
        q: &Self::Config,
        v: &SVector<f64, NV>,
    ) -> (SVector<f64, NV>, SVector<f64, NV>) {
        (Self::momentum(q, v), Self::observer_vector(q, v))
    }
}

/// One model in the runtime registry: plain function pointers over flat slices.
///
/// `q` layout: floating → `[R_B row-major (9), p_B (3), θ (nj)]`; fixed → `θ`.
/// `v` has `nv` entries. Matrix outputs are row-major (`nv * nv`), vectors `nv`.
/// On a wrong slice length a function writes nothing and returns false (it never panics).
#[derive(Clone, Copy, Debug)]
pub struct ModelEntry {
    /// Model name, as in its file.
    pub name: &'static str,
    /// True for a floating base.
    pub floating: bool,
    /// Number of joint coordinates.
    pub nj: usize,
    /// Number of generalized velocities.
    pub nv: usize,
    /// Joint coordinate names, in the order of θ.
    pub coordinates: &'static [&'static str],
    /// q layout: floating → [R_B row-major (9), p_B (3), θ (nj)]; fixed → θ. Outputs row-major.
    /// Wrong slice lengths: the function writes nothing and returns false (never panics).
    pub mass_matrix: fn(q: &[f64], out: &mut [f64]) -> bool,
    /// C(q, v), row-major.
    pub coriolis_matrix: fn(q: &[f64], v: &[f64], out: &mut [f64]) -> bool,
    /// G(q).
    pub gravity: fn(q: &[f64], out: &mut [f64]) -> bool,
    /// M(q) v.
    pub momentum: fn(q: &[f64], v: &[f64], out: &mut [f64]) -> bool,
    /// Cᵀ(q, v) v − G(q).
    pub observer_vector: fn(q: &[f64], v: &[f64], out: &mut [f64]) -> bool,
    /// C(q, v) v + G(q).
    pub bias: fn(q: &[f64], v: &[f64], out: &mut [f64]) -> bool,
}

impl ModelEntry {
    /// Length of the flat configuration slice `q`.
    pub fn nq(&self) -> usize {
        if self.floating { 12 + self.nj } else { self.nj }
    }
}

include!(concat!(env!("OUT_DIR"), "/models.rs"));

/// Every compiled model, in file-name order.
pub fn models() -> &'static [ModelEntry] {
    &MODELS
}

/// The compiled model with this name.
pub fn model(name: &str) -> Option<&'static ModelEntry> {
    MODELS.iter().find(|m| m.name == name)
}

/// The model file that compiled model `name` was generated from, byte for byte (also
/// `generated::NAME::MODEL_JSON`).
pub fn model_file(name: &str) -> Option<&'static str> {
    MODEL_FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}

/// `Model::dynamics_fingerprint()` of compiled model `name`, computed at build time (also
/// `generated::NAME::FINGERPRINT`).
pub fn fingerprint(name: &str) -> Option<&'static str> {
    FINGERPRINTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, f)| *f)
}

/// The compiled model whose dynamics have this fingerprint. Two files may describe the same
/// dynamics (an imported copy of a shipped model): the one named `name` wins, else the first
/// in file-name order.
pub fn model_with_fingerprint(fingerprint: &str, name: &str) -> Option<&'static ModelEntry> {
    let mut matching = FINGERPRINTS.iter().filter(|(_, f)| *f == fingerprint);
    let first = matching.clone().next()?;
    let (found, _) = matching.find(|(n, _)| *n == name).unwrap_or(first);
    model(found)
}

/// Names of the compiled models the rig pipeline can run (floating base, `gait` and `aero`
/// sections), the list of [`for_each_pipeline_model!`].
pub fn pipeline_models() -> &'static [&'static str] {
    &PIPELINE_MODELS
}

/// `(sin x, cos x)`, inlined into the generated code.
///
/// For |x| < 1e5 (every joint angle in practice): Cody–Waite reduction by π/2 and the
/// fdlibm minimax kernels on [−π/4, π/4], within 1 ulp of the correctly rounded result
/// and about 1e-16 absolute; no call, no table, same result with and without std.
/// Larger or non-finite x falls back to std's `sin_cos`, or libm without std.
#[doc(hidden)]
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // Written so that NaN also takes the fallback.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(x.abs() < 1.0e5) {
        #[cfg(feature = "std")]
        {
            return x.sin_cos();
        }
        #[cfg(not(feature = "std"))]
        {
            return libm::sincos(x);
        }
    }
    let (quadrant, s, c) = reduced_sin_cos(x);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The shared core of [`sin_cos`] and [`sin_cos_n`], for |x| < 1e5: x = n·π/2 + r with
/// |r| ≤ π/4, and `(n mod 4, sin r, cos r)`.
#[inline(always)]
fn reduced_sin_cos(x: f64) -> (u64, f64, f64) {
    const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI;
    // π/2 = PIO2_1 + PIO2_1T; PIO2_1 has 33 significant bits, so n·PIO2_1 is exact for |n| < 2^20.
    const PIO2_1: f64 = 1.570_796_326_734_125_6;
    const PIO2_1T: f64 = 6.077_100_506_506_192e-11;
    const S1: f64 = -1.666_666_666_666_663_2e-1;
    const S2: f64 = 8.333_333_333_322_49e-3;
    const S3: f64 = -1.984_126_982_985_795e-4;
    const S4: f64 = 2.755_731_370_707_006_8e-6;
    const S5: f64 = -2.505_076_025_340_686_3e-8;
    const S6: f64 = 1.589_690_995_211_55e-10;
    const C1: f64 = 4.166_666_666_666_66e-2;
    const C2: f64 = -1.388_888_888_887_411e-3;
    const C3: f64 = 2.480_158_728_947_673e-5;
    const C4: f64 = -2.755_731_435_139_066_3e-7;
    const C5: f64 = 2.087_572_321_298_175e-9;
    const C6: f64 = -1.135_964_755_778_819_5e-11;
    // Adding and subtracting 1.5·2^52 rounds to the nearest integer (core has no f64::round).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    // Every angle of a generated function passes through here before anything else can start,
    // so the chain's latency is paid once per call: each step is one fused multiply-add
    // ([`fma`]) where the target has them (about 55 cycles instead of 85 on x86-64-v3).
    let t = fma(x, FRAC_2_PI, ROUND);
    // 1.5·2^52 is a multiple of 4, so the sum's two low mantissa bits are n mod 4 (an integer
    // operation, which vectorizes where an `as i64` cast does not).
    let quadrant = t.to_bits() & 3;
    let n = t - ROUND;
    // n·PIO2_1 is exact (above), so the first step rounds the same with or without fusion.
    let r = fma(n, -PIO2_1T, fma(n, -PIO2_1, x));
    let z = r * r;
    let sp = fma(z, fma(z, fma(z, fma(z, S6, S5), S4), S3), S2);
    let s = fma(z * r, fma(z, sp, S1), r);
    let cp = z * fma(z, fma(z, fma(z, fma(z, fma(z, C6, C5), C4), C3), C2), C1);
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + fma(z, cp, (1.0 - w) - hz);
    (quadrant, s, c)
}

/// True when the generated functions run their AVX-512 builds: the CPU has AVX-512F and
/// AVX-512VL and the environment variable `AEROBAT_NO_AVX512` is unset (read once).
#[cfg(aerobat_avx512)]
#[doc(hidden)]
#[inline]
pub fn avx512() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| {
        std::env::var_os("AEROBAT_NO_AVX512").is_none()
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
    })
}

/// Which build of the generated functions runs on this CPU: `"avx512"` (x86-64 with AVX-512F
/// and AVX-512VL, unless `AEROBAT_NO_AVX512` is set) or `"portable"` (the build target's).
pub fn instruction_set() -> &'static str {
    #[cfg(aerobat_avx512)]
    if avx512() {
        return "avx512";
    }
    #[cfg(all(target_feature = "avx512f", target_feature = "avx512vl"))]
    return "avx512";
    #[allow(unreachable_code)]
    "portable"
}

/// Two f64 lanes: the generated code computes a pair of mirrored subtrees (Aerobat's wings) in
/// one register (`codegen::lanes`). Its `mul_add` rounds once exactly where [`fma`] does.
#[doc(hidden)]
pub use wide::f64x2 as F2;

/// `a·b + c`, rounded once where the target has fused multiply-add (x86-64-v3, the workspace's
/// default, and aarch64), else a product and a sum. The generated code folds each product
/// whose only use is a sum into one of these.
#[doc(hidden)]
#[inline(always)]
pub fn fma(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(all(feature = "std", any(target_feature = "fma", target_arch = "aarch64")))]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(all(feature = "std", any(target_feature = "fma", target_arch = "aarch64"))))]
    {
        a * b + c
    }
}

/// [`sin_cos`] of every element of `x`, bit for bit, written lane by lane without branches so
/// that the compiler runs the polynomial on SIMD lanes: the quadrant is applied by bit selects
/// instead of a `match` (which does not vectorize). Any element
/// out of [`sin_cos`]'s polynomial range (or NaN) sends the whole call to the scalar path.
#[doc(hidden)]
#[inline(always)]
pub fn sin_cos_n<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    // One vector compare instead of a branch per angle (`|`, not `any`, which stops early).
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if x.iter().fold(false, |bad, v| bad | !(v.abs() < 1.0e5)) {
        let mut out = ([0.0; N], [0.0; N]);
        for (i, &v) in x.iter().enumerate() {
            (out.0[i], out.1[i]) = sin_cos(v);
        }
        return out;
    }
    let mut sin = [0.0; N];
    let mut cos = [0.0; N];
    for i in 0..N {
        let (quadrant, s, c) = reduced_sin_cos(x[i]);
        // Quadrants 0..3 give (s, c), (c, −s), (−s, −c), (−c, s).
        let odd = (quadrant & 1).wrapping_neg();
        let (sb, cb) = (s.to_bits(), c.to_bits());
        let first = (sb & !odd) | (cb & odd);
        let second = (cb & !odd) | (sb & odd);
        sin[i] = f64::from_bits(first ^ ((quadrant & 2) << 62));
        cos[i] = f64::from_bits(second ^ (((quadrant + 1) & 2) << 62));
    }
    (sin, cos)
}

/// Writes a matrix row-major into `out` (length already checked by the caller).
#[doc(hidden)]
pub fn write_matrix<const R: usize, const C: usize>(
    m: &SMatrix<f64, R, C>,
    out: &mut [f64],
) -> bool {
    if out.len() != R * C {
        return false;
    }
    for (k, o) in out.iter_mut().enumerate() {
        // k < R * C, so the row and column are in range.
        if let Some(x) = m.get((k / C.max(1), k % C.max(1))) {
            *o = *x;
        }
    }
    true
}

/// Writes a vector into `out` (length already checked by the caller).
#[doc(hidden)]
pub fn write_vector<const N: usize>(v: &SVector<f64, N>, out: &mut [f64]) -> bool {
    if out.len() != N {
        return false;
    }
    for (o, x) in out.iter_mut().zip(v.iter()) {
        *o = *x;
    }
    true
}
