//! URDF import into the project's model format, and URDF / MJCF export of a model.
//!
//! - [`import`] reads a URDF robot description and writes model JSON (observer/doc/DESIGN.md
//!   §3), verified with `model::parse`, the same validation the generator runs.
//! - [`export::to_urdf`] and [`export::to_mjcf`] write a validated [`model::Model`] for
//!   Pinocchio, MuJoCo or any other URDF / MJCF tool, so that their numbers can be compared with
//!   ours.
//!
//! # Why roxmltree
//! URDF is plain XML read once into a tree. `roxmltree` is a maintained, dependency-light
//! (only `memchr`), read-only DOM parser with no `unsafe` in its API surface, byte positions
//! for every node (so each error names the line and column of the element), a node limit
//! against hostile input, and DTDs refused by default (no entity expansion attacks). Crates
//! that model URDF directly (`urdf-rs`) pull in serde-xml machinery, drop positions and accept
//! less strictly; a streaming parser (`quick-xml`) would need a hand-written tree on top.
//!
//! # What is read
//! Links' `<inertial>` (origin `xyz` + `rpy`: the inertia is rotated into the link frame and
//! the centre of mass is `xyz`), joints' `<origin>` (`xyz` + `rpy` → the body `origin`),
//! `<axis>` (default `1 0 0`), the types `revolute`, `continuous` (revolute without position
//! limits), `prismatic` and `fixed`, and `<limit>`. `<visual>`, `<collision>`, meshes,
//! `<transmission>`, `<gazebo>`, `<material>` and anything else are ignored.
//!
//! # Links without mass
//! A link with no `<inertial>` (or with mass 0 and a zero inertia) carries no mass:
//! - if links are welded to it by fixed joints and some of them have mass, their composite
//!   becomes its inertia;
//! - otherwise, reached by a fixed joint (or the root of a fixed base), it is removed and its
//!   joints reattach to its parent with the composed transform; a massless root of a fixed base
//!   gets a nominal 1 kg, unit inertia, which does not enter a fixed base's dynamics;
//! - moved by a joint, with no mass anywhere below it (a massless leaf), it is dropped with
//!   its joints (a coordinate that moves no mass makes M singular), with a warning;
//! - moved by a joint and followed by exactly one joint at the same point (zero `xyz` and
//!   `rpy`), the two joints become one body's joint chain (how [`export::to_urdf`] writes a
//!   body with several joints);
//! - any other massless link moved by a joint and carrying links is an error.
//!
//! A link with mass reached by a fixed joint becomes a body without joints, welded to its
//! parent: its inertia is merged into the parent's by the generator.
//!
//! # Bounds
//! A file of at most [`MAX_FILE_BYTES`] bytes and [`MAX_XML_NODES`] XML nodes, with at most
//! [`MAX_LINKS`] links and [`MAX_JOINTS`] joints.

#![forbid(unsafe_code)]
#![warn(missing_docs)]
// `!(x > tol)` is deliberate: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod export;
pub mod geometry;

use geometry::{MassProps, Mat3};
use model::{Base, IDENTITY};
use roxmltree::{Document, Node};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt;

/// Largest URDF file read, in bytes.
pub const MAX_FILE_BYTES: usize = 8 << 20;
/// Largest number of XML nodes (elements, text, comments) in a file.
pub const MAX_XML_NODES: u32 = 1_000_000;
/// Largest number of `<link>` elements.
pub const MAX_LINKS: usize = 1000;
/// Largest number of `<joint>` elements.
pub const MAX_JOINTS: usize = 1000;

/// A rejected URDF file: one line, `file:line:column: element: message`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {element}: {message}")]
pub struct UrdfError {
    /// The file (as given to [`import`]).
    pub file: String,
    /// 1-based line of the offending element.
    pub line: u32,
    /// 1-based column of the offending element.
    pub column: u32,
    /// The element, for example `<joint name="hip">` or `<origin> of joint 'hip'`.
    pub element: String,
    /// What is wrong.
    pub message: String,
}

/// How serious a [`Notice`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Something the user should know about what was done (a rename, a merge).
    Info,
    /// The result differs from the URDF's intent (a mimic joint, a dropped link).
    Warning,
}

/// Something the importer did that the user should hear about (printed to stderr by the CLI).
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    /// Info or warning.
    pub level: Level,
    /// One line, naming the file and the elements concerned.
    pub text: String,
}

impl fmt::Display for Notice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.level {
            Level::Info => write!(f, "note: {}", self.text),
            Level::Warning => write!(f, "warning: {}", self.text),
        }
    }
}

/// Import options.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Whether the root link is welded to the world or free.
    pub base: Base,
    /// Model name; the robot's `name`, sanitized, when `None`.
    pub name: Option<String>,
    /// Gravity magnitude (m/s²); URDF has none.
    pub gravity: f64,
    /// The coordinate order (the imported, sanitized joint names, each once); depth-first
    /// order when `None`.
    pub coordinates: Option<Vec<String>>,
}

impl Options {
    /// Options with the standard gravity 9.81 m/s² and the robot's own name.
    pub fn new(base: Base) -> Self {
        Options {
            base,
            name: None,
            gravity: 9.81,
            coordinates: None,
        }
    }
}

/// The result of [`import`].
#[derive(Clone, Debug)]
pub struct Imported {
    /// The model file text (JSON), ready to write to `models/NAME.json`.
    pub json: String,
    /// The same model, as `model::parse` validated it.
    pub model: model::Model,
    /// Renames, merges and warnings, in the order they happened.
    pub notices: Vec<Notice>,
}

/// Converts URDF text into model JSON. `file` is used in messages only.
pub fn import(text: &str, file: &str, options: &Options) -> Result<Imported, UrdfError> {
    let at_start = |element: &str, message: String| UrdfError {
        file: file.to_string(),
        line: 1,
        column: 1,
        element: element.to_string(),
        message,
    };
    if text.len() > MAX_FILE_BYTES {
        return Err(at_start(
            "file",
            format!(
                "{} bytes exceed the limit of {MAX_FILE_BYTES} bytes for a URDF file",
                text.len()
            ),
        ));
    }
    if let Some(name) = &options.name
        && model::RESERVED_MODEL_NAMES.contains(&name.as_str())
    {
        return Err(at_start(
            "--name",
            format!(
                "'{name}' is reserved in the generated crate (it holds items of that name); choose another model name"
            ),
        ));
    }
    if let Some(name) = &options.name
        && !model::is_safe_identifier(name)
    {
        return Err(at_start(
            "--name",
            format!(
                "'{name}' is not a safe identifier (ASCII letters, digits and '_', not starting with a digit, not a Rust keyword, at most 64 characters)"
            ),
        ));
    }
    if !(options.gravity >= 0.0) || !options.gravity.is_finite() {
        return Err(at_start(
            "--gravity",
            format!(
                "must be a finite non-negative number, got {}",
                options.gravity
            ),
        ));
    }
    let doc = Document::parse_with_options(
        text,
        roxmltree::ParsingOptions {
            allow_dtd: false,
            nodes_limit: MAX_XML_NODES,
            ..roxmltree::ParsingOptions::default()
        },
    )
    .map_err(|e| {
        let p = e.pos();
        UrdfError {
            file: file.to_string(),
            line: p.row,
            column: p.col,
            element: "XML".to_string(),
            message: one_line(&format!("malformed XML: {e}")),
        }
    })?;
    let mut imp = Importer {
        file,
        doc: &doc,
        links: Vec::new(),
        joints: Vec::new(),
        bodies: Vec::new(),
        notices: Vec::new(),
        floating: options.base == Base::Floating,
    };
    imp.read()?;
    let root = imp.tree()?;
    imp.emit(root, None, Tf::IDENTITY, Vec::new())?;
    imp.finish(options)
}

/// A rigid transform: translation `xyz`, then rotation `rot`. `rpy` is the file's own
/// roll-pitch-yaw when `rot` came straight from it (written back unchanged, so the model
/// rebuilds the identical matrix).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tf {
    xyz: [f64; 3],
    rot: Mat3,
    rpy: Option<[f64; 3]>,
}

impl Tf {
    const IDENTITY: Tf = Tf {
        xyz: [0.0; 3],
        rot: IDENTITY,
        rpy: None,
    };

    fn is_identity(&self) -> bool {
        self.xyz == [0.0; 3] && self.rot == IDENTITY
    }

    /// `self · o`: first `self`, then `o` in the frame `self` reaches.
    fn then(&self, o: &Tf) -> Tf {
        if self.is_identity() {
            return *o;
        }
        if o.is_identity() {
            return *self;
        }
        let p = geometry::apply(&self.rot, &o.xyz);
        Tf {
            xyz: std::array::from_fn(|k| self.xyz[k] + p[k]),
            rot: geometry::mul(&self.rot, &o.rot),
            rpy: if o.rot == IDENTITY {
                self.rpy
            } else if self.rot == IDENTITY {
                o.rpy
            } else {
                None
            },
        }
    }
}

/// Links (or joints) with the transform that reaches them.
type Placed = Vec<(usize, Tf)>;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

/// Where an element starts, and how messages name it.
#[derive(Clone, Debug)]
struct Place {
    line: u32,
    column: u32,
    element: String,
}

struct Link {
    name: String,
    place: Place,
    /// Mass properties in the link frame; `None` when the link carries no mass.
    inertial: Option<MassProps>,
    /// Where the `<inertial>` is, for messages about the inertia.
    inertial_place: Option<Place>,
    parent_joint: Option<usize>,
    /// Child joints in document order.
    children: Vec<usize>,
}

struct UJoint {
    name: String,
    place: Place,
    kind: Kind,
    parent: usize,
    child: usize,
    origin: Tf,
    axis: [f64; 3],
    limits: model::Limits,
    /// The joint it mimics, if any (imported as an independent coordinate).
    mimic: Option<String>,
    /// The axis length in the file, when it was not 1 (the axis is normalized).
    normalized: Option<f64>,
}

/// One body of the output, before names are sanitized.
struct OutBody {
    link: usize,
    parent: Option<usize>,
    origin: Tf,
    joints: Vec<usize>,
    props: MassProps,
}

struct Importer<'a, 'input> {
    file: &'a str,
    doc: &'a Document<'input>,
    links: Vec<Link>,
    joints: Vec<UJoint>,
    bodies: Vec<OutBody>,
    notices: Vec<Notice>,
    floating: bool,
}

impl<'input> Importer<'_, 'input> {
    fn place(&self, node: Node<'_, 'input>, element: String) -> Place {
        let p = self.doc.text_pos_at(node.range().start);
        Place {
            line: p.row,
            column: p.col,
            element,
        }
    }

    fn err(&self, place: &Place, message: impl Into<String>) -> UrdfError {
        UrdfError {
            file: self.file.to_string(),
            line: place.line,
            column: place.column,
            element: one_line(&place.element),
            message: one_line(&message.into()),
        }
    }

    fn note(&mut self, level: Level, text: String) {
        let text = format!("{}: {}", self.file, one_line(&text));
        self.notices.push(Notice { level, text });
    }

    /// The `N` numbers of attribute `attr`, or `default` when it is absent.
    fn numbers<const N: usize>(
        &self,
        node: Node<'_, 'input>,
        place: &Place,
        attr: &str,
        default: Option<[f64; N]>,
    ) -> Result<[f64; N], UrdfError> {
        let Some(text) = node.attribute(attr) else {
            return default
                .ok_or_else(|| self.err(place, format!("attribute '{attr}' is missing")));
        };
        let bad = || {
            self.err(
                place,
                format!(
                    "attribute '{attr}' = \"{}\": expected {N} finite number{}",
                    shorten(text),
                    if N == 1 { "" } else { "s" }
                ),
            )
        };
        let mut out = [0.0; N];
        let mut parts = text.split_ascii_whitespace();
        for x in out.iter_mut() {
            *x = parts
                .next()
                .and_then(|s| s.parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(bad)?;
        }
        if parts.next().is_some() {
            return Err(bad());
        }
        Ok(out)
    }

    fn number(
        &self,
        node: Node<'_, 'input>,
        place: &Place,
        attr: &str,
    ) -> Result<Option<f64>, UrdfError> {
        if node.attribute(attr).is_none() {
            return Ok(None);
        }
        Ok(Some(self.numbers::<1>(node, place, attr, None)?[0]))
    }

    fn origin(&self, parent: Node<'_, 'input>, of: &str) -> Result<Tf, UrdfError> {
        let Some(o) = child(parent, "origin") else {
            return Ok(Tf::IDENTITY);
        };
        let place = self.place(o, format!("<origin> of {of}"));
        let xyz = self.numbers(o, &place, "xyz", Some([0.0; 3]))?;
        let rpy = self.numbers(o, &place, "rpy", Some([0.0; 3]))?;
        Ok(if rpy == [0.0; 3] {
            Tf {
                xyz,
                rot: IDENTITY,
                rpy: None,
            }
        } else {
            Tf {
                xyz,
                rot: model::rpy_matrix(rpy),
                rpy: Some(rpy),
            }
        })
    }

    fn name_of(&self, node: Node<'_, 'input>, what: &str) -> Result<String, UrdfError> {
        match node.attribute("name") {
            Some(n) if !n.is_empty() => Ok(n.to_string()),
            _ => Err(self.err(
                &self.place(node, format!("<{what}>")),
                "attribute 'name' is missing or empty",
            )),
        }
    }

    /// Reads every `<link>` and `<joint>` of `<robot>`.
    fn read(&mut self) -> Result<(), UrdfError> {
        let robot = self.doc.root_element();
        if robot.tag_name().name() != "robot" {
            let place = self.place(robot, format!("<{}>", robot.tag_name().name()));
            return Err(self.err(&place, "the root element must be <robot>"));
        }
        let mut link_index: HashMap<String, usize> = HashMap::new();
        let mut joint_nodes = Vec::new();
        for node in robot.children().filter(Node::is_element) {
            if node
                .tag_name()
                .namespace()
                .is_some_and(|n| n.contains("xacro"))
            {
                let place = self.place(node, format!("<xacro:{}>", node.tag_name().name()));
                return Err(self.err(
                    &place,
                    "this is a xacro file; expand it first (`xacro FILE.urdf.xacro > FILE.urdf`)",
                ));
            }
            match node.tag_name().name() {
                "link" => {
                    let name = self.name_of(node, "link")?;
                    let place = self.place(node, format!("<link name=\"{}\">", shorten(&name)));
                    if self.links.len() == MAX_LINKS {
                        return Err(self.err(
                            &place,
                            format!("more than {MAX_LINKS} links (the importer's limit)"),
                        ));
                    }
                    if link_index.contains_key(&name) {
                        return Err(self.err(&place, "duplicate link name"));
                    }
                    let (inertial, inertial_place) = self.inertial(node, &name)?;
                    link_index.insert(name.clone(), self.links.len());
                    self.links.push(Link {
                        name,
                        place,
                        inertial,
                        inertial_place,
                        parent_joint: None,
                        children: Vec::new(),
                    });
                }
                "joint" => joint_nodes.push(node),
                _ => {}
            }
        }
        if self.links.is_empty() {
            let place = self.place(robot, "<robot>".to_string());
            return Err(self.err(&place, "no <link> element"));
        }
        let mut joint_names: HashMap<String, usize> = HashMap::new();
        for node in joint_nodes {
            let name = self.name_of(node, "joint")?;
            let place = self.place(node, format!("<joint name=\"{}\">", shorten(&name)));
            if self.joints.len() == MAX_JOINTS {
                return Err(self.err(
                    &place,
                    format!("more than {MAX_JOINTS} joints (the importer's limit)"),
                ));
            }
            if joint_names.contains_key(&name) {
                return Err(self.err(&place, "duplicate joint name"));
            }
            let joint = self.joint(node, name, place, &link_index)?;
            if let Some(n) = joint.normalized {
                let text = format!("joint '{}': axis normalized from length {n}", joint.name);
                self.note(Level::Info, text);
            }
            if let Some(m) = &joint.mimic {
                let text = format!(
                    "{}:{}:{}: joint '{}' mimics joint '{m}'; imported as an independent coordinate (the constraint is not modelled)",
                    self.file, joint.place.line, joint.place.column, joint.name
                );
                self.notices.push(Notice {
                    level: Level::Warning,
                    text: one_line(&text),
                });
            }
            let j = self.joints.len();
            joint_names.insert(joint.name.clone(), j);
            if let Some(other) = self.links[joint.child].parent_joint {
                return Err(self.err(
                    &joint.place,
                    format!(
                        "link '{}' already has the parent joint '{}'; a link has at most one parent",
                        self.links[joint.child].name, self.joints[other].name
                    ),
                ));
            }
            self.links[joint.child].parent_joint = Some(j);
            self.links[joint.parent].children.push(j);
            self.joints.push(joint);
        }
        Ok(())
    }

    fn inertial(
        &self,
        link: Node<'_, 'input>,
        name: &str,
    ) -> Result<(Option<MassProps>, Option<Place>), UrdfError> {
        let Some(node) = child(link, "inertial") else {
            return Ok((None, None));
        };
        let of = format!("link '{}'", shorten(name));
        let place = self.place(node, format!("<inertial> of {of}"));
        let origin = self.origin(node, &of)?;
        let mass_node = child(node, "mass").ok_or_else(|| self.err(&place, "no <mass> element"))?;
        let mass_place = self.place(mass_node, format!("<mass> of {of}"));
        let mass = self.numbers::<1>(mass_node, &mass_place, "value", None)?[0];
        let inertia_node =
            child(node, "inertia").ok_or_else(|| self.err(&place, "no <inertia> element"))?;
        let ip = self.place(inertia_node, format!("<inertia> of {of}"));
        let mut c = [0.0; 6];
        for (x, key) in c.iter_mut().zip(["ixx", "iyy", "izz", "ixy", "ixz", "iyz"]) {
            *x = self.numbers::<1>(inertia_node, &ip, key, None)?[0];
        }
        let [xx, yy, zz, xy, xz, yz] = c;
        if mass == 0.0 && c.iter().all(|&x| x == 0.0) {
            return Ok((None, None));
        }
        if !(mass > 0.0) {
            return Err(self.err(&mass_place, format!("mass must be positive, got {mass}")));
        }
        let i = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]];
        // Sylvester's criterion; the triangle inequality is left to model::parse.
        let m2 = xx * yy - xy * xy;
        let det = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
        if !(xx > 0.0 && m2 > 0.0 && det > 0.0) {
            return Err(self.err(&ip, "the inertia is not positive definite"));
        }
        let props = MassProps {
            mass,
            com: [0.0; 3],
            inertia: i,
        }
        .transformed(&origin.xyz, &origin.rot);
        Ok((Some(props), Some(place)))
    }

    fn joint(
        &self,
        node: Node<'_, 'input>,
        name: String,
        place: Place,
        links: &HashMap<String, usize>,
    ) -> Result<UJoint, UrdfError> {
        let kind = match node.attribute("type") {
            Some("revolute") => Kind::Revolute,
            Some("continuous") => Kind::Continuous,
            Some("prismatic") => Kind::Prismatic,
            Some("fixed") => Kind::Fixed,
            Some(t @ ("floating" | "planar")) => {
                return Err(self.err(
                    &place,
                    format!(
                        "a {t} joint inside the tree is not supported; only the root can float (--base floating)"
                    ),
                ));
            }
            Some(t) => {
                return Err(self.err(
                    &place,
                    format!(
                        "unknown joint type \"{}\"; expected revolute, continuous, prismatic or fixed",
                        shorten(t)
                    ),
                ));
            }
            None => return Err(self.err(&place, "attribute 'type' is missing")),
        };
        let end = |tag: &str| -> Result<usize, UrdfError> {
            let n =
                child(node, tag).ok_or_else(|| self.err(&place, format!("no <{tag}> element")))?;
            let p = self.place(n, format!("<{tag}> of joint '{}'", shorten(&name)));
            let link = n
                .attribute("link")
                .ok_or_else(|| self.err(&p, "attribute 'link' is missing"))?;
            links
                .get(link)
                .copied()
                .ok_or_else(|| self.err(&p, format!("no link is named '{}'", shorten(link))))
        };
        let parent = end("parent")?;
        let child_link = end("child")?;
        let of = format!("joint '{}'", shorten(&name));
        let origin = self.origin(node, &of)?;
        let mut axis = [1.0, 0.0, 0.0];
        let mut normalized = None;
        if kind != Kind::Fixed
            && let Some(a) = child(node, "axis")
        {
            let p = self.place(a, format!("<axis> of {of}"));
            axis = self.numbers(a, &p, "xyz", Some(axis))?;
            let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
            if !(n > 1e-12) {
                return Err(self.err(&p, "the axis is zero"));
            }
            if (n - 1.0).abs() > 1e-12 {
                normalized = Some(n);
            }
            axis = axis.map(|x| x / n);
        }
        let mut limits = model::Limits::default();
        if kind != Kind::Fixed
            && let Some(l) = child(node, "limit")
        {
            let p = self.place(l, format!("<limit> of {of}"));
            if kind != Kind::Continuous {
                limits.lower = self.number(l, &p, "lower")?;
                limits.upper = self.number(l, &p, "upper")?;
            }
            for (key, slot) in [
                ("velocity", &mut limits.velocity),
                ("effort", &mut limits.effort),
            ] {
                match self.number(l, &p, key)? {
                    Some(x) if x < 0.0 => {
                        return Err(self.err(&p, format!("{key} must not be negative, got {x}")));
                    }
                    // URDF files write 0 for "not given".
                    Some(x) if x > 0.0 => *slot = Some(x),
                    _ => {}
                }
            }
            if let (Some(lo), Some(hi)) = (limits.lower, limits.upper)
                && lo > hi
            {
                return Err(self.err(&p, format!("lower ({lo}) is above upper ({hi})")));
            }
        }
        let mimic = child(node, "mimic").map(|m| m.attribute("joint").unwrap_or("?").to_string());
        Ok(UJoint {
            name,
            place,
            kind,
            parent,
            child: child_link,
            origin,
            axis,
            limits,
            mimic,
            normalized,
        })
    }

    /// The root link, after checking that every link hangs from it.
    fn tree(&self) -> Result<usize, UrdfError> {
        let roots: Vec<usize> = (0..self.links.len())
            .filter(|&l| self.links[l].parent_joint.is_none())
            .collect();
        let robot = self.place(self.doc.root_element(), "<robot>".to_string());
        let root = match roots.as_slice() {
            [] => {
                return Err(self.err(
                    &robot,
                    "no root link: every link is some joint's child, so the joints form a cycle",
                ));
            }
            [r] => *r,
            [a, b, ..] => {
                return Err(self.err(
                    &self.links[*b].place,
                    format!(
                        "{} root links ('{}', '{}', ...): a URDF tree has exactly one link that is no joint's child",
                        roots.len(),
                        self.links[*a].name,
                        self.links[*b].name
                    ),
                ));
            }
        };
        let mut seen = vec![false; self.links.len()];
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            seen[l] = true;
            stack.extend(self.links[l].children.iter().map(|&j| self.joints[j].child));
        }
        if let Some(l) = seen.iter().position(|s| !s) {
            // Not reachable from the only root, with one parent each: on or below a cycle.
            let mut cur = l;
            let mut steps = 0;
            while let Some(j) = self.links[cur].parent_joint {
                cur = self.joints[j].parent;
                steps += 1;
                if cur == l || steps > self.links.len() {
                    break;
                }
            }
            let j = self.links[cur].parent_joint.unwrap_or(0);
            return Err(self.err(
                &self.joints[j].place,
                format!(
                    "the joints form a cycle through link '{}' (not reachable from the root link '{}')",
                    self.links[cur].name, self.links[root].name
                ),
            ));
        }
        Ok(root)
    }

    /// Links welded to `l` by fixed joints (with their transforms from `l`'s frame), and the
    /// movable joints leaving that rigid group (with the transforms to their joint frames).
    fn rigid_group(&self, l: usize) -> (Placed, Placed) {
        let mut group = Vec::new();
        let mut frontier = Vec::new();
        let mut stack = vec![(l, Tf::IDENTITY)];
        while let Some((g, t)) = stack.pop() {
            group.push((g, t));
            for &j in self.links[g].children.iter().rev() {
                let joint = &self.joints[j];
                let tj = t.then(&joint.origin);
                if joint.kind == Kind::Fixed {
                    stack.push((joint.child, tj));
                } else {
                    frontier.push((j, tj));
                }
            }
        }
        // Document order (the stack reversed it).
        frontier.sort_by_key(|&(j, _)| j);
        (group, frontier)
    }

    fn subtree_massless(&self, l: usize) -> bool {
        let mut stack = vec![l];
        while let Some(k) = stack.pop() {
            if self.links[k].inertial.is_some() {
                return false;
            }
            stack.extend(self.links[k].children.iter().map(|&j| self.joints[j].child));
        }
        true
    }

    fn subtree_joints(&self, l: usize) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![l];
        while let Some(k) = stack.pop() {
            for &j in &self.links[k].children {
                if self.joints[j].kind != Kind::Fixed {
                    out.push(self.joints[j].name.clone());
                }
                stack.push(self.joints[j].child);
            }
        }
        out
    }

    fn push_body(
        &mut self,
        link: usize,
        parent: Option<usize>,
        origin: Tf,
        joints: Vec<usize>,
        props: MassProps,
    ) -> usize {
        self.bodies.push(OutBody {
            link,
            parent,
            origin,
            joints,
            props,
        });
        self.bodies.len() - 1
    }

    /// Emits link `l` (and below) as bodies. `t` is the transform from the parent body's frame
    /// to `l`'s joint frame, `joints` the movable joints between them (empty: welded).
    fn emit(
        &mut self,
        l: usize,
        parent: Option<usize>,
        t: Tf,
        joints: Vec<usize>,
    ) -> Result<(), UrdfError> {
        if let Some(props) = self.links[l].inertial {
            let b = self.push_body(l, parent, t, joints, props);
            for j in self.links[l].children.clone() {
                let joint = &self.joints[j];
                let moving = if joint.kind == Kind::Fixed {
                    vec![]
                } else {
                    vec![j]
                };
                self.emit(joint.child, Some(b), joint.origin, moving)?;
            }
            return Ok(());
        }
        let (group, frontier) = self.rigid_group(l);
        let mut composite = MassProps::ZERO;
        let mut merged = Vec::new();
        for (g, tg) in &group {
            if let Some(p) = self.links[*g].inertial {
                composite = composite.combined(&p.transformed(&tg.xyz, &tg.rot));
                merged.push(self.links[*g].name.clone());
            }
        }
        let name = self.links[l].name.clone();
        if composite.mass > 0.0 {
            self.note(
                Level::Info,
                format!(
                    "link '{name}' has no mass; the links welded to it ({}) are merged into it",
                    merged.join(", ")
                ),
            );
            let b = self.push_body(l, parent, t, joints, composite);
            for (j, tj) in frontier {
                self.emit(self.joints[j].child, Some(b), tj, vec![j])?;
            }
            return Ok(());
        }
        if joints.is_empty() {
            match parent {
                None if self.floating => {
                    return Err(self.err(
                        &self.links[l].place,
                        "the root link and the links welded to it have no <inertial>; a floating base needs mass",
                    ));
                }
                None => {
                    self.note(
                        Level::Info,
                        format!(
                            "root link '{name}' has no mass; a fixed base's inertia does not enter the dynamics, so it gets a nominal 1 kg and unit inertia"
                        ),
                    );
                    let nominal = MassProps {
                        mass: 1.0,
                        com: [0.0; 3],
                        inertia: IDENTITY,
                    };
                    let b = self.push_body(l, None, t, joints, nominal);
                    for (j, tj) in frontier {
                        self.emit(self.joints[j].child, Some(b), tj, vec![j])?;
                    }
                }
                Some(p) => {
                    if !frontier.is_empty() {
                        self.note(
                            Level::Info,
                            format!(
                                "link '{name}' has no mass and is removed; its joints attach to its parent"
                            ),
                        );
                    }
                    for (j, tj) in frontier {
                        self.emit(self.joints[j].child, Some(p), t.then(&tj), vec![j])?;
                    }
                }
            }
            return Ok(());
        }
        if self.subtree_massless(l) {
            let mut dropped: Vec<String> = joints
                .iter()
                .map(|&j| self.joints[j].name.clone())
                .collect();
            dropped.extend(self.subtree_joints(l));
            self.note(
                Level::Warning,
                format!(
                    "link '{name}' and everything below it carry no mass; dropped with the joints {} (a coordinate that moves no mass would make M singular)",
                    dropped.join(", ")
                ),
            );
            return Ok(());
        }
        if let [(j, tj)] = frontier.as_slice()
            && tj.is_identity()
        {
            // A massless link between two joints at one point: one body, two joints.
            let mut chain = joints;
            chain.push(*j);
            return self.emit(self.joints[*j].child, parent, t, chain);
        }
        let by = &self.joints[*joints.last().unwrap_or(&0)].name;
        Err(self.err(
            &self.links[l].place,
            format!(
                "no <inertial>, but the link is moved by joint '{by}' and carries other links; give it an <inertial> (a massless link is accepted only as a leaf, or between two joints at the same point)"
            ),
        ))
    }

    /// Sanitizes names, writes the JSON and checks it with `model::parse`.
    fn finish(mut self, options: &Options) -> Result<Imported, UrdfError> {
        let robot = self.doc.root_element();
        let robot_place = self.place(robot, "<robot>".to_string());
        let name = match &options.name {
            Some(n) => n.clone(),
            None => {
                let raw = robot.attribute("name").unwrap_or("robot");
                let s = sanitize(raw, &mut Vec::new());
                if s != raw {
                    self.note(
                        Level::Info,
                        format!("robot name '{raw}' becomes the model name '{s}'"),
                    );
                }
                s
            }
        };
        let mut used_bodies = Vec::new();
        let mut body_names = Vec::new();
        for b in &self.bodies {
            let raw = &self.links[b.link].name;
            let s = sanitize(raw, &mut used_bodies);
            body_names.push(s);
        }
        let mut used_joints = Vec::new();
        let mut joint_names: HashMap<usize, String> = HashMap::new();
        let mut coordinates = Vec::new();
        for b in &self.bodies {
            for &j in &b.joints {
                let s = sanitize(&self.joints[j].name, &mut used_joints);
                coordinates.push(s.clone());
                joint_names.insert(j, s);
            }
        }
        if let Some(order) = &options.coordinates {
            let mut sorted = order.clone();
            sorted.sort();
            let mut have = coordinates.clone();
            have.sort();
            if sorted != have {
                return Err(self.err(
                    &robot_place,
                    format!(
                        "the coordinate order must list each movable joint once: {}",
                        coordinates.join(", ")
                    ),
                ));
            }
            coordinates = order.clone();
        }
        for (b, s) in self.bodies.iter().zip(&body_names) {
            let raw = &self.links[b.link].name;
            if raw != s {
                let text = format!("link '{raw}' becomes body '{s}'");
                self.notices.push(Notice {
                    level: Level::Info,
                    text: format!("{}: {}", self.file, one_line(&text)),
                });
            }
        }
        let mut renames = Vec::new();
        for b in &self.bodies {
            for &j in &b.joints {
                let raw = &self.joints[j].name;
                if *raw != joint_names[&j] {
                    renames.push(format!(
                        "joint '{raw}' becomes coordinate '{}'",
                        joint_names[&j]
                    ));
                }
            }
        }
        for r in renames {
            self.note(Level::Info, r);
        }
        let base = if self.floating { "floating" } else { "fixed" };
        let mut body_json = Vec::new();
        for (k, b) in self.bodies.iter().enumerate() {
            let origin = if b.parent.is_none() || (b.origin.is_identity()) {
                None
            } else if b.origin.rot == IDENTITY {
                Some(OutOrigin::Plain(b.origin.xyz))
            } else {
                Some(OutOrigin::Rotated {
                    xyz: b.origin.xyz,
                    rpy: b
                        .origin
                        .rpy
                        .unwrap_or_else(|| geometry::matrix_rpy(&b.origin.rot)),
                })
            };
            let joints = b
                .joints
                .iter()
                .map(|&j| {
                    let joint = &self.joints[j];
                    let l = joint.limits;
                    let has_limits = l.lower.is_some()
                        || l.upper.is_some()
                        || l.velocity.is_some()
                        || l.effort.is_some();
                    OutJoint {
                        name: joint_names[&j].clone(),
                        kind: if joint.kind == Kind::Prismatic {
                            "prismatic"
                        } else {
                            "revolute"
                        },
                        axis: joint.axis,
                        limits: has_limits.then_some(OutLimits {
                            lower: l.lower,
                            upper: l.upper,
                            velocity: l.velocity,
                            effort: l.effort,
                        }),
                    }
                })
                .collect();
            let i = b.props.inertia;
            let inertia = if i[0][1] == 0.0 && i[0][2] == 0.0 && i[1][2] == 0.0 {
                OutInertia::Diagonal([i[0][0], i[1][1], i[2][2]])
            } else {
                OutInertia::Full {
                    xx: i[0][0],
                    yy: i[1][1],
                    zz: i[2][2],
                    xy: i[0][1],
                    xz: i[0][2],
                    yz: i[1][2],
                }
            };
            let body = OutBodyJson {
                name: body_names[k].clone(),
                parent: b.parent.map(|p| body_names[p].clone()),
                origin,
                joints,
                mass: b.props.mass,
                com: b.props.com,
                inertia,
            };
            body_json.push(
                serde_json::to_string(&body).map_err(|e| self.err(&robot_place, e.to_string()))?,
            );
        }
        let to = |v: &dyn erased::Ser| v.json().map_err(|e| self.err(&robot_place, e.to_string()));
        let json = format!(
            "{{\n  \"name\": {},\n  \"gravity\": {},\n  \"base\": {},\n  \"coordinates\": {},\n  \"bodies\": [\n    {}\n  ]\n}}\n",
            to(&name)?,
            to(&options.gravity)?,
            to(&base)?,
            to(&coordinates)?,
            body_json.join(",\n    ")
        );
        let parsed = model::parse(&json, self.file).map_err(|e| {
            // Point at the link the rejected body came from, when the error names one.
            let place = self
                .bodies
                .iter()
                .zip(&body_names)
                .find(|(_, n)| e.location.starts_with(&format!("body '{n}'")))
                .map(|(b, _)| {
                    let link = &self.links[b.link];
                    link.inertial_place
                        .clone()
                        .unwrap_or_else(|| link.place.clone())
                })
                .unwrap_or_else(|| robot_place.clone());
            self.err(&place, format!("the imported model is rejected: {e}"))
        })?;
        for w in &parsed.warnings {
            self.notices.push(Notice {
                level: Level::Warning,
                text: w.clone(),
            });
        }
        Ok(Imported {
            json,
            model: parsed,
            notices: self.notices,
        })
    }
}

mod erased {
    /// Object-safe JSON serialization, for the top-level fields written one by one.
    pub trait Ser {
        fn json(&self) -> Result<String, serde_json::Error>;
    }
    impl<T: serde::Serialize> Ser for T {
        fn json(&self) -> Result<String, serde_json::Error> {
            serde_json::to_string(self)
        }
    }
}

#[derive(Serialize)]
struct OutBodyJson {
    name: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    parent: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    origin: Option<OutOrigin>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    joints: Vec<OutJoint>,
    mass: f64,
    com: [f64; 3],
    inertia: OutInertia,
}

#[derive(Serialize)]
#[serde(untagged)]
enum OutOrigin {
    Plain([f64; 3]),
    Rotated { xyz: [f64; 3], rpy: [f64; 3] },
}

#[derive(Serialize)]
struct OutJoint {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    axis: [f64; 3],
    #[serde(skip_serializing_if = "Option::is_none")]
    limits: Option<OutLimits>,
}

#[derive(Serialize)]
struct OutLimits {
    #[serde(skip_serializing_if = "Option::is_none")]
    lower: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    upper: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    velocity: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    effort: Option<f64>,
}

#[derive(Serialize)]
#[serde(untagged)]
enum OutInertia {
    Diagonal([f64; 3]),
    Full {
        xx: f64,
        yy: f64,
        zz: f64,
        xy: f64,
        xz: f64,
        yz: f64,
    },
}

/// The first element child of `node` named `tag`.
fn child<'a, 'input>(node: Node<'a, 'input>, tag: &str) -> Option<Node<'a, 'input>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// `s` with control characters (a newline in an attribute, say) escaped, so that every message
/// stays on one line.
fn one_line(s: &str) -> String {
    if s.chars().any(char::is_control) {
        s.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_debug().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect()
    } else {
        s.to_string()
    }
}

/// At most 40 characters of a user string, for messages.
fn shorten(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        let head: String = s.chars().take(40).collect();
        format!("{head}...")
    }
}

/// A safe identifier made from `raw`, different from every name in `used` (then added to it):
/// other characters become `_`, a leading digit gets `n_`, a keyword gets a trailing `_`, the
/// length is capped, and a clash gets `_2`, `_3`, ...
pub fn sanitize(raw: &str, used: &mut Vec<String>) -> String {
    let mut s: String = raw
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(56)
        .collect();
    if s.is_empty() || s == "_" {
        s = "unnamed".to_string();
    }
    if s.starts_with(|c: char| c.is_ascii_digit()) {
        s = format!("n_{s}");
    }
    if !model::is_safe_identifier(&s) {
        s.push('_');
    }
    let mut candidate = s.clone();
    let mut k = 2;
    while used.contains(&candidate) || !model::is_safe_identifier(&candidate) {
        candidate = format!("{s}_{k}");
        k += 1;
    }
    used.push(candidate.clone());
    candidate
}
