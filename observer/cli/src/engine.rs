//! One interface over the two ways to evaluate a model's dynamics: the compiled code of a
//! built-in model (through `generated`'s runtime registry) and the numeric [`Reference`]
//! interpreting any model file. Used by `aerobat dynamics` and `aerobat bench`.
//!
//! Slices use the registry's layout: a floating configuration is `[R_B row-major (9), p_B (3),
//! θ]`, a fixed one is `θ`; matrices are written row-major.

use model::Model;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rbd::reference::{Data, Reference, State};

/// The embedded model file of a built-in model (what `bench` and `dynamics` use without a
/// source tree): the exact file `generated` compiled it from.
pub fn builtin_model_file(name: &str) -> Option<&'static str> {
    generated::model_file(name)
}

/// A model's dynamics, compiled or interpreted.
pub enum Engine {
    /// Compiled code of a built-in model.
    Compiled(&'static generated::ModelEntry),
    /// The numeric reference on a parsed model, with its scratch.
    Interpreted(Box<(Reference, Data)>),
}

/// Names of the built-in (compiled) models.
pub fn builtin_names() -> Vec<&'static str> {
    generated::models().iter().map(|m| m.name).collect()
}

impl Engine {
    /// The compiled engine of built-in model `name`, or an error listing the available ones.
    pub fn compiled(name: &str) -> Result<Self, String> {
        generated::model(name).map(Engine::Compiled).ok_or_else(|| {
            format!(
                "unknown built-in model '{name}'; available: {}",
                builtin_names().join(", ")
            )
        })
    }

    /// The interpreted engine of a parsed model.
    pub fn interpreted(model: &Model) -> Self {
        let r = Reference::new(model);
        let d = Data::new(&r);
        Engine::Interpreted(Box::new((r, d)))
    }

    /// True for a floating base.
    pub fn floating(&self) -> bool {
        match self {
            Engine::Compiled(e) => e.floating,
            Engine::Interpreted(b) => b.0.model().base == model::Base::Floating,
        }
    }

    /// Number of joint coordinates.
    pub fn nj(&self) -> usize {
        match self {
            Engine::Compiled(e) => e.nj,
            Engine::Interpreted(b) => b.0.model().nj(),
        }
    }

    /// Number of generalized velocities.
    pub fn nv(&self) -> usize {
        match self {
            Engine::Compiled(e) => e.nv,
            Engine::Interpreted(b) => b.0.nv(),
        }
    }

    /// Length of the configuration slice.
    pub fn nq(&self) -> usize {
        if self.floating() {
            12 + self.nj()
        } else {
            self.nj()
        }
    }

    /// Evaluates M, C (row-major, nv × nv) and G (nv) at configuration `q` and velocity `v`.
    /// Returns false when a slice has the wrong length.
    pub fn evaluate(
        &mut self,
        q: &[f64],
        v: &[f64],
        m: &mut [f64],
        c: &mut [f64],
        g: &mut [f64],
    ) -> bool {
        let (nq, nv) = (self.nq(), self.nv());
        if q.len() != nq
            || v.len() != nv
            || m.len() != nv * nv
            || c.len() != nv * nv
            || g.len() != nv
        {
            return false;
        }
        match self {
            Engine::Compiled(e) => {
                (e.mass_matrix)(q, m) && (e.coriolis_matrix)(q, v, c) && (e.gravity)(q, g)
            }
            Engine::Interpreted(b) => {
                let (r, d) = &mut **b;
                let state = state_from_slice(r.model(), q);
                let vv = DVector::from_column_slice(v);
                let mm = r.mass_matrix(d, &state);
                let cc = r.coriolis_matrix(d, &state, &vv);
                let gg = r.gravity(d, &state);
                write_row_major(&mm, m);
                write_row_major(&cc, c);
                g.copy_from_slice(gg.as_slice());
                true
            }
        }
    }
}

/// Builds a reference [`State`] from the registry's slice layout (length already checked).
pub fn state_from_slice(model: &Model, q: &[f64]) -> State {
    if model.base == model::Base::Floating {
        State {
            rotation: Matrix3::from_row_slice(&q[..9]),
            position: Vector3::new(q[9], q[10], q[11]),
            joints: DVector::from_column_slice(&q[12..]),
        }
    } else {
        State::from_joints(DVector::from_column_slice(q))
    }
}

/// Writes `a` row-major into `out` (length nrows × ncols).
pub fn write_row_major(a: &DMatrix<f64>, out: &mut [f64]) {
    let n = a.ncols();
    for ((i, j), x) in a
        .iter()
        .enumerate()
        .map(|(k, x)| ((k % a.nrows(), k / a.nrows()), x))
    {
        out[i * n + j] = *x;
    }
}

#[cfg(test)]
mod tests {
    /// Every compiled model has its file embedded, and the embedded file describes it (same
    /// name, size and coordinates).
    #[test]
    fn every_compiled_model_has_its_file_embedded() {
        for m in generated::models() {
            let text = super::builtin_model_file(m.name)
                .unwrap_or_else(|| panic!("model '{}' is not embedded", m.name));
            let parsed = model::parse(text, m.name).expect("embedded model parses");
            assert_eq!(parsed.name, m.name);
            assert_eq!(parsed.nv(), m.nv);
            let coords: Vec<&str> = parsed.coordinates.iter().map(String::as_str).collect();
            assert_eq!(coords, m.coordinates);
        }
    }
}
