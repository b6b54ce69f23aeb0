//! The model's `aero` section: the geometry of the flat plates that carry aerodynamic load.
//!
//! This is model description, not aerodynamics: the simulator's blade elements and the
//! estimator's centres of pressure both read the plates from here, so neither depends on the
//! other. Each surface is a flat plate in its body's x–y plane (normal = body e3), spanning
//! `y_start..y_end` of the body frame, leading edge at `x = x_le`, chord running along −x. It is
//! cut into `strips` equal spanwise strips whose force acts at the quarter chord.

use crate::file::Obj;
use crate::{Model, ModelError};
use serde::Deserialize;

/// Largest `strips` a model may set (each strip is evaluated at every simulation step).
pub const MAX_STRIPS: usize = 10_000;
/// Most surfaces a model may list (each is evaluated at every simulation step).
pub const MAX_SURFACES: usize = 1_000;

/// One plate, as in the model file.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Body index in the model.
    pub body: usize,
    /// Span start, body y (m).
    pub y_start: f64,
    /// Span end, body y (m).
    pub y_end: f64,
    /// Leading edge, body x (m).
    pub x_le: f64,
    /// Chord (m), along −x.
    pub chord: f64,
}

impl Surface {
    /// Quarter-chord x of the plate (body frame), where every strip's force acts.
    pub fn x_quarter_chord(&self) -> f64 {
        self.x_le - 0.25 * self.chord
    }
}

/// The `aero` section: air density, strip count and plates.
///
/// ```json
/// "aero": {"description": "free text", "rho": 1.225, "strips": 10,
///          "surfaces": [{"body": "wing_L", "y_start": 0, "y_end": 0.1, "x_le": 0.02, "chord": 0.12}]}
/// ```
///
/// `rho` ≥ 0; `strips` a whole number in 1..=[`MAX_STRIPS`]; each surface names a body, has a
/// positive `chord` and `y_end` ≠ `y_start` (a negative span runs along −y).
#[derive(Clone, Debug, PartialEq)]
pub struct Plates {
    /// The free-text description, if any.
    pub description: Option<String>,
    /// Air density (kg/m³).
    pub rho: f64,
    /// Strips per surface, 1..=[`MAX_STRIPS`].
    pub strips: usize,
    /// The surfaces, in file order.
    pub surfaces: Vec<Surface>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AeroFile {
    #[serde(default)]
    description: Option<String>,
    rho: f64,
    strips: f64,
    surfaces: Vec<Obj<SurfaceFile>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SurfaceFile {
    body: String,
    y_start: f64,
    y_end: f64,
    x_le: f64,
    chord: f64,
}

/// Checks the `aero` section against the bodies (given by name, in model order).
pub(crate) fn validate(a: AeroFile, bodies: &[&str], file: &str) -> Result<Plates, ModelError> {
    let err = |field: &str, msg: String| ModelError::at(file, "aero", field, msg);
    if !(a.rho >= 0.0 && a.rho.is_finite()) {
        return Err(err("rho", format!("must be non-negative, got {}", a.rho)));
    }
    let n = a.strips;
    if !(n >= 1.0 && n.fract() == 0.0 && n <= MAX_STRIPS as f64) {
        return Err(err(
            "strips",
            format!("must be a whole number in 1..={MAX_STRIPS}, got {n}"),
        ));
    }
    if a.surfaces.len() > MAX_SURFACES {
        return Err(err(
            "surfaces",
            format!("{} surfaces; at most {MAX_SURFACES}", a.surfaces.len()),
        ));
    }
    let mut surfaces = Vec::with_capacity(a.surfaces.len());
    for (i, Obj(s)) in a.surfaces.into_iter().enumerate() {
        let f = |k: &str| format!("surfaces[{i}].{k}");
        let body = bodies
            .iter()
            .position(|b| *b == s.body)
            .ok_or_else(|| err(&f("body"), format!("no body named '{}'", s.body)))?;
        if !(s.chord > 0.0) {
            return Err(err(
                &f("chord"),
                format!("must be positive, got {}", s.chord),
            ));
        }
        if s.y_end == s.y_start {
            return Err(err(&f("y_end"), "must differ from 'y_start'".into()));
        }
        surfaces.push(Surface {
            body,
            y_start: s.y_start,
            y_end: s.y_end,
            x_le: s.x_le,
            chord: s.chord,
        });
    }
    Ok(Plates {
        description: a.description,
        rho: a.rho,
        strips: n as usize,
        surfaces,
    })
}

impl Plates {
    /// The model's `aero` section; an error names the model when it has none.
    pub fn from_model(model: &Model) -> Result<Self, ModelError> {
        model
            .aero
            .clone()
            .ok_or_else(|| crate::missing_section(model, "aero"))
    }

    /// The strips of surface `s`: `(y, area)` of each strip's centre line (body y, m) and its
    /// plate area (m²), root to tip.
    pub fn strips_of(&self, s: &Surface) -> impl Iterator<Item = (f64, f64)> + '_ {
        let n = self.strips;
        let dy = (s.y_end - s.y_start) / n as f64;
        let (y0, chord) = (s.y_start, s.chord);
        (0..n).map(move |k| (y0 + (k as f64 + 0.5) * dy, chord * dy.abs()))
    }
}
