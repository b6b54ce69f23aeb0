//! The model's `gait` section: one harmonic of the crank phase φ = 2π f t per coordinate
//! (observer/doc/DESIGN.md §6).
//!
//! ```json
//! "gait": {
//!   "description": "free text",
//!   "stroke_coordinate": "p_L",
//!   "angles": {
//!     "p_L": {"offset": -0.4, "amplitude": 0.94, "phase": 2.4, "form": "sin"},
//!     "p_R": {"same_as": "p_L"}
//!   }
//! }
//! ```
//!
//! - `angles` names every coordinate of the model once, and nothing else. An entry is a term
//!   `θ = offset + amplitude · sin(φ + phase)` (`"form": "cos"` for cosine; `offset` and
//!   `phase` default to 0, `form` to `"sin"`, `amplitude` is required), or
//!   `{"same_as": "OTHER"}`, which copies another coordinate's term (chains are followed; a
//!   cycle is an error).
//! - `stroke_coordinate` (default `p_L` when the model has it, else the first coordinate)
//!   defines the downstroke: the half-cycle in which it decreases. It must move.

use crate::ModelError;
use crate::file::{Obj, UniqueMap};
use serde::Deserialize;
use std::f64::consts::PI;

/// Sine or cosine term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// offset + amplitude · sin(φ + phase)
    Sin,
    /// offset + amplitude · cos(φ + phase)
    Cos,
}

/// One joint's trajectory: a single harmonic of the crank phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// Constant part (rad, or m for a prismatic coordinate).
    pub offset: f64,
    /// Amplitude (rad or m).
    pub amplitude: f64,
    /// Phase added to φ (rad).
    pub phase: f64,
    /// Sine or cosine.
    pub form: Form,
}

impl Term {
    /// The sine-form phase: cos(x) = sin(x + π/2).
    #[inline]
    pub fn sin_phase(&self) -> f64 {
        match self.form {
            Form::Sin => self.phase,
            Form::Cos => self.phase + 0.5 * PI,
        }
    }

    /// (θ, dθ/dφ, d²θ/dφ²) at crank phase `phi`.
    #[inline]
    pub fn eval_phase(&self, phi: f64) -> (f64, f64, f64) {
        let (s, c) = (phi + self.sin_phase()).sin_cos();
        let a = self.amplitude;
        (self.offset + a * s, a * c, -a * s)
    }
}

/// The validated `gait` section.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitSection {
    /// The free-text description, if any.
    pub description: Option<String>,
    /// The resolved term of each coordinate (`same_as` followed), in model coordinate order.
    pub terms: Vec<Term>,
    /// Index of the stroke coordinate (defines the downstroke); its amplitude is non-zero.
    pub stroke_coordinate: usize,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GaitFile {
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    stroke_coordinate: Option<String>,
    angles: UniqueMap<Obj<AngleFile>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AngleFile {
    #[serde(default)]
    offset: Option<f64>,
    #[serde(default)]
    amplitude: Option<f64>,
    #[serde(default)]
    phase: Option<f64>,
    #[serde(default)]
    form: Option<Form>,
    #[serde(default)]
    same_as: Option<String>,
}

impl AngleFile {
    fn is_link_only(&self) -> bool {
        self.offset.is_none()
            && self.amplitude.is_none()
            && self.phase.is_none()
            && self.form.is_none()
    }
}

pub(crate) fn validate(
    g: GaitFile,
    coordinates: &[String],
    file: &str,
) -> Result<GaitSection, ModelError> {
    let err = |field: &str, msg: &str| ModelError::at(file, "gait", field, msg);
    if let Some((k, _)) = g.angles.0.iter().find(|(k, _)| !coordinates.contains(k)) {
        return Err(err(&format!("angles.{k}"), "not a coordinate of the model"));
    }
    let mut terms = Vec::with_capacity(coordinates.len());
    for name in coordinates {
        terms.push(resolve(&g.angles, name, coordinates.len(), file)?);
    }
    let stroke_name = match g.stroke_coordinate {
        Some(s) => s,
        None if coordinates.iter().any(|c| c == "p_L") => "p_L".to_string(),
        None => coordinates
            .first()
            .cloned()
            .ok_or_else(|| err("", "the model has no coordinates to move"))?,
    };
    let stroke = coordinates
        .iter()
        .position(|c| *c == stroke_name)
        .ok_or_else(|| {
            err(
                "stroke_coordinate",
                &format!("'{stroke_name}' is not a coordinate"),
            )
        })?;
    if terms[stroke].amplitude == 0.0 {
        return Err(err(
            &format!("angles.{stroke_name}.amplitude"),
            "the stroke coordinate must move (non-zero amplitude) to define the downstroke",
        ));
    }
    Ok(GaitSection {
        description: g.description,
        terms,
        stroke_coordinate: stroke,
    })
}

/// The term of `name`, following `same_as` links (at most `limit` of them, so a cycle fails).
fn resolve(
    angles: &UniqueMap<Obj<AngleFile>>,
    name: &str,
    limit: usize,
    file: &str,
) -> Result<Term, ModelError> {
    let err = |field: String, msg: &str| ModelError::at(file, "gait", &field, msg);
    let mut current = name.to_string();
    for _ in 0..=limit {
        let path = format!("angles.{current}");
        let entry = match angles.get(&current) {
            Some(Obj(e)) => e,
            None if current == name => {
                return Err(err(path, "missing: every coordinate needs a gait entry"));
            }
            None => return Err(err(path, "missing (named by same_as)")),
        };
        if let Some(other) = &entry.same_as {
            if !entry.is_link_only() {
                return Err(err(
                    format!("{path}.same_as"),
                    "same_as cannot be combined with other fields",
                ));
            }
            current = other.clone();
            continue;
        }
        let finite = |x: Option<f64>, key: &str| -> Result<f64, ModelError> {
            match x {
                Some(v) if !v.is_finite() => {
                    Err(err(format!("{path}.{key}"), "must be a finite number"))
                }
                Some(v) => Ok(v),
                None => Ok(0.0),
            }
        };
        let amplitude = entry
            .amplitude
            .ok_or_else(|| err(format!("{path}.amplitude"), "missing"))?;
        return Ok(Term {
            offset: finite(entry.offset, "offset")?,
            amplitude: finite(Some(amplitude), "amplitude")?,
            phase: finite(entry.phase, "phase")?,
            form: entry.form.unwrap_or(Form::Sin),
        });
    }
    Err(err(
        format!("angles.{name}.same_as"),
        "same_as links form a cycle",
    ))
}
