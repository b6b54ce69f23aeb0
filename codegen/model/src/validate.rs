//! The validation pass: from the file as serde read it ([`crate::file`]) to the [`Model`].
//!
//! Checks what types cannot: names that are safe Rust identifiers, a physical mass and inertia,
//! unit axes (others are normalized, with a warning), the tree (one root, parents that exist,
//! no cycle, topological order), every coordinate driven by exactly one joint, the joint types'
//! rules and the limits; then the extra sections against the bodies and coordinates.

use crate::file::{
    BaseFile, BodyFile, InertiaFile, JointFile, JointTypeFile, LimitsFile, ModelFile, Obj,
    OriginFile,
};
use crate::{
    Base, Body, IDENTITY, Joint, JointKind, Limits, MAX_FILE_BODIES, MAX_FILE_COORDINATES, Model,
    ModelError, is_safe_identifier, quaternion_matrix, rpy_matrix,
};
use std::collections::{HashMap, HashSet};

pub(crate) struct Validator<'a> {
    pub file: &'a str,
    pub warnings: Vec<String>,
}

struct RawBody {
    body: Body,
    parent: Option<String>,
}

impl Validator<'_> {
    fn err(&self, location: &str, field: &str, message: impl Into<String>) -> ModelError {
        ModelError::at(self.file, location, field, message)
    }

    pub fn model(mut self, f: ModelFile) -> Result<Model, ModelError> {
        self.check_identifier("", "name", &f.name)?;
        if !(f.gravity >= 0.0 && f.gravity.is_finite()) {
            return Err(self.err("", "gravity", "must be non-negative (it acts along -e3)"));
        }
        let base = match f.base {
            BaseFile::Floating => Base::Floating,
            BaseFile::Fixed => Base::Fixed,
        };
        if f.coordinates.len() > MAX_FILE_COORDINATES {
            return Err(self.err(
                "",
                "coordinates",
                format!(
                    "{} coordinates; a model file has at most {MAX_FILE_COORDINATES}",
                    f.coordinates.len()
                ),
            ));
        }
        if f.bodies.len() > MAX_FILE_BODIES {
            return Err(self.err(
                "",
                "bodies",
                format!(
                    "{} bodies; a model file has at most {MAX_FILE_BODIES}",
                    f.bodies.len()
                ),
            ));
        }
        let mut coordinates: Vec<String> = Vec::with_capacity(f.coordinates.len());
        let mut seen = HashSet::new();
        for c in f.coordinates {
            self.check_identifier("coordinates", "coordinates", &c)?;
            if !seen.insert(c.clone()) {
                return Err(self.err(
                    "coordinates",
                    "coordinates",
                    format!("duplicate coordinate '{c}'"),
                ));
            }
            coordinates.push(c);
        }
        if f.bodies.is_empty() {
            return Err(self.err("", "bodies", "must hold at least the root body"));
        }
        let raw: Vec<RawBody> = f
            .bodies
            .into_iter()
            .enumerate()
            .map(|(i, Obj(b))| self.body(i, b, &coordinates))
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
        let names: Vec<&str> = bodies.iter().map(|b| b.name.as_str()).collect();
        let gait = f
            .gait
            .map(|Obj(g)| crate::gait::validate(g, &coordinates, self.file))
            .transpose()?;
        let aero = f
            .aero
            .map(|Obj(a)| crate::plates::validate(a, &names, self.file))
            .transpose()?;
        let rig = f
            .rig
            .map(|Obj(r)| crate::rig::validate(r, self.file))
            .transpose()?;
        let sensors = f
            .sensors
            .map(|Obj(s)| crate::sensors::validate(s, self.file))
            .transpose()?;
        Ok(Model {
            name: f.name,
            gravity: f.gravity,
            base,
            coordinates,
            bodies,
            warnings: self.warnings,
            description: f.description,
            gait,
            aero,
            rig,
            sensors,
        })
    }

    fn body(
        &mut self,
        index: usize,
        b: BodyFile,
        coords: &[String],
    ) -> Result<RawBody, ModelError> {
        self.check_identifier(&format!("body #{index}"), "name", &b.name)?;
        let loc = format!("body '{}'", b.name);
        let root = index == 0;
        if root && b.parent.is_some() {
            return Err(self.err(
                &loc,
                "parent",
                "the first body is the root and has no parent",
            ));
        }
        if !root && b.parent.is_none() {
            return Err(self.err(
                &loc,
                "parent",
                "missing; only the first body (the root) may omit it",
            ));
        }
        let (origin, rotation) = self.origin(b.origin, &loc)?;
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
        if let Some(list) = b.joints {
            if root && !list.is_empty() {
                return Err(self.err(&loc, "joints", "the root body cannot have joints"));
            }
            let n = list.len();
            for (k, Obj(j)) in list.into_iter().enumerate() {
                if let Some(joint) = self.joint(&loc, k, j, coords)? {
                    joints.push(joint);
                } else if n > 1 {
                    return Err(self.err(
                        &format!("{loc} joint #{k}"),
                        "type",
                        "a fixed joint must be its body's only joint",
                    ));
                }
            }
        }
        if !(b.mass > 0.0 && b.mass.is_finite()) {
            return Err(self.err(&loc, "mass", format!("must be positive, got {}", b.mass)));
        }
        if b.com.iter().any(|x| !x.is_finite()) {
            return Err(self.err(&loc, "com", "entries must be finite"));
        }
        let inertia = match b.inertia {
            InertiaFile::Diagonal(d) => [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]],
            InertiaFile::Full(m) => [[m.xx, m.xy, m.xz], [m.xy, m.yy, m.yz], [m.xz, m.yz, m.zz]],
        };
        check_inertia(&inertia).map_err(|m| self.err(&loc, "inertia", m))?;
        Ok(RawBody {
            body: Body {
                name: b.name,
                parent: None,
                origin,
                rotation,
                joints,
                mass: b.mass,
                com: b.com,
                inertia,
            },
            parent: b.parent,
        })
    }

    /// `origin`: `[x, y, z]`, or `{"xyz": [3], "rpy": [3]}` / `{"xyz": [3], "quaternion":
    /// [w, x, y, z]}` for a fixed rotation too.
    fn origin(
        &mut self,
        o: Option<OriginFile>,
        loc: &str,
    ) -> Result<([f64; 3], [[f64; 3]; 3]), ModelError> {
        match o {
            None => Ok(([0.0; 3], IDENTITY)),
            Some(OriginFile::Offset(xyz)) => Ok((xyz, IDENTITY)),
            Some(OriginFile::Frame(o)) => {
                let xyz = o.xyz.unwrap_or([0.0; 3]);
                let rotation = match (o.rpy, o.quaternion) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            loc,
                            "origin",
                            "give either 'rpy' or 'quaternion', not both",
                        ));
                    }
                    (Some(rpy), None) => rpy_matrix(rpy),
                    (None, Some(q)) => {
                        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                        if !(n > 1e-12) || !n.is_finite() {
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
        }
    }

    /// One joint; `None` for a fixed joint (no coordinate, no motion).
    fn joint(
        &mut self,
        body: &str,
        k: usize,
        j: JointFile,
        coords: &[String],
    ) -> Result<Option<Joint>, ModelError> {
        self.check_identifier(&format!("{body} joint #{k}"), "name", &j.name)?;
        let loc = format!("{body} joint '{}'", j.name);
        let kind = match j.kind {
            None | Some(JointTypeFile::Revolute) => JointKind::Revolute,
            Some(JointTypeFile::Prismatic) => JointKind::Prismatic,
            Some(JointTypeFile::Fixed) => {
                if coords.contains(&j.name) {
                    return Err(self.err(
                        &loc,
                        "name",
                        "a fixed joint has no coordinate; remove it from 'coordinates'",
                    ));
                }
                if j.axis.is_some() || j.limits.is_some() {
                    return Err(self.err(
                        &loc,
                        "type",
                        "a fixed joint takes no 'axis' or 'limits'",
                    ));
                }
                return Ok(None);
            }
        };
        let axis = j.axis.ok_or_else(|| self.err(&loc, "axis", "missing"))?;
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
        let limits = j.limits.map(|Obj(l)| self.limits(l, &loc)).transpose()?;
        let coordinate = coords.iter().position(|c| *c == j.name).ok_or_else(|| {
            self.err(
                &loc,
                "name",
                "joint is missing from the model's 'coordinates' list",
            )
        })?;
        Ok(Some(Joint {
            name: j.name,
            kind,
            axis: [axis[0] / norm, axis[1] / norm, axis[2] / norm],
            coordinate,
            limits,
        }))
    }

    fn limits(&self, l: LimitsFile, loc: &str) -> Result<Limits, ModelError> {
        for (key, x) in [
            ("lower", l.lower),
            ("upper", l.upper),
            ("velocity", l.velocity),
            ("effort", l.effort),
        ] {
            let field = format!("limits.{key}");
            match x {
                Some(x) if !x.is_finite() => {
                    return Err(self.err(loc, &field, "must be a finite number"));
                }
                Some(x) if (key == "velocity" || key == "effort") && !(x > 0.0) => {
                    return Err(self.err(loc, &field, format!("must be positive, got {x}")));
                }
                _ => {}
            }
        }
        if let (Some(lo), Some(hi)) = (l.lower, l.upper)
            && lo > hi
        {
            return Err(self.err(loc, "limits", format!("lower ({lo}) is above upper ({hi})")));
        }
        Ok(Limits {
            lower: l.lower,
            upper: l.upper,
            velocity: l.velocity,
            effort: l.effort,
        })
    }

    fn order(&self, raw: Vec<RawBody>) -> Result<Vec<Body>, ModelError> {
        let mut names = HashSet::new();
        for b in &raw {
            if !names.insert(b.body.name.as_str()) {
                return Err(self.err(
                    &format!("body '{}'", b.body.name),
                    "name",
                    "duplicate body name",
                ));
            }
        }
        for b in &raw {
            if let Some(p) = &b.parent
                && !names.contains(p.as_str())
            {
                return Err(self.err(
                    &format!("body '{}'", b.body.name),
                    "parent",
                    format!("no body is named '{p}'"),
                ));
            }
        }
        // Topological order from the root, in passes over the file order (a file already in
        // topological order keeps its order); whatever is left over is on a cycle.
        let mut out: Vec<Body> = Vec::with_capacity(raw.len());
        let mut index: HashMap<&str, usize> = HashMap::new();
        let mut placed = vec![false; raw.len()];
        placed[0] = true;
        out.push(raw[0].body.clone());
        index.insert(raw[0].body.name.as_str(), 0);
        loop {
            let mut progress = false;
            for (i, b) in raw.iter().enumerate() {
                if placed[i] {
                    continue;
                }
                if let Some(&p) = b.parent.as_deref().and_then(|p| index.get(p)) {
                    let mut body = b.body.clone();
                    body.parent = Some(p);
                    index.insert(b.body.name.as_str(), out.len());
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
pub(crate) fn principal_moments(a: &[[f64; 3]; 3]) -> [f64; 3] {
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
