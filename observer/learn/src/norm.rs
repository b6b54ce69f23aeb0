//! Per-column standardization, with statistics taken from the training set only.

use serde::{Deserialize, Serialize};

/// `(x − mean) / std` per column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    /// Column means.
    pub mean: Vec<f64>,
    /// Column standard deviations (population); a constant column gets 1 so it maps to 0.
    pub std: Vec<f64>,
}

impl Normalization {
    /// Statistics of the columns of a row-major `rows × cols` matrix (two-pass, for accuracy).
    pub fn fit(data: &[f64], cols: usize) -> Self {
        let rows = data.len() / cols;
        let mut mean = vec![0.0; cols];
        for row in data.chunks_exact(cols) {
            for (m, x) in mean.iter_mut().zip(row) {
                *m += x;
            }
        }
        for m in &mut mean {
            *m /= rows.max(1) as f64;
        }
        let mut var = vec![0.0; cols];
        for row in data.chunks_exact(cols) {
            for ((v, x), m) in var.iter_mut().zip(row).zip(&mean) {
                *v += (x - m) * (x - m);
            }
        }
        let std = var
            .iter()
            .zip(&mean)
            .map(|(v, m)| {
                let s = (v / rows.max(1) as f64).sqrt();
                // A column that is (numerically) constant in training carries no information;
                // a unit scale keeps it finite instead of dividing by ~0.
                if s > 1e-12 * m.abs().max(1.0) { s } else { 1.0 }
            })
            .collect();
        Self { mean, std }
    }

    /// Number of columns.
    pub fn len(&self) -> usize {
        self.mean.len()
    }

    /// Whether there are no columns.
    pub fn is_empty(&self) -> bool {
        self.mean.is_empty()
    }

    /// Normalizes a row-major matrix in place.
    pub fn apply(&self, data: &mut [f64]) {
        for row in data.chunks_exact_mut(self.len()) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = (*x - m) / s;
            }
        }
    }

    /// Maps normalized values back in place.
    pub fn invert(&self, data: &mut [f64]) {
        for row in data.chunks_exact_mut(self.len()) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = *x * s + m;
            }
        }
    }

    /// Whether every statistic is finite and every scale positive.
    pub fn is_valid(&self) -> bool {
        self.mean.len() == self.std.len()
            && self.mean.iter().all(|m| m.is_finite())
            && self.std.iter().all(|s| s.is_finite() && *s > 0.0)
    }
}
