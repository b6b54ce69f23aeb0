//! URDF import and export end to end: the compiled fixtures agree with the numeric reference to
//! 1e-12, import(export(m)) has the same M, C and G as m, and the two commands behave.

use model::{Base, Model};
use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rbd::reference::{Data, Reference, State};
use std::path::PathBuf;
use std::process::Command;

include!("../../../tests/support/urdf_fixtures.rs");

fn random_state(m: &Model, rng: &mut ChaCha8Rng) -> (State, DVector<f64>) {
    let phi = Vector3::from_fn(|_, _| rng.random_range(-2.0..2.0));
    let state = State {
        rotation: rbd::kinematics::exp_so3(&phi),
        position: Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)),
        joints: DVector::from_fn(m.nj(), |_, _| rng.random_range(-2.5..2.5)),
    };
    let v = DVector::from_fn(m.nv(), |_, _| rng.random_range(-3.0..3.0));
    (state, v)
}

/// max |a − b| / max |b|.
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1e-300)
}

fn mcg(r: &Reference, s: &State, v: &DVector<f64>) -> [DMatrix<f64>; 3] {
    let mut d = Data::new(r);
    let g = r.gravity(&mut d, s);
    [
        r.mass_matrix(&mut d, s),
        r.coriolis_matrix(&mut d, s, v),
        DMatrix::from_column_slice(g.len(), 1, g.as_slice()),
    ]
}

#[test]
fn compiled_fixtures_agree_with_the_reference_to_1e_12() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for &(name, _) in FIXTURES {
        let name = format!("urdf_{name}");
        let e = generated::model(&name).unwrap_or_else(|| panic!("{name} is not compiled"));
        let m = model::load(&root().join(format!("models/{name}.json"))).expect("model");
        let r = Reference::new(&m);
        let mut worst = [0.0f64; 3];
        for _ in 0..20 {
            let (s, v) = random_state(&m, &mut rng);
            let mut q = Vec::new();
            if e.floating {
                for i in 0..3 {
                    q.extend((0..3).map(|j| s.rotation[(i, j)]));
                }
                q.extend(s.position.iter());
            }
            q.extend(s.joints.iter());
            let nv = e.nv;
            let (mut mm, mut cc, mut gg) = (vec![0.0; nv * nv], vec![0.0; nv * nv], vec![0.0; nv]);
            assert!((e.mass_matrix)(&q, &mut mm));
            assert!((e.coriolis_matrix)(&q, v.as_slice(), &mut cc));
            assert!((e.gravity)(&q, &mut gg));
            let ours = [
                DMatrix::from_row_slice(nv, nv, &mm),
                DMatrix::from_row_slice(nv, nv, &cc),
                DMatrix::from_column_slice(nv, 1, &gg),
            ];
            let want = mcg(&r, &s, &v);
            for k in 0..3 {
                worst[k] = worst[k].max(rel(&ours[k], &want[k]));
            }
        }
        eprintln!("{name}: compiled vs reference, M, C, G relative {worst:?}");
        assert!(
            worst.iter().all(|&w| w <= 1e-12),
            "{name}: M, C, G relative {worst:?}"
        );
    }
}

#[test]
fn import_of_the_export_has_the_same_m_c_g_for_every_model_and_fixture() {
    let mut models = Vec::new();
    for entry in std::fs::read_dir(root().join("models")).expect("models/") {
        let p = entry.expect("entry").path();
        if p.extension().is_some_and(|x| x == "json") {
            models.push(model::load(&p).expect("model"));
        }
    }
    for &(name, base) in FIXTURES {
        let file = root().join(format!("tests/urdf/{name}.urdf"));
        let text = std::fs::read_to_string(&file).expect("fixture");
        let imp = urdf_io::import(&text, name, &urdf_io::Options::new(base)).expect("import");
        models.push(imp.model);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for m in &models {
        let options = urdf_io::Options {
            base: m.base,
            name: Some(m.name.clone()),
            gravity: m.gravity,
            coordinates: Some(m.coordinates.clone()),
        };
        let back = urdf_io::import(&urdf_io::export::to_urdf(m), &m.name, &options)
            .unwrap_or_else(|e| panic!("{e}"))
            .model;
        let (a, b) = (Reference::new(m), Reference::new(&back));
        for _ in 0..5 {
            let (s, v) = random_state(m, &mut rng);
            let (x, y) = (mcg(&a, &s, &v), mcg(&b, &s, &v));
            for k in 0..3 {
                let e = rel(&y[k], &x[k]);
                assert!(
                    e <= 1e-12,
                    "{}: {} relative {e:e}",
                    m.name,
                    ["M", "C", "G"][k]
                );
            }
        }
    }
}

fn aerobat(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_aerobat"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run aerobat")
}

#[test]
fn import_and_export_commands() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("g.json");
    let o = aerobat(&[
        "import",
        "tests/urdf/mimic.urdf",
        "--base",
        "fixed",
        "--name",
        "urdf_mimic",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: tests/urdf/mimic.urdf:39:3: joint 'finger-right' mimics"),
        "{err}"
    );
    assert!(
        err.contains("joint 'finger-left' becomes coordinate 'finger_left'"),
        "{err}"
    );
    let written = std::fs::read_to_string(&out).expect("written");
    let shipped = std::fs::read_to_string(root().join("models/urdf_mimic.json")).expect("model");
    assert_eq!(written, shipped);
    // Export both formats from the written model, and refuse to overwrite the input.
    for format in ["urdf", "mjcf"] {
        let f = dir.path().join(format!("g.{format}"));
        let o = aerobat(&[
            "export",
            out.to_str().expect("utf-8"),
            "--format",
            format,
            "--out",
            f.to_str().expect("utf-8"),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            std::fs::read_to_string(&f)
                .expect("export")
                .contains("finger_right")
        );
    }
    let o = aerobat(&[
        "export",
        out.to_str().expect("utf-8"),
        "--format",
        "urdf",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(!o.status.success());
    assert_eq!(std::fs::read_to_string(&out).expect("kept"), shipped);
    // A bad URDF: one line on stderr, naming the file, line and element; nothing written.
    let bad = dir.path().join("bad.urdf");
    std::fs::write(&bad, "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n  <joint name=\"j\" type=\"planar\"><parent link=\"a\"/><child link=\"b\"/></joint>\n</robot>\n").expect("write");
    let target = dir.path().join("bad.json");
    let o = aerobat(&[
        "import",
        bad.to_str().expect("utf-8"),
        "--base",
        "fixed",
        "--out",
        target.to_str().expect("utf-8"),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.urdf:4:3: <joint name=\"j\">: a planar joint inside the tree"),
        "{err}"
    );
    assert!(!target.exists());
}
