//! The generator's traced equations (evaluated by its DAG interpreter) against this reference,
//! on the test models with rotated origins, prismatic joints and welded bodies
//! (codegen/tests/models) and on the shipped models. The generator merges welded bodies and
//! this reference keeps them, so the comparison also checks the merge.

use codegen::check::{self, evaluate, state_vars};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rbd::reference::{Data, Reference, State};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn models() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["codegen/tests/models", "models"] {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .expect("model folder")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        v.sort();
        out.extend(v);
    }
    out
}

fn rel_mat(a: &DMatrix<f64>, b: &[Vec<f64>], floor: f64) -> f64 {
    let n = a.nrows();
    let mut d = 0.0f64;
    let mut s = floor.max(1e-300);
    for i in 0..n {
        for j in 0..n {
            d = d.max((a[(i, j)] - b[i][j]).abs());
            s = s.max(a[(i, j)].abs()).max(b[i][j].abs());
        }
    }
    d / s
}

fn rel_vec(a: &DVector<f64>, b: &[f64], scale: f64) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let s = a.iter().chain(b).fold(scale, |m, x| m.max(x.abs()));
    d / s.max(1e-300)
}

fn compare(path: &Path) {
    let m = model::load(path).expect("test model is valid");
    compare_model(&m, &path.display().to_string());
}

fn compare_model(m: &model::Model, name: &str) {
    let (t, _) = codegen::recursive::trace(m);
    let r = Reference::new(m);
    let mut d = Data::new(&r);
    let mut rng = check::Rng::new(0xB11);
    for _ in 0..16 {
        let rot = check::random_rotation(&mut rng);
        let pos = [0.3, -0.2, 0.5];
        let theta: Vec<f64> = (0..m.nj()).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let v: Vec<f64> = (0..m.nv()).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let x = state_vars(&t, &rot, &pos, &theta, &v).expect("lengths");
        let got = evaluate(&t, &x);
        let q = State {
            rotation: Matrix3::from_fn(|i, j| rot[i][j]),
            position: Vector3::from(pos),
            joints: DVector::from_vec(theta.clone()),
        };
        let vv = DVector::from_vec(v.clone());
        let mass = r.mass_matrix(&mut d, &q);
        let cor = r.coriolis_matrix(&mut d, &q, &vv);
        let grav = r.gravity(&mut d, &q);
        let bias = r.bias(&mut d, &q, &vv);
        let mut mom = DVector::zeros(m.nv());
        r.momentum_into(&mut d, &q, &vv, &mut mom);
        let obs = cor.transpose() * &vv - &grav;
        // Vectors are judged against |M| |v|² (their velocity terms' scale) and themselves.
        let scale = mass.amax() * (1.0 + vv.amax()).powi(2);
        let tol = 1e-12;
        let e = rel_mat(&mass, &got.mass, 0.0);
        assert!(e <= tol, "{name}: M relative error {e:e}");
        // C scales as |M| |v| (a one-joint pendulum's C is zero).
        let e = rel_mat(&cor, &got.coriolis, mass.amax() * vv.amax());
        assert!(e <= tol, "{name}: C relative error {e:e}");
        let e = rel_vec(&grav, &got.gravity, 0.0);
        assert!(e <= tol, "{name}: G relative error {e:e}");
        let e = rel_vec(&bias, &got.bias, scale);
        assert!(e <= tol, "{name}: C v + G relative error {e:e}");
        let e = rel_vec(&mom, &got.momentum, scale);
        assert!(e <= tol, "{name}: M v relative error {e:e}");
        let e = rel_vec(&obs, &got.observer_vector, scale);
        assert!(e <= tol, "{name}: Cᵀv − G relative error {e:e}");
    }
}

#[test]
fn traced_equations_match_the_reference_on_every_test_model() {
    let all = models();
    assert!(
        all.iter()
            .any(|p| p.ends_with("codegen/tests/models/mixed.json")),
        "codegen/tests/models/mixed.json missing"
    );
    for p in &all {
        compare(p);
    }
}

fn u(rng: &mut check::Rng, k: f64) -> f64 {
    rng.uniform(-k, k)
}

fn v3(rng: &mut check::Rng, k: f64, z: f64) -> String {
    format!("[{}, {}, {}]", u(rng, k), u(rng, k), z + u(rng, k))
}

/// A random tree as model JSON: floating or fixed base, random parents, rpy or quaternion
/// origins, revolute and prismatic joints on random unit axes (one to three per body), and
/// welded bodies (no joints, or a `fixed` joint), welded chains included.
fn random_model(seed: u64) -> String {
    let mut rng = check::Rng::new(seed);
    let nb = 2 + (rng.next_u64() % 6) as usize;
    let floating = rng.next_u64().is_multiple_of(2);
    let mut coords: Vec<String> = Vec::new();
    let mut bodies = vec![
        r#"{"name": "b0", "mass": 0.5, "com": [0.01, 0, 0.02], "inertia": [0.003, 0.004, 0.005]}"#
            .to_string(),
    ];
    for b in 1..nb {
        let parent = rng.next_u64() % b as u64;
        let xyz = v3(&mut rng, 0.2, 0.0);
        let origin = match rng.next_u64() % 3 {
            0 => xyz,
            1 => format!(r#"{{"xyz": {xyz}, "rpy": {}}}"#, v3(&mut rng, 3.0, 0.0)),
            _ => {
                let w = 0.5 + u(&mut rng, 0.5);
                let v = v3(&mut rng, 1.0, 0.0);
                format!(
                    r#"{{"xyz": {xyz}, "quaternion": [{w}, {}]}}"#,
                    &v[1..v.len() - 1]
                )
            }
        };
        let joints = match rng.next_u64() % 5 {
            0 => String::new(),
            1 => r#", "joints": [{"name": "weld", "type": "fixed"}]"#.to_string(),
            _ => {
                let n = 1 + (rng.next_u64() % 3) as usize;
                let mut list = Vec::new();
                for _ in 0..n {
                    let c = format!("q{}", coords.len());
                    coords.push(format!("\"{c}\""));
                    let kind = if rng.next_u64().is_multiple_of(3) {
                        "prismatic"
                    } else {
                        "revolute"
                    };
                    let axis = v3(&mut rng, 1.0, 0.2);
                    list.push(format!(
                        r#"{{"name": "{c}", "type": "{kind}", "axis": {axis}}}"#
                    ));
                }
                format!(r#", "joints": [{}]"#, list.join(", "))
            }
        };
        let mass = 0.1 + u(&mut rng, 0.05);
        let com = v3(&mut rng, 0.1, 0.0);
        let d: Vec<f64> = (0..3).map(|_| 0.002 + u(&mut rng, 0.0005)).collect();
        let o: Vec<f64> = (0..3).map(|_| u(&mut rng, 0.0002)).collect();
        let inertia = format!(
            r#"{{"xx": {}, "yy": {}, "zz": {}, "xy": {}, "xz": {}, "yz": {}}}"#,
            d[0], d[1], d[2], o[0], o[1], o[2]
        );
        bodies.push(format!(
            r#"{{"name": "b{b}", "parent": "b{parent}", "origin": {origin}{joints}, "mass": {mass}, "com": {com}, "inertia": {inertia}}}"#
        ));
    }
    format!(
        r#"{{"name": "random{seed}", "gravity": 9.81, "base": "{}", "coordinates": [{}], "bodies": [{}]}}"#,
        if floating { "floating" } else { "fixed" },
        coords.join(", "),
        bodies.join(",\n")
    )
}

#[test]
fn traced_equations_match_the_reference_on_random_trees() {
    let (mut prismatic, mut rotated, mut welded) = (0, 0, 0);
    for seed in 0..32 {
        let text = random_model(seed);
        let m = model::parse(&text, "<random>").unwrap_or_else(|e| panic!("{e}\n{text}"));
        prismatic += usize::from(m.has_prismatic_joints());
        rotated += usize::from(m.has_rotated_origins());
        welded += m
            .bodies
            .iter()
            .skip(1)
            .filter(|b| b.joints.is_empty())
            .count();
        compare_model(&m, &format!("random tree {seed}:\n{text}\n"));
        // The generator's build-time checks (identities, §4 cross-check) pass too (on every
        // fourth tree: the optimizer is most of this test's time).
        if m.nj() > 0 && seed.is_multiple_of(4) {
            codegen::generate(&m).unwrap_or_else(|e| panic!("random tree {seed}: {e}\n{text}"));
        }
    }
    eprintln!(
        "random trees: {prismatic} with prismatic joints, {rotated} with rotated origins, {welded} welded bodies"
    );
    assert!(
        prismatic >= 4 && rotated >= 4 && welded >= 4,
        "coverage: {prismatic} {rotated} {welded}"
    );
}
