//! Sensor models: load cell and encoders (observer/doc/DESIGN.md §6).
//!
//! Everything random draws from a [`SensorRng`] (ChaCha8) seeded from a `u64`, so the same
//! seed gives bit-identical measurements on every machine. Give each simulated condition its
//! own stream with [`rng`] (`seed`, `stream`), so that parallel runs stay reproducible.
//!
//! - [`LoadCell`]: additive white Gaussian noise (per-axis standard deviation) plus a constant
//!   bias, on the 6-axis wrench, sampled at the rig rate (7 kHz by default).
//! - [`Encoder`]: joint angles quantized to `counts_per_rev`; joint velocities are estimated
//!   from the quantized angles by a [`VelocityEstimator`] (a discrete third-order tracking
//!   filter, see there for the choice and its lag).
//!
//! The configuration lives in the model file's `sensors` section:
//!
//! ```json
//! "sensors": {
//!   "seed": 1,
//!   "noise_free": false,
//!   "load_cell": {"force_noise_n": 0.003, "torque_noise_nm": 1.5e-5,
//!                 "force_bias_n": [0, 0, 0], "torque_bias_nm": [0, 0, 0]},
//!   "encoder": {"counts_per_rev": 16384, "velocity_bandwidth_hz": 40,
//!               "velocity": "tracking", "zero_phase_half_window_s": 0.007}
//! }
//! ```
//!
//! Every field is optional (defaults: 3 mN, 15 µN·m, zero bias, 16384 counts/rev, 40 Hz,
//! `"velocity": "tracking"`). `"velocity": "zero_phase"` estimates the logged velocities
//! offline instead (see [`VelocityMethod`]; the window setting is only allowed with it). `"noise_free": true` turns every sensor ideal: no noise, no bias, exact angles
//! and velocities.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

pub use observer::filters::{DEFAULT_ZERO_PHASE_HALF_WINDOW_S, zero_phase_velocity};

/// The random generator of every sensor: ChaCha8, portable and bit-reproducible.
pub type SensorRng = ChaCha8Rng;

/// A generator for `seed`, on its own independent `stream` (for example the condition index).
pub fn rng(seed: u64, stream: u64) -> SensorRng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Default load-cell force noise (N, standard deviation per axis).
pub const DEFAULT_FORCE_NOISE_N: f64 = 3e-3;
/// Default load-cell torque noise (N·m, standard deviation per axis).
pub const DEFAULT_TORQUE_NOISE_NM: f64 = 15e-6;
/// Default encoder resolution (counts per revolution; 14 bit).
pub const DEFAULT_COUNTS_PER_REV: u64 = 16384;
/// Default bandwidth of the velocity estimator (Hz).
pub const DEFAULT_VELOCITY_BANDWIDTH_HZ: f64 = 40.0;

/// A 6-axis load cell: `measured = true + bias + noise`, noise white Gaussian per axis.
///
/// The wrench is `[fx, fy, fz, tx, ty, tz]` (N, N·m), in whatever frame the caller uses (the
/// rig logs the body frame about the body origin, observer/doc/DESIGN.md §6).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadCell {
    /// Force noise standard deviation per axis (N).
    pub force_noise_n: f64,
    /// Torque noise standard deviation per axis (N·m).
    pub torque_noise_nm: f64,
    /// Constant force bias (N).
    pub force_bias_n: [f64; 3],
    /// Constant torque bias (N·m).
    pub torque_bias_nm: [f64; 3],
}

impl Default for LoadCell {
    fn default() -> Self {
        LoadCell {
            force_noise_n: DEFAULT_FORCE_NOISE_N,
            torque_noise_nm: DEFAULT_TORQUE_NOISE_NM,
            force_bias_n: [0.0; 3],
            torque_bias_nm: [0.0; 3],
        }
    }
}

impl LoadCell {
    /// An ideal load cell: no noise, no bias.
    pub fn ideal() -> Self {
        LoadCell {
            force_noise_n: 0.0,
            torque_noise_nm: 0.0,
            force_bias_n: [0.0; 3],
            torque_bias_nm: [0.0; 3],
        }
    }

    /// One sample of the measured wrench. Always draws six normals (even with zero noise), so
    /// the random stream does not depend on the noise levels.
    pub fn measure<R: Rng + ?Sized>(&self, rng: &mut R, true_wrench: [f64; 6]) -> [f64; 6] {
        let mut out = [0.0; 6];
        for (i, o) in out.iter_mut().enumerate() {
            let n: f64 = rng.sample(StandardNormal);
            let (sigma, bias) = if i < 3 {
                (self.force_noise_n, self.force_bias_n[i])
            } else {
                (self.torque_noise_nm, self.torque_bias_nm[i - 3])
            };
            *o = true_wrench[i] + bias + sigma * n;
        }
        out
    }
}

/// A rotary encoder of `counts_per_rev` counts per revolution; `0` means exact (no
/// quantization).
#[derive(Clone, Debug, PartialEq)]
pub struct Encoder {
    /// Resolution in counts per revolution (0: exact).
    pub counts_per_rev: u64,
    /// Bandwidth of the velocity estimator (Hz), see [`VelocityEstimator`].
    pub velocity_bandwidth_hz: f64,
    /// How logged velocities are estimated: online (causal tracker) or offline (zero-phase).
    pub velocity: VelocityMethod,
}

/// How the joint velocities of a log are estimated from the quantized angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelocityMethod {
    /// Online, causal: the [`VelocityEstimator`] tracker, as a real-time controller would.
    Tracking,
    /// Offline, non-causal: [`zero_phase_velocity`] over ±`half_window_s` seconds, applied to
    /// a whole recorded log by [`Encoder::apply_offline_velocity`].
    ZeroPhase {
        /// Half-width of the centred window (s).
        half_window_s: f64,
    },
}

impl Default for Encoder {
    fn default() -> Self {
        Encoder {
            counts_per_rev: DEFAULT_COUNTS_PER_REV,
            velocity_bandwidth_hz: DEFAULT_VELOCITY_BANDWIDTH_HZ,
            velocity: VelocityMethod::Tracking,
        }
    }
}

impl Encoder {
    /// An exact encoder: angles and velocities pass through unchanged.
    pub fn exact() -> Self {
        Encoder {
            counts_per_rev: 0,
            ..Encoder::default()
        }
    }

    /// Whether angles pass through unquantized (and velocities are the true ones).
    pub fn is_exact(&self) -> bool {
        self.counts_per_rev == 0
    }

    /// The angle of one count (rad); 0 for an exact encoder.
    pub fn step(&self) -> f64 {
        if self.is_exact() {
            0.0
        } else {
            2.0 * PI / self.counts_per_rev as f64
        }
    }

    /// The angle the encoder reports: the nearest whole count (an absolute encoder whose
    /// zero is calibrated to the joint zero, so the error is within ±½ count and has zero
    /// mean).
    pub fn quantize(&self, angle: f64) -> f64 {
        if self.is_exact() {
            return angle;
        }
        let step = self.step();
        (angle / step).round() * step
    }

    /// With [`VelocityMethod::ZeroPhase`] (and a quantizing encoder), replaces every
    /// `qd_NAME` column of a recorded log by the zero-phase estimate from its `q_NAME` column;
    /// returns whether it did. With `Tracking` or an exact encoder the log is left as it is.
    pub fn apply_offline_velocity(
        &self,
        log: &mut observer::log::Log,
        coordinates: &[String],
        rate_hz: f64,
    ) -> Result<bool, observer::log::LogError> {
        let VelocityMethod::ZeroPhase { half_window_s } = self.velocity else {
            return Ok(false);
        };
        if self.is_exact() {
            return Ok(false);
        }
        let m = (half_window_s * rate_hz).round().max(1.0) as usize;
        for c in coordinates {
            let q = log.require(&observer::log::q_column(c))?;
            let v = zero_phase_velocity(q, rate_hz, m);
            log.set_column(&observer::log::qd_column(c), v)?;
        }
        Ok(true)
    }

    /// A velocity estimator for this encoder sampled at `rate_hz`.
    pub fn velocity_estimator(&self, rate_hz: f64) -> VelocityEstimator {
        VelocityEstimator::new(rate_hz, self.velocity_bandwidth_hz)
    }
}

/// Joint velocity from quantized angles sampled at a fixed rate: a discrete third-order
/// tracking filter (an α–β–γ filter: angle, velocity and acceleration states).
///
/// Why this: one count at 7 kHz is a velocity step of 2π/16384 · 7000 ≈ 2.7 rad/s, about 10 % of
/// the wing's peak velocity, so a raw finite difference must be filtered. A difference followed
/// by a low-pass, or a second-order (α–β) tracker, delays the velocity by about 1/ωc: at a
/// bandwidth that removes the quantization noise that is a phase lag of ~0.1–0.2 rad at a 4 Hz
/// wingbeat, which the observer would read as a force. The third-order tracker
///
/// ```text
/// predict:  θp = θ̂ + ω̂h + âh²/2,   ωp = ω̂ + âh,   ap = â
/// correct:  e = θ_meas − θp,   θ̂ = θp + g₁e,   ω̂ = ωp + g₂e,   â = ap + g₃e
/// ```
///
/// follows a constant acceleration with zero error, so its velocity has no first-order lag.
/// In continuous form with a triple pole at −ωn, ω̂/(sθ) = (3ωn²s + ωn³)/(s + ωn)³: for a
/// sinusoid of frequency ω ≪ ωn the gain error is ≈ +3(ω/ωn)² and the phase lag ≈ 8(ω/ωn)³ rad,
/// while noise above ωn is attenuated like 1/s (velocity). The gains g are set so that the
/// three discrete poles are exactly the continuous ones mapped by z = e^{sh}, so the behaviour
/// does not depend on the rate. Start-up transient: about 8/ωn; start from a known state with
/// [`VelocityEstimator::init`] to avoid it.
///
/// Measured on a 4 Hz, 1.33 rad wingbeat at 7 kHz and 16384 counts/rev (the test
/// `velocity_estimator_tracks_a_wingbeat`; noise = quantized minus exact-angle response):
///
/// | bandwidth | gain error | phase lag | quantization noise (RMS) |
/// |---|---|---|---|
/// | 20 Hz | +9.7 % | 51 mrad | 0.0018 rad/s |
/// | 40 Hz (default) | +2.8 % | 7.4 mrad (≈ 0.3 ms) | 0.0054 rad/s |
/// | 80 Hz | +0.7 % | 0.9 mrad | 0.017 rad/s |
/// | 160 Hz | +0.2 % | 0.1 mrad | 0.053 rad/s |
///
/// The default, 40 Hz, gave the smallest momentum-observer error (tethered, load-cell mode,
/// K = 500 rad/s) in a sweep of 10–60 Hz at 3 and 4 Hz wingbeats: the observer turns velocity
/// noise into force noise, so above ~40 Hz noise dominates and below it the lag does. For
/// offline processing, [`zero_phase_velocity`] has no lag at all.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityEstimator {
    h: f64,
    gains: [f64; 3],
    state: [f64; 3],
    started: bool,
}

impl VelocityEstimator {
    /// A filter for samples at `rate_hz` with bandwidth `bandwidth_hz` (the triple pole).
    /// Non-positive or non-finite inputs are replaced by 7 kHz and the default bandwidth
    /// (configuration parsing rejects them earlier with a message).
    pub fn new(rate_hz: f64, bandwidth_hz: f64) -> Self {
        let rate = if rate_hz.is_finite() && rate_hz > 0.0 {
            rate_hz
        } else {
            7000.0
        };
        let bw = if bandwidth_hz.is_finite() && bandwidth_hz > 0.0 {
            bandwidth_hz
        } else {
            DEFAULT_VELOCITY_BANDWIDTH_HZ
        };
        let h = 1.0 / rate;
        let z = (-2.0 * PI * bw * h).exp();
        // Target characteristic polynomial (x − z)³ = x³ + c₂x² + c₁x + c₀.
        let target = [-z * z * z, 3.0 * z * z, -3.0 * z];
        VelocityEstimator {
            h,
            gains: place_poles(h, target),
            state: [0.0; 3],
            started: false,
        }
    }

    /// Starts the filter from a known angle and velocity, at zero acceleration.
    pub fn init(&mut self, angle: f64, velocity: f64) {
        self.state = [angle, velocity, 0.0];
        self.started = true;
    }

    /// Feeds one measured angle; returns the filtered angle and the velocity estimate. The
    /// first sample (without [`VelocityEstimator::init`]) starts the filter at rest there.
    pub fn update(&mut self, measured: f64) -> (f64, f64) {
        if !self.started {
            self.init(measured, 0.0);
            return (self.state[0], self.state[1]);
        }
        let p = predict(self.h, self.state);
        let e = measured - p[0];
        for (s, (pi, g)) in self.state.iter_mut().zip(p.iter().zip(&self.gains)) {
            *s = pi + g * e;
        }
        (self.state[0], self.state[1])
    }

    /// The correction gains (g₁, g₂, g₃) in use.
    pub fn gains(&self) -> [f64; 3] {
        self.gains
    }

    /// Closed-loop characteristic polynomial [c₀, c₁, c₂] of x³ + c₂x² + c₁x + c₀ (for tests).
    pub fn characteristic_polynomial(&self) -> [f64; 3] {
        charpoly(self.h, self.gains)
    }
}

/// Constant-acceleration prediction over one step.
fn predict(h: f64, s: [f64; 3]) -> [f64; 3] {
    [s[0] + s[1] * h + 0.5 * s[2] * h * h, s[1] + s[2] * h, s[2]]
}

/// Characteristic polynomial of the closed loop A = (I − g e₁ᵀ) F, as [c₀, c₁, c₂] of
/// x³ + c₂x² + c₁x + c₀ = x³ − tr(A)x² + m₂(A)x − det(A).
fn charpoly(h: f64, g: [f64; 3]) -> [f64; 3] {
    let f = [[1.0, h, 0.5 * h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]];
    let mut a = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] = f[i][j] - g[i] * f[0][j];
        }
    }
    let tr = a[0][0] + a[1][1] + a[2][2];
    let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0] + a[0][0] * a[2][2] - a[0][2] * a[2][0]
        + a[1][1] * a[2][2]
        - a[1][2] * a[2][1];
    [-det3(&a), m2, -tr]
}

fn det3(a: &[[f64; 3]; 3]) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}

/// Gains whose closed-loop polynomial is `target`. The polynomial is affine in the gains (the
/// correction is rank one), so probing it at unit gains gives a 3×3 linear system. The gains
/// are solved in the dimensionless form (g₁, g₂h, g₃h²), which keeps the system O(1).
fn place_poles(h: f64, target: [f64; 3]) -> [f64; 3] {
    let scale = [1.0, 1.0 / h, 1.0 / (h * h)];
    let c0 = charpoly(h, [0.0; 3]);
    let mut m = [[0.0; 3]; 3];
    for j in 0..3 {
        let mut g = [0.0; 3];
        g[j] = scale[j];
        let c = charpoly(h, g);
        for i in 0..3 {
            m[i][j] = c[i] - c0[i];
        }
    }
    let rhs = [target[0] - c0[0], target[1] - c0[1], target[2] - c0[2]];
    // Cramer's rule on the dimensionless system (det = 1/2 for this F).
    let d = det3(&m);
    let mut out = [0.0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let mut mk = m;
        for i in 0..3 {
            mk[i][k] = rhs[i];
        }
        *o = det3(&mk) / d * scale[k];
    }
    out
}

/// The encoders of all joints of a model, each with its velocity estimator.
#[derive(Clone, Debug)]
pub struct JointEncoders {
    encoder: Encoder,
    estimators: Vec<VelocityEstimator>,
}

impl JointEncoders {
    /// `n` joints, all with `encoder`, sampled at `rate_hz`.
    pub fn new(encoder: &Encoder, n: usize, rate_hz: f64) -> Self {
        JointEncoders {
            encoder: encoder.clone(),
            estimators: vec![encoder.velocity_estimator(rate_hz); n],
        }
    }

    /// Starts every estimator from a known state (for example the gait at t = 0).
    pub fn init(&mut self, q: &[f64], qd: &[f64]) {
        for ((e, &a), &v) in self.estimators.iter_mut().zip(q).zip(qd) {
            e.init(self.encoder.quantize(a), v);
        }
    }

    /// One sample: from the true angles and velocities, the reported angles (quantized) and
    /// the estimated velocities. An exact encoder passes both through. Does not allocate.
    pub fn measure(&mut self, q: &[f64], qd: &[f64], q_out: &mut [f64], qd_out: &mut [f64]) {
        if self.encoder.is_exact() {
            q_out.copy_from_slice(q);
            qd_out.copy_from_slice(qd);
            return;
        }
        for (i, est) in self.estimators.iter_mut().enumerate() {
            let measured = self.encoder.quantize(q[i]);
            q_out[i] = measured;
            qd_out[i] = est.update(measured).1;
        }
    }
}

/// The sensor configuration of a model (its `sensors` section).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorConfig {
    /// Base seed of every random stream.
    pub seed: u64,
    /// The load cell.
    pub load_cell: LoadCell,
    /// The joint encoders.
    pub encoder: Encoder,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            seed: 1,
            load_cell: LoadCell::default(),
            encoder: Encoder::default(),
        }
    }
}

impl SensorConfig {
    /// Ideal sensors: no noise, no bias, exact encoders (and true velocities).
    pub fn noise_free() -> Self {
        SensorConfig {
            seed: 1,
            load_cell: LoadCell::ideal(),
            encoder: Encoder::exact(),
        }
    }

    /// Whether every sensor is ideal.
    pub fn is_noise_free(&self) -> bool {
        self.load_cell == LoadCell::ideal() && self.encoder.is_exact()
    }

    /// The configuration of a model: its `sensors` section (validated when the model was
    /// parsed, `model::sensors`) over the defaults, or the defaults without one. The `Result`
    /// is the crate's error for symmetry with the other section readers; a parsed model always
    /// gives `Ok`.
    pub fn from_model(model: &model::Model) -> Result<Self, crate::Error> {
        let Some(s) = &model.sensors else {
            return Ok(Self::default());
        };
        let mut cfg = SensorConfig::default();
        if let Some(seed) = s.seed {
            cfg.seed = seed;
        }
        if s.noise_free {
            cfg = SensorConfig::noise_free();
            cfg.seed = s.seed.unwrap_or(cfg.seed);
            return Ok(cfg);
        }
        let lc = &s.load_cell;
        let cell = &mut cfg.load_cell;
        cell.force_noise_n = lc.force_noise_n.unwrap_or(cell.force_noise_n);
        cell.torque_noise_nm = lc.torque_noise_nm.unwrap_or(cell.torque_noise_nm);
        cell.force_bias_n = lc.force_bias_n.unwrap_or(cell.force_bias_n);
        cell.torque_bias_nm = lc.torque_bias_nm.unwrap_or(cell.torque_bias_nm);
        let e = &s.encoder;
        let enc = &mut cfg.encoder;
        enc.counts_per_rev = e.counts_per_rev.unwrap_or(enc.counts_per_rev);
        enc.velocity_bandwidth_hz = e.velocity_bandwidth_hz.unwrap_or(enc.velocity_bandwidth_hz);
        enc.velocity = match e.velocity {
            None | Some(model::sensors::Velocity::Tracking) => VelocityMethod::Tracking,
            Some(model::sensors::Velocity::ZeroPhase { half_window_s }) => {
                VelocityMethod::ZeroPhase {
                    half_window_s: half_window_s.unwrap_or(DEFAULT_ZERO_PHASE_HALF_WINDOW_S),
                }
            }
        };
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_gives_bit_identical_load_cell_samples() {
        let lc = LoadCell::default();
        let w = [0.1, -0.2, 0.3, 1e-3, -2e-3, 3e-3];
        let run = |seed, stream| {
            let mut r = rng(seed, stream);
            (0..1000)
                .flat_map(|_| lc.measure(&mut r, w))
                .map(f64::to_bits)
                .collect::<Vec<u64>>()
        };
        assert_eq!(run(7, 0), run(7, 0));
        assert_ne!(run(7, 0), run(8, 0));
        assert_ne!(run(7, 0), run(7, 1));
    }

    #[test]
    fn load_cell_noise_and_bias_statistics() {
        let lc = LoadCell {
            force_noise_n: 3e-3,
            torque_noise_nm: 15e-6,
            force_bias_n: [0.01, -0.02, 0.0],
            torque_bias_nm: [0.0, 1e-4, 0.0],
        };
        let w = [0.5, 0.0, -1.0, 0.0, 1e-3, 0.0];
        let mut r = rng(42, 3);
        let n = 200_000;
        let mut sum = [0.0; 6];
        let mut sq = [0.0; 6];
        for _ in 0..n {
            let m = lc.measure(&mut r, w);
            for i in 0..6 {
                let d = m[i] - w[i];
                sum[i] += d;
                sq[i] += d * d;
            }
        }
        for i in 0..6 {
            let (sigma, bias) = if i < 3 {
                (lc.force_noise_n, lc.force_bias_n[i])
            } else {
                (lc.torque_noise_nm, lc.torque_bias_nm[i - 3])
            };
            let mean = sum[i] / n as f64;
            let std = (sq[i] / n as f64 - mean * mean).sqrt();
            // Standard error of the mean is σ/√n ≈ 0.0022σ; of the std ≈ 0.0016σ.
            assert!((mean - bias).abs() < 0.01 * sigma, "axis {i}: mean {mean}");
            assert!((std / sigma - 1.0).abs() < 0.01, "axis {i}: std {std}");
        }
    }

    #[test]
    fn ideal_load_cell_is_exact() {
        let w = [0.1, -0.2, 0.3, 1e-3, -2e-3, 3e-3];
        let mut r = rng(1, 0);
        assert_eq!(LoadCell::ideal().measure(&mut r, w), w);
    }

    #[test]
    fn encoder_quantization_step() {
        let e = Encoder::default();
        let step = 2.0 * PI / 16384.0;
        assert_eq!(e.step(), step);
        assert_eq!(e.quantize(0.0), 0.0);
        assert_eq!(e.quantize(0.49 * step), 0.0);
        assert_eq!(e.quantize(0.51 * step), step);
        assert_eq!(e.quantize(-1.49 * step), -step);
        assert_eq!(e.quantize(100.2 * step), 100.0 * step);
        // Error within half a count everywhere, and outputs are whole counts.
        for k in 0..10_000 {
            let a = -3.0 + k as f64 * 6e-4 + 1e-7;
            let q = e.quantize(a);
            assert!((q - a).abs() <= 0.5 * step + 1e-15);
            let counts = q / step;
            assert!((counts - counts.round()).abs() < 1e-9);
        }
        assert_eq!(Encoder::exact().quantize(0.123456789), 0.123456789);
    }

    /// Runs the estimator on d/dt [amp sin ωt] sampled at 7 kHz. Returns (gain − 1, phase lag)
    /// of the response to exact angles (fit of A cos ωt + B sin ωt), the RMS of the
    /// quantization-induced error (quantized run minus exact run), and the NRMSE of the
    /// quantized run against the true velocity.
    fn track_sinusoid(bw: f64, amp: f64, f: f64) -> (f64, f64, f64, f64) {
        let enc = Encoder {
            velocity_bandwidth_hz: bw,
            ..Encoder::default()
        };
        let rate = 7000.0;
        let w = 2.0 * PI * f;
        let (mut exact, mut quant) = (enc.velocity_estimator(rate), enc.velocity_estimator(rate));
        exact.init(0.0, amp * w);
        quant.init(enc.quantize(0.0), amp * w);
        let n = 14_000;
        let (mut cc, mut ss, mut cs, mut vc, mut vs) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut noise, mut se, mut sv) = (0.0, 0.0, 0.0);
        for k in 1..=n {
            let t = k as f64 / rate;
            let angle = amp * (w * t).sin();
            let ve = exact.update(angle).1;
            let vq = quant.update(enc.quantize(angle)).1;
            let (s, c) = (w * t).sin_cos();
            cc += c * c;
            ss += s * s;
            cs += c * s;
            vc += ve * c;
            vs += ve * s;
            noise += (vq - ve).powi(2);
            se += (vq - amp * w * c).powi(2);
            sv += (amp * w * c).powi(2);
        }
        let det = cc * ss - cs * cs;
        let a = (vc * ss - vs * cs) / det;
        let b = (vs * cc - vc * cs) / det;
        let gain = (a * a + b * b).sqrt() / (amp * w) - 1.0;
        // v = G cos(ωt − lag) = G cos·cos lag + G sin·sin lag, so lag = atan2(B, A).
        let lag = b.atan2(a);
        (gain, lag, (noise / n as f64).sqrt(), (se / sv).sqrt())
    }

    /// The velocity estimator tracks a wing-like sinusoid from quantized angles with the gain,
    /// lag and noise documented on [`VelocityEstimator`], and beats a raw difference.
    #[test]
    fn velocity_estimator_tracks_a_wingbeat() {
        let (gain, lag, noise, nrmse) = track_sinusoid(DEFAULT_VELOCITY_BANDWIDTH_HZ, 1.33, 4.0);
        // Theory at 40 Hz: +3(ω/ωn)² = +3 %, lag 8(ω/ωn)³ = 8 mrad (higher-order terms lower
        // both a little: measured +2.8 %, 7.4 mrad).
        assert!((gain - 0.028).abs() < 0.002, "gain error {gain}");
        assert!(lag > 0.006 && lag < 0.009, "lag {lag}");
        assert!(noise < 0.007, "noise {noise}");
        assert!(nrmse < 0.035, "NRMSE {nrmse}");
        // Bandwidth trades lag for noise.
        let (g80, l80, n80, _) = track_sinusoid(80.0, 1.33, 4.0);
        assert!((g80 - 0.0075).abs() < 0.001 && l80 < 1.5e-3 && n80 > 2.0 * noise);
        // A raw finite difference (centred on its half-sample delay) is far noisier.
        let enc = Encoder::default();
        let (amp, w, rate) = (1.33, 2.0 * PI * 4.0, 7000.0);
        let (mut fe, mut sv, mut prev) = (0.0, 0.0, enc.quantize(0.0));
        for k in 1..=14_000 {
            let t = k as f64 / rate;
            let q = enc.quantize(amp * (w * t).sin());
            let truth = amp * w * (w * (t - 0.5 / rate)).cos();
            fe += ((q - prev) * rate - truth).powi(2);
            sv += truth * truth;
            prev = q;
        }
        // Its error is almost all quantization noise (≈ Δ·rate/√6 ≈ 1.1 rad/s RMS).
        let fd_rms = (fe / 14_000.0).sqrt();
        assert!(fd_rms > 0.5 && fd_rms > 50.0 * noise, "difference {fd_rms}");
        assert!((fe / sv).sqrt() > nrmse);
    }

    /// Pole placement: the discrete closed loop has the triple pole e^{−ωn h}, and a constant
    /// acceleration is tracked with zero steady-state velocity error.
    #[test]
    fn velocity_estimator_poles_and_constant_acceleration() {
        let est = VelocityEstimator::new(7000.0, 80.0);
        let z = (-2.0 * PI * 80.0 / 7000.0f64).exp();
        let c = est.characteristic_polynomial();
        let want = [-z * z * z, 3.0 * z * z, -3.0 * z];
        for i in 0..3 {
            assert!(
                (c[i] - want[i]).abs() < 1e-12,
                "c{i}: {} vs {}",
                c[i],
                want[i]
            );
        }
        let mut est = VelocityEstimator::new(7000.0, 80.0);
        let mut v = 0.0;
        let n = 7000;
        for k in 0..=n {
            let t = k as f64 / 7000.0;
            v = est.update(0.3 + 2.5 * t + 4.0 * t * t).1;
        }
        let truth = 2.5 + 8.0 * (n as f64 / 7000.0);
        assert!((v - truth).abs() < 1e-8, "{v} vs {truth}");
    }

    #[test]
    fn zero_phase_velocity_has_no_lag() {
        let enc = Encoder::default();
        let (amp, w, rate) = (1.33, 2.0 * PI * 4.0, 7000.0);
        let n = 14_000;
        let angles: Vec<f64> = (0..n)
            .map(|k| enc.quantize(amp * (w * k as f64 / rate).sin()))
            .collect();
        let m = 35;
        let v = zero_phase_velocity(&angles, rate, m);
        assert_eq!(v.len(), n);
        // Interior: gain 3(sin x − x cos x)/x³, no phase shift, small noise.
        let x = w * m as f64 / rate;
        let gain = 3.0 * (x.sin() - x * x.cos()) / x.powi(3);
        let (mut se, mut sv) = (0.0, 0.0);
        for (k, vk) in v.iter().enumerate().take(n - m).skip(m) {
            let truth = gain * amp * w * (w * k as f64 / rate).cos();
            se += (vk - truth).powi(2);
            sv += truth * truth;
        }
        let rms = (se / (n - 2 * m) as f64).sqrt();
        assert!(rms < 0.01, "noise {rms}");
        assert!((se / sv).sqrt() < 5e-4);
        // The ends (a shifted quadratic fit): the error is the fit's bias from the cubic term
        // (≈ 0.1 rad/s here), under 1 % of the velocity amplitude; a one-sample difference
        // would be off by up to a count per sample, 2.7 rad/s.
        let (mut se_end, mut count) = (0.0, 0);
        for (k, vk) in v.iter().enumerate() {
            if k < m || k + m >= n {
                let truth = amp * w * (w * k as f64 / rate).cos();
                se_end += (vk - truth).powi(2);
                count += 1;
            }
        }
        let rms_end = (se_end / count as f64).sqrt();
        println!("zero-phase velocity RMS error: interior {rms}, ends {rms_end} rad/s");
        assert!(
            rms_end < 0.01 * amp * w,
            "end error {rms_end} (interior {rms})"
        );
        // Exact on a line and on a quadratic, including the ends and a record shorter than the
        // window.
        for len in [50, 7, 2] {
            let line: Vec<f64> = (0..len).map(|k| 0.2 + 3.0 * k as f64 / rate).collect();
            for vk in zero_phase_velocity(&line, rate, 10) {
                assert!((vk - 3.0).abs() < 1e-9, "{vk}");
            }
        }
        let quad = |k: usize| {
            let t = k as f64 / rate;
            (0.2 + 3.0 * t + 40.0 * t * t, 3.0 + 80.0 * t)
        };
        let q: Vec<f64> = (0..60).map(|k| quad(k).0).collect();
        for (k, vk) in zero_phase_velocity(&q, rate, 10).iter().enumerate() {
            assert!(
                (vk - quad(k).1).abs() < 1e-8,
                "sample {k}: {vk} vs {}",
                quad(k).1
            );
        }
        assert_eq!(zero_phase_velocity(&[1.0], rate, 3), vec![0.0]);
    }

    #[test]
    fn offline_velocity_replaces_qd_columns() {
        let rate = 7000.0;
        let enc = Encoder::default();
        let coords = vec!["a".to_string()];
        let t: Vec<f64> = (0..200).map(|k| k as f64 / rate).collect();
        let q: Vec<f64> = t.iter().map(|&t| enc.quantize(2.0 * t)).collect();
        let make = || {
            observer::log::Log::from_columns(vec![
                ("t".into(), t.clone()),
                ("q_a".into(), q.clone()),
                ("qd_a".into(), vec![0.0; t.len()]),
            ])
            .expect("log")
        };
        let mut log = make();
        assert!(
            !enc.apply_offline_velocity(&mut log, &coords, rate)
                .expect("ok")
        );
        assert_eq!(log, make());
        let zp = Encoder {
            velocity: VelocityMethod::ZeroPhase {
                half_window_s: 0.007,
            },
            ..Encoder::default()
        };
        assert!(
            zp.apply_offline_velocity(&mut log, &coords, rate)
                .expect("ok")
        );
        assert_eq!(
            log.column("qd_a").expect("qd"),
            zero_phase_velocity(&q, rate, 49).as_slice()
        );
        let e = zp
            .apply_offline_velocity(&mut log, &["b".to_string()], rate)
            .expect_err("no q_b");
        assert_eq!(e.column.as_deref(), Some("q_b"));
    }

    #[test]
    fn joint_encoders_noise_free_pass_through() {
        let mut j = JointEncoders::new(&Encoder::exact(), 2, 7000.0);
        let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
        j.measure(&[0.1, 0.2], &[3.0, 4.0], &mut q, &mut qd);
        assert_eq!((q, qd), ([0.1, 0.2], [3.0, 4.0]));
        let mut j = JointEncoders::new(&Encoder::default(), 2, 7000.0);
        j.measure(&[0.1, 0.2], &[3.0, 4.0], &mut q, &mut qd);
        assert_eq!(q[0], Encoder::default().quantize(0.1));
    }

    /// A one-body model with this `sensors` section.
    fn with_sensors(section: &str) -> Result<model::Model, model::ModelError> {
        model::parse(
            &format!(
                r#"{{"name": "m", "gravity": 9.81, "base": "floating", "coordinates": [],
                    "bodies": [{{"name": "b", "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]}}],
                    "sensors": {section}}}"#
            ),
            "m.json",
        )
    }

    fn config(section: &str) -> SensorConfig {
        SensorConfig::from_model(&with_sensors(section).expect("valid")).expect("config")
    }

    #[test]
    fn reads_the_sensors_section_over_the_defaults() {
        let c = config(
            r#"{"seed": 9, "load_cell": {"force_noise_n": 0.001, "torque_bias_nm": [1e-6, 0, 0]},
                "encoder": {"counts_per_rev": 4096}}"#,
        );
        assert_eq!(c.seed, 9);
        assert_eq!(c.load_cell.force_noise_n, 0.001);
        assert_eq!(c.load_cell.torque_noise_nm, DEFAULT_TORQUE_NOISE_NM);
        assert_eq!(c.load_cell.torque_bias_nm, [1e-6, 0.0, 0.0]);
        assert_eq!(c.encoder.counts_per_rev, 4096);
        assert_eq!(
            c.encoder.velocity_bandwidth_hz,
            DEFAULT_VELOCITY_BANDWIDTH_HZ
        );
        let c = config(r#"{"seed": 3, "noise_free": true}"#);
        assert!(c.is_noise_free());
        assert_eq!(c.seed, 3);
        assert_eq!(config("{}"), SensorConfig::default());
        assert_eq!(
            config(r#"{"encoder": {"velocity": "zero_phase"}}"#)
                .encoder
                .velocity,
            VelocityMethod::ZeroPhase {
                half_window_s: DEFAULT_ZERO_PHASE_HALF_WINDOW_S
            }
        );
        assert_eq!(
            config(r#"{"encoder": {"velocity": "zero_phase", "zero_phase_half_window_s": 0.01}}"#)
                .encoder
                .velocity,
            VelocityMethod::ZeroPhase {
                half_window_s: 0.01
            }
        );
        assert_eq!(
            config(r#"{"encoder": {"velocity": "tracking"}}"#)
                .encoder
                .velocity,
            VelocityMethod::Tracking
        );
        // Without a section: the defaults.
        let m = with_sensors("{}").expect("valid");
        let bare = model::Model { sensors: None, ..m };
        assert_eq!(
            SensorConfig::from_model(&bare).expect("defaults"),
            SensorConfig::default()
        );
    }

    #[test]
    fn parses_the_aerobat_model() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/aerobat.json");
        let model = model::load(&path).expect("aerobat model");
        let c = SensorConfig::from_model(&model).expect("sensors");
        assert_eq!(c.load_cell.force_noise_n, 0.003);
        assert_eq!(c.load_cell.torque_noise_nm, 1.5e-5);
        assert_eq!(c.encoder.counts_per_rev, 16384);
        assert_eq!(c.seed, 1);
    }
}
