//! The compiled code agrees with the generator's DAG interpreter, reproduces the textbook
#![allow(clippy::needless_range_loop)]
//! closed forms, and follows changes of the model file.

use codegen::check::{self, Values, evaluate, state_vars};
use codegen::trace::trace;
use generated::ModelEntry;
use std::path::PathBuf;

include!("../../tests/support/double_pendulum.rs");

fn model_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../models/{name}.json"))
}

/// Runs every registry function of `e` at a flat state.
fn compiled(e: &ModelEntry, q: &[f64], v: &[f64]) -> Values {
    let nv = e.nv;
    let mut m = vec![0.0; nv * nv];
    let mut c = vec![0.0; nv * nv];
    let mut vecs = vec![vec![0.0; nv]; 4];
    assert!((e.mass_matrix)(q, &mut m));
    assert!((e.coriolis_matrix)(q, v, &mut c));
    assert!((e.gravity)(q, &mut vecs[0]));
    assert!((e.momentum)(q, v, &mut vecs[1]));
    assert!((e.observer_vector)(q, v, &mut vecs[2]));
    assert!((e.bias)(q, v, &mut vecs[3]));
    let rows = |x: &[f64]| x.chunks(nv).map(|r| r.to_vec()).collect();
    Values {
        mass: rows(&m),
        coriolis: rows(&c),
        gravity: vecs[0].clone(),
        momentum: vecs[1].clone(),
        observer_vector: vecs[2].clone(),
        bias: vecs[3].clone(),
    }
}

fn max_rel(a: &Values, b: &Values) -> f64 {
    let flat = |v: &Values| -> Vec<f64> {
        let mut out: Vec<f64> = v.mass.iter().flatten().copied().collect();
        out.extend(v.coriolis.iter().flatten());
        out.extend(&v.gravity);
        out.extend(&v.momentum);
        out.extend(&v.observer_vector);
        out.extend(&v.bias);
        out
    };
    let (x, y) = (flat(a), flat(b));
    let scale = x.iter().fold(1e-300f64, |s, v| s.max(v.abs()));
    x.iter()
        .zip(&y)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs() / scale))
}

fn random_flat(
    e: &ModelEntry,
    rng: &mut check::Rng,
) -> (Vec<f64>, [[f64; 3]; 3], Vec<f64>, Vec<f64>) {
    let r = check::random_rotation(rng);
    let theta: Vec<f64> = (0..e.nj).map(|_| rng.uniform(-3.1, 3.1)).collect();
    let v: Vec<f64> = (0..e.nv).map(|_| rng.uniform(-3.0, 3.0)).collect();
    let mut q = Vec::new();
    if e.floating {
        q.extend(r.iter().flatten());
        q.extend([0.1, -0.2, 0.3]);
    }
    q.extend(&theta);
    (q, r, theta, v)
}

#[test]
fn compiled_code_matches_the_interpreter() {
    for e in generated::models() {
        let m = codegen::model::load(&model_path(e.name)).expect("valid");
        let t = trace(&m);
        let mut rng = check::Rng::new(3);
        for _ in 0..20 {
            let (q, r, theta, v) = random_flat(e, &mut rng);
            let x = state_vars(&t, &r, &[0.1, -0.2, 0.3], &theta, &v).expect("lengths");
            let want = evaluate(&t, &x);
            let got = compiled(e, &q, &v);
            let err = max_rel(&want, &got);
            assert!(err < 1e-13, "{}: compiled vs interpreter {err:e}", e.name);
        }
    }
}

#[test]
fn double_pendulum_closed_form_compiled() {
    use generated::double_pendulum as dp;
    // Values from models/double_pendulum.json, written out independently here.
    let p = DoublePendulum {
        m1: 1.5,
        m2: 0.8,
        lc1: 0.35,
        lc2: 0.25,
        l1: 0.7,
        i1: 0.08,
        i2: 0.03,
        g: 9.81,
    };
    for k in 0..20 {
        let q = [0.3 * k as f64 - 2.0, 1.1 - 0.17 * k as f64];
        let qd = [0.5 - 0.1 * k as f64, 0.05 * k as f64];
        let cfg = dp::Config { joints: q.into() };
        let v = qd.into();
        let mm = dp::mass_matrix(&cfg);
        let cc = dp::coriolis_matrix(&cfg, &v);
        let gg = dp::gravity(&cfg);
        let (expect_m, c, [g1, g2]) = p.closed_form(q, qd);
        for i in 0..2 {
            for j in 0..2 {
                assert!((mm[(i, j)] - expect_m[i][j]).abs() < 1e-12, "M{i}{j}");
                assert!((cc[(i, j)] - c[i][j]).abs() < 1e-12, "C{i}{j}");
            }
        }
        assert!(
            (gg[0] - g1).abs() < 1e-11 && (gg[1] - g2).abs() < 1e-11,
            "G"
        );
    }
}

#[test]
fn rigid_body_euler_compiled() {
    use generated::nalgebra::{Matrix3, Vector3, Vector6};
    use generated::rigid_body as rb;
    let inertia = Matrix3::new(
        0.012, 0.001, -0.0005, 0.001, 0.02, 0.0008, -0.0005, 0.0008, 0.026,
    );
    let mass = 0.75;
    let rot = generated::nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.9).into_inner();
    let cfg = rb::Config {
        rotation: rot,
        position: Vector3::new(1.0, 2.0, 3.0),
        joints: Default::default(),
    };
    let w = Vector3::new(1.3, -2.1, 0.7);
    let v = Vector6::new(w.x, w.y, w.z, 0.4, -0.5, 0.6);
    let m = rb::mass_matrix(&cfg);
    for i in 0..6 {
        for j in 0..6 {
            let e = if i < 3 && j < 3 {
                inertia[(i, j)]
            } else if i == j {
                mass
            } else {
                0.0
            };
            assert!((m[(i, j)] - e).abs() < 1e-15, "M{i}{j}");
        }
    }
    // I ω̇ + ω × Iω = 0 for the free body ⇒ the rotational bias is ω × Iω.
    let b = rb::bias(&cfg, &v);
    let euler = w.cross(&(inertia * w));
    for i in 0..3 {
        assert!((b[i] - euler[i]).abs() < 1e-15, "bias {i}");
    }
    assert!(b[3].abs() < 1e-15 && b[4].abs() < 1e-15);
    assert!((b[5] - mass * 9.81).abs() < 1e-13);
}

/// Change a length in a copy of a model: the generator's output and the numbers change,
/// and the unchanged file reproduces the compiled numbers exactly.
#[test]
fn regeneration_follows_the_model_file() {
    let text = std::fs::read_to_string(model_path("aerobat")).expect("model");
    let changed = text.replacen("\"origin\": [0, 0.05, 0]", "\"origin\": [0, 0.06, 0]", 1);
    assert_ne!(text, changed, "the wing offset was found and changed");
    let dir = std::env::temp_dir().join(format!("h1-regen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let copy = dir.join("aerobat.json");
    std::fs::write(&copy, &changed).expect("write copy");
    let original = codegen::generate_file(&model_path("aerobat")).expect("generates");
    let regenerated = codegen::generate_file(&copy).expect("generates");
    assert_ne!(original.source, regenerated.source);

    let e = generated::model("aerobat").expect("aerobat");
    let mut rng = check::Rng::new(5);
    let (q, r, theta, v) = random_flat(e, &mut rng);
    let old_t = trace(&codegen::model::load(&model_path("aerobat")).expect("valid"));
    let new_t = trace(&codegen::model::load(&copy).expect("valid"));
    let pos = [0.1, -0.2, 0.3];
    let old = evaluate(
        &old_t,
        &state_vars(&old_t, &r, &pos, &theta, &v).expect("lengths"),
    );
    let new = evaluate(
        &new_t,
        &state_vars(&new_t, &r, &pos, &theta, &v).expect("lengths"),
    );
    let got = compiled(e, &q, &v);
    assert!(
        max_rel(&old, &got) < 1e-13,
        "the compiled code is the original model's"
    );
    assert!(
        max_rel(&new, &got) > 1e-3,
        "the changed length changes the numbers"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
