//! Stage 1 of the pipeline: parse and validate a model file (observer/doc/DESIGN.md §3).
//!
//! The output, [`Model`], is the constant description every later stage and
//! the numeric reference work from. Nothing here panics on any input: every
//! problem becomes a [`ModelError`] naming the file, the body or joint, and
//! the field.

#![forbid(unsafe_code)]
#![warn(missing_docs)]
// `!(x > tol)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod plates;

use serde_json::{Map, Value};
use std::fmt;
use std::path::Path;

/// Whether the root body is free (6 extra velocity coordinates) or welded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Base {
    /// Root body free in space: `v = [ω_B (body), ṗ_B (world), θ̇]`.
    Floating,
    /// Root body fixed to the world: `v = θ̇`.
    Fixed,
}

/// How an elementary joint moves its body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation by the coordinate (rad) about `axis`.
    Revolute,
    /// Translation by the coordinate (m) along `axis`.
    Prismatic,
}

/// Joint limits: stored and validated, never used by the dynamics.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Limits {
    /// Lowest position (rad or m).
    pub lower: Option<f64>,
    /// Highest position (rad or m).
    pub upper: Option<f64>,
    /// Largest speed magnitude (rad/s or m/s), positive.
    pub velocity: Option<f64>,
    /// Largest effort magnitude (N·m or N), positive.
    pub effort: Option<f64>,
}

/// One elementary movable joint of a body (a `fixed` joint in the file adds none).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint (and coordinate) name; a safe Rust identifier.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit rotation or translation axis, in the frame reached so far.
    pub axis: [f64; 3],
    /// Index of this joint's coordinate in `Model::coordinates`.
    pub coordinate: usize,
    /// Limits, if the file gives any.
    pub limits: Option<Limits>,
}

/// One rigid body of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Body name; a safe Rust identifier.
    pub name: String,
    /// Index of the parent body in `Model::bodies` (always smaller), or `None` for the root.
    pub parent: Option<usize>,
    /// Joint frame origin in the parent's frame.
    pub origin: [f64; 3],
    /// Fixed rotation of the joint frame relative to the parent's frame (row-major; maps
    /// joint-frame vectors to parent-frame vectors), applied after the `origin` translation and
    /// before the joints. The identity unless the file gives `rpy` or `quaternion`.
    pub rotation: [[f64; 3]; 3],
    /// Elementary movable joints, applied in order; none means welded to the parent.
    pub joints: Vec<Joint>,
    /// Mass in kg.
    pub mass: f64,
    /// Centre of mass in the body's own frame.
    pub com: [f64; 3],
    /// Inertia about the centre of mass, body frame, symmetric.
    pub inertia: [[f64; 3]; 3],
}

/// A validated model: the constant description of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Model name; a safe Rust identifier (becomes the generated module name).
    pub name: String,
    /// Gravity magnitude (m/s²), acting along −e3 of the world.
    pub gravity: f64,
    /// Floating or fixed base.
    pub base: Base,
    /// Joint coordinate names, in the order of θ.
    pub coordinates: Vec<String>,
    /// Bodies in topological order (parents before children); `bodies[0]` is the root.
    pub bodies: Vec<Body>,
    /// Warnings raised while validating (for example a normalized axis).
    pub warnings: Vec<String>,
    /// Extra sections (`gait`, `aero`, `rig`, …) kept verbatim for other tools.
    pub extra: Map<String, Value>,
}

impl Model {
    /// Number of joint coordinates.
    pub fn nj(&self) -> usize {
        self.coordinates.len()
    }

    /// Number of generalized velocities (6 + NJ for a floating base).
    pub fn nv(&self) -> usize {
        match self.base {
            Base::Floating => 6 + self.nj(),
            Base::Fixed => self.nj(),
        }
    }

    /// Velocity index of joint coordinate `c`.
    pub fn velocity_index(&self, coordinate: usize) -> usize {
        match self.base {
            Base::Floating => 6 + coordinate,
            Base::Fixed => coordinate,
        }
    }

    /// Index of the body with this name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Total mass of the tree.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }

    /// Everything the equations of motion depend on, and nothing else (not the name, the
    /// limits or the extra sections): two models with equal fingerprints have the same M, C
    /// and G in the same coordinates.
    pub fn dynamics_fingerprint(&self) -> String {
        let bodies: Vec<String> = self
            .bodies
            .iter()
            .map(|b| {
                let joints: Vec<String> = b
                    .joints
                    .iter()
                    .map(|j| format!("{}:{:?}:{:?}:{}", j.name, j.kind, j.axis, j.coordinate))
                    .collect();
                format!(
                    "{}<{:?}|{:?}|{:?}|{:?}|{}|{:?}|{:?}",
                    b.name, b.parent, b.origin, b.rotation, joints, b.mass, b.com, b.inertia
                )
            })
            .collect();
        format!(
            "{}|{:?}|{:?}|{:?}",
            self.gravity, self.base, self.coordinates, bodies
        )
    }

    /// True when a body has a fixed rotation other than the identity.
    pub fn has_rotated_origins(&self) -> bool {
        self.bodies.iter().any(|b| b.rotation != IDENTITY)
    }

    /// True when a joint is prismatic.
    pub fn has_prismatic_joints(&self) -> bool {
        self.bodies
            .iter()
            .flat_map(|b| &b.joints)
            .any(|j| j.kind == JointKind::Prismatic)
    }
}

/// The 3×3 identity, the rotation of an origin without `rpy` or `quaternion`.
pub const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// URDF's roll-pitch-yaw: `R = Rz(yaw) · Ry(pitch) · Rx(roll)` (fixed axes x, then y, then z).
pub fn rpy_matrix(rpy: [f64; 3]) -> [[f64; 3]; 3] {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// The rotation of a unit quaternion `[w, x, y, z]`.
pub fn quaternion_matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A rejected model file.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// File the model came from (or `<memory>`).
    pub file: String,
    /// Where in the model: `body 'arm_L'`, `body 'arm_L' joint 'm_L'`, `coordinates`, … or empty.
    pub location: String,
    /// The offending field, or empty.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if !self.location.is_empty() {
            write!(f, ": {}", self.location)?;
        }
        if !self.field.is_empty() {
            write!(f, ": field '{}'", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ModelError {}

/// Reads and validates a model file.
pub fn load(path: &Path) -> Result<Model, ModelError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ModelError {
        file: file.clone(),
        location: String::new(),
        field: String::new(),
        message: format!("cannot read file: {e}"),
    })?;
    parse(&text, &file)
}

/// Parses and validates model JSON. `file` is used in error messages only.
pub fn parse(text: &str, file: &str) -> Result<Model, ModelError> {
    let value: Value = serde_json::from_str(text).map_err(|e| ModelError {
        file: file.to_string(),
        location: format!("line {}, column {}", e.line(), e.column()),
        field: String::new(),
        message: format!("malformed JSON: {e}"),
    })?;
    Parser {
        file,
        warnings: Vec::new(),
    }
    .model(&value)
}

/// Extra top-level sections that other tools read; the generator ignores them.
pub const EXTRA_SECTIONS: &[&str] = &["description", "gait", "aero", "rig", "sensors"];

const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "union", "core", "std",
];

/// True when `name` is a plain ASCII identifier that is safe to splice into generated Rust.
pub fn is_safe_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    name.len() <= 64
        && (first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name != "_"
        && !RUST_KEYWORDS.contains(&name)
}

struct Parser<'a> {
    file: &'a str,
    warnings: Vec<String>,
}

impl Parser<'_> {
    fn err(&self, location: &str, field: &str, message: impl Into<String>) -> ModelError {
        ModelError {
            file: self.file.to_string(),
            location: location.to_string(),
            field: field.to_string(),
            message: message.into(),
        }
    }

    fn model(mut self, value: &Value) -> Result<Model, ModelError> {
        let obj = value
            .as_object()
            .ok_or_else(|| self.err("", "", "the model must be a JSON object"))?;
        let known = ["name", "gravity", "base", "coordinates", "bodies"];
        let mut extra = Map::new();
        for (key, v) in obj {
            if EXTRA_SECTIONS.contains(&key.as_str()) {
                extra.insert(key.clone(), v.clone());
            } else if !known.contains(&key.as_str()) {
                return Err(self.err(
                    "",
                    key,
                    format!(
                        "unknown field; expected one of {known:?} or an extra section {EXTRA_SECTIONS:?}"
                    ),
                ));
            }
        }
        let name = self.identifier(obj, "", "name")?;
        let gravity = self.number(obj, "", "gravity")?;
        if gravity < 0.0 {
            return Err(self.err("", "gravity", "must be non-negative (it acts along -e3)"));
        }
        let base = match self.string(obj, "", "base")? {
            "floating" => Base::Floating,
            "fixed" => Base::Fixed,
            other => {
                return Err(self.err(
                    "",
                    "base",
                    format!("must be \"floating\" or \"fixed\", got {other:?}"),
                ));
            }
        };
        let coords_v = obj
            .get("coordinates")
            .ok_or_else(|| self.err("", "coordinates", "missing"))?
            .as_array()
            .ok_or_else(|| self.err("", "coordinates", "must be an array of names"))?;
        let mut coordinates = Vec::new();
        for c in coords_v {
            let c = c
                .as_str()
                .ok_or_else(|| self.err("coordinates", "coordinates", "entries must be strings"))?;
            self.check_identifier("coordinates", "coordinates", c)?;
            if coordinates.iter().any(|x: &String| x == c) {
                return Err(self.err(
                    "coordinates",
                    "coordinates",
                    format!("duplicate coordinate '{c}'"),
                ));
            }
            coordinates.push(c.to_string());
        }
        let bodies_v = obj
            .get("bodies")
            .ok_or_else(|| self.err("", "bodies", "missing"))?
            .as_array()
            .ok_or_else(|| self.err("", "bodies", "must be an array"))?;
        if bodies_v.is_empty() {
            return Err(self.err("", "bodies", "must hold at least the root body"));
        }
        let raw: Vec<RawBody> = bodies_v
            .iter()
            .enumerate()
            .map(|(i, b)| self.body(i, b, &coordinates))
            .collect::<Result<_, _>>()?;
        let bodies = self.order(raw)?;
        // Every coordinate is driven by exactly one joint.
        let mut used = vec![None::<String>; coordinates.len()];
        for b in &bodies {
            for j in &b.joints {
                if let Some(other) = &used[j.coordinate] {
                    return Err(self.err(
                        &format!("body '{}' joint '{}'", b.name, j.name),
                        "name",
                        format!("joint name already used by body '{other}'"),
                    ));
                }
                used[j.coordinate] = Some(b.name.clone());
            }
        }
        if let Some(i) = used.iter().position(Option::is_none) {
            return Err(self.err(
                "coordinates",
                "coordinates",
                format!(
                    "coordinate '{}' is not the name of any joint",
                    coordinates[i]
                ),
            ));
        }
        Ok(Model {
            name,
            gravity,
            base,
            coordinates,
            bodies,
            warnings: self.warnings,
            extra,
        })
    }

    fn body(&mut self, index: usize, v: &Value, coords: &[String]) -> Result<RawBody, ModelError> {
        let anon = format!("body #{index}");
        let obj = v
            .as_object()
            .ok_or_else(|| self.err(&anon, "", "must be a JSON object"))?;
        let name = self.identifier(obj, &anon, "name")?;
        let loc = format!("body '{name}'");
        let root = index == 0;
        let allowed = [
            "name", "parent", "origin", "joints", "mass", "com", "inertia",
        ];
        for key in obj.keys() {
            if !allowed.contains(&key.as_str()) {
                return Err(self.err(
                    &loc,
                    key,
                    format!("unknown field; expected one of {allowed:?}"),
                ));
            }
        }
        let parent = match obj.get("parent") {
            None | Some(Value::Null) => None,
            Some(Value::String(p)) => Some(p.clone()),
            Some(_) => return Err(self.err(&loc, "parent", "must be a body name")),
        };
        if root && parent.is_some() {
            return Err(self.err(
                &loc,
                "parent",
                "the first body is the root and has no parent",
            ));
        }
        if !root && parent.is_none() {
            return Err(self.err(
                &loc,
                "parent",
                "missing; only the first body (the root) may omit it",
            ));
        }
        let (origin, rotation) = self.origin(obj, &loc)?;
        // The root's frame is the base frame (p_B is its origin): an offset there would mean
        // nothing to the generator and the reference, but would move the simulator's bodies.
        if root && (origin != [0.0; 3] || rotation != IDENTITY) {
            return Err(self.err(
                &loc,
                "origin",
                "the root body's frame is the base frame; omit 'origin' or make it [0, 0, 0]",
            ));
        }
        let mut joints = Vec::new();
        if let Some(jv) = obj.get("joints") {
            let arr = jv
                .as_array()
                .ok_or_else(|| self.err(&loc, "joints", "must be an array"))?;
            if root && !arr.is_empty() {
                return Err(self.err(&loc, "joints", "the root body cannot have joints"));
            }
            for (k, j) in arr.iter().enumerate() {
                if let Some(joint) = self.joint(&loc, k, j, coords)? {
                    joints.push(joint);
                } else if arr.len() > 1 {
                    return Err(self.err(
                        &format!("{loc} joint #{k}"),
                        "type",
                        "a fixed joint must be its body's only joint",
                    ));
                }
            }
        }
        let mass = self.number(obj, &loc, "mass")?;
        if mass <= 0.0 {
            return Err(self.err(&loc, "mass", format!("must be positive, got {mass}")));
        }
        let com = self.vec3(obj, &loc, "com")?;
        let inertia = self.inertia(obj, &loc)?;
        Ok(RawBody {
            body: Body {
                name,
                parent: None,
                origin,
                rotation,
                joints,
                mass,
                com,
                inertia,
            },
            parent,
        })
    }

    /// `origin`: `[x, y, z]`, or `{"xyz": [3], "rpy": [3]}` / `{"xyz": [3], "quaternion":
    /// [w, x, y, z]}` for a fixed rotation too.
    fn origin(
        &mut self,
        obj: &Map<String, Value>,
        loc: &str,
    ) -> Result<([f64; 3], [[f64; 3]; 3]), ModelError> {
        match obj.get("origin") {
            None => Ok(([0.0; 3], IDENTITY)),
            Some(Value::Object(o)) => {
                let allowed = ["xyz", "rpy", "quaternion"];
                for key in o.keys() {
                    if !allowed.contains(&key.as_str()) {
                        return Err(self.err(
                            loc,
                            &format!("origin.{key}"),
                            format!("unknown field; expected one of {allowed:?}"),
                        ));
                    }
                }
                let xyz = match o.get("xyz") {
                    None => [0.0; 3],
                    Some(_) => self.vec3(o, loc, "xyz").map_err(|e| prefix(e, "origin."))?,
                };
                let rotation = match (o.get("rpy"), o.get("quaternion")) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            loc,
                            "origin",
                            "give either 'rpy' or 'quaternion', not both",
                        ));
                    }
                    (Some(_), None) => {
                        rpy_matrix(self.vec3(o, loc, "rpy").map_err(|e| prefix(e, "origin."))?)
                    }
                    (None, Some(_)) => {
                        let q = self
                            .numbers::<4>(o, loc, "quaternion")
                            .map_err(|e| prefix(e, "origin."))?;
                        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                        if !(n > 1e-12) {
                            return Err(self.err(
                                loc,
                                "origin.quaternion",
                                "must be a non-zero [w, x, y, z]",
                            ));
                        }
                        if (n - 1.0).abs() > 1e-12 {
                            self.warnings.push(format!(
                                "{}: {loc}: field 'origin.quaternion': normalized from length {n}",
                                self.file
                            ));
                        }
                        quaternion_matrix(q.map(|x| x / n))
                    }
                    (None, None) => IDENTITY,
                };
                Ok((xyz, rotation))
            }
            Some(_) => Ok((self.vec3(obj, loc, "origin")?, IDENTITY)),
        }
    }

    /// One joint; `None` for a fixed joint (no coordinate, no motion).
    fn joint(
        &mut self,
        body: &str,
        k: usize,
        v: &Value,
        coords: &[String],
    ) -> Result<Option<Joint>, ModelError> {
        let anon = format!("{body} joint #{k}");
        let obj = v
            .as_object()
            .ok_or_else(|| self.err(&anon, "", "must be a JSON object"))?;
        let name = self.identifier(obj, &anon, "name")?;
        let loc = format!("{body} joint '{name}'");
        let allowed = ["name", "type", "axis", "limits"];
        for key in obj.keys() {
            if !allowed.contains(&key.as_str()) {
                return Err(self.err(
                    &loc,
                    key,
                    format!("unknown field; expected one of {allowed:?}"),
                ));
            }
        }
        let kind = match obj.get("type") {
            None => JointKind::Revolute,
            Some(_) => match self.string(obj, &loc, "type")? {
                "revolute" => JointKind::Revolute,
                "prismatic" => JointKind::Prismatic,
                "fixed" => {
                    if coords.contains(&name) {
                        return Err(self.err(
                            &loc,
                            "name",
                            "a fixed joint has no coordinate; remove it from 'coordinates'",
                        ));
                    }
                    if obj.contains_key("axis") || obj.contains_key("limits") {
                        return Err(self.err(
                            &loc,
                            "type",
                            "a fixed joint takes no 'axis' or 'limits'",
                        ));
                    }
                    return Ok(None);
                }
                other => {
                    return Err(self.err(
                        &loc,
                        "type",
                        format!("must be \"revolute\", \"prismatic\" or \"fixed\", got {other:?}"),
                    ));
                }
            },
        };
        let axis = self.vec3(obj, &loc, "axis")?;
        let norm = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        if !(norm > 1e-12) || !norm.is_finite() {
            return Err(self.err(&loc, "axis", "must be a non-zero vector"));
        }
        if (norm - 1.0).abs() > 1e-12 {
            self.warnings.push(format!(
                "{}: {loc}: field 'axis': normalized from length {norm}",
                self.file
            ));
        }
        let limits = match obj.get("limits") {
            None => None,
            Some(Value::Object(l)) => Some(self.limits(l, &loc)?),
            Some(_) => return Err(self.err(&loc, "limits", "must be an object")),
        };
        let coordinate = coords.iter().position(|c| *c == name).ok_or_else(|| {
            self.err(
                &loc,
                "name",
                "joint is missing from the model's 'coordinates' list",
            )
        })?;
        Ok(Some(Joint {
            name,
            kind,
            axis: [axis[0] / norm, axis[1] / norm, axis[2] / norm],
            coordinate,
            limits,
        }))
    }

    fn limits(&self, l: &Map<String, Value>, loc: &str) -> Result<Limits, ModelError> {
        let allowed = ["lower", "upper", "velocity", "effort"];
        let mut out = Limits::default();
        for (key, v) in l {
            let field = format!("limits.{key}");
            if !allowed.contains(&key.as_str()) {
                return Err(self.err(
                    loc,
                    &field,
                    format!("unknown field; expected one of {allowed:?}"),
                ));
            }
            let x = v
                .as_f64()
                .filter(|x| x.is_finite())
                .ok_or_else(|| self.err(loc, &field, "must be a finite number"))?;
            match key.as_str() {
                "lower" => out.lower = Some(x),
                "upper" => out.upper = Some(x),
                "velocity" | "effort" if !(x > 0.0) => {
                    return Err(self.err(loc, &field, format!("must be positive, got {x}")));
                }
                "velocity" => out.velocity = Some(x),
                _ => out.effort = Some(x),
            }
        }
        if let (Some(lo), Some(hi)) = (out.lower, out.upper)
            && lo > hi
        {
            return Err(self.err(loc, "limits", format!("lower ({lo}) is above upper ({hi})")));
        }
        Ok(out)
    }

    fn inertia(&self, obj: &Map<String, Value>, loc: &str) -> Result<[[f64; 3]; 3], ModelError> {
        let v = obj
            .get("inertia")
            .ok_or_else(|| self.err(loc, "inertia", "missing"))?;
        let i = match v {
            Value::Array(_) => {
                let d = self.vec3(obj, loc, "inertia")?;
                [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
            }
            Value::Object(m) => {
                let keys = ["xx", "yy", "zz", "xy", "xz", "yz"];
                for key in m.keys() {
                    if !keys.contains(&key.as_str()) {
                        return Err(self.err(
                            loc,
                            &format!("inertia.{key}"),
                            format!("unknown component; expected one of {keys:?}"),
                        ));
                    }
                }
                let g = |k: &str| -> Result<f64, ModelError> {
                    let field = format!("inertia.{k}");
                    let x = m
                        .get(k)
                        .ok_or_else(|| self.err(loc, &field, "missing"))?
                        .as_f64()
                        .ok_or_else(|| self.err(loc, &field, "must be a number"))?;
                    if !x.is_finite() {
                        return Err(self.err(loc, &field, "must be finite"));
                    }
                    Ok(x)
                };
                let (xx, yy, zz) = (g("xx")?, g("yy")?, g("zz")?);
                let (xy, xz, yz) = (g("xy")?, g("xz")?, g("yz")?);
                [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
            }
            _ => {
                return Err(self.err(
                    loc,
                    "inertia",
                    "must be [Ixx, Iyy, Izz] or {\"xx\",\"yy\",\"zz\",\"xy\",\"xz\",\"yz\"}",
                ));
            }
        };
        check_inertia(&i).map_err(|m| self.err(loc, "inertia", m))?;
        Ok(i)
    }

    fn order(&self, raw: Vec<RawBody>) -> Result<Vec<Body>, ModelError> {
        for (i, b) in raw.iter().enumerate() {
            if raw[..i].iter().any(|o| o.body.name == b.body.name) {
                return Err(self.err(
                    &format!("body '{}'", b.body.name),
                    "name",
                    "duplicate body name",
                ));
            }
            if let Some(p) = &b.parent
                && !raw.iter().any(|o| &o.body.name == p)
            {
                return Err(self.err(
                    &format!("body '{}'", b.body.name),
                    "parent",
                    format!("no body is named '{p}'"),
                ));
            }
        }
        // Topological order from the root; whatever is left over is on a cycle.
        let mut out: Vec<Body> = Vec::with_capacity(raw.len());
        let mut placed = vec![false; raw.len()];
        placed[0] = true;
        out.push(raw[0].body.clone());
        loop {
            let mut progress = false;
            for (i, b) in raw.iter().enumerate() {
                if placed[i] {
                    continue;
                }
                if let Some(p) = out.iter().position(|o| Some(&o.name) == b.parent.as_ref()) {
                    let mut body = b.body.clone();
                    body.parent = Some(p);
                    out.push(body);
                    placed[i] = true;
                    progress = true;
                }
            }
            if !progress {
                break;
            }
        }
        if let Some(i) = placed.iter().position(|p| !p) {
            return Err(self.err(
                &format!("body '{}'", raw[i].body.name),
                "parent",
                "the parent chain forms a cycle and never reaches the root",
            ));
        }
        Ok(out)
    }

    fn string<'v>(
        &self,
        obj: &'v Map<String, Value>,
        loc: &str,
        field: &str,
    ) -> Result<&'v str, ModelError> {
        obj.get(field)
            .ok_or_else(|| self.err(loc, field, "missing"))?
            .as_str()
            .ok_or_else(|| self.err(loc, field, "must be a string"))
    }

    fn identifier(
        &self,
        obj: &Map<String, Value>,
        loc: &str,
        field: &str,
    ) -> Result<String, ModelError> {
        let s = self.string(obj, loc, field)?;
        self.check_identifier(loc, field, s)?;
        Ok(s.to_string())
    }

    fn check_identifier(&self, loc: &str, field: &str, s: &str) -> Result<(), ModelError> {
        if is_safe_identifier(s) {
            Ok(())
        } else {
            Err(self.err(
                loc,
                field,
                format!(
                    "{s:?} is not a safe identifier (ASCII letter or '_' first, then letters, digits, '_'; at most 64; no Rust keyword)"
                ),
            ))
        }
    }

    fn number(&self, obj: &Map<String, Value>, loc: &str, field: &str) -> Result<f64, ModelError> {
        let x = obj
            .get(field)
            .ok_or_else(|| self.err(loc, field, "missing"))?
            .as_f64()
            .ok_or_else(|| self.err(loc, field, "must be a number"))?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(loc, field, "must be finite"))
        }
    }

    fn vec3(
        &self,
        obj: &Map<String, Value>,
        loc: &str,
        field: &str,
    ) -> Result<[f64; 3], ModelError> {
        self.numbers::<3>(obj, loc, field)
    }

    fn numbers<const N: usize>(
        &self,
        obj: &Map<String, Value>,
        loc: &str,
        field: &str,
    ) -> Result<[f64; N], ModelError> {
        let arr = obj
            .get(field)
            .ok_or_else(|| self.err(loc, field, "missing"))?
            .as_array()
            .ok_or_else(|| self.err(loc, field, format!("must be an array of {N} numbers")))?;
        if arr.len() != N {
            return Err(self.err(
                loc,
                field,
                format!("must have {N} numbers, got {}", arr.len()),
            ));
        }
        let mut out = [0.0; N];
        for (o, x) in out.iter_mut().zip(arr) {
            *o = x
                .as_f64()
                .ok_or_else(|| self.err(loc, field, "entries must be numbers"))?;
            if !o.is_finite() {
                return Err(self.err(loc, field, "entries must be finite"));
            }
        }
        Ok(out)
    }
}

/// Puts `origin.` in front of a nested field's name.
fn prefix(mut e: ModelError, p: &str) -> ModelError {
    e.field = format!("{p}{}", e.field);
    e
}

struct RawBody {
    body: Body,
    parent: Option<String>,
}

/// Checks that a symmetric inertia is physical: finite, positive definite, and its principal
/// moments obey the triangle inequality.
fn check_inertia(i: &[[f64; 3]; 3]) -> Result<(), String> {
    if i.iter().flatten().any(|x| !x.is_finite()) {
        return Err("must be finite".into());
    }
    let (xx, yy, zz) = (i[0][0], i[1][1], i[2][2]);
    let (xy, xz, yz) = (i[0][1], i[0][2], i[1][2]);
    // Sylvester's criterion for positive definiteness.
    let m2 = xx * yy - xy * xy;
    let det = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
    if !(xx > 0.0 && m2 > 0.0 && det > 0.0) {
        return Err("must be positive definite (all principal moments > 0)".into());
    }
    let p = principal_moments(i);
    let tol = 1e-9 * (p[0] + p[1] + p[2]);
    for k in 0..3 {
        let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
        if a > b + c + tol {
            return Err(format!(
                "violates the triangle inequality: principal moment {a:e} > {b:e} + {c:e}"
            ));
        }
    }
    Ok(())
}

/// Eigenvalues of a symmetric 3×3 matrix (closed form).
fn principal_moments(a: &[[f64; 3]; 3]) -> [f64; 3] {
    let p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if p1 == 0.0 {
        return [a[0][0], a[1][1], a[2][2]];
    }
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let mut b = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            b[r][c] = (a[r][c] - if r == c { q } else { 0.0 }) / p;
        }
    }
    let det_b = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
        - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let phi = (det_b / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    [e1, 3.0 * q - e1 - e3, e3]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn aerobat() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/aerobat.json"
        ))
        .expect("the shipped model exists")
    }

    #[test]
    fn aerobat_parses() {
        let m = parse(&aerobat(), "aerobat.json").expect("valid");
        assert_eq!(m.nv(), 14);
        assert_eq!(m.bodies.len(), 5);
        assert!((m.total_mass() - 0.030).abs() < 1e-12);
        assert!(m.warnings.is_empty());
    }

    #[test]
    fn schema_additions_parse() {
        let text = r#"{"name": "m", "gravity": 9.81, "base": "fixed", "coordinates": ["a", "s"],
          "bodies": [
            {"name": "root", "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]},
            {"name": "arm", "parent": "root", "origin": {"xyz": [0, 0, 1], "rpy": [0, 0, 1.5707963267948966]},
             "joints": [{"name": "a", "axis": [1, 0, 0], "limits": {"lower": -1, "upper": 1, "effort": 3}}],
             "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]},
            {"name": "slider", "parent": "arm", "origin": {"quaternion": [1, 0, 0, 0]},
             "joints": [{"name": "s", "type": "prismatic", "axis": [0, 0, 2]}],
             "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]},
            {"name": "tip", "parent": "slider", "joints": [{"name": "weld", "type": "fixed"}],
             "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]}
          ]}"#;
        let m = parse(text, "m.json").expect("valid");
        let r = m.bodies[1].rotation;
        assert!((r[0][1] + 1.0).abs() < 1e-15 && (r[1][0] - 1.0).abs() < 1e-15);
        assert_eq!(
            m.bodies[1].joints[0].limits.and_then(|l| l.effort),
            Some(3.0)
        );
        assert_eq!(m.bodies[2].joints[0].kind, JointKind::Prismatic);
        assert_eq!(m.bodies[2].rotation, IDENTITY);
        assert!(m.bodies[3].joints.is_empty());
        assert_eq!(m.warnings.len(), 1, "the prismatic axis was normalized");
        let bad = text.replace(r#""lower": -1"#, r#""lower": 2"#);
        let e = parse(&bad, "m.json").expect_err("lower > upper");
        assert_eq!(e.field, "limits");
        let bad = text.replace(
            r#""type": "fixed""#,
            r#""type": "fixed", "axis": [1, 0, 0]"#,
        );
        assert!(parse(&bad, "m.json").is_err());
    }

    #[test]
    fn principal_moments_of_rotated_diagonal() {
        let p = principal_moments(&[[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
        let mut s = p;
        s.sort_by(f64::total_cmp);
        assert!(
            (s[0] - 1.0).abs() < 1e-12 && (s[1] - 3.0).abs() < 1e-12 && (s[2] - 5.0).abs() < 1e-12
        );
    }
}
