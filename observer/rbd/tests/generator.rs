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
    let (t, _) = codegen::recursive::trace(&m);
    let r = Reference::new(&m);
    let mut d = Data::new(&r);
    let mut rng = check::Rng::new(0xB11);
    let name = path.display();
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
