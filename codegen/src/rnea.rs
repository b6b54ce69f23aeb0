//! Recursive Newton–Euler (RNEA) for the bias forces C v + G and for G, traced on symbolic
//! scalars.
//!
//! Forward pass: the velocity-product acceleration of each body, `a_b = a_parent + Σ Ṡ_j v'_j`
//! over its own columns, starting from the root's `a_0 = (0, g γ − ω_B × u)`: gravity as an
//! upward acceleration of the root (γ = R_Bᵀ e3, the world's up in root axes), and
//! `−ω_B × u`, which makes the primed-velocity RNEA return the bias of the true velocities
//! (`u̇ = R_Bᵀ p̈_B − ω_B × u`, so p̈_B = 0 and ω̇_B = 0 give that root acceleration; see
//! [`crate::recursive`] for the frame change). Body forces `f_b = I_b a_b + V_b ×* I_b V_b`
//! are summed from the leaves to the root, and `τ'_j = S_jᵀ f_b(j)`.
//!
//! G alone needs no recursion over accelerations: with the subtree's mass m_b and first
//! moment `(m c)_b`, `G'_j = S_jᵀ (g (m c)_b × γ, g m_b γ) = g a_j · (((m c)_b − m_b o_j) × γ)`
//! for a revolute column S_j = (a_j, o_j × a_j): O(N) operations.

use crate::expr::{Arena, Id};
use crate::kinematics::{BodyFrames, Kinematics};
use crate::model::Model;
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
            // (a, b) has b = o × a, so any o on the line works; the body origin is the one
            // kinematics used.
            let o = k.origin[b];
            let mb = a.constant(mass[b]);
            let mo = sp::scale3(a, mb, o);
            let d = sp::sub3(a, mc[b], mo);
            let t = sp::cross(a, d, gamma);
            let x = sp::dot3(a, s.top, t);
            a.mul(gk, x)
        })
        .collect()
}

/// Spatial momentum I V of every body.
pub fn body_momenta(a: &mut Arena, k: &Kinematics, inertia: &[Inertia]) -> Vec<Sv> {
    (0..inertia.len())
        .map(|f| sp::inertia_mul(a, &inertia[f], k.vel[f]))
        .collect()
}

/// Spatial momentum of every body from its own frame: `p = m (v + ω × c)`,
/// `L = R (I_body ω_local) + c × p`, so the body's inertia is never rotated.
pub fn body_momenta_local(
    model: &Model,
    a: &mut Arena,
    k: &Kinematics,
    bf: &BodyFrames,
) -> Vec<Sv> {
    (0..model.bodies.len())
        .map(|f| {
            let w = k.vel[f].top;
            let c = bf.com[f];
            let wxc = sp::cross(a, w, c);
            let cdot = sp::add3(a, k.vel[f].bottom, wxc);
            let p = sp::scale3(a, bf.mass[f], cdot);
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

/// RNEA with zero joint accelerations from the root acceleration `a0`: S_jᵀ f_b(j) per column.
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
