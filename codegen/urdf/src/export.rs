//! Writing a validated model as URDF (for Pinocchio and ROS tools) or MJCF (for MuJoCo).
//!
//! Both keep the dynamics exactly: numbers are written in Rust's shortest round-trip form, so
//! reading them back gives the same `f64`s, and fixed rotations go through roll-pitch-yaw (URDF)
//! or a unit quaternion (MJCF), which round-trip to about 1e-16.
//!
//! **URDF.** One link per body, with its inertial (`com` as the inertial origin, inertia about
//! the com in the body frame, `rpy = 0`). A body with k joints becomes k joints joined by k − 1
//! massless links named `BODY__JOINT` at the same point (the importer merges such chains back
//! into one body). A body without joints is welded by a `fixed` joint named `BODY_fixed`. A
//! revolute joint with both position limits is `revolute`, one without is `continuous`; unknown
//! `effort` and `velocity` are written as `0` (URDF requires them). A floating base is the
//! URDF's root link with no world joint: load it in Pinocchio with
//! `pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer())`. URDF has no gravity;
//! the file says it in a comment.
//!
//! **MJCF.** Nested `<body>` elements with `pos`, `quat` (only when rotated), one `<joint>`
//! (`hinge` or `slide`) per model joint in order, `<inertial>` with `diaginertia` or
//! `fullinertia`, a `<freejoint>` in the root body of a floating base, and the model's gravity
//! in `<option>`. A body named `world` (a name MuJoCo reserves) is written as `world_body`.

use crate::geometry::{matrix_quaternion, matrix_rpy};
use model::{Base, Body, IDENTITY, JointKind, Model};
use std::fmt::Write as _;

/// Escapes the XML special characters (model names are identifiers, but be safe).
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn v3(v: &[f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn unique(base: String, taken: &mut Vec<String>) -> String {
    let mut name = base.clone();
    let mut k = 2;
    while taken.contains(&name) {
        name = format!("{base}_{k}");
        k += 1;
    }
    taken.push(name.clone());
    name
}

fn urdf_inertial(out: &mut String, b: &Body, indent: &str) {
    let i = b.inertia;
    let _ = writeln!(out, "{indent}<inertial>");
    let _ = writeln!(
        out,
        "{indent}  <origin xyz=\"{}\" rpy=\"0 0 0\"/>",
        v3(&b.com)
    );
    let _ = writeln!(out, "{indent}  <mass value=\"{}\"/>", b.mass);
    let _ = writeln!(
        out,
        "{indent}  <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>",
        i[0][0], i[0][1], i[0][2], i[1][1], i[1][2], i[2][2]
    );
    let _ = writeln!(out, "{indent}</inertial>");
}

/// The model as a URDF document.
pub fn to_urdf(m: &Model) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n");
    let _ = writeln!(
        out,
        "<!-- Written by `aerobat export` from model '{}'. Gravity: {} m/s^2 along -z (URDF has no gravity). -->",
        esc(&m.name),
        m.gravity
    );
    if m.base == Base::Floating {
        out.push_str(
            "<!-- Floating base: the root link is free (no world joint). In Pinocchio:\n     pinocchio.buildModelFromUrdf(path, pinocchio.JointModelFreeFlyer()). -->\n",
        );
    }
    let _ = writeln!(out, "<robot name=\"{}\">", esc(&m.name));
    let mut link_names: Vec<String> = m.bodies.iter().map(|b| b.name.clone()).collect();
    let mut joint_names: Vec<String> = m.coordinates.clone();
    for b in &m.bodies {
        let _ = writeln!(out, "  <link name=\"{}\">", esc(&b.name));
        urdf_inertial(&mut out, b, "    ");
        out.push_str("  </link>\n");
    }
    for b in &m.bodies {
        let Some(p) = b.parent else { continue };
        let origin = if b.rotation == IDENTITY {
            format!("<origin xyz=\"{}\" rpy=\"0 0 0\"/>", v3(&b.origin))
        } else {
            format!(
                "<origin xyz=\"{}\" rpy=\"{}\"/>",
                v3(&b.origin),
                v3(&matrix_rpy(&b.rotation))
            )
        };
        if b.joints.is_empty() {
            let name = unique(format!("{}_fixed", b.name), &mut joint_names);
            let _ = writeln!(out, "  <joint name=\"{}\" type=\"fixed\">", esc(&name));
            let _ = writeln!(out, "    <parent link=\"{}\"/>", esc(&m.bodies[p].name));
            let _ = writeln!(out, "    <child link=\"{}\"/>", esc(&b.name));
            let _ = writeln!(out, "    {origin}");
            out.push_str("  </joint>\n");
            continue;
        }
        let mut parent = m.bodies[p].name.clone();
        for (k, j) in b.joints.iter().enumerate() {
            let last = k + 1 == b.joints.len();
            let child = if last {
                b.name.clone()
            } else {
                let n = unique(format!("{}__{}", b.name, j.name), &mut link_names);
                let _ = writeln!(
                    out,
                    "  <link name=\"{}\"/> <!-- massless: between joints of body '{}' -->",
                    esc(&n),
                    esc(&b.name)
                );
                n
            };
            let l = j.limits.unwrap_or_default();
            let (kind, bounded) = match j.kind {
                JointKind::Prismatic => ("prismatic", true),
                JointKind::Revolute if l.lower.is_some() && l.upper.is_some() => ("revolute", true),
                JointKind::Revolute => ("continuous", false),
            };
            let _ = writeln!(out, "  <joint name=\"{}\" type=\"{kind}\">", esc(&j.name));
            let _ = writeln!(out, "    <parent link=\"{}\"/>", esc(&parent));
            let _ = writeln!(out, "    <child link=\"{}\"/>", esc(&child));
            if k == 0 {
                let _ = writeln!(out, "    {origin}");
            }
            let _ = writeln!(out, "    <axis xyz=\"{}\"/>", v3(&j.axis));
            let mut limit = String::new();
            if bounded {
                if let Some(lo) = l.lower {
                    let _ = write!(limit, " lower=\"{lo}\"");
                }
                if let Some(hi) = l.upper {
                    let _ = write!(limit, " upper=\"{hi}\"");
                }
            } else if l.lower.is_some() || l.upper.is_some() {
                let _ = writeln!(
                    out,
                    "    <!-- one-sided position limit (lower {:?}, upper {:?}) not expressible in URDF -->",
                    l.lower, l.upper
                );
            }
            if bounded || l.velocity.is_some() || l.effort.is_some() {
                let _ = writeln!(
                    out,
                    "    <limit{limit} effort=\"{}\" velocity=\"{}\"/>",
                    l.effort.unwrap_or(0.0),
                    l.velocity.unwrap_or(0.0)
                );
            }
            out.push_str("  </joint>\n");
            parent = child;
        }
    }
    out.push_str("</robot>\n");
    out
}

/// The model as a MuJoCo MJCF document.
pub fn to_mjcf(m: &Model) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<!-- Written by `aerobat export` from model '{}'. -->",
        esc(&m.name)
    );
    let _ = writeln!(out, "<mujoco model=\"{}\">", esc(&m.name));
    out.push_str("  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n");
    let _ = writeln!(out, "  <option gravity=\"0 0 {}\"/>", -m.gravity);
    out.push_str("  <worldbody>\n");
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); m.bodies.len()];
    for (k, b) in m.bodies.iter().enumerate() {
        if let Some(p) = b.parent {
            children[p].push(k);
        }
    }
    // MuJoCo reserves the body name "world" (the worldbody): rename such a body.
    let mut taken: Vec<String> = m.bodies.iter().map(|b| b.name.clone()).collect();
    let names: Vec<String> = m
        .bodies
        .iter()
        .map(|b| {
            if b.name == "world" {
                let n = unique("world_body".to_string(), &mut taken);
                let _ = writeln!(
                    out,
                    "    <!-- body 'world' is named '{n}' here: MuJoCo reserves 'world' -->"
                );
                n
            } else {
                b.name.clone()
            }
        })
        .collect();
    // Depth-first, with an explicit stack: (body, depth, closing?).
    let mut stack = vec![(0usize, 2usize, false)];
    while let Some((k, depth, closing)) = stack.pop() {
        let ind = "  ".repeat(depth);
        if closing {
            let _ = writeln!(out, "{ind}</body>");
            continue;
        }
        let b = &m.bodies[k];
        let mut attrs = format!("name=\"{}\"", esc(&names[k]));
        if b.origin != [0.0; 3] {
            let _ = write!(attrs, " pos=\"{}\"", v3(&b.origin));
        }
        if b.rotation != IDENTITY {
            let q = matrix_quaternion(&b.rotation);
            let _ = write!(attrs, " quat=\"{} {} {} {}\"", q[0], q[1], q[2], q[3]);
        }
        let _ = writeln!(out, "{ind}<body {attrs}>");
        if k == 0 && m.base == Base::Floating {
            let _ = writeln!(out, "{ind}  <freejoint name=\"{}_free\"/>", esc(&names[k]));
        }
        for j in &b.joints {
            let kind = match j.kind {
                JointKind::Revolute => "hinge",
                JointKind::Prismatic => "slide",
            };
            let mut range = String::new();
            if let Some(l) = j.limits
                && let (Some(lo), Some(hi)) = (l.lower, l.upper)
            {
                range = format!(" limited=\"true\" range=\"{lo} {hi}\"");
            }
            let _ = writeln!(
                out,
                "{ind}  <joint name=\"{}\" type=\"{kind}\" axis=\"{}\"{range}/>",
                esc(&j.name),
                v3(&j.axis)
            );
        }
        let i = b.inertia;
        let inertia = if i[0][1] == 0.0 && i[0][2] == 0.0 && i[1][2] == 0.0 {
            format!("diaginertia=\"{} {} {}\"", i[0][0], i[1][1], i[2][2])
        } else {
            format!(
                "fullinertia=\"{} {} {} {} {} {}\"",
                i[0][0], i[1][1], i[2][2], i[0][1], i[0][2], i[1][2]
            )
        };
        let _ = writeln!(
            out,
            "{ind}  <inertial pos=\"{}\" mass=\"{}\" {inertia}/>",
            v3(&b.com),
            b.mass
        );
        stack.push((k, depth, true));
        for &c in children[k].iter().rev() {
            stack.push((c, depth + 1, false));
        }
    }
    out.push_str("  </worldbody>\n</mujoco>\n");
    out
}
