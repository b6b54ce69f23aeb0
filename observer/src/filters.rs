//! Velocity filters for recorded logs: re-estimating joint velocities from quantized angles.
//!
//! The causal tracking filter a real-time controller runs lives with the sensor models in the
//! simulator; this is the offline, zero-phase estimate the estimator applies to any log.

/// Default half-width of the zero-phase window (s): ±7 ms, i.e. ±49 samples at 7 kHz. In a
/// sweep (3 and 4 Hz wingbeats, K = 500 rad/s) ±50 samples brought the load-cell observer's
/// error down to that with exact encoders.
pub const DEFAULT_ZERO_PHASE_HALF_WINDOW_S: f64 = 0.007;

/// Zero-phase (non-causal) joint velocity from a whole record of quantized angles, for
/// offline processing of a log: the slope of a least-squares line (equivalently a quadratic,
/// Savitzky–Golay) fitted over a centred window of ±`half_window` samples,
/// `v_i = Σ k θ_{i+k} / (h Σ k²)`. It has no lag; for a sinusoid its gain is
/// 3(sin x − x cos x)/x³ ≈ 1 − x²/10 with x = ω·half_window·h, and quantization noise is reduced
/// by √(Σk²).
///
/// Within `half_window` samples of either end the centred window does not fit, so the window
/// keeps its length and is shifted inside the record, and the velocity is the slope at sample
/// i of a least-squares quadratic: exact for quadratics, unbiased where a straight line
/// through an off-centre window would read the curvature as velocity, and with a noise of the
/// same order as in the interior (a shrinking window, down to a one-sample difference at the
/// very end, would pass a whole count per sample: ±2.7 rad/s at 7 kHz and 14 bits, which the
/// momentum observer turns into a force of order 1 N). Records shorter than the window use
/// the whole record. Returns one velocity per angle.
pub fn zero_phase_velocity(angles: &[f64], rate_hz: f64, half_window: usize) -> Vec<f64> {
    let n = angles.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let m = half_window.max(1);
    let len = (2 * m + 1).min(n);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        if i >= m && i + m < n {
            let mut num = 0.0;
            for k in 1..=m {
                num += k as f64 * (angles[i + k] - angles[i - k]);
            }
            let mf = m as f64;
            let sum_k2 = mf * (mf + 1.0) * (2.0 * mf + 1.0) / 3.0; // Σ_{k=−m..m} k²
            out.push(num * rate_hz / sum_k2);
        } else {
            let lo = i.saturating_sub(m).min(n - len);
            out.push(edge_slope(&angles[lo..lo + len], i - lo) * rate_hz);
        }
    }
    out
}

/// Slope (per sample) at index `at` of the least-squares quadratic through `window`; a line
/// when the window has only two samples.
fn edge_slope(window: &[f64], at: usize) -> f64 {
    let origin = window[at];
    // Normal equations in the offset x = j − at, with θ taken relative to θ_at.
    let (mut s, mut t) = ([0.0; 5], [0.0; 3]);
    for (j, &theta) in window.iter().enumerate() {
        let x = j as f64 - at as f64;
        let y = theta - origin;
        let mut p = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += p;
            if k < 3 {
                t[k] += p * y;
            }
            p *= x;
        }
    }
    if window.len() < 3 {
        // Line: slope = (n Σxy − Σx Σy) / (n Σx² − (Σx)²).
        return (s[0] * t[1] - s[1] * t[0]) / (s[0] * s[2] - s[1] * s[1]);
    }
    let a = nalgebra::Matrix3::new(s[0], s[1], s[2], s[1], s[2], s[3], s[2], s[3], s[4]);
    let b = nalgebra::Vector3::new(t[0], t[1], t[2]);
    a.lu().solve(&b).map_or(0.0, |c| c[1])
}
