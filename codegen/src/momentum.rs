//! O(N) observer vectors: the generalized momentum p = M v and Cᵀv − G, with no matrix formed.
//!
//! # Derivation
//!
//! Work in the root frame with the primed velocity `v' = [ω_B, u = R_Bᵀ ṗ_B, θ̇] = Tᵀ v`,
//! `T = diag(1, R_B, 1)` (see [`crate::kinematics`]), where every column S_j is attached to a
//! body and `Ṡ_j = V × S_j`. Let `h_b = I_b V_b` be the spatial momentum of body b and
//! `hc_b = Σ_{d ⪰ b} h_d` the composite momentum of its subtree.
//!
//! **Momentum.** `M' v' = Σ_b J_bᵀ I_b J_b v' = Σ_b J_bᵀ h_b`, and column j of J_b is S_j for
//! every body b in the subtree of b(j), the body carrying j. So `p'_j = S_jᵀ hc_b(j)`, and
//! `p = M v = T M' Tᵀ v = T p'` (only the ṗ rows are rotated, by R_B).
//!
//! **Cᵀv in the primed system.** With [`crate::coriolis`]'s `C'_§4 = Σ_b J_bᵀ(I_b J̇_b + B_b J_b)`,
//! `C'_§4ᵀ v' = Σ_b J̇_bᵀ I_b V_b + J_bᵀ B_bᵀ V_b`. The second term vanishes for every body:
//! `V_bᵀ B_b S_j = ω · (−I_c(ω × ω_j) + ω_j × h_c) + ċ · (ω_j × m ċ) = −h_c·(ω × ω_j) +
//! ω·(ω_j × h_c) + 0 = 0`. Column j of J̇_b is Ṡ_j for every b in the subtree of b(j), so
//! `(C'_§4ᵀ v')_j = Ṡ_jᵀ hc_b(j) = −S_jᵀ (V ×* hc_b(j))`: the cross product of the column with
//! the subtree's composite momentum.
//!
//! **Back to the true velocities.** `v = T v'` with `Ṫ = T Ω`, `Ω = diag(0, S(ω_B), 0)`. The
//! §4 Jacobians of v are `J = J' Tᵀ` (J' those of v'), so `J̇ = J̇' Tᵀ + J' Ṫᵀ = J̇' Tᵀ −
//! J' Ω Tᵀ`, and `C = T (C'_§4 − M' Ω) Tᵀ` (the Ω term reaches only the ṗ columns, where W = 0,
//! so it is purely translational). Hence
//!
//! ```text
//! Cᵀ v = T (C'_§4ᵀ − Ωᵀ M') Tᵀ v = T (C'_§4ᵀ v' + Ω p'),    (Ω p')_u = ω_B × p'_u
//! ```
//!
//! and `observer_vector = Cᵀ v − G = T (Ṡᵀ hc + Ω p') − G`. Each term is a fixed number of
//! operations per body or column: O(N) in all. As a check on the signs, a free rigid body
//! with its CoM at the origin gives `Ṡ_ωᵀ hc = e_i · (I ω × ω)` (so ṗ_ω = I ω̇ = −ω × I ω) and,
//! on the ṗ rows, `(ω × e_i)·m u + (ω × m u)_i = 0`.
//!
//! # Frames
//!
//! The derivation uses the root frame, but every row is a pairing of a motion vector with a
//! force vector, the same number in any frame. [`observer_terms`] forms each row in the frame
//! of its own joint, where the column and the body's inertia are constants (see there): on
//! Aerobat this takes the fused `momentum_observer_vector` from 950 operations (root frame,
//! every body's inertia and column rotated into the root's axes) to 588 (571 with the G of
//! [`crate::rnea::gravity_local`]).
//!
//! The generator checks all of this at build time: the traced vectors against M v and Cᵀv − G
//! formed from the traced matrices ([`crate::check`]), and against the §4 trace.

use crate::expr::{Arena, Id};
use crate::kinematics::{self, BodyFrames, Kinematics};
use crate::model::Model;
use crate::spatial::{self as sp, Sv, V3};

/// The root-frame form of the same rows ([`momentum`], [`coriolis_transpose_v`]), kept as an
/// alternative: it costs fewer operations on a floating base with few joints (`welded` in
/// models/: 172 operations against 177), where carrying the base's velocity into a body frame
/// saves nothing. The generator emits whichever form is cheaper per function.
///
/// Spatial momentum of every body in the root frame: `p = m (v + ω × c)`,
/// `L = R (I_body ω_local) + c × p`, so the body's inertia is never rotated.
pub fn body_momenta_root(model: &Model, a: &mut Arena, k: &Kinematics, bf: &BodyFrames) -> Vec<Sv> {
    (0..model.bodies.len())
        .map(|f| {
            let c = bf.com[f];
            let p = linear_momentum(a, k, bf, f);
            let il = sp::nmv(a, &model.bodies[f].inertia, k.omega_local[f]);
            let lw = sp::mv(a, &k.rot[f], il);
            let cxp = sp::cross(a, c, p);
            Sv {
                top: sp::add3(a, lw, cxp),
                bottom: p,
            }
        })
        .collect()
}

/// Linear momentum of body `f` in the root frame, `p = m (v + ω × c)` (c its CoM).
pub fn linear_momentum(a: &mut Arena, k: &Kinematics, bf: &BodyFrames, f: usize) -> V3 {
    let w = k.vel[f].top;
    let wxc = sp::cross(a, w, bf.com[f]);
    let cdot = sp::add3(a, k.vel[f].bottom, wxc);
    sp::scale3(a, bf.mass[f], cdot)
}

/// Composite momenta hc_b of every subtree from the bodies' momenta.
pub fn composite(model: &Model, a: &mut Arena, k: &Kinematics, h: &[Sv]) -> Vec<Sv> {
    let mut hc = h.to_vec();
    for f in (0..model.bodies.len()).rev() {
        for &ch in &k.children[f] {
            hc[f] = sp::sadd(a, hc[f], hc[ch]);
        }
    }
    hc
}

/// p' = S_jᵀ hc_b(j).
pub fn momentum(a: &mut Arena, k: &Kinematics, hc: &[Sv]) -> Vec<Id> {
    (0..k.col.len())
        .map(|j| sp::sdot(a, k.col[j], hc[k.col_body[j]]))
        .collect()
}

/// C'_§4ᵀ v' + Ω p' (primed rows), given p'.
pub fn coriolis_transpose_v(
    a: &mut Arena,
    k: &Kinematics,
    hc: &[Sv],
    p: &[Id],
    floating: bool,
) -> Vec<Id> {
    let mut x: Vec<Id> = (0..k.col.len())
        .map(|j| sp::sdot(a, k.col_dot[j], hc[k.col_body[j]]))
        .collect();
    if floating {
        let w = [k.vp[0], k.vp[1], k.vp[2]];
        let wp = sp::cross(a, w, [p[3], p[4], p[5]]);
        for i in 0..3 {
            x[3 + i] = a.add(x[3 + i], wp[i]);
        }
    }
    x
}

/// p' and `C'_§4ᵀ v' + Ω p'` (primed rows, root-frame meaning as derived above), computed in
/// each body's own frame, Featherstone style.
///
/// Both rows are pairings of a motion vector with a force vector, `p'_j = S_jᵀ hc` and
/// `(C'_§4ᵀ v')_j = (V × S_j)ᵀ hc`, and a pairing is the same number in every frame
/// (`(X V) × (X S) = X (V × S)` and `(X S)ᵀ (X* f) = Sᵀ f`). So each is formed in the frame
/// just after joint j, where the column is the constant `(a_j, 0)` (revolute) or `(0, a_j)`
/// (prismatic) and the body's spatial inertia about its origin is a constant: the body
/// inertias are never rotated, and the numeric offsets, fixed rotations and axes fold into the
/// DAG as numbers.
///
/// Forward, the velocity is carried from frame to frame: into the origin frame
/// `Trans(o) · Rot(R)` by `ω ← Rᵀ ω`, `v ← Rᵀ (v + ω × o)`; through a revolute joint by
/// `Eᵀ(q)` on both parts, then `ω += a q̇`; through a prismatic one by `v ← v + ω × (q a)`,
/// then `v += a q̇`. The body's momentum in its frame is `f = m (v + ω × c)`,
/// `n = I_c ω + c × f`. Backward, the subtree's composite momentum is carried to each joint's
/// frame and on to the parent's by the inverse force transforms (`n, f ← E n, E f`;
/// `n ← n + (q a) × f`; `f ← R f`, `n ← R n + o × f`). The root's frame is the root frame of
/// [`crate::kinematics`], so the floating base's rows are the same expressions as there.
pub fn observer_terms(
    model: &Model,
    a: &mut Arena,
    theta: &[Id],
    vp: &[Id],
    floating: bool,
) -> (Vec<Id>, Vec<Id>) {
    let nb = model.bodies.len();
    let base = if floating { 6 } else { 0 };
    let nv = model.nv();
    let lk = kinematics::local(model, a, theta, vp, floating);
    let mut hc: Vec<Sv> = (0..nb)
        .map(|f| kinematics::inertia_mul_local(a, &model.bodies[f], lk.body_vel[f]))
        .collect();
    let mut p = vec![crate::expr::ZERO; nv];
    let mut x = vec![crate::expr::ZERO; nv];
    for f in (0..nb).rev() {
        let Some(parent) = model.bodies[f].parent else {
            continue;
        };
        let mut h = hc[f];
        for (k, jt) in model.bodies[f].joints.iter().enumerate().rev() {
            let c = base + jt.coordinate;
            let s = kinematics::local_column(a, jt);
            p[c] = sp::sdot(a, s, h);
            let sdot = sp::cross_motion(a, lk.joint_vel[f][k], s);
            x[c] = sp::sdot(a, sdot, h);
            h = lk.force_through_joint(a, theta, f, k, h, jt);
        }
        h = kinematics::force_to_parent(a, &model.bodies[f], h);
        hc[parent] = sp::sadd(a, hc[parent], h);
    }
    if floating {
        let v0 = lk.body_vel[0];
        for i in 0..6 {
            let mut s = Sv::ZERO;
            if i < 3 {
                s.top = sp::unit(i);
            } else {
                s.bottom = sp::unit(i - 3);
            }
            p[i] = sp::sdot(a, s, hc[0]);
            let sdot = sp::cross_motion(a, v0, s);
            x[i] = sp::sdot(a, sdot, hc[0]);
        }
        let w = [vp[0], vp[1], vp[2]];
        let wp = sp::cross(a, w, [p[3], p[4], p[5]]);
        for i in 0..3 {
            x[3 + i] = a.add(x[3 + i], wp[i]);
        }
    }
    (p, x)
}
