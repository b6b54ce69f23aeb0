//! The Adam optimizer (Kingma & Ba 2015) with bias correction, on a flat parameter vector.

/// Adam state: first and second moment estimates and the step count.
#[derive(Clone, Debug)]
pub struct Adam {
    /// Exponential decay of the first moment.
    pub beta1: f64,
    /// Exponential decay of the second moment.
    pub beta2: f64,
    /// Added to the root of the second moment, for stability.
    pub eps: f64,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
}

impl Adam {
    /// State for `n` parameters with the usual defaults (β₁ 0.9, β₂ 0.999, ε 1e-8).
    pub fn new(n: usize) -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One update of `params` along `grad` with learning rate `lr`.
    pub fn step(&mut self, params: &mut [f64], grad: &[f64], lr: f64) {
        assert!(params.len() == self.m.len() && grad.len() == self.m.len());
        self.t = self.t.saturating_add(1);
        let (b1, b2) = (self.beta1, self.beta2);
        // Bias corrections folded into the step size.
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let step = lr / c1;
        let c2_sqrt = c2.sqrt();
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut())
            .zip(self.v.iter_mut())
        {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= step * *m / (v.sqrt() / c2_sqrt + self.eps);
        }
    }
}

/// Cosine decay of the learning rate from `lr` (at `progress` 0) to `lr · final_fraction` (at
/// `progress` 1), the schedule of every training run.
pub fn cosine_lr(lr: f64, final_fraction: f64, progress: f64) -> f64 {
    let f = final_fraction;
    lr * (f + (1.0 - f) * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos()))
}
