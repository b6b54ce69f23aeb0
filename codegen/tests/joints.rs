//! Rotated origins, prismatic joints and welded bodies against independent answers: textbook
//! closed forms (a prismatic cart, a cart-pole), the same robot with its origin rotations folded
//! into axes and offsets, and a welded body against its parent with the inertia merged by hand.
//! Both traces (the emitted recursive one and the §4 one) are evaluated by the DAG interpreter.
#![allow(clippy::needless_range_loop)]

use codegen::check::{self, Values, evaluate, state_vars};
use codegen::model::{self, IDENTITY, Model};
use codegen::trace::Traced;
use std::path::PathBuf;

type Mat = [[f64; 3]; 3];

fn load(name: &str) -> Model {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/models/{name}.json"));
    model::load(&p).expect("test model is valid")
}

/// Both traces of a model.
fn traces(m: &Model) -> [Traced; 2] {
    [codegen::recursive::trace(m).0, codegen::trace::trace(m)]
}

fn close(a: f64, b: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * scale.max(1.0),
        "{what}: {a} vs {b}"
    );
}

fn mul(a: &Mat, b: &Mat) -> Mat {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    o
}

fn tr(a: &Mat) -> Mat {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = a[j][i];
        }
    }
    o
}

fn mv(a: &Mat, x: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| (0..3).map(|k| a[i][k] * x[k]).sum())
}

fn add(x: [f64; 3], y: [f64; 3]) -> [f64; 3] {
    [x[0] + y[0], x[1] + y[1], x[2] + y[2]]
}

/// Evaluates `t` at a random state drawn from `rng` (R_B, p_B, θ, v).
fn eval_random(t: &Traced, nj: usize, rng: &mut check::Rng) -> (Values, Vec<f64>, Vec<f64>) {
    let r = check::random_rotation(rng);
    let p = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.5];
    let q: Vec<f64> = (0..nj).map(|_| rng.uniform(-2.0, 2.0)).collect();
    let v: Vec<f64> = (0..t.nv).map(|_| rng.uniform(-2.0, 2.0)).collect();
    let x = state_vars(t, &r, &p, &q, &v).expect("lengths");
    (evaluate(t, &x), q, v)
}

/// A prismatic cart on a fixed rail, its origin pitched by −0.5 rad: the slide axis is
/// (cos 0.5, 0, sin 0.5) in the world, so M = m, C = 0, G = m g sin 0.5.
#[test]
fn prismatic_cart_closed_form() {
    let m = load("cart");
    let mass = m.bodies[1].mass;
    for t in traces(&m) {
        let mut rng = check::Rng::new(3);
        for _ in 0..10 {
            let (v, _, _) = eval_random(&t, 1, &mut rng);
            close(v.mass[0][0], mass, 1.0, "M");
            close(v.coriolis[0][0], 0.0, 1.0, "C");
            close(v.gravity[0], mass * m.gravity * 0.5f64.sin(), 10.0, "G");
        }
    }
    // All of it folds to constants: the generated code does no arithmetic.
    let g = codegen::generate(&m).expect("generates");
    assert_eq!(g.report.ops_mcg_fused, 0, "{:?}", g.report.functions);
}

/// The textbook cart-pole: a cart (mass m_c) sliding along x, a pole (mass m_p, CoM at l up
/// the pole, inertia I_yy about it) hinged about y. With s = sin θ, c = cos θ:
/// M = [[m_c + m_p, m_p l c], [m_p l c, m_p l² + I]], C = [[0, −m_p l s θ̇], [0, 0]],
/// G = [0, −m_p g l s].
#[test]
fn cart_pole_closed_form() {
    let m = load("cart_pole");
    let (mc, mp) = (m.bodies[1].mass, m.bodies[2].mass);
    let l = m.bodies[2].com[2];
    let iyy = m.bodies[2].inertia[1][1];
    let g = m.gravity;
    for t in traces(&m) {
        let mut rng = check::Rng::new(5);
        for _ in 0..20 {
            let (v, q, qd) = eval_random(&t, 2, &mut rng);
            let (s, c) = q[1].sin_cos();
            let mm = [[mc + mp, mp * l * c], [mp * l * c, mp * l * l + iyy]];
            let cc = [[0.0, -mp * l * s * qd[1]], [0.0, 0.0]];
            let gg = [0.0, -mp * g * l * s];
            for i in 0..2 {
                for j in 0..2 {
                    close(v.mass[i][j], mm[i][j], 1.0, "M");
                    close(v.coriolis[i][j], cc[i][j], 1.0, "C");
                }
                close(v.gravity[i], gg[i], 10.0, "G");
                let cv: f64 = (0..2).map(|j| cc[i][j] * qd[j]).sum();
                close(v.bias[i], cv + gg[i], 10.0, "C v + G");
            }
        }
    }
}

/// The same robot without fixed rotations: with Q_b = Q_parent R_b, every frame of the
/// original is the folded frame times Q_b, so the folded model has origin Q_parent o, axes
/// Q_b a, CoM Q_b c and inertia Q_b I Q_bᵀ, and the same M, C, G in the same coordinates.
fn fold_rotations(m: &Model) -> Model {
    let mut out = m.clone();
    let mut q: Vec<Mat> = Vec::with_capacity(m.bodies.len());
    for (i, b) in m.bodies.iter().enumerate() {
        let qp = b.parent.map_or(IDENTITY, |p| q[p]);
        let qb = mul(&qp, &b.rotation);
        let f = &mut out.bodies[i];
        f.origin = mv(&qp, b.origin);
        f.rotation = IDENTITY;
        for j in &mut f.joints {
            j.axis = mv(&qb, j.axis);
        }
        f.com = mv(&qb, b.com);
        f.inertia = mul(&mul(&qb, &b.inertia), &tr(&qb));
        q.push(qb);
    }
    assert!(!out.has_rotated_origins());
    out
}

fn assert_same(a: &Values, b: &Values, what: &str, with_c: bool) {
    let scale = a.mass.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
    let n = a.mass.len();
    for i in 0..n {
        for j in 0..n {
            close(
                a.mass[i][j],
                b.mass[i][j],
                scale,
                &format!("{what}: M[{i}][{j}]"),
            );
            if with_c {
                let (x, y) = (a.coriolis[i][j], b.coriolis[i][j]);
                close(x, y, 3.0 * scale, &format!("{what}: C[{i}][{j}]"));
            }
        }
        let s = 10.0 * scale;
        close(a.gravity[i], b.gravity[i], s, &format!("{what}: G[{i}]"));
        close(a.bias[i], b.bias[i], s, &format!("{what}: Cv + G[{i}]"));
        close(a.momentum[i], b.momentum[i], s, &format!("{what}: Mv[{i}]"));
        let (x, y) = (a.observer_vector[i], b.observer_vector[i]);
        close(x, y, s, &format!("{what}: Cᵀv − G[{i}]"));
    }
}

#[test]
fn rotated_origins_equal_the_folded_model() {
    for name in ["mixed", "cart", "welded_rpy"] {
        let m = load(name);
        assert!(m.has_rotated_origins(), "{name} has rotated origins");
        let folded = fold_rotations(&m);
        let [ra, sa] = traces(&m);
        let [rb, sb] = traces(&folded);
        let mut rng = check::Rng::new(17);
        for _ in 0..10 {
            let (x, _, _) = eval_random(&ra, m.nj(), &mut rng.clone());
            let (y, _, _) = eval_random(&rb, m.nj(), &mut rng.clone());
            let (z, _, _) = eval_random(&sa, m.nj(), &mut rng.clone());
            let (w, _, _) = eval_random(&sb, m.nj(), &mut rng);
            assert_same(
                &x,
                &y,
                &format!("{name}: recursive, rotated vs folded"),
                true,
            );
            assert_same(&z, &w, &format!("{name}: §4, rotated vs folded"), true);
            assert_same(&x, &z, &format!("{name}: recursive vs §4"), true);
        }
    }
}

/// `welded_rpy` welds `sensor` (offset, rpy-rotated, full inertia) to `arm`, and hangs `tip`
/// from it. The hand-merged model puts the sensor's mass into the arm by the parallel-axis
/// theorem and re-attaches the tip to the arm through the sensor's frame.
fn hand_merged(m: &Model) -> Model {
    let (arm, sensor, tip) = (&m.bodies[1], &m.bodies[2], &m.bodies[3]);
    let rs = model::rpy_matrix([0.4, -0.3, 0.9]);
    assert_eq!(sensor.rotation, rs, "the test model's sensor rotation");
    let (ma, ms) = (arm.mass, sensor.mass);
    let mt = ma + ms;
    let cs = add(sensor.origin, mv(&rs, sensor.com));
    let c = [0, 1, 2].map(|k| (ma * arm.com[k] + ms * cs[k]) / mt);
    // Steiner: I_c + m (|d|² 1 − d dᵀ) about the merged CoM, each part's inertia in arm axes.
    let steiner = |i: &Mat, m: f64, d: [f64; 3]| -> Mat {
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let mut o = *i;
        for r in 0..3 {
            for k in 0..3 {
                o[r][k] += m * (if r == k { dd } else { 0.0 } - d[r] * d[k]);
            }
        }
        o
    };
    let da = [0, 1, 2].map(|k| arm.com[k] - c[k]);
    let ds = [0, 1, 2].map(|k| cs[k] - c[k]);
    let ia = steiner(&arm.inertia, ma, da);
    let is = steiner(&mul(&mul(&rs, &sensor.inertia), &tr(&rs)), ms, ds);
    let mut out = m.clone();
    let a = &mut out.bodies[1];
    a.mass = mt;
    a.com = c;
    for r in 0..3 {
        for k in 0..3 {
            a.inertia[r][k] = ia[r][k] + is[r][k];
        }
    }
    let mut t = tip.clone();
    t.parent = Some(1);
    t.origin = add(sensor.origin, mv(&rs, tip.origin));
    t.rotation = mul(&rs, &tip.rotation);
    out.bodies = vec![out.bodies[0].clone(), out.bodies[1].clone(), t];
    out
}

#[test]
fn welded_body_equals_the_hand_merged_parent() {
    let m = load("welded_rpy");
    let merged = hand_merged(&m);
    // The generator's own merge gives the same tree.
    let tree = codegen::tree::merge_welded(&m);
    assert_eq!(tree.model.bodies.len(), 3);
    for (x, y) in tree.model.bodies.iter().zip(&merged.bodies) {
        assert_eq!(x.parent, y.parent);
        for k in 0..3 {
            close(x.origin[k], y.origin[k], 1.0, "origin");
            close(x.com[k], y.com[k], 1.0, "com");
            for l in 0..3 {
                close(x.rotation[k][l], y.rotation[k][l], 1.0, "rotation");
                close(x.inertia[k][l], y.inertia[k][l], 1e-4, "inertia");
            }
        }
        close(x.mass, y.mass, 1.0, "mass");
    }
    // Dynamics: the welded model (§4 trace keeps the sensor as a body; the recursive trace
    // merges it) against the §4 trace of the hand-merged model.
    let [rec, s4] = traces(&m);
    let hand = codegen::trace::trace(&merged);
    let mut rng = check::Rng::new(23);
    for _ in 0..10 {
        let (x, _, v) = eval_random(&rec, m.nj(), &mut rng.clone());
        let (y, _, _) = eval_random(&s4, m.nj(), &mut rng.clone());
        let (z, _, _) = eval_random(&hand, m.nj(), &mut rng);
        assert_same(
            &x,
            &y,
            "welded: recursive (merged) vs §4 (as written)",
            true,
        );
        // The §4 C is a sum over bodies and is not invariant under merging: the difference
        // is skew and annihilates v (so C v, Cᵀ v and Ṁ = C + Cᵀ agree; see
        // codegen::tree::Merged::spread).
        assert_same(&y, &z, "welded: as written vs hand-merged", false);
        let n = v.len();
        let d: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| y.coriolis[i][j] - z.coriolis[i][j])
                    .collect()
            })
            .collect();
        let scale = y
            .coriolis
            .iter()
            .flatten()
            .fold(1.0f64, |s, x| s.max(x.abs()));
        for i in 0..n {
            for j in 0..n {
                close(d[i][j], -d[j][i], scale, "C difference is skew");
            }
            let dv: f64 = (0..n).map(|j| d[i][j] * v[j]).sum();
            close(dv, 0.0, scale, "C difference annihilates v");
        }
    }
    let g = codegen::generate(&m).expect("generates");
    assert_eq!(g.report.welded, 1);
}

/// Every test model generates: the identities and the §4 cross-check pass at build time.
#[test]
fn test_models_generate() {
    for name in ["cart", "cart_pole", "mixed", "welded_rpy"] {
        let g = codegen::generate(&load(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(g.report.cross_check.max_relative <= check::CROSS_CHECK_TOLERANCE);
    }
}

/// `tree::align_axes` turns every body's first joint onto a coordinate axis (the folded test
/// models have none there: their rotations went into the axes, prismatic and multi-joint
/// bodies included) and keeps the dynamics: the recursive trace of the model as written, which
/// runs on the aligned model, equals the §4 trace of the model as written.
#[test]
fn aligned_axes_keep_the_dynamics() {
    for name in ["mixed", "cart", "welded_rpy"] {
        let folded = fold_rotations(&load(name));
        let merged = codegen::tree::merge_welded(&folded).model;
        let aligned = codegen::tree::align_axes(&merged);
        assert_eq!(aligned.coordinates, merged.coordinates);
        assert_eq!(aligned.bodies.len(), merged.bodies.len());
        let unaligned = |m: &Model| {
            m.bodies
                .iter()
                .skip(1)
                .filter(|b| {
                    b.joints
                        .first()
                        .is_some_and(|j| j.axis.iter().filter(|x| **x != 0.0).count() > 1)
                })
                .count()
        };
        assert!(
            unaligned(&merged) > 0,
            "{name}: the test needs unaligned axes"
        );
        assert_eq!(unaligned(&aligned), 0, "{name}: first axes not aligned");
        let [r, s] = traces(&folded);
        let mut rng = check::Rng::new(23);
        for _ in 0..10 {
            let (x, _, _) = eval_random(&r, folded.nj(), &mut rng.clone());
            let (y, _, _) = eval_random(&s, folded.nj(), &mut rng);
            assert_same(&x, &y, &format!("{name}: aligned recursive vs §4"), true);
        }
    }
}
