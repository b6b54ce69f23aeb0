//! The model's `aero` section: the geometry of the flat plates that carry aerodynamic load.
//!
//! This is model description, not aerodynamics: the simulator's blade elements and the
//! estimator's centres of pressure both read the plates from here, so neither depends on the
//! other. Each surface is a flat plate in its body's x–y plane (normal = body e3), spanning
//! `y_start..y_end` of the body frame, leading edge at `x = x_le`, chord running along −x. It is
//! cut into `strips` equal spanwise strips whose force acts at the quarter chord.

use crate::Model;
use serde_json::{Map, Value};

/// Largest `strips` a model may set (each strip is evaluated at every simulation step).
pub const MAX_STRIPS: usize = 10_000;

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
#[derive(Clone, Debug, PartialEq)]
pub struct Plates {
    /// Air density (kg/m³).
    pub rho: f64,
    /// Strips per surface, 1..=[`MAX_STRIPS`].
    pub strips: usize,
    /// The surfaces, in file order.
    pub surfaces: Vec<Surface>,
}

fn field<'a>(obj: &'a Map<String, Value>, key: &str, loc: &str) -> Result<&'a Value, String> {
    obj.get(key)
        .ok_or_else(|| format!("{loc}: field '{key}' is missing"))
}

fn number(obj: &Map<String, Value>, key: &str, loc: &str) -> Result<f64, String> {
    let x = field(obj, key, loc)?
        .as_f64()
        .ok_or_else(|| format!("{loc}: field '{key}' must be a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("{loc}: field '{key}' must be finite"))
    }
}

impl Plates {
    /// Reads the model's `aero` section. Errors name the section, surface and field.
    pub fn from_model(model: &Model) -> Result<Self, String> {
        let sec = model
            .extra
            .get("aero")
            .ok_or_else(|| format!("model '{}': no 'aero' section", model.name))?
            .as_object()
            .ok_or("aero: must be an object")?;
        let rho = number(sec, "rho", "aero")?;
        if rho < 0.0 {
            return Err("aero: field 'rho' must be non-negative".into());
        }
        let n = number(sec, "strips", "aero")?;
        if n < 1.0 || n.fract() != 0.0 || n > MAX_STRIPS as f64 {
            return Err(format!(
                "aero: field 'strips' must be a whole number in 1..={MAX_STRIPS}"
            ));
        }
        let list = field(sec, "surfaces", "aero")?
            .as_array()
            .ok_or("aero: field 'surfaces' must be an array")?;
        let mut surfaces = Vec::with_capacity(list.len());
        for (i, s) in list.iter().enumerate() {
            let loc = format!("aero.surfaces[{i}]");
            let s = s.as_object().ok_or(format!("{loc}: must be an object"))?;
            let name = field(s, "body", &loc)?
                .as_str()
                .ok_or(format!("{loc}: field 'body' must be a string"))?;
            let body = model
                .body_index(name)
                .ok_or(format!("{loc}: field 'body': no body named '{name}'"))?;
            let surf = Surface {
                body,
                y_start: number(s, "y_start", &loc)?,
                y_end: number(s, "y_end", &loc)?,
                x_le: number(s, "x_le", &loc)?,
                chord: number(s, "chord", &loc)?,
            };
            if surf.chord <= 0.0 {
                return Err(format!("{loc}: field 'chord' must be positive"));
            }
            if surf.y_end == surf.y_start {
                return Err(format!("{loc}: field 'y_end' must differ from 'y_start'"));
            }
            surfaces.push(surf);
        }
        Ok(Plates {
            rho,
            strips: n as usize,
            surfaces,
        })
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
