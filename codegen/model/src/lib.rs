//! Stage 1 of the pipeline: parse and validate a model file (observer/doc/DESIGN.md §3).
//!
//! The output, [`Model`], is the constant description every later stage and
//! the numeric reference work from. Nothing here panics on any input: every
//! problem becomes a [`ModelError`] naming the file (with the line and column for
//! malformed JSON and wrongly typed values), the body or joint, and the field.
//!
//! Two passes: serde reads the text into the file's types (the `file` module, and one type per extra
//! section), every object `deny_unknown_fields` and no key twice; then a validation pass checks
//! the values and the tree and builds the [`Model`]. The extra sections (`gait`, `aero`, `rig`,
//! `sensors`) are validated as strictly as the bodies, and reach the simulator typed.

#![forbid(unsafe_code)]
#![warn(missing_docs)]
// `!(x > tol)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod chain;
mod error;
mod file;
pub mod gait;
pub mod plates;
pub mod rig;
pub mod sensors;
mod validate;

pub use error::ModelError;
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
    /// The top-level free-text `description`, if any.
    pub description: Option<String>,
    /// The `gait` section, validated against the coordinates.
    pub gait: Option<gait::GaitSection>,
    /// The `aero` section (plate geometry), validated against the bodies.
    pub aero: Option<plates::Plates>,
    /// The `rig` section.
    pub rig: Option<rig::Rig>,
    /// The `sensors` section.
    pub sensors: Option<sensors::Sensors>,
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

/// Largest model file (bytes): Aerobat's is 4 KB, and a 10,000-body tree fits.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Most bodies a model file may list (validation stays fast; the generator's own limit,
/// `codegen::MAX_BODIES`, is lower).
pub const MAX_FILE_BODIES: usize = 10_000;
/// Most coordinates a model file may list.
pub const MAX_FILE_COORDINATES: usize = 10_000;

/// Reads and validates a model file (at most [`MAX_FILE_BYTES`]).
pub fn load(path: &Path) -> Result<Model, ModelError> {
    use std::io::Read;
    let file = path.display().to_string();
    let cannot =
        |e: std::io::Error| ModelError::at(&file, "", "", format!("cannot read file: {e}"));
    let mut text = String::new();
    std::fs::File::open(path)
        .map_err(cannot)?
        .take(MAX_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(cannot)?;
    parse(&text, &file)
}

/// Parses and validates model JSON (at most [`MAX_FILE_BYTES`]). `file` is used in error
/// messages only.
pub fn parse(text: &str, file: &str) -> Result<Model, ModelError> {
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(ModelError::at(
            file,
            "",
            "",
            format!("larger than {MAX_FILE_BYTES} bytes (model::MAX_FILE_BYTES)"),
        ));
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let file::Obj(raw): file::Obj<file::ModelFile> =
        serde_path_to_error::deserialize(&mut de).map_err(|e| error::from_serde(file, text, e))?;
    // Nothing but whitespace may follow the object.
    de.end().map_err(|e| error::from_json(file, e))?;
    validate::Validator {
        file,
        warnings: Vec::new(),
    }
    .model(raw)
}

/// The error of a command that needs a section the model does not have.
pub fn missing_section(model: &Model, section: &str) -> ModelError {
    ModelError::at(
        "",
        &format!("model '{}'", model.name),
        section,
        format!("missing: this needs the model's '{section}' section"),
    )
}

/// The extra sections a model file may hold besides the tree; the generator ignores them.
pub const SECTIONS: &[&str] = &["gait", "aero", "rig", "sensors"];

const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "union", "core", "std",
];

/// Model names that would collide with the items of the `generated` crate, where each model
/// becomes a module (`generated::NAME`); the build and `aerobat import --name` refuse them.
pub const RESERVED_MODEL_NAMES: &[&str] = &[
    "nalgebra",
    "models",
    "model",
    "sin_cos",
    "write_matrix",
    "write_vector",
    "model_file",
    "Dynamics",
    "ModelEntry",
    "FloatingConfig",
    "FixedConfig",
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
        let p = validate::principal_moments(&[[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
        let mut s = p;
        s.sort_by(f64::total_cmp);
        assert!(
            (s[0] - 1.0).abs() < 1e-12 && (s[1] - 3.0).abs() < 1e-12 && (s[2] - 5.0).abs() < 1e-12
        );
    }
}
