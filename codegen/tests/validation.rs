//! Every rejection of observer/doc/DESIGN.md §3: the error names the file, the body/joint and the field.

use codegen::model::{ModelError, parse};
use serde_json::{Value, json};

const FILE: &str = "test.json";

fn base() -> Value {
    json!({
        "name": "m",
        "gravity": 9.81,
        "base": "floating",
        "coordinates": ["a", "b"],
        "bodies": [
            {"name": "root", "mass": 1.0, "com": [0, 0, 0], "inertia": [1.0, 1.0, 1.0]},
            {"name": "l1", "parent": "root", "origin": [0, 0.1, 0],
             "joints": [{"name": "a", "axis": [1, 0, 0]}],
             "mass": 0.5, "com": [0, 0.1, 0], "inertia": [0.01, 0.01, 0.01]},
            {"name": "l2", "parent": "l1", "origin": [0, 0.2, 0],
             "joints": [{"name": "b", "axis": [0, 0, 1]}],
             "mass": 0.2, "com": [0, 0.1, 0],
             "inertia": {"xx": 0.01, "yy": 0.02, "zz": 0.025, "xy": 0.001, "xz": 0.0, "yz": 0.0}}
        ]
    })
}

fn reject(v: &Value) -> ModelError {
    match parse(&v.to_string(), FILE) {
        Ok(_) => panic!("accepted: {v}"),
        Err(e) => {
            assert_eq!(e.file, FILE);
            e
        }
    }
}

fn expect(e: &ModelError, location: &str, field: &str, msg: &str) {
    assert_eq!(e.location, location, "{e}");
    assert_eq!(e.field, field, "{e}");
    assert!(e.message.contains(msg), "{e}: expected '{msg}'");
    let shown = e.to_string();
    assert!(shown.starts_with(FILE) && shown.contains(field), "{shown}");
}

#[test]
fn the_base_model_is_valid() {
    let m = parse(&base().to_string(), FILE).expect("valid");
    assert_eq!(m.nv(), 8);
    assert!(m.warnings.is_empty());
}

#[test]
fn malformed_json_names_line_and_column() {
    let e = parse("{\n  \"name\": \"m\",\n  oops\n}", FILE).expect_err("malformed");
    assert_eq!((e.line, e.column), (Some(3), Some(3)));
    assert!(e.message.contains("malformed JSON"));
    assert!(
        e.to_string().starts_with("test.json:3:3: malformed JSON"),
        "{e}"
    );
}

#[test]
fn unknown_field() {
    let mut v = base();
    v["bodies"][1]["masss"] = json!(1.0);
    expect(&reject(&v), "body 'l1'", "masss", "unknown field");
    let mut v = base();
    v["extra_stuff"] = json!(1);
    expect(&reject(&v), "", "extra_stuff", "unknown field");
}

#[test]
fn duplicate_body_name() {
    let mut v = base();
    v["bodies"][2]["name"] = json!("l1");
    v["bodies"][2]["parent"] = json!("root");
    expect(&reject(&v), "body 'l1'", "name", "duplicate body name");
}

#[test]
fn duplicate_coordinate() {
    let mut v = base();
    v["coordinates"] = json!(["a", "a"]);
    expect(
        &reject(&v),
        "coordinates",
        "coordinates",
        "duplicate coordinate 'a'",
    );
}

#[test]
fn duplicate_joint_name() {
    let mut v = base();
    v["bodies"][2]["joints"][0]["name"] = json!("a");
    expect(&reject(&v), "body 'l2' joint 'a'", "name", "already used");
}

#[test]
fn missing_parent() {
    let mut v = base();
    v["bodies"][2]["parent"] = json!("ghost");
    expect(
        &reject(&v),
        "body 'l2'",
        "parent",
        "no body is named 'ghost'",
    );
    let mut v = base();
    v["bodies"][2].as_object_mut().map(|o| o.remove("parent"));
    expect(&reject(&v), "body 'l2'", "parent", "missing");
}

#[test]
fn parent_cycle() {
    let mut v = base();
    v["bodies"][1]["parent"] = json!("l2");
    expect(&reject(&v), "body 'l1'", "parent", "cycle");
}

#[test]
fn mass_not_positive_or_not_finite() {
    for bad in [json!(0.0), json!(-1.0)] {
        let mut v = base();
        v["bodies"][1]["mass"] = bad;
        expect(&reject(&v), "body 'l1'", "mass", "must be positive");
    }
    let mut v = base();
    v["bodies"][1]["mass"] = json!("heavy");
    expect(&reject(&v), "body 'l1'", "mass", "must be a number");
    // JSON has no NaN/inf literal; an overflowing number is the closest thing and is refused.
    let text = base().to_string().replace("\"mass\":0.5", "\"mass\":1e999");
    let e = parse(&text, FILE).expect_err("overflow");
    assert!(e.to_string().contains(FILE));
}

#[test]
fn inertia_not_positive() {
    let mut v = base();
    v["bodies"][1]["inertia"] = json!([0.01, -0.01, 0.01]);
    expect(&reject(&v), "body 'l1'", "inertia", "positive definite");
    let mut v = base();
    v["bodies"][1]["inertia"] = json!([0.0, 0.01, 0.01]);
    expect(&reject(&v), "body 'l1'", "inertia", "positive definite");
}

#[test]
fn inertia_triangle_inequality() {
    let mut v = base();
    v["bodies"][1]["inertia"] = json!([0.01, 0.01, 0.03]);
    expect(&reject(&v), "body 'l1'", "inertia", "triangle inequality");
    // A full tensor whose principal moments violate it.
    let mut v = base();
    v["bodies"][2]["inertia"] =
        json!({"xx": 0.05, "yy": 0.05, "zz": 0.001, "xy": 0.049, "xz": 0.0, "yz": 0.0});
    expect(&reject(&v), "body 'l2'", "inertia", "triangle inequality");
}

#[test]
fn inertia_not_finite_or_malformed() {
    let mut v = base();
    v["bodies"][2]["inertia"]["xy"] = json!("x");
    expect(&reject(&v), "body 'l2'", "inertia.xy", "must be a number");
    let mut v = base();
    v["bodies"][1]["inertia"] = json!([0.01, 0.01]);
    expect(&reject(&v), "body 'l1'", "inertia", "3 numbers");
}

#[test]
fn axis_zero() {
    let mut v = base();
    v["bodies"][1]["joints"][0]["axis"] = json!([0, 0, 0]);
    expect(&reject(&v), "body 'l1' joint 'a'", "axis", "non-zero");
}

#[test]
fn axis_not_finite() {
    let text = base()
        .to_string()
        .replace("\"axis\":[1,0,0]", "\"axis\":[1e999,0,0]");
    assert!(parse(&text, FILE).is_err());
    let mut v = base();
    v["bodies"][1]["joints"][0]["axis"] = json!([1, "y", 0]);
    expect(
        &reject(&v),
        "body 'l1' joint 'a'",
        "axis",
        "entry 1: must be a number",
    );
}

#[test]
fn axis_normalized_with_warning() {
    let mut v = base();
    v["bodies"][1]["joints"][0]["axis"] = json!([2, 0, 0]);
    let m = parse(&v.to_string(), FILE).expect("accepted");
    assert_eq!(m.bodies[1].joints[0].axis, [1.0, 0.0, 0.0]);
    assert_eq!(m.warnings.len(), 1);
    assert!(m.warnings[0].contains("joint 'a'") && m.warnings[0].contains("normalized"));
}

#[test]
fn coordinate_without_joint() {
    let mut v = base();
    v["coordinates"] = json!(["a", "b", "c"]);
    expect(
        &reject(&v),
        "coordinates",
        "coordinates",
        "'c' is not the name of any joint",
    );
}

#[test]
fn joint_missing_from_coordinates() {
    let mut v = base();
    v["coordinates"] = json!(["a"]);
    expect(
        &reject(&v),
        "body 'l2' joint 'b'",
        "name",
        "missing from the model's 'coordinates'",
    );
}

#[test]
fn unsafe_identifiers_are_refused() {
    let injections = [
        "x\"); std::process::exit(1); (\"",
        "a-b",
        "fn",
        "self",
        "9lives",
        "",
        "_",
        "é",
    ];
    for bad in injections {
        let mut v = base();
        v["name"] = json!(bad);
        expect(&reject(&v), "", "name", "not a safe identifier");
        let mut v = base();
        v["bodies"][1]["name"] = json!(bad);
        expect(&reject(&v), "body #1", "name", "not a safe identifier");
        let mut v = base();
        v["coordinates"] = json!([bad, "b"]);
        expect(
            &reject(&v),
            "coordinates",
            "coordinates",
            "not a safe identifier",
        );
        let mut v = base();
        v["bodies"][1]["joints"][0]["name"] = json!(bad);
        expect(
            &reject(&v),
            "body 'l1' joint #0",
            "name",
            "not a safe identifier",
        );
    }
}

#[test]
fn root_rules() {
    let mut v = base();
    v["bodies"][0]["parent"] = json!("l1");
    expect(&reject(&v), "body 'root'", "parent", "root");
    let mut v = base();
    v["bodies"][0]["joints"] = json!([{"name": "a", "axis": [1, 0, 0]}]);
    expect(
        &reject(&v),
        "body 'root'",
        "joints",
        "root body cannot have joints",
    );
    // An offset of the root would move the simulator's bodies but not the generator's.
    let mut v = base();
    v["bodies"][0]["origin"] = json!([0, 0, 0.1]);
    expect(&reject(&v), "body 'root'", "origin", "base frame");
    let mut v = base();
    v["bodies"][0]["origin"] = json!([0, 0, 0]);
    parse(&v.to_string(), FILE).expect("a zero root origin is accepted");
}

#[test]
fn extra_sections_are_ignored_by_the_generator() {
    let mut v = base();
    v["gait"] = json!({"angles": {"a": {"amplitude": 1}, "b": {"same_as": "a"}}});
    v["aero"] = json!({"rho": 1.2, "strips": 2,
        "surfaces": [{"body": "l1", "y_start": 0, "y_end": 0.1, "x_le": 0, "chord": 0.1}]});
    v["rig"] = json!({"sample_rate_hz": 100, "seconds": 1,
        "grid": {"freq_hz": [1], "wind_mps": [0], "pitch_deg": [0]}});
    v["sensors"] = json!({"seed": 3});
    let with = parse(&v.to_string(), FILE).expect("valid");
    let without = parse(&base().to_string(), FILE).expect("valid");
    assert_eq!(with.dynamics_fingerprint(), without.dynamics_fingerprint());
    let a = codegen::generate(&with).expect("generates");
    let b = codegen::generate(&without).expect("generates");
    assert_eq!(a.source, b.source);
}
