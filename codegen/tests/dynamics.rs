//! The traced equations against textbook closed forms, and the checker refusing wrong C.
#![allow(clippy::needless_range_loop)]

use codegen::check::{self, evaluate, state_vars};
use codegen::expr::Id;
use codegen::model;
use codegen::trace::trace;
use std::path::PathBuf;

include!("../../tests/support/double_pendulum.rs");

fn load(name: &str) -> model::Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../models/{name}.json"));
    model::load(&p).expect("shipped model is valid")
}

const I3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

fn close(a: f64, b: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * scale.max(1.0),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn checker_refuses_a_wrong_coriolis_matrix() {
    let m = load("aerobat");
    let good = trace(&m);
    check::check("aerobat", &good, 32, 1).expect("the traced C passes");

    // 1. Perturb one entry: Ṁ = C + Cᵀ breaks at that entry.
    let mut bad = good.clone();
    let c = bad.coriolis[6][7];
    let k = bad.arena.constant(1e-4);
    bad.coriolis[6][7] = bad.arena.add(c, k);
    let e = check::check("aerobat", &bad, 32, 1).expect_err("refused");
    assert_eq!(e.identity, "Ṁ = C + Cᵀ");
    assert!(e.entry == (6, 7) || e.entry == (7, 6), "{e}");
    assert!(e.relative > 1e-9);
    let text = e.to_string();
    assert!(
        text.contains("aerobat") && text.contains("(6, 7)") | text.contains("(7, 6)"),
        "{text}"
    );

    // 2. Cᵀ instead of C still satisfies Ṁ = C + Cᵀ, but no longer matches C v + G.
    let mut bad = good.clone();
    let nv = bad.nv;
    let ct: Vec<Vec<Id>> = (0..nv)
        .map(|i| (0..nv).map(|j| good.coriolis[j][i]).collect())
        .collect();
    bad.coriolis = ct;
    let e = check::check("aerobat", &bad, 32, 1).expect_err("refused");
    assert!(
        e.identity.contains("observer_vector") || e.identity.contains("bias"),
        "{e}"
    );

    // 3. A non-positive-definite M is refused.
    let mut bad = good.clone();
    let neg = bad.arena.neg(bad.mass[10][10]);
    bad.mass[10][10] = neg;
    let e = check::check("aerobat", &bad, 32, 1).expect_err("refused");
    assert_eq!(e.identity, "M positive definite");
}

/// Textbook planar double pendulum (Spong): rotation about y, links along x, gravity −z.
#[test]
fn double_pendulum_closed_form() {
    let m = load("double_pendulum");
    let t = trace(&m);
    let p = DoublePendulum {
        m1: m.bodies[1].mass,
        m2: m.bodies[2].mass,
        lc1: m.bodies[1].com[0],
        lc2: m.bodies[2].com[0],
        l1: m.bodies[2].origin[0],
        i1: m.bodies[1].inertia[1][1],
        i2: m.bodies[2].inertia[1][1],
        g: m.gravity,
    };
    let mut rng = check::Rng::new(7);
    for _ in 0..50 {
        let q = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let qd = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
        let x = state_vars(&t, &I3, &[0.0; 3], &q, &qd).expect("lengths");
        let v = evaluate(&t, &x);
        let (mm, c, [g1, g2]) = p.closed_form(q, qd);
        let m11 = mm[0][0];
        for i in 0..2 {
            for j in 0..2 {
                close(v.mass[i][j], mm[i][j], m11, "M");
                close(v.coriolis[i][j], c[i][j], 1.0, "C");
            }
        }
        close(v.gravity[0], g1, 10.0, "G1");
        close(v.gravity[1], g2, 10.0, "G2");
    }
}

/// A free rigid body: M = diag(I, m I₃) and the rotational bias is ω × Iω (Euler's equations).
#[test]
fn rigid_body_euler_equations() {
    let m = load("rigid_body");
    let t = trace(&m);
    let body = &m.bodies[0];
    assert_eq!(
        body.com, [0.0; 3],
        "the test model has its frame at the CoM"
    );
    let inertia = body.inertia;
    let mut rng = check::Rng::new(11);
    for _ in 0..50 {
        let r = check::random_rotation(&mut rng);
        let p = [
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        ];
        let vel: Vec<f64> = (0..6).map(|_| rng.uniform(-5.0, 5.0)).collect();
        let x = state_vars(&t, &r, &p, &[], &vel).expect("lengths");
        let v = evaluate(&t, &x);
        for i in 0..6 {
            for j in 0..6 {
                let expect = if i < 3 && j < 3 {
                    inertia[i][j]
                } else if i == j {
                    body.mass
                } else {
                    0.0
                };
                close(v.mass[i][j], expect, 1.0, "M");
            }
        }
        let w = [vel[0], vel[1], vel[2]];
        let iw: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| inertia[i][j] * w[j]).sum())
            .collect();
        let wxiw = [
            w[1] * iw[2] - w[2] * iw[1],
            w[2] * iw[0] - w[0] * iw[2],
            w[0] * iw[1] - w[1] * iw[0],
        ];
        for i in 0..3 {
            close(v.bias[i], wxiw[i], 1.0, "bias ω rows");
            close(v.momentum[i], iw[i], 1.0, "angular momentum");
            close(
                v.momentum[3 + i],
                body.mass * vel[3 + i],
                1.0,
                "linear momentum",
            );
        }
        // Translational rows: only gravity, m g e3.
        close(v.bias[3], 0.0, 1.0, "bias x");
        close(v.bias[4], 0.0, 1.0, "bias y");
        close(v.bias[5], body.mass * m.gravity, 1.0, "bias z");
        // The free body's momentum observer drift Cᵀv − G: C ω-block is the −S(Iω) part.
        close(
            v.observer_vector[5],
            -body.mass * m.gravity,
            1.0,
            "observer z",
        );
    }
}

/// The build-time cross-check has teeth: the recursive trace agrees with the §4 trace, and a
/// skew perturbation of C (C + X with X skew keeps Ṁ = C + Cᵀ) is refused by the comparison,
/// naming the entry.
#[test]
fn cross_check_refuses_a_c_that_the_identities_accept() {
    let m = load("aerobat");
    let (good, _) = codegen::recursive::trace(&m);
    let reference = trace(&m);
    let ok = check::agree("aerobat", &good, &reference, 4, 9).expect("traces agree");
    assert!(ok.max_relative <= check::CROSS_CHECK_TOLERANCE);
    let mut bad = good.clone();
    // X = ε (e_6 e_7ᵀ − e_7 e_6ᵀ) scaled by a velocity, so that C stays linear in v.
    let v0 = bad.arena.var_id(
        bad.vars
            .iter()
            .position(|k| *k == codegen::trace::VarKind::Vel(0))
            .expect("v0") as u32,
    );
    let x = bad.arena.scale(1e-3, v0);
    let nx = bad.arena.neg(x);
    bad.coriolis[6][7] = bad.arena.add(bad.coriolis[6][7], x);
    bad.coriolis[7][6] = bad.arena.add(bad.coriolis[7][6], nx);
    let e = check::agree("aerobat", &bad, &reference, 4, 9).expect_err("refused");
    assert!(e.identity.starts_with("C:"), "{e}");
    assert!(e.entry == (6, 7) || e.entry == (7, 6), "{e}");
}
