//! Generalized-momentum observer (observer/doc/DESIGN.md §5).
//!
//! With p = M(q) v and the drift β = Cᵀ(q, v) v − G(q), the equations of motion give
//! ṗ = τ_known + τ_ext + β (this uses Ṁ = C + Cᵀ). The observer
//!
//! ```text
//! r(t) = K ( p(t) − p(0) − ∫₀ᵗ ( τ_known + β + r ) ds )
//! ```
//!
//! satisfies ṙ = K (τ_ext − r): each channel of r is a first-order low-pass of the unknown
//! generalized force τ_ext, with cut-off K (rad/s). (The paper prints ṙ = K r + K u_a, a sign
//! slip; this is the stable, correct form.)
//!
//! # Discretization
//! Write z(t) = p(t) − ∫₀ᵗ (τ_known + β) ds, so that ż = τ_ext and ṙ = K (ż − r). Over one
//! sample interval [t_k, t_k + h] we take τ_ext constant and equal to its mean, Δz/h, where
//!
//! ```text
//! Δz = p_{k+1} − p_k − h/2 (β_k + β_{k+1}) − h/2 (τ_k + τ_{k+1}) − h τ_held
//! ```
//!
//! (the momentum difference is exact; the drift and sampled known forces use the trapezoid rule,
//! second-order accurate; a known force that is held constant over the interval, such as a
//! digital motor command, is integrated exactly as h τ_held). The linear ODE is then solved
//! exactly over the step:
//!
//! ```text
//! r_{k+1} = a r_k + (1 − a) Δz / h,      a = e^{−K h}.
//! ```
//!
//! This is exact for a piecewise-constant τ_ext, unconditionally stable for every K > 0 and
//! every rate (unlike forward Euler, which needs K h < 2 and distorts the pole), and for a step
//! of τ_ext at a sample instant it reproduces r = τ_ext (1 − e^{−K t}) exactly at the samples.
//! Working with differences of p (instead of p − p(0)) avoids growing integrals and their
//! round-off over long logs.

use generated::{Dynamics, FixedConfig, FloatingConfig};
use nalgebra::SVector;
use std::marker::PhantomData;

/// Default sampling rate of the observer (Hz), the rig's 7 kHz.
pub const DEFAULT_RATE_HZ: f64 = 7000.0;

/// A configuration whose entries can be checked for finiteness.
pub trait CheckFinite {
    /// True when every entry is finite.
    fn is_finite(&self) -> bool;
}

impl<const NJ: usize> CheckFinite for FloatingConfig<NJ> {
    fn is_finite(&self) -> bool {
        self.rotation.iter().all(|x| x.is_finite())
            && self.position.iter().all(|x| x.is_finite())
            && self.joints.iter().all(|x| x.is_finite())
    }
}

impl<const NJ: usize> CheckFinite for FixedConfig<NJ> {
    fn is_finite(&self) -> bool {
        self.joints.iter().all(|x| x.is_finite())
    }
}

/// A rejected observer input or configuration.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObserverError {
    /// The gain or rate is not finite and positive.
    #[error("observer: {0}")]
    BadParameter(String),
    /// An input sample holds NaN or infinity (`what` names it); the state is unchanged.
    #[error("observer: sample {sample}: non-finite {what}; sample rejected")]
    NonFinite {
        /// Which input: `q`, `v`, `tau_known`, `tau_held`, or a derived quantity.
        what: &'static str,
        /// Index of the rejected sample (0 = the first sample given).
        sample: u64,
    },
}

/// Discrete-time generalized-momentum observer for the compiled model `D`.
///
/// Allocation-free: all state is fixed-size.
#[derive(Clone, Debug)]
pub struct MomentumObserver<D: Dynamics<NV>, const NV: usize> {
    h: f64,
    /// a = e^{−K h} per channel.
    a: SVector<f64, NV>,
    /// (1 − a) / h per channel.
    b: SVector<f64, NV>,
    gain: SVector<f64, NV>,
    r: SVector<f64, NV>,
    p_prev: SVector<f64, NV>,
    /// β_k + τ_k of the previous sample (trapezoid terms).
    drift_prev: SVector<f64, NV>,
    samples: u64,
    _model: PhantomData<D>,
}

fn is_finite<const N: usize>(x: &SVector<f64, N>) -> bool {
    x.iter().all(|v| v.is_finite())
}

impl<D: Dynamics<NV>, const NV: usize> MomentumObserver<D, NV>
where
    D::Config: CheckFinite,
{
    /// An observer with diagonal gain `gain` (rad/s, each > 0) at `rate_hz` samples per second.
    pub fn new(gain: SVector<f64, NV>, rate_hz: f64) -> Result<Self, ObserverError> {
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(ObserverError::BadParameter(format!(
                "rate must be finite and positive, got {rate_hz}"
            )));
        }
        if let Some(k) = gain.iter().find(|k| !(k.is_finite() && **k > 0.0)) {
            return Err(ObserverError::BadParameter(format!(
                "every gain must be finite and positive, got {k}"
            )));
        }
        let h = 1.0 / rate_hz;
        let a = gain.map(|k| (-k * h).exp());
        let b = a.map(|a| (1.0 - a) / h);
        Ok(MomentumObserver {
            h,
            a,
            b,
            gain,
            r: SVector::zeros(),
            p_prev: SVector::zeros(),
            drift_prev: SVector::zeros(),
            samples: 0,
            _model: PhantomData,
        })
    }

    /// An observer with the same gain `k` on every channel.
    pub fn uniform(k: f64, rate_hz: f64) -> Result<Self, ObserverError> {
        Self::new(SVector::repeat(k), rate_hz)
    }

    /// The gain K (rad/s).
    pub fn gain(&self) -> &SVector<f64, NV> {
        &self.gain
    }

    /// The sample interval h (s).
    pub fn step_seconds(&self) -> f64 {
        self.h
    }

    /// The current estimate r of τ_ext.
    pub fn residual(&self) -> &SVector<f64, NV> {
        &self.r
    }

    /// Number of samples accepted so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Forgets everything: the next sample starts a new run with r = 0.
    pub fn reset(&mut self) {
        self.r = SVector::zeros();
        self.samples = 0;
    }

    /// Feeds one sample: configuration `q`, velocity `v`, and the known generalized force
    /// `tau_known` measured at this sample (integrated with the trapezoid rule). Returns r.
    pub fn step(
        &mut self,
        q: &D::Config,
        v: &SVector<f64, NV>,
        tau_known: &SVector<f64, NV>,
    ) -> Result<&SVector<f64, NV>, ObserverError> {
        self.step_held(q, v, tau_known, &SVector::zeros())
    }

    /// Like [`MomentumObserver::step`], plus a known force `tau_held` that acted, constant,
    /// over the interval that ends at this sample (e.g. the motor command issued at the
    /// previous sample). Ignored on the first sample.
    ///
    /// A non-finite input (or a non-finite derived momentum or drift) is rejected with an
    /// error and leaves the observer exactly as it was.
    pub fn step_held(
        &mut self,
        q: &D::Config,
        v: &SVector<f64, NV>,
        tau_known: &SVector<f64, NV>,
        tau_held: &SVector<f64, NV>,
    ) -> Result<&SVector<f64, NV>, ObserverError> {
        let n = self.samples;
        // Fast path: NaN and ±∞ propagate through M(q)v, Cᵀv − G and the update into p, the
        // drift or r (0·x is ±0 for finite x and NaN otherwise, so one sum checks a vector
        // without branches). Only the base position enters none of them; it is checked
        // with q. The slow path runs only on a rejected sample, to name the input.
        let (p, obs) = D::momentum_observer_vector(q, v);
        let drift = obs + tau_known;
        let r = if n == 0 {
            SVector::zeros()
        } else {
            let half_h = 0.5 * self.h;
            let dz = p - self.p_prev - (drift + self.drift_prev) * half_h - tau_held * self.h;
            self.a.component_mul(&self.r) + self.b.component_mul(&dz)
        };
        let poison = (p * 0.0 + drift * 0.0 + r * 0.0 + tau_held * 0.0).sum();
        if !(poison == 0.0 && q.is_finite()) {
            return Err(self.name_non_finite(q, v, tau_known, tau_held, &p, &drift));
        }
        self.r = r;
        self.p_prev = p;
        self.drift_prev = drift;
        self.samples = n + 1;
        Ok(&self.r)
    }

    /// The error of a rejected sample: the first non-finite input, else the derived quantity.
    #[cold]
    fn name_non_finite(
        &self,
        q: &D::Config,
        v: &SVector<f64, NV>,
        tau_known: &SVector<f64, NV>,
        tau_held: &SVector<f64, NV>,
        p: &SVector<f64, NV>,
        drift: &SVector<f64, NV>,
    ) -> ObserverError {
        let sample = self.samples;
        let what = if !q.is_finite() {
            "q"
        } else if !is_finite(v) {
            "v"
        } else if !is_finite(tau_known) {
            "tau_known"
        } else if !is_finite(tau_held) {
            "tau_held"
        } else if !is_finite(p) {
            "momentum M(q)v"
        } else if !is_finite(drift) {
            "drift Cᵀv − G"
        } else {
            "residual"
        };
        ObserverError::NonFinite { what, sample }
    }
}
