//! Recursive Newton–Euler (RNEA) for the bias forces C v + G and for G, traced on symbolic
//! scalars.
//!
//! Forward pass: the velocity-product acceleration of each body, `a_b = a_parent + Σ Ṡ_j v'_j`
//! over its own columns, starting from the root's `a_0 = (0, g γ − ω_B × u)`: gravity as an
//! upward acceleration of the root (γ = R_Bᵀ e3, the world's up in root axes), and
//! `−ω_B × u`, which makes the primed-velocity RNEA return the bias of the true velocities
//! (`u̇ = R_Bᵀ p̈_B − ω_B × u`, so p̈_B = 0 and ω̇_B = 0 give that root acceleration; see
//! [`crate::recursive`] for the frame change). Body forces `f_b = I_b a_b + V_b ×* I_b V_b`
//! are summed from the leaves to the root, and `τ'_j = S_jᵀ f_b(j)`. The generator runs it
//! with u = 0 (C v does not depend on ṗ_B) and without gravity (G is added with its exact ṗ
//! rows, see [`crate::recursive`]), so `a_0 = 0`, and in the bodies' own frames
//! ([`bias_local`]), where each body's inertia is a constant.
//!
//! G alone needs no recursion over accelerations: with the subtree's mass m_b and first
//! moment `(m c)_b`, `G'_j = S_jᵀ (g (m c)_b × γ, g m_b γ) = g a_j · (((m c)_b − m_b o_j) × γ)`
//! for a revolute column S_j = (a_j, o_j × a_j), and `G'_j = g m_b γ · a_j` for a prismatic
//! column S_j = (0, a_j): O(N) operations.

use crate::expr::{Arena, Id};
use crate::kinematics::{self, BodyFrames, Kinematics};
use crate::model::{JointKind, Model};
use crate::spatial::{self as sp, Inertia, Sv, V3};

/// G' (primed rows; the base's u rows are g m γ).
pub fn gravity(
    model: &Model,
    a: &mut Arena,
    k: &Kinematics,
    bf: &BodyFrames,
    gamma: V3,
    g: f64,
) -> Vec<Id> {
    let nb = model.bodies.len();
    let mut mc: Vec<V3> = (0..nb)
        .map(|f| sp::scale3(a, bf.mass[f], bf.com[f]))
        .collect();
    let mut mass: Vec<f64> = model.bodies.iter().map(|b| b.mass).collect();
    for f in (0..nb).rev() {
        for &ch in &k.children[f] {
            mc[f] = sp::add3(a, mc[f], mc[ch]);
            mass[f] += mass[ch];
        }
    }
    let gk = a.constant(g);
    (0..k.col.len())
        .map(|j| {
            let b = k.col_body[j];
            let s = k.col[j];
            // A pure translation column (0, e): g m γ · e.
            if s.top == sp::Z3 {
                let mg = a.constant(mass[b] * g);
                let d = sp::dot3(a, s.bottom, gamma);
                return a.mul(mg, d);
            }
            // Lever from the joint's line: (m c)_b − m_b o, with o on the axis. A column
            // (a, b) has b = o × a, so any o on the line works; kinematics records the one
            // it used.
            let o = k.col_origin[j];
            let mb = a.constant(mass[b]);
            let mo = sp::scale3(a, mb, o);
            let d = sp::sub3(a, mc[b], mo);
            let t = sp::cross(a, d, gamma);
            let x = sp::dot3(a, s.top, t);
            a.mul(gk, x)
        })
        .collect()
}

/// RNEA with zero joint accelerations from the root acceleration `a0`, in the root frame:
/// S_jᵀ f_b(j) per column. Kept as an alternative to [`bias_local`]: it is cheaper on tiny
/// trees (the cart-pole of codegen/tests/models: 4 operations against 14).
pub fn bias(
    model: &Model,
    a: &mut Arena,
    k: &Kinematics,
    inertia: &[Inertia],
    momenta: &[Sv],
    a0: Sv,
) -> Vec<Id> {
    let nb = model.bodies.len();
    let mut acc: Vec<Sv> = Vec::with_capacity(nb);
    let mut force: Vec<Sv> = Vec::with_capacity(nb);
    for f in 0..nb {
        let mut x = match model.bodies[f].parent {
            Some(p) => acc[p],
            None => a0,
        };
        for &c in &k.support[f] {
            if k.col_body[c] == f && model.bodies[f].parent.is_some() {
                let t = sp::sscale(a, k.vp[c], k.col_dot[c]);
                x = sp::sadd(a, x, t);
            }
        }
        acc.push(x);
        let ia = sp::inertia_mul(a, &inertia[f], x);
        let vxh = sp::cross_force(a, k.vel[f], momenta[f]);
        force.push(sp::sadd(a, ia, vxh));
    }
    for f in (0..nb).rev() {
        for &ch in &k.children[f] {
            force[f] = sp::sadd(a, force[f], force[ch]);
        }
    }
    (0..k.col.len())
        .map(|j| sp::sdot(a, k.col[j], force[k.col_body[j]]))
        .collect()
}

/// G' by the same identity in each joint's own frame, where the joint axis is a constant:
/// `G'_j = γ_j · (a_j × g d_j)`, with γ_j the world's up and d_j the subtree's first mass
/// moment about the joint's origin, both in the frame just after joint j. γ is carried down
/// the chain and g d up it by one elementary rotation per joint, so a principal axis costs a
/// few operations per joint (a fixed origin rotation costs one numeric rotation each way, a
/// prismatic joint shifts d by m q a). Two savings: g is folded into the numeric first moments
/// (γ itself is never scaled), and a revolute joint's row is formed one frame up, as
/// `γ_{j−1} · (a_j × E_j g d_j)` (E_j turns about a_j, so `E (a × d) = a × E d`, and `E_j d_j`
/// is what the parent needs anyway): γ is never carried past a chain's last joint. The
/// floating base's rows are `g (m c)_tree × γ` (angular) and `g m γ` (linear, replaced by
/// `g m e3` in the world frame).
pub fn gravity_local(model: &Model, a: &mut Arena, floating: bool, gamma: V3, g: f64) -> Vec<Id> {
    let nb = model.bodies.len();
    let base = if floating { 6 } else { 0 };
    let nv = model.nv();
    let mut out = vec![crate::expr::ZERO; nv];
    let theta0 = if floating { 12 } else { 0 };
    let trig = |a: &mut Arena, c: usize| {
        let v = a.var_id((theta0 + c) as u32);
        (a.sin(v), a.cos(v))
    };
    // Forward: γ in each body frame, and just before each joint (a prismatic joint turns
    // nothing, so its γ is the same on both sides).
    let mut gamma_body: Vec<V3> = Vec::with_capacity(nb);
    let mut gamma_before: Vec<Vec<V3>> = Vec::with_capacity(nb);
    let mut rots: Vec<Vec<sp::M3>> = Vec::with_capacity(nb);
    for body in &model.bodies {
        let mut x = match body.parent {
            Some(p) => gamma_body[p],
            None => gamma,
        };
        if body.rotation != crate::model::IDENTITY {
            x = sp::ntmv(a, &body.rotation, x);
        }
        let mut gj = Vec::new();
        let mut rs = Vec::new();
        for jt in &body.joints {
            gj.push(x);
            // Unused entries (γ past a chain's last joint) are dropped with the dead code.
            let e = match jt.kind {
                JointKind::Revolute => {
                    let (s, c) = trig(a, jt.coordinate);
                    let e = sp::rot(a, jt.axis, s, c);
                    x = sp::mtv(a, &e, x);
                    e
                }
                JointKind::Prismatic => sp::identity(),
            };
            rs.push(e);
        }
        gamma_body.push(x);
        gamma_before.push(gj);
        rots.push(rs);
    }
    // Backward: g times the first moment of each subtree about its body origin, body frame.
    let mut mass: Vec<f64> = model.bodies.iter().map(|b| b.mass).collect();
    let mut d: Vec<V3> = model
        .bodies
        .iter()
        .map(|b| {
            let gm = g * b.mass;
            sp::const3(a, [gm * b.com[0], gm * b.com[1], gm * b.com[2]])
        })
        .collect();
    for f in (0..nb).rev() {
        let body = &model.bodies[f];
        let mut x = d[f];
        for (k, jt) in body.joints.iter().enumerate().rev() {
            let ax = sp::const3(a, jt.axis);
            match jt.kind {
                JointKind::Revolute => {
                    x = sp::mv(a, &rots[f][k], x);
                    let axd = sp::cross(a, ax, x);
                    out[base + jt.coordinate] = sp::dot3(a, gamma_before[f][k], axd);
                }
                JointKind::Prismatic => {
                    // S = (0, a): G = m_subtree g γ · a. Before the slide the origin sits
                    // q·a behind, so the first moment about it gains m_subtree q a.
                    let ga = sp::dot3(a, gamma_before[f][k], ax);
                    let mg = a.constant(mass[f] * g);
                    out[base + jt.coordinate] = a.mul(mg, ga);
                    let q = a.var_id((theta0 + jt.coordinate) as u32);
                    let mq = a.mul(mg, q);
                    let shift = sp::scale3(a, mq, ax);
                    x = sp::add3(a, x, shift);
                }
            }
        }
        if let Some(p) = body.parent {
            // Into the parent's axes, then about the parent's origin: add m_subtree · origin.
            if body.rotation != crate::model::IDENTITY {
                x = sp::nmv(a, &body.rotation, x);
            }
            let o = body.origin;
            let gm = g * mass[f];
            let mo = sp::const3(a, [gm * o[0], gm * o[1], gm * o[2]]);
            let moved = sp::add3(a, x, mo);
            d[p] = sp::add3(a, d[p], moved);
            mass[p] += mass[f];
        }
    }
    if floating {
        let t = sp::cross(a, d[0], gamma);
        out[..3].copy_from_slice(&t);
        let mg = a.constant(mass[0] * g);
        for i in 0..3 {
            out[3 + i] = a.mul(mg, gamma[i]);
        }
    }
    out
}

/// C'v' (RNEA with zero joint accelerations and a zero root acceleration, see the module
/// docs) in the bodies' own frames: each body's constant spatial inertia about its origin, the accelerations and forces
/// carried between frames by the transforms of [`kinematics::LocalKinematics`], and
/// `τ'_j = S_jᵀ f` formed in the frame of joint j, where S_j is a constant. The pairing is the
/// same number in every frame, so the rows are those of the root-frame recursion the module
/// docs describe; the body inertias are never rotated (Aerobat's `bias`: 1,340 operations in
/// the root frame, 830 here).
pub fn bias_local(
    model: &Model,
    a: &mut Arena,
    theta: &[Id],
    vp: &[Id],
    floating: bool,
) -> Vec<Id> {
    let nb = model.bodies.len();
    let base = if floating { 6 } else { 0 };
    let lk = kinematics::local(model, a, theta, vp, floating);
    let mut acc: Vec<Sv> = Vec::with_capacity(nb);
    let mut force: Vec<Sv> = Vec::with_capacity(nb);
    for (f, body) in model.bodies.iter().enumerate() {
        let x = match body.parent {
            Some(p) => kinematics::acceleration_local(model, a, theta, &lk, f, acc[p]),
            None => Sv::ZERO,
        };
        let ia = kinematics::inertia_mul_local(a, body, x);
        let h = kinematics::inertia_mul_local(a, body, lk.body_vel[f]);
        let vxh = sp::cross_force(a, lk.body_vel[f], h);
        acc.push(x);
        force.push(sp::sadd(a, ia, vxh));
    }
    let mut out = vec![crate::expr::ZERO; model.nv()];
    for f in (0..nb).rev() {
        let Some(parent) = model.bodies[f].parent else {
            continue;
        };
        let mut h = force[f];
        for (k, jt) in model.bodies[f].joints.iter().enumerate().rev() {
            let s = kinematics::local_column(a, jt);
            out[base + jt.coordinate] = sp::sdot(a, s, h);
            h = lk.force_through_joint(a, theta, f, k, h, jt);
        }
        h = kinematics::force_to_parent(a, &model.bodies[f], h);
        force[parent] = sp::sadd(a, force[parent], h);
    }
    if floating {
        out[..3].copy_from_slice(&force[0].top);
        out[3..6].copy_from_slice(&force[0].bottom);
    }
    out
}
