//! Self-consistency and closed-form tests of the numeric reference.

use super::*;
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn load(name: &str) -> Model {
    let path = format!("{}/../../models/{name}.json", env!("CARGO_MANIFEST_DIR"));
    model::load(std::path::Path::new(&path)).expect("shipped model parses")
}

const MODELS: &[&str] = &["aerobat", "double_pendulum", "rigid_body", "chain12"];

fn so3_exp(w: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*w).into_inner()
}

fn random_state(m: &Model, rng: &mut ChaCha8Rng) -> (State, DVector<f64>) {
    let w = Vector3::from_fn(|_, _| rng.random_range(-2.0..2.0));
    let q = State {
        rotation: so3_exp(&w),
        position: Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0)),
        joints: DVector::from_fn(m.nj(), |_, _| rng.random_range(-3.0..3.0)),
    };
    let v = DVector::from_fn(m.nv(), |_, _| rng.random_range(-3.0..3.0));
    (q, v)
}

fn step(m: &Model, q: &State, v: &DVector<f64>, h: f64) -> State {
    let mut out = q.clone();
    if m.base == Base::Floating {
        out.rotation = q.rotation * so3_exp(&(Vector3::new(v[0], v[1], v[2]) * h));
        out.position += Vector3::new(v[3], v[4], v[5]) * h;
    }
    for c in 0..m.nj() {
        out.joints[c] += h * v[m.velocity_index(c)];
    }
    out
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / (a.amax().max(b.amax())).max(1e-300)
}

#[test]
fn mass_matrix_derivative_is_c_plus_c_transpose() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for name in MODELS {
        let m = load(name);
        let r = Reference::new(&m);
        let mut d = Data::new(&r);
        for _ in 0..20 {
            let (q, v) = random_state(&m, &mut rng);
            let h = 1e-5;
            let mp = r.mass_matrix(&mut d, &step(&m, &q, &v, h));
            let mm = r.mass_matrix(&mut d, &step(&m, &q, &v, -h));
            let mdot = (mp - mm) / (2.0 * h);
            let c = r.coriolis_matrix(&mut d, &q, &v);
            // Scale by |C| too: for a lone rigid body Ṁ = 0 and C is skew.
            let scale = mdot.amax().max(c.amax());
            let e = (&mdot - (&c + c.transpose())).amax() / scale;
            assert!(e < 1e-7, "{name}: Ṁ vs C + Cᵀ relative error {e}");
        }
    }
}

#[test]
fn rnea_equals_m_a_plus_c_v_plus_g() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for name in MODELS {
        let m = load(name);
        let r = Reference::new(&m);
        let mut d = Data::new(&r);
        for _ in 0..20 {
            let (q, v) = random_state(&m, &mut rng);
            let a = DVector::from_fn(m.nv(), |_, _| rng.random_range(-5.0..5.0));
            let tau = r.rnea(&mut d, &q, &v, &a);
            let mm = r.mass_matrix(&mut d, &q);
            let c = r.coriolis_matrix(&mut d, &q, &v);
            let g = r.gravity(&mut d, &q);
            let expect = &mm * &a + &c * &v + &g;
            let e = (&tau - &expect).amax() / expect.amax();
            assert!(
                e < 1e-12,
                "{name}: RNEA vs M a + C v + G relative error {e}"
            );
            // Forward dynamics inverts inverse dynamics.
            let acc = r
                .forward_dynamics(&mut d, &q, &v, &tau)
                .expect("M is positive definite");
            let e = (&acc - &a).amax() / a.amax();
            assert!(e < 1e-8, "{name}: forward dynamics error {e}");
        }
    }
}

#[test]
fn crba_equals_jacobian_sum_and_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for name in MODELS {
        let m = load(name);
        let r = Reference::new(&m);
        let mut d = Data::new(&r);
        let nv = m.nv();
        let (mut j, mut w) = (DMatrix::zeros(3, nv), DMatrix::zeros(3, nv));
        for _ in 0..10 {
            let (q, v) = random_state(&m, &mut rng);
            let mm = r.mass_matrix(&mut d, &q);
            r.forward_kinematics(&mut d, &q, &v);
            let mut sum = DMatrix::zeros(nv, nv);
            let first = if m.base == Base::Floating { 0 } else { 1 };
            for (b, body) in m.bodies.iter().enumerate().skip(first) {
                let com = Vector3::from(body.com);
                r.point_jacobian(&d, b, &com, &mut j);
                r.angular_jacobian_body(&d, b, &mut w);
                let i = &r.bodies[b].inertia;
                let idyn = DMatrix::from_fn(3, 3, |a, c| i[(a, c)]);
                sum += j.transpose() * &j * body.mass + w.transpose() * idyn * &w;
                // Jacobians reproduce the kinematic velocities.
                let pv = r.point_velocity_world(&d, b, &com);
                assert!((&j * &v - DVector::from_column_slice(pv.as_slice())).amax() < 1e-12);
                let wb = r.body_angular_velocity_body(&d, b);
                assert!((&w * &v - DVector::from_column_slice(wb.as_slice())).amax() < 1e-12);
            }
            let e = rel(&mm, &sum);
            assert!(
                e < 1e-12,
                "{name}: CRBA vs Σ JᵀmJ + WᵀIW relative error {e}"
            );
            let t = r.kinetic_energy(&mut d, &q, &v);
            let t2 = 0.5 * v.dot(&(&mm * &v));
            assert!(
                (t - t2).abs() < 1e-12 * t.abs().max(1e-12),
                "{name}: energy {t} vs {t2}"
            );
        }
    }
}

#[test]
fn gravity_is_gradient_of_potential() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for name in MODELS {
        let m = load(name);
        let r = Reference::new(&m);
        let mut d = Data::new(&r);
        for _ in 0..10 {
            let (q, v) = random_state(&m, &mut rng);
            let h = 1e-6;
            let up = r.potential_energy(&mut d, &step(&m, &q, &v, h));
            let um = r.potential_energy(&mut d, &step(&m, &q, &v, -h));
            let du = (up - um) / (2.0 * h);
            let g = r.gravity(&mut d, &q);
            let gv = g.dot(&v);
            assert!(
                (du - gv).abs() < 1e-6 * (g.amax() * v.amax()),
                "{name}: dU/dt {du} vs Gᵀv {gv}"
            );
        }
    }
}

#[test]
fn double_pendulum_closed_form() {
    let m = load("double_pendulum");
    let r = Reference::new(&m);
    let mut d = Data::new(&r);
    let (m1, m2, l1, c1, c2, i1, i2, g) = (1.5, 0.8, 0.7, 0.35, 0.25, 0.08, 0.03, 9.81);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..20 {
        let (q1, q2): (f64, f64) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        let (v1, v2): (f64, f64) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        let q = State::from_joints(DVector::from_vec(vec![q1, q2]));
        let v = DVector::from_vec(vec![v1, v2]);
        let m11 = i1 + i2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2.0 * l1 * c2 * q2.cos());
        let m12 = i2 + m2 * (c2 * c2 + l1 * c2 * q2.cos());
        let m22 = i2 + m2 * c2 * c2;
        let mm = r.mass_matrix(&mut d, &q);
        let expect = DMatrix::from_row_slice(2, 2, &[m11, m12, m12, m22]);
        assert!(rel(&mm, &expect) < 1e-13, "M {mm} vs {expect}");
        // Rotation about +y turns +x toward −z, so z = −c sin q.
        let g1 = -m1 * g * c1 * q1.cos() - m2 * g * (l1 * q1.cos() + c2 * (q1 + q2).cos());
        let g2 = -m2 * g * c2 * (q1 + q2).cos();
        let gg = r.gravity(&mut d, &q);
        assert!(
            (gg[0] - g1).abs() < 1e-12 && (gg[1] - g2).abs() < 1e-12,
            "G {gg}"
        );
        let hh = m2 * l1 * c2 * q2.sin();
        let cv = r.bias(&mut d, &q, &v) - &gg;
        let e1 = -hh * (2.0 * v1 * v2 + v2 * v2);
        let e2 = hh * v1 * v1;
        assert!(
            (cv[0] - e1).abs() < 1e-12 && (cv[1] - e2).abs() < 1e-12,
            "Cv {cv}"
        );
    }
}

#[test]
fn free_rigid_body_obeys_euler_equations() {
    let m = load("rigid_body");
    let r = Reference::new(&m);
    let mut d = Data::new(&r);
    let body = &m.bodies[0];
    let i = Matrix3::from_fn(|a, b| body.inertia[a][b]);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for _ in 0..10 {
        let (q, v) = random_state(&m, &mut rng);
        let w = Vector3::new(v[0], v[1], v[2]);
        let tau = DVector::from_fn(6, |_, _| rng.random_range(-1.0..1.0));
        let acc = r.forward_dynamics(&mut d, &q, &v, &tau).expect("SPD");
        let n = Vector3::new(tau[0], tau[1], tau[2]);
        let f = Vector3::new(tau[3], tau[4], tau[5]);
        // I ω̇ + ω × I ω = n (body frame); m p̈ = f − m g e3 (world frame).
        let wd = i.try_inverse().expect("invertible") * (n - w.cross(&(i * w)));
        let pdd = f / body.mass - Vector3::new(0.0, 0.0, m.gravity);
        for k in 0..3 {
            assert!((acc[k] - wd[k]).abs() < 1e-10 * wd.amax().max(1.0));
            assert!((acc[3 + k] - pdd[k]).abs() < 1e-12 * pdd.amax().max(1.0));
        }
    }
}

#[test]
fn kinematics_of_aerobat_shoulder() {
    // Zero pose: the left wing frame sits at shoulder + arm length along +y.
    let m = load("aerobat");
    let r = Reference::new(&m);
    let mut d = Data::new(&r);
    let mut q = State::zero(&m);
    q.position = Vector3::new(1.0, 2.0, 3.0);
    r.forward_kinematics_position(&mut d, &q);
    let wing = m.body_index("wing_L").expect("body");
    let p = r.body_position(&d, wing);
    assert!((p - Vector3::new(1.0, 2.0 + 0.0207 + 0.05, 3.0075)).amax() < 1e-15);
}
