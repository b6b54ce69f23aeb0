//! The model file's schema: every field of the additions and the extra sections, and every
//! rejection, each naming the file, the place (body, joint or section), the field and, for what
//! the JSON reader finds, the line and column.

use model::gait::Form;
use model::rig::{Controller, ScenarioName};
use model::sensors::Velocity;
use model::{IDENTITY, JointKind, ModelError, parse, quaternion_matrix, rpy_matrix};
use serde_json::{Value, json};

const FILE: &str = "robot.json";

/// A valid model with every section; each test case changes one thing.
fn base() -> Value {
    json!({
        "name": "m",
        "description": "a test robot",
        "gravity": 9.81,
        "base": "floating",
        "coordinates": ["a", "b", "s"],
        "bodies": [
            {"name": "root", "mass": 1.0, "com": [0, 0, 0], "inertia": [1.0, 1.0, 1.0]},
            {"name": "l1", "parent": "root", "origin": {"xyz": [0, 0.1, 0], "rpy": [0.1, 0.2, 0.3]},
             "joints": [{"name": "a", "axis": [1, 0, 0],
                         "limits": {"lower": -1, "upper": 1, "velocity": 5, "effort": 2}}],
             "mass": 0.5, "com": [0, 0.1, 0], "inertia": [0.01, 0.01, 0.01]},
            {"name": "l2", "parent": "l1", "origin": [0, 0.2, 0],
             "joints": [{"name": "b", "type": "revolute", "axis": [0, 0, 1]}],
             "mass": 0.2, "com": [0, 0.1, 0],
             "inertia": {"xx": 0.01, "yy": 0.02, "zz": 0.025, "xy": 0.001, "xz": 0.0, "yz": 0.0}},
            {"name": "slider", "parent": "l2", "origin": {"quaternion": [1, 0, 0, 0]},
             "joints": [{"name": "s", "type": "prismatic", "axis": [0, 1, 0]}],
             "mass": 0.1, "com": [0, 0, 0], "inertia": [0.001, 0.001, 0.001]},
            {"name": "tip", "parent": "slider", "origin": [0, 0.05, 0],
             "joints": [{"name": "weld", "type": "fixed"}],
             "mass": 0.1, "com": [0, 0, 0], "inertia": [0.001, 0.001, 0.001]}
        ],
        "gait": {
            "description": "one term each",
            "stroke_coordinate": "a",
            "angles": {
                "a": {"offset": 0.1, "amplitude": 0.5, "phase": 0.2, "form": "cos"},
                "b": {"same_as": "a"},
                "s": {"amplitude": 0.01}
            }
        },
        "aero": {
            "description": "one plate",
            "rho": 1.2, "strips": 4,
            "surfaces": [{"body": "l2", "y_start": 0, "y_end": -0.1, "x_le": 0.02, "chord": 0.05}]
        },
        "rig": {
            "description": "short",
            "sample_rate_hz": 1000, "seconds": 0.5,
            "grid": {"freq_hz": [2, 3], "wind_mps": [0, 1], "pitch_deg": [-5]},
            "controller": {"natural_freq_hz": 30, "damping": 0.8},
            "scenario": "damaged_wing"
        },
        "sensors": {
            "description": "quiet",
            "seed": 7, "noise_free": false,
            "load_cell": {"force_noise_n": 0.001, "torque_noise_nm": 1e-6,
                          "force_bias_n": [0.1, 0, 0], "torque_bias_nm": [0, 0, 0.2]},
            "encoder": {"counts_per_rev": 4096, "velocity_bandwidth_hz": 30,
                        "velocity": "zero_phase", "zero_phase_half_window_s": 0.01}
        }
    })
}

/// The pretty-printed text, so that errors have lines to name.
fn text(v: &Value) -> String {
    serde_json::to_string_pretty(v).expect("serializable")
}

fn reject_text(t: &str) -> ModelError {
    match parse(t, FILE) {
        Ok(_) => panic!("accepted:\n{t}"),
        Err(e) => {
            assert_eq!(e.file, FILE);
            assert!(e.to_string().starts_with(FILE), "{e}");
            e
        }
    }
}

/// Sets (or inserts) the value at a JSON pointer; `Value::Null` removes the key.
fn with(pointer: &str, value: Value) -> Value {
    let mut v = base();
    let (parent, key) = pointer.rsplit_once('/').expect("pointer");
    let target = v
        .pointer_mut(parent)
        .unwrap_or_else(|| panic!("no {parent}"));
    match (target, value) {
        (Value::Object(o), Value::Null) => {
            o.remove(key).unwrap_or_else(|| panic!("no {pointer}"));
        }
        (Value::Object(o), value) => {
            o.insert(key.to_string(), value);
        }
        (Value::Array(a), value) => a[key.parse::<usize>().expect("index")] = value,
        _ => panic!("{parent} is not a container"),
    }
    v
}

/// (1-based line, 1-based column) of byte offset `at` in `t`.
fn line_col(t: &str, at: usize) -> (u32, u32) {
    let before = &t[..at];
    let line = before.matches('\n').count() + 1;
    let col = at - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    (line as u32, col as u32)
}

#[test]
fn the_base_model_parses_every_field() {
    let m = parse(&text(&base()), FILE).expect("valid");
    assert_eq!(m.description.as_deref(), Some("a test robot"));
    assert_eq!(m.nv(), 9);
    // The fixed joint is dropped: the tip is welded to the slider.
    assert!(m.bodies[4].joints.is_empty());
    assert_eq!(m.bodies[3].joints[0].kind, JointKind::Prismatic);
    assert_eq!(m.bodies[2].joints[0].kind, JointKind::Revolute);
    assert_eq!(
        m.bodies[1].joints[0].kind,
        JointKind::Revolute,
        "the default type"
    );
    let l = m.bodies[1].joints[0].limits.expect("limits");
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (Some(-1.0), Some(1.0), Some(5.0), Some(2.0))
    );
    assert_eq!(m.bodies[2].joints[0].limits, None);
    assert_eq!(m.bodies[1].origin, [0.0, 0.1, 0.0]);
    assert_eq!(m.bodies[3].rotation, IDENTITY);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);

    let g = m.gait.as_ref().expect("gait");
    assert_eq!(g.description.as_deref(), Some("one term each"));
    assert_eq!(g.stroke_coordinate, 0);
    assert_eq!(g.terms[0], g.terms[1], "same_as copies the term");
    assert_eq!(
        (
            g.terms[0].offset,
            g.terms[0].amplitude,
            g.terms[0].phase,
            g.terms[0].form
        ),
        (0.1, 0.5, 0.2, Form::Cos)
    );
    assert_eq!(
        (g.terms[2].offset, g.terms[2].phase, g.terms[2].form),
        (0.0, 0.0, Form::Sin),
        "defaults"
    );

    let a = m.aero.as_ref().expect("aero");
    assert_eq!((a.rho, a.strips, a.surfaces.len()), (1.2, 4, 1));
    assert_eq!(a.surfaces[0].body, 2);
    assert_eq!(a.surfaces[0].y_end, -0.1);
    assert_eq!(a.description.as_deref(), Some("one plate"));

    let r = m.rig.as_ref().expect("rig");
    assert_eq!((r.sample_rate_hz, r.seconds), (1000.0, 0.5));
    assert_eq!(r.grid.conditions().len(), 4);
    assert_eq!(
        r.controller,
        Controller {
            natural_freq_hz: 30.0,
            damping: 0.8
        }
    );
    assert_eq!(r.scenario, Some(ScenarioName::DamagedWing), "the alias");

    let s = m.sensors.as_ref().expect("sensors");
    assert_eq!((s.seed, s.noise_free), (Some(7), false));
    assert_eq!(s.load_cell.force_noise_n, Some(0.001));
    assert_eq!(s.load_cell.force_bias_n, Some([0.1, 0.0, 0.0]));
    assert_eq!(s.load_cell.torque_bias_nm, Some([0.0, 0.0, 0.2]));
    assert_eq!(s.encoder.counts_per_rev, Some(4096));
    assert_eq!(s.encoder.velocity_bandwidth_hz, Some(30.0));
    assert_eq!(
        s.encoder.velocity,
        Some(Velocity::ZeroPhase {
            half_window_s: Some(0.01)
        })
    );
}

#[test]
fn sections_are_optional_and_their_optional_fields_default() {
    let mut v = base();
    for k in ["description", "gait", "aero", "rig", "sensors"] {
        v.as_object_mut().expect("object").remove(k);
    }
    let m = parse(&text(&v), FILE).expect("a model without sections is valid");
    assert!(m.description.is_none() && m.gait.is_none() && m.aero.is_none());
    assert!(m.rig.is_none() && m.sensors.is_none());
    let missing = model::plates::Plates::from_model(&m).expect_err("no aero");
    assert_eq!(
        (missing.location.as_str(), missing.field.as_str()),
        ("model 'm'", "aero")
    );
    assert_eq!(
        missing.to_string(),
        "model 'm': field 'aero': missing: this needs the model's 'aero' section"
    );
    // Every shipped model parses; the pendulum has no extra section at all.
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).expect("models/") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "json") {
            model::load(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 7, "{n} models");
    let p = model::load(std::path::Path::new(&format!("{dir}/pendulum.json"))).expect("pendulum");
    assert!(p.gait.is_none() && p.aero.is_none() && p.rig.is_none() && p.sensors.is_none());

    let mut v = base();
    v["rig"].as_object_mut().expect("rig").remove("controller");
    v["rig"].as_object_mut().expect("rig").remove("scenario");
    v["sensors"] = json!({});
    v["gait"]["angles"]["a"] = json!({"amplitude": 1});
    v["gait"]
        .as_object_mut()
        .expect("gait")
        .remove("stroke_coordinate");
    let m = parse(&text(&v), FILE).expect("valid");
    let r = m.rig.expect("rig");
    assert_eq!(r.controller, Controller::default());
    assert_eq!(
        (r.controller.natural_freq_hz, r.controller.damping),
        (60.0, 1.0)
    );
    assert_eq!(r.scenario, None);
    assert_eq!(
        m.sensors.expect("sensors"),
        model::sensors::Sensors::default()
    );
    assert_eq!(
        m.gait.expect("gait").stroke_coordinate,
        0,
        "no p_L: the first coordinate"
    );
}

/// Independent closed forms: the elementary rotations multiplied out numerically.
fn mat_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn rx(t: f64) -> [[f64; 3]; 3] {
    [
        [1.0, 0.0, 0.0],
        [0.0, t.cos(), -t.sin()],
        [0.0, t.sin(), t.cos()],
    ]
}
fn ry(t: f64) -> [[f64; 3]; 3] {
    [
        [t.cos(), 0.0, t.sin()],
        [0.0, 1.0, 0.0],
        [-t.sin(), 0.0, t.cos()],
    ]
}
fn rz(t: f64) -> [[f64; 3]; 3] {
    [
        [t.cos(), -t.sin(), 0.0],
        [t.sin(), t.cos(), 0.0],
        [0.0, 0.0, 1.0],
    ]
}

/// Rodrigues: R = I + sin θ K + (1 − cos θ) K² for the unit axis n.
fn rodrigues(n: [f64; 3], t: f64) -> [[f64; 3]; 3] {
    let k = [[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]];
    let k2 = mat_mul(k, k);
    let mut r = IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] += t.sin() * k[i][j] + (1.0 - t.cos()) * k2[i][j];
        }
    }
    r
}

fn assert_close(a: [[f64; 3]; 3], b: [[f64; 3]; 3], what: &str) {
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (a[i][j] - b[i][j]).abs() < 1e-14,
                "{what}: [{i}][{j}] {} vs {}",
                a[i][j],
                b[i][j]
            );
        }
    }
}

#[test]
fn rpy_and_quaternion_match_closed_forms() {
    let rpy_cases = [
        [0.1, 0.2, 0.3],
        [-1.2, 0.7, 2.9],
        [3.0, -1.5, -0.4],
        [0.0, 0.0, 0.0],
    ];
    for rpy in rpy_cases {
        // URDF: fixed axes x, then y, then z, i.e. R = Rz(y) Ry(p) Rx(r).
        let want = mat_mul(rz(rpy[2]), mat_mul(ry(rpy[1]), rx(rpy[0])));
        assert_close(rpy_matrix(rpy), want, "rpy_matrix");
        let m = parse(&text(&with("/bodies/1/origin/rpy", json!(rpy))), FILE).expect("valid");
        assert_close(m.bodies[1].rotation, want, "parsed rpy");
    }
    let axis_angle: [([f64; 3], f64); 3] = [
        ([0.0, 0.0, 1.0], 0.5),
        ([0.6, 0.0, 0.8], -2.0),
        ([1.0, 0.0, 0.0], 3.1),
    ];
    for (n, t) in axis_angle {
        let q = [
            (t / 2.0).cos(),
            n[0] * (t / 2.0).sin(),
            n[1] * (t / 2.0).sin(),
            n[2] * (t / 2.0).sin(),
        ];
        let want = rodrigues(n, t);
        assert_close(quaternion_matrix(q), want, "quaternion_matrix");
        let m = parse(&text(&with("/bodies/3/origin/quaternion", json!(q))), FILE).expect("valid");
        assert_close(m.bodies[3].rotation, want, "parsed quaternion");
        assert!(m.warnings.is_empty());
        // A scaled quaternion is normalized, with a warning naming the body.
        let q2 = q.map(|x| 2.0 * x);
        let m = parse(&text(&with("/bodies/3/origin/quaternion", json!(q2))), FILE).expect("valid");
        assert_close(m.bodies[3].rotation, want, "normalized quaternion");
        assert_eq!(m.warnings.len(), 1);
        assert!(
            m.warnings[0].contains("body 'slider'") && m.warnings[0].contains("normalized"),
            "{:?}",
            m.warnings
        );
    }
    // rpy about one axis is that axis' elementary rotation, and agrees with the quaternion.
    let m = parse(
        &text(&with("/bodies/1/origin/rpy", json!([0, 0, 0.9]))),
        FILE,
    )
    .expect("ok");
    assert_close(m.bodies[1].rotation, rz(0.9), "yaw only");
    let q = [(0.45f64).cos(), 0.0, 0.0, (0.45f64).sin()];
    assert_close(quaternion_matrix(q), rz(0.9), "yaw quaternion");
    // An origin object without a rotation is a translation only.
    let m = parse(
        &text(&with("/bodies/1/origin", json!({"xyz": [1, 2, 3]}))),
        FILE,
    )
    .expect("ok");
    assert_eq!(
        (m.bodies[1].origin, m.bodies[1].rotation),
        ([1.0, 2.0, 3.0], IDENTITY)
    );
    let m = parse(&text(&with("/bodies/1/origin", json!({}))), FILE).expect("ok");
    assert_eq!(
        (m.bodies[1].origin, m.bodies[1].rotation),
        ([0.0; 3], IDENTITY)
    );
}

/// (what is changed, location, field, message part) for one rejected value.
type Case = (Value, &'static str, &'static str, &'static str);

fn check(cases: Vec<Case>) {
    let n = cases.len();
    for (v, location, field, msg) in cases {
        let e = reject_text(&text(&v));
        assert_eq!(e.location, location, "{e}");
        assert_eq!(e.field, field, "{e}");
        assert!(e.message.contains(msg), "{e}: expected '{msg}'");
        let shown = e.to_string();
        assert!(
            shown.contains(&format!("field '{field}'")) || field.is_empty(),
            "{shown}"
        );
    }
    assert!(n > 0);
}

#[test]
fn unknown_fields_are_refused_everywhere() {
    let u = "unknown field";
    check(vec![
        (with("/colour", json!(1)), "", "colour", u),
        (with("/bodies/1/colour", json!(1)), "body 'l1'", "colour", u),
        (
            with("/bodies/1/origin/rxyz", json!(1)),
            "body 'l1'",
            "origin.rxyz",
            u,
        ),
        (
            with("/bodies/1/joints/0/kind", json!(1)),
            "body 'l1' joint 'a'",
            "kind",
            u,
        ),
        (
            with("/bodies/1/joints/0/limits/lowr", json!(1)),
            "body 'l1' joint 'a'",
            "limits.lowr",
            u,
        ),
        (
            with("/bodies/2/inertia/xx2", json!(1)),
            "body 'l2'",
            "inertia.xx2",
            u,
        ),
        (with("/gait/speed", json!(1)), "gait", "speed", u),
        (
            with("/gait/angles/a/ampl", json!(1)),
            "gait",
            "angles.a.ampl",
            u,
        ),
        (with("/gait/angles/b/x", json!(1)), "gait", "angles.b.x", u),
        (with("/aero/mu", json!(1)), "aero", "mu", u),
        (
            with("/aero/surfaces/0/span", json!(1)),
            "aero",
            "surfaces[0].span",
            u,
        ),
        (with("/rig/rate", json!(1)), "rig", "rate", u),
        (with("/rig/grid/gust", json!([1])), "rig", "grid.gust", u),
        (
            with("/rig/controller/kp", json!(1)),
            "rig",
            "controller.kp",
            u,
        ),
        (with("/sensors/imu", json!({})), "sensors", "imu", u),
        (
            with("/sensors/load_cell/drift", json!(1)),
            "sensors",
            "load_cell.drift",
            u,
        ),
        (
            with("/sensors/encoder/cpr", json!(10)),
            "sensors",
            "encoder.cpr",
            u,
        ),
    ]);
    // The message lists what is allowed.
    let e = reject_text(&text(&with("/bodies/1/joints/0/limits/lowr", json!(1))));
    assert!(
        e.message.contains("'lower'") && e.message.contains("'effort'"),
        "{e}"
    );
}

#[test]
fn wrong_types_name_the_field_line_and_column() {
    check(vec![
        (
            with("/gravity", json!("g")),
            "",
            "gravity",
            "must be a number",
        ),
        (
            with("/base", json!("free")),
            "",
            "base",
            "\"floating\" or \"fixed\"",
        ),
        (
            with("/coordinates", json!("a")),
            "",
            "coordinates",
            "must be an array",
        ),
        (
            with("/coordinates/1", json!(2)),
            "coordinates",
            "coordinates",
            "a string",
        ),
        (
            with("/bodies/1/mass", json!("heavy")),
            "body 'l1'",
            "mass",
            "must be a number",
        ),
        (
            with("/bodies/1/com", json!([0, 0])),
            "body 'l1'",
            "com",
            "3 numbers, got 2",
        ),
        (
            with("/bodies/1/origin", json!("up")),
            "body 'l1'",
            "origin",
            "[x, y, z] or",
        ),
        (
            with("/bodies/1/origin/rpy", json!([0, 0])),
            "body 'l1'",
            "origin.rpy",
            "3 numbers",
        ),
        (
            with("/bodies/3/origin/quaternion", json!([1, 0, 0])),
            "body 'slider'",
            "origin.quaternion",
            "4 numbers",
        ),
        (
            with("/bodies/1/inertia", json!(1)),
            "body 'l1'",
            "inertia",
            "[Ixx, Iyy, Izz] or",
        ),
        (
            with("/bodies/2/joints/0/type", json!("planar")),
            "body 'l2' joint 'b'",
            "type",
            "one of \"revolute\", \"prismatic\", \"fixed\", got `planar`",
        ),
        (
            with("/bodies/1/joints/0/limits", json!([1, 2])),
            "body 'l1' joint 'a'",
            "limits",
            "must be",
        ),
        (
            with("/bodies/1/joints/0/limits/upper", json!("x")),
            "body 'l1' joint 'a'",
            "limits.upper",
            "must be a number",
        ),
        (
            with("/description", json!({"a": 1})),
            "",
            "description",
            "a string",
        ),
        // serde would read a struct from an array of its fields in order; the schema does not.
        (
            with("/rig/controller", json!([60, 1])),
            "rig",
            "controller",
            "must be an object",
        ),
        (
            with("/bodies/1", json!(["l1", "root"])),
            "body #1",
            "",
            "must be an object",
        ),
        (
            with("/bodies/1/joints/0", json!(["a"])),
            "body 'l1' joint #0",
            "",
            "must be an object",
        ),
        (
            with("/gait/angles", json!([1])),
            "gait",
            "angles",
            "an object",
        ),
        (
            with("/gait/angles/a/form", json!("tan")),
            "gait",
            "angles.a.form",
            "\"sin\" or \"cos\"",
        ),
        (
            with("/gait/description", json!(3)),
            "gait",
            "description",
            "a string",
        ),
        (
            with("/aero/strips", json!("ten")),
            "aero",
            "strips",
            "must be a number",
        ),
        (
            with("/aero/surfaces/0/body", json!(2)),
            "aero",
            "surfaces[0].body",
            "a string",
        ),
        (
            with("/rig/grid/freq_hz", json!(3)),
            "rig",
            "grid.freq_hz",
            "an array",
        ),
        (
            with("/rig/scenario", json!("hail")),
            "rig",
            "scenario",
            "gust",
        ),
        (
            with("/sensors/seed", json!(-1)),
            "sensors",
            "seed",
            "non-negative integer",
        ),
        (
            with("/sensors/noise_free", json!(1)),
            "sensors",
            "noise_free",
            "true or false",
        ),
        (
            with("/sensors/encoder/counts_per_rev", json!(1.5)),
            "sensors",
            "encoder.counts_per_rev",
            "non-negative integer",
        ),
        (
            with("/sensors/encoder/velocity", json!("magic")),
            "sensors",
            "encoder.velocity",
            "\"tracking\" or \"zero_phase\"",
        ),
        (
            with("/sensors/load_cell/force_bias_n", json!([0, "a", 0])),
            "sensors",
            "load_cell.force_bias_n",
            "entry 1: must be a number",
        ),
    ]);
    // The position is the offending value's: line and column of `"heavy"` in the text.
    let t = text(&with("/bodies/1/mass", json!("heavy")));
    let e = reject_text(&t);
    let at = t.find("\"heavy\"").expect("value") + "\"heavy\"".len();
    assert_eq!(
        (e.line, e.column),
        (Some(line_col(&t, at).0), Some(line_col(&t, at).1 - 1))
    );
    assert!(
        e.to_string().starts_with(&format!(
            "{FILE}:{}:{}: body 'l1': field 'mass': ",
            e.line.unwrap(),
            e.column.unwrap()
        )),
        "{e}"
    );
}

#[test]
fn duplicate_keys_are_errors_with_line_and_column() {
    // Each case: the text with one key written twice, and where the error must be.
    let t = text(&base());
    let cases: Vec<(&str, &str, &str, &str)> = [
        // (first occurrence to duplicate, location, field)
        ("\"gravity\": 9.81", "", "gravity"),
        ("\"mass\": 0.5", "body 'l1'", "mass"),
        (
            "\"axis\": [\n            0,\n            0,\n            1\n          ]",
            "body 'l2' joint 'b'",
            "axis",
        ),
        ("\"xy\": 0.001", "body 'l2'", "inertia.xy"),
        ("\"lower\": -1", "body 'l1' joint 'a'", "limits.lower"),
        ("\"rpy\": [", "body 'l1'", "origin.rpy"),
        ("\"a\": {\n        \"amplitude\": 0.5", "gait", "angles.a"),
        ("\"amplitude\": 0.01", "gait", "angles.s.amplitude"),
        ("\"rho\": 1.2", "aero", "rho"),
        ("\"chord\": 0.05", "aero", "surfaces[0].chord"),
        ("\"seconds\": 0.5", "rig", "seconds"),
        ("\"damping\": 0.8", "rig", "controller.damping"),
        ("\"pitch_deg\": [", "rig", "grid.pitch_deg"),
        ("\"seed\": 7", "sensors", "seed"),
        (
            "\"counts_per_rev\": 4096",
            "sensors",
            "encoder.counts_per_rev",
        ),
        (
            "\"force_noise_n\": 0.001",
            "sensors",
            "load_cell.force_noise_n",
        ),
    ]
    .into_iter()
    .map(|(a, b, c)| (a, b, c, ""))
    .collect();
    for (first, location, field, _) in cases {
        let at = t
            .find(first)
            .unwrap_or_else(|| panic!("{first:?} not in the text"));
        let colon = at + first.find(':').expect("key");
        let key = &t[at..colon];
        // `"key": value, "key": 0`: the second copy right after the first value.
        let end = value_end(&t, colon + 1);
        let dup_text = format!("{}, {key}: 0{}", &t[..end], &t[end..]);
        let e = reject_text(&dup_text);
        assert_eq!(
            (e.location.as_str(), e.field.as_str()),
            (location, field),
            "{e}"
        );
        assert!(e.message.contains("duplicate key"), "{e}");
        // The error points at the second copy of the key.
        let (line, key_col) = line_col(&dup_text, end + 2);
        assert_eq!(e.line, Some(line), "{e}");
        let col = e.column.expect("column");
        assert!(
            col >= key_col && col <= key_col + key.len() as u32 + 1,
            "{e}: column {col}, the second key spans {key_col}..{}",
            key_col + key.len() as u32
        );
        assert!(
            e.to_string().starts_with(&format!("{FILE}:{line}:{col}: ")),
            "{e}"
        );
    }
}

/// Byte offset just past the JSON value that starts after `from` (skipping blanks).
fn value_end(t: &str, from: usize) -> usize {
    let b = t.as_bytes();
    let mut i = from;
    while b[i].is_ascii_whitespace() {
        i += 1;
    }
    if b[i] == b'[' || b[i] == b'{' {
        let mut depth = 0i32;
        loop {
            match b[i] {
                b'[' | b'{' => depth += 1,
                b']' | b'}' => depth -= 1,
                _ => {}
            }
            i += 1;
            if depth == 0 {
                return i;
            }
        }
    }
    while !matches!(b[i], b',' | b'\n' | b'}' | b']') {
        i += 1;
    }
    i
}

#[test]
fn malformed_json_is_file_line_col() {
    let t = text(&base());
    // A missing comma on a known line.
    let at = t.find("\"gravity\"").expect("gravity");
    let broken = format!("{}{}", &t[..at - 4], &t[at - 3..]); // drop the comma before gravity
    let e = reject_text(&broken);
    let (line, col) = line_col(&broken, broken.find("\"gravity\"").expect("gravity"));
    assert_eq!((e.line, e.column), (Some(line), Some(col)), "{e}");
    assert!(e.message.starts_with("malformed JSON"), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("{FILE}:{line}:{col}: malformed JSON")),
        "{e}"
    );
    // Truncated, trailing text, not an object, a number out of range.
    let trailing = format!("{t} {{}}");
    for (bad, msg) in [
        (&t[..t.len() / 2], "malformed JSON"),
        (trailing.as_str(), "malformed JSON: trailing characters"),
        ("[1, 2]", "must be"),
        ("", "malformed JSON"),
    ] {
        let e = reject_text(bad);
        assert!(e.message.contains(msg), "{e}");
        assert!(e.line.is_some(), "{e}");
    }
    let huge = t.replacen("0.5", "1e999", 1);
    let e = reject_text(&huge);
    assert!(
        e.message.contains("malformed JSON") && e.line.is_some(),
        "{e}"
    );
}

#[test]
fn fixed_joint_rules() {
    check(vec![
        (
            with("/bodies/4/joints/0/axis", json!([1, 0, 0])),
            "body 'tip' joint 'weld'",
            "type",
            "no 'axis' or 'limits'",
        ),
        (
            with("/bodies/4/joints/0/limits", json!({"lower": 0})),
            "body 'tip' joint 'weld'",
            "type",
            "no 'axis' or 'limits'",
        ),
        (
            with("/coordinates", json!(["a", "b", "s", "weld"])),
            "body 'tip' joint 'weld'",
            "name",
            "remove it from 'coordinates'",
        ),
        (
            with(
                "/bodies/4/joints",
                json!([{"name": "weld", "type": "fixed"}, {"name": "c", "axis": [1, 0, 0]}]),
            ),
            "body 'tip' joint #0",
            "type",
            "only joint",
        ),
        (
            with(
                "/bodies/0/joints",
                json!([{"name": "weld", "type": "fixed"}]),
            ),
            "body 'root'",
            "joints",
            "root body cannot have joints",
        ),
    ]);
    // A fixed joint is the same as no joint at all.
    let welded = parse(&text(&base()), FILE).expect("valid");
    let mut v = base();
    v["bodies"][4]
        .as_object_mut()
        .expect("tip")
        .remove("joints");
    let none = parse(&text(&v), FILE).expect("valid");
    assert_eq!(welded.bodies, none.bodies);
    assert_eq!(welded.dynamics_fingerprint(), none.dynamics_fingerprint());
    let mut v = base();
    v["bodies"][4]["joints"] = json!([]);
    assert_eq!(parse(&text(&v), FILE).expect("valid").bodies, none.bodies);
}

#[test]
fn joint_and_limit_rules() {
    let lim = "/bodies/1/joints/0/limits";
    let loc = "body 'l1' joint 'a'";
    check(vec![
        (
            with(&format!("{lim}/lower"), json!(2)),
            loc,
            "limits",
            "lower (2) is above upper (1)",
        ),
        (
            with(&format!("{lim}/velocity"), json!(0)),
            loc,
            "limits.velocity",
            "must be positive",
        ),
        (
            with(&format!("{lim}/velocity"), json!(-1)),
            loc,
            "limits.velocity",
            "must be positive",
        ),
        (
            with(&format!("{lim}/effort"), json!(0)),
            loc,
            "limits.effort",
            "must be positive",
        ),
        (
            with("/bodies/2/joints/0/axis", Value::Null),
            "body 'l2' joint 'b'",
            "axis",
            "missing",
        ),
        (
            with("/bodies/3/joints/0/axis", json!([0, 0, 0])),
            "body 'slider' joint 's'",
            "axis",
            "non-zero",
        ),
        (
            with("/bodies/1/joints/0/name", Value::Null),
            "body 'l1' joint #0",
            "name",
            "missing",
        ),
        (
            with("/bodies/1/origin/quaternion", json!([1, 0, 0, 0])),
            "body 'l1'",
            "origin",
            "either 'rpy' or 'quaternion'",
        ),
        (
            with("/bodies/3/origin/quaternion", json!([0, 0, 0, 0])),
            "body 'slider'",
            "origin.quaternion",
            "non-zero",
        ),
        (
            with("/bodies/0/origin", json!({"rpy": [0, 0, 0.1]})),
            "body 'root'",
            "origin",
            "base frame",
        ),
    ]);
    // Limits are each optional; equal bounds are allowed; they do not enter the dynamics.
    let v = with(lim, json!({"lower": 0.5, "upper": 0.5}));
    let m = parse(&text(&v), FILE).expect("valid");
    let l = m.bodies[1].joints[0].limits.expect("limits");
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (Some(0.5), Some(0.5), None, None)
    );
    let base_m = parse(&text(&base()), FILE).expect("valid");
    assert_eq!(m.dynamics_fingerprint(), base_m.dynamics_fingerprint());
    let m = parse(&text(&with(lim, json!({}))), FILE).expect("valid");
    assert_eq!(m.bodies[1].joints[0].limits, Some(model::Limits::default()));
    // A prismatic axis is normalized like a revolute one, with a warning.
    let m = parse(
        &text(&with("/bodies/3/joints/0/axis", json!([0, 3, 4]))),
        FILE,
    )
    .expect("ok");
    assert_eq!(m.bodies[3].joints[0].axis, [0.0, 0.6, 0.8]);
    assert!(
        m.warnings.iter().any(|w| w.contains("joint 's'")),
        "{:?}",
        m.warnings
    );
}

#[test]
fn gait_rules() {
    let g = |angles: Value| {
        let mut v = base();
        v["gait"]["angles"] = angles;
        v
    };
    check(vec![
        (
            g(json!({"a": {"amplitude": 1}, "b": {"same_as": "a"}})),
            "gait",
            "angles.s",
            "every coordinate",
        ),
        (
            g(json!({"a": {"amplitude": 1}, "b": {"same_as": "z"}, "s": {"amplitude": 1}})),
            "gait",
            "angles.z",
            "named by same_as",
        ),
        (
            g(json!({"a": {"same_as": "b"}, "b": {"same_as": "a"}, "s": {"amplitude": 1}})),
            "gait",
            "angles.a.same_as",
            "cycle",
        ),
        (
            g(json!({"a": {"offset": 1}, "b": {"same_as": "a"}, "s": {"amplitude": 1}})),
            "gait",
            "angles.a.amplitude",
            "missing",
        ),
        (
            g(
                json!({"a": {"amplitude": 1}, "b": {"same_as": "a", "phase": 1}, "s": {"amplitude": 1}}),
            ),
            "gait",
            "angles.b.same_as",
            "cannot be combined",
        ),
        (
            g(
                json!({"a": {"amplitude": 1}, "b": {"same_as": "a"}, "s": {"amplitude": 1}, "c": {"amplitude": 1}}),
            ),
            "gait",
            "angles.c",
            "not a coordinate",
        ),
        (
            g(json!({"a": {"amplitude": 0}, "b": {"same_as": "a"}, "s": {"amplitude": 1}})),
            "gait",
            "angles.a.amplitude",
            "must move",
        ),
        (
            with("/gait/stroke_coordinate", json!("q")),
            "gait",
            "stroke_coordinate",
            "not a coordinate",
        ),
        (
            with("/gait/angles", Value::Null),
            "gait",
            "angles",
            "missing",
        ),
    ]);
}

#[test]
fn aero_rules() {
    let s = "/aero/surfaces/0";
    check(vec![
        (with("/aero/rho", json!(-1)), "aero", "rho", "non-negative"),
        (
            with("/aero/strips", json!(0)),
            "aero",
            "strips",
            "whole number in 1..=10000",
        ),
        (
            with("/aero/strips", json!(2.5)),
            "aero",
            "strips",
            "whole number",
        ),
        (
            with("/aero/strips", json!(10001)),
            "aero",
            "strips",
            "whole number in 1..=10000",
        ),
        (
            with("/aero/surfaces", Value::Null),
            "aero",
            "surfaces",
            "missing",
        ),
        (
            with(&format!("{s}/body"), json!("ghost")),
            "aero",
            "surfaces[0].body",
            "no body named 'ghost'",
        ),
        (
            with(&format!("{s}/chord"), json!(0)),
            "aero",
            "surfaces[0].chord",
            "must be positive",
        ),
        (
            with(&format!("{s}/y_end"), json!(0)),
            "aero",
            "surfaces[0].y_end",
            "must differ",
        ),
        (
            with(&format!("{s}/x_le"), Value::Null),
            "aero",
            "surfaces[0].x_le",
            "missing",
        ),
    ]);
    // strips may be written 4.0; rho 0 (vacuum) is allowed.
    let m = parse(&text(&with("/aero/strips", json!(4.0))), FILE).expect("valid");
    assert_eq!(m.aero.expect("aero").strips, 4);
    parse(&text(&with("/aero/rho", json!(0))), FILE).expect("vacuum");
}

#[test]
fn rig_rules() {
    check(vec![
        (
            with("/rig/sample_rate_hz", json!(0)),
            "rig",
            "sample_rate_hz",
            "positive",
        ),
        (
            with("/rig/sample_rate_hz", json!(200000)),
            "rig",
            "seconds",
            "MAX_RATE_HZ",
        ),
        (
            with("/rig/seconds", json!(-1)),
            "rig",
            "seconds",
            "positive",
        ),
        (
            with("/rig/seconds", json!(1e5)),
            "rig",
            "seconds",
            "MAX_SAMPLES_PER_CONDITION",
        ),
        (
            with("/rig/seconds", json!(1e-5)),
            "rig",
            "seconds",
            "fewer than 2 samples",
        ),
        (
            with("/rig/seconds", Value::Null),
            "rig",
            "seconds",
            "missing",
        ),
        (
            with("/rig/grid/freq_hz", json!([])),
            "rig",
            "grid.freq_hz",
            "at least one",
        ),
        (
            with("/rig/grid/freq_hz", json!([2, 0])),
            "rig",
            "grid.freq_hz",
            "positive",
        ),
        (
            with("/rig/grid/wind_mps", json!([1, 1])),
            "rig",
            "grid.wind_mps",
            "twice",
        ),
        (
            with("/rig/grid/pitch_deg", Value::Null),
            "rig",
            "grid.pitch_deg",
            "missing",
        ),
        (
            with(
                "/rig/grid",
                json!({"freq_hz": (1..=101).collect::<Vec<_>>(),
                                     "wind_mps": (0..100).collect::<Vec<_>>(), "pitch_deg": [0]}),
            ),
            "rig",
            "grid",
            "10100 conditions; a grid has 1 to 10000",
        ),
        (
            with("/rig/controller/damping", json!(0)),
            "rig",
            "controller.damping",
            "positive",
        ),
        (
            with("/rig/controller/natural_freq_hz", json!(-3)),
            "rig",
            "controller.natural_freq_hz",
            "positive",
        ),
        (
            with("/rig/controller/damping", Value::Null),
            "rig",
            "controller.damping",
            "missing",
        ),
    ]);
    for (name, want) in [
        ("nominal", ScenarioName::Nominal),
        ("gust", ScenarioName::Gust),
        ("damaged-wing", ScenarioName::DamagedWing),
        ("wing-mass", ScenarioName::WingMass),
        ("wing_mass", ScenarioName::WingMass),
    ] {
        let m = parse(&text(&with("/rig/scenario", json!(name))), FILE).expect("valid");
        assert_eq!(m.rig.expect("rig").scenario, Some(want));
    }
}

#[test]
fn sensors_rules() {
    check(vec![
        (
            with("/sensors/load_cell/force_noise_n", json!(-1)),
            "sensors",
            "load_cell.force_noise_n",
            "≥ 0",
        ),
        (
            with("/sensors/load_cell/torque_noise_nm", json!(-1e-9)),
            "sensors",
            "load_cell.torque_noise_nm",
            "≥ 0",
        ),
        (
            with("/sensors/load_cell/force_bias_n", json!([0, 0])),
            "sensors",
            "load_cell.force_bias_n",
            "3 numbers",
        ),
        (
            with("/sensors/encoder/velocity_bandwidth_hz", json!(0)),
            "sensors",
            "encoder.velocity_bandwidth_hz",
            "> 0",
        ),
        (
            with("/sensors/encoder/zero_phase_half_window_s", json!(0)),
            "sensors",
            "encoder.zero_phase_half_window_s",
            "> 0",
        ),
        (
            with("/sensors/encoder/velocity", json!("tracking")),
            "sensors",
            "encoder.zero_phase_half_window_s",
            "only used with",
        ),
        (
            with("/sensors/encoder/velocity", Value::Null),
            "sensors",
            "encoder.zero_phase_half_window_s",
            "only used with",
        ),
        (
            with("/sensors", json!([1])),
            "",
            "sensors",
            "must be an object",
        ),
    ]);
    let m = parse(&text(&with("/sensors", json!({"noise_free": true}))), FILE).expect("valid");
    assert!(m.sensors.expect("sensors").noise_free);
}

#[test]
fn error_display_is_file_line_col_then_place_field_message() {
    let e = ModelError {
        file: "f.json".into(),
        line: Some(3),
        column: Some(7),
        location: "body 'b'".into(),
        field: "mass".into(),
        message: "must be positive".into(),
    };
    assert_eq!(
        e.to_string(),
        "f.json:3:7: body 'b': field 'mass': must be positive"
    );
    let e = ModelError {
        line: None,
        column: None,
        ..e
    };
    assert_eq!(
        e.to_string(),
        "f.json: body 'b': field 'mass': must be positive"
    );
    let e = ModelError {
        location: String::new(),
        field: String::new(),
        ..e
    };
    assert_eq!(e.to_string(), "f.json: must be positive");
}

#[test]
fn bodies_are_put_in_topological_order_and_sizes_are_bounded() {
    // A child listed before its parent moves after it; the rest keeps the file order.
    let mut v = base();
    let bodies = v["bodies"].as_array_mut().expect("bodies");
    bodies.swap(1, 2); // l2 (child of l1) now comes before l1
    let m = parse(&text(&v), FILE).expect("valid");
    let names: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["root", "l1", "l2", "slider", "tip"]);
    assert_eq!(names[0], "root");
    let pos = |n: &str| names.iter().position(|x| *x == n).expect("body");
    for b in &m.bodies[1..] {
        let p = b.parent.expect("parent");
        assert!(p < pos(&b.name), "{} before its parent", b.name);
    }
    assert_eq!(m.bodies[pos("l2")].parent, Some(pos("l1")));
    // Bounds on what a file may list.
    let mut v = base();
    let extra: Vec<Value> = (0..model::MAX_FILE_BODIES)
        .map(|i| json!({"name": format!("x{i}"), "parent": "root", "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]}))
        .collect();
    v["bodies"].as_array_mut().expect("bodies").extend(extra);
    let e = reject_text(&v.to_string());
    assert_eq!(e.field, "bodies", "{e}");
    assert!(e.message.contains("at most 10000"), "{e}");
    let names: Vec<String> = (0..=model::MAX_FILE_COORDINATES)
        .map(|i| format!("c{i}"))
        .collect();
    let e = reject_text(&with("/coordinates", json!(names)).to_string());
    assert_eq!(e.field, "coordinates", "{e}");
    assert!(e.message.contains("at most 10000"), "{e}");
    let huge = " ".repeat(model::MAX_FILE_BYTES as usize + 1);
    let e = reject_text(&huge);
    assert!(e.message.contains("MAX_FILE_BYTES"), "{e}");
}

#[test]
fn null_is_the_same_as_absent_for_optional_fields() {
    let mut v = base();
    v["bodies"][1]["joints"][0]["limits"] = Value::Null;
    v["bodies"][2]["joints"][0]["type"] = Value::Null;
    v["bodies"][0]["parent"] = Value::Null;
    v["sensors"] = Value::Null;
    v["rig"]["scenario"] = Value::Null;
    let m = parse(&text(&v), FILE).expect("valid");
    assert_eq!(m.bodies[1].joints[0].limits, None);
    assert_eq!(m.bodies[2].joints[0].kind, JointKind::Revolute);
    assert_eq!(m.sensors, None);
    assert_eq!(m.rig.expect("rig").scenario, None);
    // A required field cannot be null.
    let mut v = base();
    v["bodies"][1]["mass"] = Value::Null;
    let e = reject_text(&text(&v));
    assert_eq!(
        (e.location.as_str(), e.field.as_str()),
        ("body 'l1'", "mass"),
        "{e}"
    );
    assert!(e.message.contains("must be a number, got null"), "{e}");
}
