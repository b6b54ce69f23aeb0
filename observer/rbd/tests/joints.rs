//! The kinematics layer with rotated origins and prismatic joints: velocities against finite
//! differences of positions, and the generalized force of a point wrench against its power.

use model::Model;
use nalgebra::{Matrix3, Vector3};
use rbd::kinematics::{Frames, Kinematics, exp_so3};
use std::path::PathBuf;

fn load(name: &str) -> Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../codegen/tests/models/{name}.json"));
    model::load(&p).expect("test model is valid")
}

/// A deterministic pseudo-random sequence in [-1, 1) (no dependency needed).
struct Seq(u64);

impl Seq {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

struct Pose {
    r: Matrix3<f64>,
    p: Vector3<f64>,
    q: Vec<f64>,
}

fn update(k: &Kinematics, f: &mut Frames, s: &Pose, v: &[f64]) {
    k.update(f, &s.r, &s.p, &s.q, v);
}

/// The pose after time h along v (R_B exp(S(ω_B) h), p_B + ṗ h, θ + θ̇ h).
fn advance(s: &Pose, v: &[f64], h: f64, floating: bool) -> Pose {
    let off = if floating { 6 } else { 0 };
    let (r, p) = if floating {
        (
            s.r * exp_so3(&(Vector3::new(v[0], v[1], v[2]) * h)),
            s.p + Vector3::new(v[3], v[4], v[5]) * h,
        )
    } else {
        (s.r, s.p)
    };
    Pose {
        r,
        p,
        q: s.q
            .iter()
            .enumerate()
            .map(|(c, x)| x + h * v[off + c])
            .collect(),
    }
}

#[test]
fn velocities_match_finite_differences_and_wrench_power_balances() {
    for name in ["mixed", "cart", "cart_pole"] {
        let m = load(name);
        let k = Kinematics::new(&m);
        let floating = m.base == model::Base::Floating;
        let mut f = k.frames();
        let mut g = k.frames();
        let mut seq = Seq(7);
        for _ in 0..20 {
            let s = Pose {
                r: exp_so3(&Vector3::new(seq.next(), seq.next(), seq.next())),
                p: Vector3::new(seq.next(), seq.next(), seq.next()),
                q: (0..m.nj()).map(|_| 2.0 * seq.next()).collect(),
            };
            let v: Vec<f64> = (0..k.nv()).map(|_| 2.0 * seq.next()).collect();
            update(&k, &mut f, &s, &v);
            let h = 1e-6;
            for b in 0..k.bodies() {
                let point = Vector3::new(seq.next(), seq.next(), seq.next()) * 0.1;
                // Position of the point (and the frame) at t ± h: central differences.
                let mut at = |t: f64| {
                    update(&k, &mut g, &advance(&s, &v, t, floating), &v);
                    (g.origin[b] + g.rotation[b] * point, g.rotation[b])
                };
                let (xp, rp) = at(h);
                let (xm, rm) = at(-h);
                let xdot = (xp - xm) / (2.0 * h);
                let want = k.point_velocity(&f, b, &point);
                assert!(
                    (xdot - want).norm() <= 1e-7 * (1.0 + want.norm()),
                    "{name} body {b}: point velocity {want:?} vs finite difference {xdot:?}"
                );
                // ω from Ṙ Rᵀ.
                let w = (rp - rm) / (2.0 * h) * f.rotation[b].transpose();
                let w = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                assert!(
                    (w - f.omega[b]).norm() <= 1e-7 * (1.0 + w.norm()),
                    "{name} body {b}: ω {:?} vs finite difference {w:?}",
                    f.omega[b]
                );
                // τ · v equals the wrench's power F · ẋ + n · ω.
                let x = f.origin[b] + f.rotation[b] * point;
                let force = Vector3::new(seq.next(), seq.next(), seq.next());
                let moment = Vector3::new(seq.next(), seq.next(), seq.next());
                let mut tau = vec![0.0; k.nv()];
                k.add_point_wrench(&f, b, &x, &force, &moment, &mut tau);
                let power: f64 = tau.iter().zip(&v).map(|(a, b)| a * b).sum();
                let expect = force.dot(&want) + moment.dot(&f.omega[b]);
                assert!(
                    (power - expect).abs() <= 1e-12 * (1.0 + expect.abs()),
                    "{name} body {b}: τ·v = {power} vs power {expect}"
                );
                // The joint columns add up to the point's velocity relative to the base.
                let off = if floating { 6 } else { 0 };
                let mut u = Vector3::zeros();
                let mut w_joints = Vector3::zeros();
                for c in 0..m.nj() {
                    if k.moves(c, b) {
                        let (wc, uc) = k.joint_column(&f, c, &x);
                        u += uc * v[off + c];
                        w_joints += wc * v[off + c];
                    }
                }
                let base_w = f.omega[0];
                let base_v = f.velocity[0] + base_w.cross(&(x - f.origin[0]));
                assert!((base_v + u - want).norm() <= 1e-12 * (1.0 + want.norm()));
                assert!((base_w + w_joints - f.omega[b]).norm() <= 1e-12 * (1.0 + w.norm()));
            }
        }
    }
}

#[test]
fn prismatic_coordinates_are_flagged() {
    let m = load("mixed");
    let k = Kinematics::new(&m);
    let flags: Vec<bool> = (0..m.nj()).map(|c| k.is_prismatic(c)).collect();
    // Coordinates: slide (prismatic), hinge, twist, ext (prismatic), knee.
    assert_eq!(flags, [true, false, false, true, false]);
}
