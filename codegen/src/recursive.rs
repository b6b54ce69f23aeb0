//! The recursive trace: M, C, G and the observer vectors from the recursive algorithms
//! ([`crate::kinematics`] → [`crate::crba`], [`crate::coriolis`], [`crate::rnea`],
//! [`crate::momentum`]), run on symbolic scalars. This is the trace the generator emits; the
//! §4 trace ([`crate::trace`]) is its independent cross-check.
//!
//! The algorithms work in the root frame (CRBA, Coriolis; the vector passes in the bodies'
//! own frames, with the same meaning, see [`crate::kinematics::local`]) with primed
//! velocities `v' = Tᵀ v`, `T = diag(1, R_B, 1)`. The true-velocity quantities follow as `M = T M' Tᵀ`,
//! `C = T (C'_§4 − M' Ω) Tᵀ` with `Ω = diag(0, S(ω_B), 0)`, `G = T G'`, `p = T p'`,
//! `Cᵀv − G = T (C'_§4ᵀ v' + Ω p') − G` (derivation in [`crate::momentum`]), and
//! `C v + G = T · RNEA'` with the root acceleration of [`crate::rnea`]. R_B enters only in
//! that last rotation of the ṗ rows and columns, and where the world-frame result is R_B-free
//! outright it is used directly: `M_ṗṗ = Σ m I₃`, `G_ṗ = Σ m g e3`.

use crate::expr::{Id, ZERO};
use crate::kinematics::{self, Symbols};
use crate::model::Model;
use crate::spatial::{self as sp, M3, Sv};
use crate::trace::Traced;
use crate::{coriolis, crba, momentum, rnea};

/// Traces M, C, G and the three vectors of a validated model with the recursive algorithms;
/// also returns the [`Alternative`] forms of the vectors that contain G.
///
/// Welded bodies are merged first ([`crate::tree::merge_welded`]): they cost no recursion step.
/// Then each body's first joint is turned onto a coordinate axis by re-orienting body frames
/// ([`crate::tree::align_axes`]), so that every elementary rotation is sparse.
pub fn trace(model_as_written: &Model) -> (Traced, Alternative) {
    let merged = crate::tree::merge_welded(model_as_written);
    let aligned = crate::tree::align_axes(&merged.model);
    let model = &aligned;
    let mut sym = Symbols::new(model);
    // Without u for M, C, G and C v + G (see `kinematics::kinematics`); the momentum and Cᵀv
    // need it and run in the bodies' own frames from v' itself.
    let kin = kinematics::kinematics(model, &mut sym, false);
    // The root-frame form of the momentum and Cᵀv (an alternative) needs the root-frame pass with u.
    let kin_u = kinematics::kinematics(model, &mut sym, true);
    let floating = sym.floating;
    let (nj, nv) = (model.nj(), model.nv());
    let rot = sym.rot;
    let a = &mut sym.arena;
    let bf = kinematics::body_frames(model, a, &kin);
    let bi = crba::body_inertias(model, a, &kin, &bf);
    let own: Vec<sp::Inertia> = bi.iter().map(|b| b.spatial).collect();
    let ic = crba::composite(model, a, &kin, &own);
    let g_cols = crba::column_forces(a, &kin, &ic);
    let mut mp = crba::mass_matrix(a, &kin, &g_cols);
    crba::leaf_blocks(model, a, &sym.theta, &kin, &mut mp);
    let terms = coriolis::body_terms(model, a, &kin, &bf, &bi, &merged.spread);
    let mut cp = coriolis::coriolis_matrix(model, a, &kin, &ic, &g_cols, &terms, &mp);
    // Gravity direction in root axes: γ = R_Bᵀ e3 (the third row of R_B).
    let gamma = if floating {
        [rot[2][0], rot[2][1], rot[2][2]]
    } else {
        sp::unit(2)
    };
    let gp = rnea::gravity_local(model, a, floating, gamma, model.gravity);
    // The root-frame G shares the CoM positions with M and C: cheaper inside a fused function.
    let gp_shared = rnea::gravity(model, a, &kin, &bf, gamma, model.gravity);
    let (pp, xp) = momentum::observer_terms(model, a, &sym.theta, &sym.vel_primed, floating);
    let h_u = momentum::body_momenta_root(model, a, &kin_u, &bf);
    let hc = momentum::composite(model, a, &kin_u, &h_u);
    let pp_root = momentum::momentum(a, &kin_u, &hc);
    let xp_root = momentum::coriolis_transpose_v(a, &kin_u, &hc, &pp_root, floating);
    // C v by RNEA with u = 0 and no gravity (G is added with its exact ṗ rows).
    let cv = rnea::bias_local(model, a, &sym.theta, &kin.vp, floating);
    let h = momentum::body_momenta_root(model, a, &kin, &bf);
    let cv_root = rnea::bias(model, a, &kin, &own, &h, Sv::ZERO);

    let total_mass = model.total_mass();
    let (mass, coriolis, momentum, momentum_root);
    let (gravity, observer_vector, bias);
    if floating {
        // C = T (C'_§4 − M' Ω) Tᵀ, whose ṗ columns vanish: J_c's ṗ columns are the constant
        // I₃ and W's are zero, so every §4 term of a ṗ column is zero. Only the ṗ rows rotate.
        for row in cp.iter_mut() {
            for x in &mut row[3..6] {
                *x = ZERO;
            }
        }
        let mut m = rotate_rows(a, &rot, &mp);
        m = rotate_cols(a, &rot, &m);
        let mt = a.constant(total_mass);
        for r in 0..3 {
            for c in 0..3 {
                m[3 + r][3 + c] = if r == c { mt } else { ZERO };
            }
        }
        for i in 0..nv {
            for j in 0..i {
                m[i][j] = m[j][i];
            }
        }
        mass = m;
        coriolis = rotate_rows(a, &rot, &cp);
        momentum = rotate_vec(a, &rot, &pp);
        momentum_root = rotate_vec(a, &rot, &pp_root);
    } else {
        for i in 0..nv {
            for j in 0..i {
                mp[i][j] = mp[j][i];
            }
        }
        mass = mp;
        coriolis = cp;
        momentum = pp;
        momentum_root = pp_root;
    }
    let g = model.gravity;
    (gravity, observer_vector, bias) = vectors(a, floating, &rot, &gp, &xp, &cv, total_mass, g);
    let (g2, x2, b2) = vectors(a, floating, &rot, &gp_shared, &xp, &cv, total_mass, g);
    let (_, x3, b3) = vectors(a, floating, &rot, &gp, &xp_root, &cv_root, total_mass, g);
    let (_, _, b4) = vectors(
        a, floating, &rot, &gp_shared, &xp_root, &cv_root, total_mass, g,
    );
    // G_j = g γ · (Ic S_j)_linear, the ṗ_z row of M times g (see [`Alternative`]).
    let gravity_from_mass: Vec<Id> = (0..nv)
        .map(|j| {
            let y = if floating {
                mass[5][j]
            } else {
                g_cols[j].bottom[2]
            };
            a.scale(g, y)
        })
        .collect();
    let alt = Alternative {
        gravity: g2,
        observer_vector: x2,
        bias: b2,
        momentum_root,
        observer_vector_root: x3,
        bias_root: [b3, b4],
        gravity_from_mass,
    };
    let t = Traced {
        arena: sym.arena,
        vars: sym.vars,
        floating,
        nj,
        nv,
        mass,
        coriolis,
        gravity,
        momentum,
        observer_vector,
        bias,
    };
    (t, alt)
}

/// The same G, Cᵀv − G and C v + G from the root-frame G of [`rnea::gravity`], and M v and
/// Cᵀv − G by the root-frame form of [`momentum`] (other DAGs with the same values): the
/// generator emits whichever costs fewer operations per function.
#[derive(Clone, Debug)]
pub struct Alternative {
    /// G.
    pub gravity: Vec<Id>,
    /// Cᵀ v − G.
    pub observer_vector: Vec<Id>,
    /// C v + G.
    pub bias: Vec<Id>,
    /// M v by the root-frame form of [`momentum`] (the emitted form is the body-frame one).
    pub momentum_root: Vec<Id>,
    /// Cᵀ v − G by the root-frame form, with the G of [`rnea::gravity_local`].
    pub observer_vector_root: Vec<Id>,
    /// C v + G by the root-frame RNEA ([`rnea::bias`]), with the G of [`rnea::gravity_local`]
    /// and of [`rnea::gravity`].
    pub bias_root: [Vec<Id>; 2],
    /// G from M's ṗ_z row: `G_j = g e3 · M_ṗj` (the fixed base's `g e3 · (Ic S_j)_linear`).
    /// A column's gravity force is `S_jᵀ (g (m c)_b × γ, g m_b γ) = g γ · (m_b b_j − (m c)_b ×
    /// a_j)`, the linear part of `Ic_b S_j` (M's column) seen along γ = R_Bᵀ e3: nearly free
    /// where M is formed too (the fused `mass_coriolis_gravity`).
    pub gravity_from_mass: Vec<Id>,
}

/// G, Cᵀv − G and C v + G of the true velocities from the primed G', C'_§4ᵀv' + Ω p' and C'v'.
#[allow(clippy::too_many_arguments)]
fn vectors(
    a: &mut crate::expr::Arena,
    floating: bool,
    rot: &M3,
    gp: &[Id],
    xp: &[Id],
    cv: &[Id],
    total_mass: f64,
    g: f64,
) -> (Vec<Id>, Vec<Id>, Vec<Id>) {
    let nv = gp.len();
    if !floating {
        let xv = (0..nv).map(|i| a.sub(xp[i], gp[i])).collect();
        let yv = (0..nv).map(|i| a.add(cv[i], gp[i])).collect();
        return (gp.to_vec(), xv, yv);
    }
    let mut gv = rotate_vec(a, rot, gp);
    gv[3] = ZERO;
    gv[4] = ZERO;
    gv[5] = a.constant(total_mass * g);
    // (C'_§4ᵀ v' + Ω p') vanishes on the u rows: Ṡ_u = (0, ω × e_k) pairs with the total
    // momentum P to (P × ω)_k, and (Ω p')_u = ω × P.
    let mut xv = xp.to_vec();
    for i in 0..nv {
        if (3..6).contains(&i) {
            xv[i] = ZERO;
        }
        xv[i] = a.sub(xv[i], gv[i]);
    }
    let mut yv = rotate_vec(a, rot, cv);
    for i in 0..nv {
        yv[i] = a.add(yv[i], gv[i]);
    }
    (gv, xv, yv)
}

/// Rows 3..6 ← R · rows 3..6.
fn rotate_rows(a: &mut crate::expr::Arena, r: &M3, m: &[Vec<Id>]) -> Vec<Vec<Id>> {
    let mut out = m.to_vec();
    for c in 0..m[0].len() {
        let col = [m[3][c], m[4][c], m[5][c]];
        let rc = sp::mv(a, r, col);
        for k in 0..3 {
            out[3 + k][c] = rc[k];
        }
    }
    out
}

/// Columns 3..6 ← columns 3..6 · Rᵀ.
fn rotate_cols(a: &mut crate::expr::Arena, r: &M3, m: &[Vec<Id>]) -> Vec<Vec<Id>> {
    let mut out = m.to_vec();
    for (i, row) in m.iter().enumerate() {
        let x = [row[3], row[4], row[5]];
        let rx = sp::mv(a, r, x);
        out[i][3..6].copy_from_slice(&rx);
    }
    out
}

fn rotate_vec(a: &mut crate::expr::Arena, r: &M3, v: &[Id]) -> Vec<Id> {
    let mut out = v.to_vec();
    let x = sp::mv(a, r, [v[3], v[4], v[5]]);
    out[3..6].copy_from_slice(&x);
    out
}
