//! The importer on the hand-written fixtures of tests/urdf/, on bad input, and through the
//! exporters (import(export(m)) == m).

use model::{Base, Model};
use std::path::PathBuf;
use urdf_io::{Level, Options, export, import};

include!("../../../tests/support/urdf_fixtures.rs");

fn import_fixture(name: &str, base: Base) -> urdf_io::Imported {
    let file = format!("tests/urdf/{name}.urdf");
    let text = std::fs::read_to_string(root().join(&file)).expect("fixture");
    let options = Options {
        name: Some(format!("urdf_{name}")),
        ..Options::new(base)
    };
    import(&text, &file, &options).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn models_are_exactly_what_the_importer_makes_of_the_fixtures() {
    for &(name, base) in FIXTURES {
        let got = import_fixture(name, base).json;
        let path = root().join(format!("models/urdf_{name}.json"));
        let want = std::fs::read_to_string(&path).expect("models/urdf_*.json");
        assert!(
            got == want,
            "{} differs from the import of tests/urdf/{name}.urdf; regenerate it with\n  \
             aerobat import tests/urdf/{name}.urdf --base {} --name urdf_{name} --out models/urdf_{name}.json",
            path.display(),
            if base == Base::Floating {
                "floating"
            } else {
                "fixed"
            }
        );
    }
}

#[test]
fn the_double_pendulum_fixture_is_the_hand_written_model() {
    let imported = import_fixture("double_pendulum", Base::Fixed).model;
    let written = model::load(&root().join("models/double_pendulum.json")).expect("model");
    assert_eq!(
        imported.dynamics_fingerprint(),
        written.dynamics_fingerprint()
    );
}

#[test]
fn the_quadruped_has_twelve_rotated_joints_with_unaligned_axes() {
    let imp = import_fixture("quadruped", Base::Floating);
    let m = &imp.model;
    assert_eq!(m.base, Base::Floating);
    assert_eq!(m.nj(), 12);
    assert_eq!(m.bodies.len(), 13);
    assert!(m.has_rotated_origins());
    let unaligned = m
        .bodies
        .iter()
        .flat_map(|b| &b.joints)
        .filter(|j| j.axis.iter().filter(|x| x.abs() > 1e-9).count() > 1)
        .count();
    assert_eq!(unaligned, 12);
    for j in m.bodies.iter().flat_map(|b| &b.joints) {
        let n: f64 = j.axis.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-15);
    }
    // Depth-first order of the movable joints.
    assert_eq!(
        &m.coordinates[..4],
        [
            "FL_hip_abduction",
            "FL_hip_flexion",
            "FL_knee",
            "FR_hip_abduction"
        ]
    );
    // The trunk's inertial has an rpy: the inertia is rotated into the link frame (a full
    // tensor), its trace is kept, and the com is the inertial's xyz.
    let trunk = &m.bodies[0];
    assert_eq!(trunk.com, [0.012, -0.003, 0.021]);
    let trace = trunk.inertia[0][0] + trunk.inertia[1][1] + trunk.inertia[2][2];
    assert!((trace - (0.082 + 0.24 + 0.27)).abs() < 1e-15);
    assert!((trunk.inertia[0][1] - 0.0011).abs() > 1e-4);
}

#[test]
fn fixed_joints_are_merged_with_the_mass_kept() {
    let imp = import_fixture("fixed_merge", Base::Fixed);
    let m = &imp.model;
    let names: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    // world takes base_link's inertia, wrist_mount and tool0 disappear, camera folds into
    // flange, sensor stays a welded body.
    assert_eq!(names, ["world", "upper_arm", "sensor", "forearm", "flange"]);
    assert_eq!(m.coordinates, ["shoulder", "elbow", "wrist"]);
    assert!(m.bodies[2].joints.is_empty());
    let total: f64 = 4.0 + 2.0 + 0.12 + 1.1 + 0.3;
    assert!((m.total_mass() - total).abs() < 1e-15);
    // base_link's com (0, 0, 0.02) behind the world→base joint (z 0.05).
    assert!((m.bodies[0].com[2] - 0.07).abs() < 1e-15);
    // The wrist origin: forearm → (0.25, 0, 0) then Ry(π/2) → (0, 0, 0.02): x = 0.25 + 0.02.
    let flange = &m.bodies[4];
    assert!((flange.origin[0] - 0.27).abs() < 1e-15 && flange.origin[2].abs() < 1e-15);
    let notes: Vec<String> = imp.notices.iter().map(|n| n.to_string()).collect();
    assert!(
        notes
            .iter()
            .any(|n| n.contains("'wrist_mount' has no mass and is removed"))
    );
    assert!(
        notes
            .iter()
            .any(|n| n.contains("links welded to it (camera)"))
    );
}

#[test]
fn mimic_joints_warn_and_names_are_sanitized() {
    let imp = import_fixture("mimic", Base::Fixed);
    let m = &imp.model;
    assert_eq!(m.coordinates, ["wrist_roll", "finger_left", "finger_right"]);
    assert!(m.has_prismatic_joints());
    let warn: Vec<&str> = imp
        .notices
        .iter()
        .filter(|n| n.level == Level::Warning)
        .map(|n| n.text.as_str())
        .collect();
    assert_eq!(warn.len(), 1, "{warn:?}");
    assert!(
        warn[0].contains(
            "tests/urdf/mimic.urdf:39:3: joint 'finger-right' mimics joint 'finger-left'"
        )
    );
    let text: Vec<String> = imp.notices.iter().map(|n| n.text.clone()).collect();
    assert!(
        text.iter()
            .any(|t| t.ends_with("link '1st_finger' becomes body 'n_1st_finger'"))
    );
    assert!(
        text.iter()
            .any(|t| t.ends_with("joint 'finger-left' becomes coordinate 'finger_left'"))
    );
}

#[test]
fn sanitized_names_stay_unique() {
    let mut used = Vec::new();
    let a = urdf_io::sanitize("a-b", &mut used);
    let b = urdf_io::sanitize("a.b", &mut used);
    let k = urdf_io::sanitize("fn", &mut used);
    let d = urdf_io::sanitize("3d", &mut used);
    let e = urdf_io::sanitize("", &mut used);
    assert_eq!([a, b, k, d, e], ["a_b", "a_b_2", "fn_", "n_3d", "unnamed"]);
    assert!(used.iter().all(|n| model::is_safe_identifier(n)));
}

// ---------------------------------------------------------------------------------------------
// Bad input: one line, with the file, the line and column, and the element.

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"  <link name="{name}">{INERTIAL}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
    )
}

fn robot(lines: &[String]) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"r\">\n");
    for l in lines {
        s.push_str(l);
        s.push('\n');
    }
    s.push_str("</robot>\n");
    s
}

/// (what, URDF, the text on the line the error must point at, the element, the message).
fn bad_cases() -> Vec<(
    &'static str,
    String,
    &'static str,
    &'static str,
    &'static str,
)> {
    let ok_joint = |extra: &str| {
        robot(&[
            link("a"),
            link("b"),
            joint("j", "revolute", "a", "b", extra),
        ])
    };
    let mut many = vec![link("l0")];
    for k in 1..=urdf_io::MAX_LINKS {
        many.push(link(&format!("l{k}")));
    }
    vec![
        (
            "malformed XML",
            "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n  <link name=\"a\">\n</robot>\n".into(),
            "</robot>",
            "XML",
            "malformed XML",
        ),
        (
            "no <robot>",
            "<?xml version=\"1.0\"?>\n<model name=\"r\"/>\n".into(),
            "<model",
            "<model>",
            "must be <robot>",
        ),
        (
            "no link",
            robot(&[]),
            "<robot",
            "<robot>",
            "no <link>",
        ),
        (
            "two root links",
            robot(&[link("a"), link("b")]),
            "<link name=\"b\"",
            "<link name=\"b\">",
            "2 root links",
        ),
        (
            "a link with two parents",
            robot(&[
                link("a"),
                link("b"),
                link("c"),
                joint("j1", "revolute", "a", "c", ""),
                joint("j2", "revolute", "b", "c", ""),
            ]),
            "name=\"j2\"",
            "<joint name=\"j2\">",
            "already has the parent joint 'j1'",
        ),
        (
            "a cycle",
            robot(&[
                link("r"),
                link("a"),
                link("b"),
                joint("j1", "revolute", "a", "b", ""),
                joint("j2", "revolute", "b", "a", ""),
            ]),
            "name=\"j",
            "<joint name=\"j",
            "the joints form a cycle",
        ),
        (
            "a joint naming a missing link",
            robot(&[link("a"), joint("j", "revolute", "a", "nowhere", "")]),
            "name=\"j\"",
            "<child> of joint 'j'",
            "no link is named 'nowhere'",
        ),
        (
            "a planar joint",
            robot(&[link("a"), link("b"), joint("j", "planar", "a", "b", "")]),
            "name=\"j\"",
            "<joint name=\"j\">",
            "a planar joint inside the tree is not supported",
        ),
        (
            "a floating joint",
            robot(&[link("a"), link("b"), joint("j", "floating", "a", "b", "")]),
            "name=\"j\"",
            "<joint name=\"j\">",
            "a floating joint inside the tree is not supported",
        ),
        (
            "an unknown joint type",
            robot(&[link("a"), link("b"), joint("j", "ball", "a", "b", "")]),
            "name=\"j\"",
            "<joint name=\"j\">",
            "unknown joint type \"ball\"",
        ),
        (
            "a missing inertial on a moving body with children",
            robot(&[
                link("a"),
                "  <link name=\"b\"/>".into(),
                link("c"),
                joint("j1", "revolute", "a", "b", ""),
                joint("j2", "revolute", "b", "c", "<origin xyz=\"0.1 0 0\"/>"),
            ]),
            "<link name=\"b\"/>",
            "<link name=\"b\">",
            "no <inertial>, but the link is moved by joint 'j1' and carries other links",
        ),
        (
            "a non-positive mass",
            robot(&[
                link("a"),
                r#"  <link name="b"><inertial><mass value="-2"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#.into(),
                joint("j", "revolute", "a", "b", ""),
            ]),
            "value=\"-2\"",
            "<mass> of link 'b'",
            "mass must be positive, got -2",
        ),
        (
            "a bad number in xyz",
            ok_joint("<origin xyz=\"0 1e999 0\"/>"),
            "<origin",
            "<origin> of joint 'j'",
            "attribute 'xyz' = \"0 1e999 0\": expected 3 finite numbers",
        ),
        (
            "a short rpy",
            ok_joint("<origin rpy=\"0 0.5\"/>"),
            "<origin",
            "<origin> of joint 'j'",
            "attribute 'rpy' = \"0 0.5\": expected 3 finite numbers",
        ),
        (
            "a word in the axis",
            ok_joint("<axis xyz=\"0 one 0\"/>"),
            "<axis",
            "<axis> of joint 'j'",
            "attribute 'xyz' = \"0 one 0\"",
        ),
        (
            "a zero axis",
            ok_joint("<axis xyz=\"0 0 0\"/>"),
            "<axis",
            "<axis> of joint 'j'",
            "the axis is zero",
        ),
        (
            "an inertia that is not positive definite",
            robot(&[
                link("a"),
                r#"  <link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#.into(),
                joint("j", "revolute", "a", "b", ""),
            ]),
            "ixy=\"2\"",
            "<inertia> of link 'b'",
            "not positive definite",
        ),
        (
            "an inertia that violates the triangle inequality",
            robot(&[
                link("a"),
                r#"  <link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="5"/></inertial></link>"#.into(),
                joint("j", "revolute", "a", "b", ""),
            ]),
            "izz=\"5\"",
            "<inertial> of link 'b'",
            "triangle inequality",
        ),
        (
            "lower above upper",
            ok_joint("<limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/>"),
            "<limit",
            "<limit> of joint 'j'",
            "lower (1) is above upper (-1)",
        ),
        (
            "a duplicate link",
            robot(&[link("a"), link("a")]),
            "<link name=\"a\">",
            "<link name=\"a\">",
            "duplicate link name",
        ),
        (
            "too many links",
            robot(&many),
            "<link name=\"l1000\"",
            "<link name=\"l1000\">",
            "more than 1000 links",
        ),
        (
            "a xacro file",
            "<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n  <xacro:macro name=\"m\"/>\n</robot>\n".into(),
            "<xacro:macro",
            "<xacro:macro>",
            "this is a xacro file",
        ),
    ]
}

#[test]
fn bad_urdf_gets_a_one_line_error_with_file_line_and_element() {
    let cases = bad_cases();
    assert!(cases.len() >= 10);
    for (what, text, needle, element, message) in cases {
        let e = import(&text, "bad.urdf", &Options::new(Base::Fixed))
            .map(|_| ())
            .expect_err(what);
        // The last line holding the needle for the duplicate case, the first otherwise.
        let lines: Vec<usize> = text
            .lines()
            .enumerate()
            .filter(|(_, l)| l.contains(needle))
            .map(|(i, _)| i + 1)
            .collect();
        let shown = e.to_string();
        assert!(!shown.contains('\n'), "{what}: {shown}");
        assert!(
            shown.starts_with(&format!("bad.urdf:{}:", e.line)),
            "{what}: {shown}"
        );
        assert!(
            lines.contains(&(e.line as usize)),
            "{what}: line {} not in {lines:?}: {shown}",
            e.line
        );
        assert!(e.column >= 1, "{what}");
        assert!(
            e.element.starts_with(element),
            "{what}: element {:?}: {shown}",
            e.element
        );
        assert!(shown.contains(message), "{what}: {shown}");
    }
}

#[test]
fn a_floating_base_needs_a_root_with_mass_and_limits_are_bounded() {
    let text = robot(&[
        "  <link name=\"base\"/>".into(),
        link("b"),
        joint("j", "revolute", "base", "b", ""),
    ]);
    let e = import(&text, "f.urdf", &Options::new(Base::Floating)).expect_err("massless root");
    assert!(
        e.to_string()
            .starts_with("f.urdf:3:3: <link name=\"base\">: the root link"),
        "{e}"
    );
    // The same tree with a fixed base: the root's inertia does not matter, a nominal one is used.
    let ok = import(&text, "f.urdf", &Options::new(Base::Fixed)).expect("fixed base");
    assert_eq!(ok.model.bodies[0].mass, 1.0);
    let big = "x".repeat(urdf_io::MAX_FILE_BYTES + 1);
    let e = import(&big, "big.urdf", &Options::new(Base::Fixed)).expect_err("too long");
    assert!(e.to_string().contains("exceed the limit"), "{e}");
    let e = import(
        &text,
        "f.urdf",
        &Options {
            name: Some("fn".into()),
            ..Options::new(Base::Fixed)
        },
    )
    .expect_err("bad name");
    assert!(
        e.to_string().contains("'fn' is not a safe identifier"),
        "{e}"
    );
    // A name the generated crate already uses would only fail later, in the build.
    let e = import(
        &text,
        "f.urdf",
        &Options {
            name: Some("Dynamics".into()),
            ..Options::new(Base::Fixed)
        },
    )
    .expect_err("reserved name");
    assert!(e.to_string().contains("'Dynamics' is reserved"), "{e}");
}

#[test]
fn a_massless_leaf_is_dropped_with_a_warning_and_a_joint_chain_is_one_body() {
    let text = robot(&[
        link("a"),
        "  <link name=\"tip\"/>".into(),
        "  <link name=\"gimbal\"/>".into(),
        link("c"),
        joint("leaf", "revolute", "a", "tip", ""),
        joint("j1", "revolute", "a", "gimbal", "<origin xyz=\"0 0 1\"/>"),
        joint("j2", "continuous", "gimbal", "c", "<axis xyz=\"0 1 0\"/>"),
    ]);
    let imp = import(&text, "t.urdf", &Options::new(Base::Fixed)).expect("import");
    let m = &imp.model;
    assert_eq!(m.coordinates, ["j1", "j2"]);
    assert_eq!(m.bodies.len(), 2);
    assert_eq!(m.bodies[1].name, "c");
    assert_eq!(m.bodies[1].origin, [0.0, 0.0, 1.0]);
    assert_eq!(m.bodies[1].joints.len(), 2);
    assert!(imp.notices.iter().any(|n| n.level == Level::Warning
        && n.text.contains(
            "link 'tip' and everything below it carry no mass; dropped with the joints leaf"
        )));
}

// ---------------------------------------------------------------------------------------------
// Export round trip.

fn all_models() -> Vec<Model> {
    let mut out = Vec::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("models"))
        .expect("models/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    for f in files {
        out.push(model::load(&f).unwrap_or_else(|e| panic!("{e}")));
    }
    for &(name, base) in FIXTURES {
        out.push(import_fixture(name, base).model);
    }
    out
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-12 * scale.max(1.0)
}

/// Same tree, names, joints and numbers (to 1e-12 relative): the same M, C and G.
fn assert_same_dynamics(a: &Model, b: &Model) {
    let what = &a.name;
    assert_eq!(a.base, b.base, "{what}");
    assert_eq!(a.gravity, b.gravity, "{what}");
    assert_eq!(a.coordinates, b.coordinates, "{what}");
    assert_eq!(a.bodies.len(), b.bodies.len(), "{what}");
    for (x, y) in a.bodies.iter().zip(&b.bodies) {
        let at = format!("{what} body {}", x.name);
        assert_eq!(x.name, y.name, "{at}");
        assert_eq!(x.parent, y.parent, "{at}");
        assert!(close(x.mass, y.mass, x.mass), "{at} mass");
        let len: f64 = x
            .origin
            .iter()
            .chain(&x.com)
            .fold(0.0, |s, v| s.max(v.abs()));
        for k in 0..3 {
            assert!(close(x.origin[k], y.origin[k], len), "{at} origin");
            assert!(close(x.com[k], y.com[k], len), "{at} com");
            for l in 0..3 {
                assert!(
                    close(x.rotation[k][l], y.rotation[k][l], 1.0),
                    "{at} rotation"
                );
                let s = x.inertia[0][0] + x.inertia[1][1] + x.inertia[2][2];
                assert!(
                    (x.inertia[k][l] - y.inertia[k][l]).abs() <= 1e-12 * s,
                    "{at} inertia"
                );
            }
        }
        assert_eq!(x.joints.len(), y.joints.len(), "{at}");
        for (j, k) in x.joints.iter().zip(&y.joints) {
            assert_eq!(
                (&j.name, j.kind, j.coordinate),
                (&k.name, k.kind, k.coordinate),
                "{at}"
            );
            for c in 0..3 {
                assert!(close(j.axis[c], k.axis[c], 1.0), "{at} axis");
            }
        }
    }
}

#[test]
fn import_of_the_urdf_export_is_the_same_model() {
    let models = all_models();
    assert!(models.len() >= 12);
    for m in &models {
        let urdf = export::to_urdf(m);
        let options = Options {
            base: m.base,
            name: Some(m.name.clone()),
            gravity: m.gravity,
            coordinates: Some(m.coordinates.clone()),
        };
        let back = import(&urdf, &format!("{}.urdf", m.name), &options)
            .unwrap_or_else(|e| panic!("{e}\n{urdf}"));
        assert_same_dynamics(m, &back.model);
        // Limits survive too (they are not dynamics, but a user would miss them).
        for (x, y) in m.bodies.iter().zip(&back.model.bodies) {
            for (j, k) in x.joints.iter().zip(&y.joints) {
                let (a, b) = (j.limits.unwrap_or_default(), k.limits.unwrap_or_default());
                assert_eq!(a, b, "{} joint {}", m.name, j.name);
            }
        }
        if m.bodies.iter().all(|b| b.rotation == model::IDENTITY) {
            assert_eq!(
                m.dynamics_fingerprint(),
                back.model.dynamics_fingerprint(),
                "{}",
                m.name
            );
        }
    }
}

#[test]
fn the_mjcf_export_has_every_body_joint_and_inertial() {
    for m in all_models() {
        let text = export::to_mjcf(&m);
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let count = |tag: &str| doc.descendants().filter(|n| n.has_tag_name(tag)).count();
        assert_eq!(count("body"), m.bodies.len(), "{}", m.name);
        assert_eq!(count("joint"), m.nj(), "{}", m.name);
        assert_eq!(count("inertial"), m.bodies.len(), "{}", m.name);
        assert_eq!(
            count("freejoint"),
            usize::from(m.base == Base::Floating),
            "{}",
            m.name
        );
        let option = doc
            .descendants()
            .find(|n| n.has_tag_name("option"))
            .expect("option");
        assert_eq!(
            option.attribute("gravity"),
            Some(format!("0 0 {}", -m.gravity).as_str())
        );
        // Each body's parent in the MJCF nesting is its parent in the model.
        for b in doc.descendants().filter(|n| n.has_tag_name("body")) {
            let name = b.attribute("name").expect("name");
            let name = if name == "world_body" { "world" } else { name };
            let k = m.body_index(name).expect("known body");
            let parent = b
                .parent_element()
                .and_then(|p| p.attribute("name"))
                .map(|p| if p == "world_body" { "world" } else { p });
            let want = m.bodies[k].parent.map(|p| m.bodies[p].name.as_str());
            assert_eq!(parent.filter(|_| want.is_some()), want, "{} {name}", m.name);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Hostile input: mutated fixtures and a deep chain never panic.

#[test]
fn mutated_fixtures_give_a_model_or_an_error_never_a_panic() {
    let mut state = 0x9e3779b97f4a7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let pieces = [
        "<", ">", "/", "\"", "0", "-", "e9", "nan", " ", "link", "joint", "fixed", "1e-300",
        "&amp;",
    ];
    let mut outcomes = [0usize; 2];
    for &(name, base) in FIXTURES {
        let text = std::fs::read_to_string(root().join(format!("tests/urdf/{name}.urdf")))
            .expect("fixture");
        for _ in 0..300 {
            let mut bytes: Vec<char> = text.chars().collect();
            for _ in 0..(1 + next() % 4) {
                let at = (next() as usize) % bytes.len();
                match next() % 3 {
                    0 => {
                        bytes.remove(at);
                    }
                    1 => {
                        let p = pieces[(next() as usize) % pieces.len()];
                        for (k, c) in p.chars().enumerate() {
                            bytes.insert(at + k, c);
                        }
                    }
                    _ => {
                        bytes[at] = pieces[(next() as usize) % pieces.len()]
                            .chars()
                            .next()
                            .unwrap_or('x')
                    }
                }
            }
            let mutated: String = bytes.into_iter().collect();
            match import(&mutated, "m.urdf", &Options::new(base)) {
                Ok(imp) => {
                    assert!(model::parse(&imp.json, "m.json").is_ok());
                    assert!(imp.notices.iter().all(|n| !n.text.contains('\n')));
                    outcomes[0] += 1;
                }
                Err(e) => {
                    assert!(!e.to_string().contains('\n'), "{e}");
                    outcomes[1] += 1;
                }
            }
        }
    }
    // Both outcomes occur, so the mutations are neither all harmless nor all fatal.
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "{outcomes:?}");
}

#[test]
fn a_chain_of_the_largest_link_count_imports() {
    let mut lines = vec![link("l0")];
    for k in 1..urdf_io::MAX_LINKS {
        lines.push(link(&format!("l{k}")));
        lines.push(joint(
            &format!("j{k}"),
            "revolute",
            &format!("l{}", k - 1),
            &format!("l{k}"),
            "<origin xyz=\"0 0 0.1\" rpy=\"0.1 0 0\"/>",
        ));
    }
    let imp = import(&robot(&lines), "chain.urdf", &Options::new(Base::Floating)).expect("chain");
    assert_eq!(imp.model.nj(), urdf_io::MAX_LINKS - 1);
}
