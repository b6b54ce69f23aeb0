//! The recursive trace: M, C, G and the observer vectors from the recursive algorithms
//! ([`crate::kinematics`] → [`crate::crba`], [`crate::coriolis`], [`crate::rnea`],
//! [`crate::momentum`]), run on symbolic scalars. This is the trace the generator emits; the
//! §4 trace ([`crate::trace`]) is its independent cross-check.
//!
//! The algorithms work in the root frame with primed velocities `v' = Tᵀ v`,
//! `T = diag(1, R_B, 1)`. The true-velocity quantities follow as `M = T M' Tᵀ`,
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

/// Traces M, C, G and the three vectors of a validated model with the recursive algorithms.
pub fn trace(model: &Model) -> Traced {
    let mut sym = Symbols::new(model);
    let kin = kinematics::kinematics(model, &mut sym);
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
    let terms = coriolis::body_terms(model, a, &kin, &bf, &bi);
    let mut cp = coriolis::coriolis_matrix(model, a, &kin, &ic, &g_cols, &terms);
    // Gravity direction in root axes: γ = R_Bᵀ e3 (the third row of R_B).
    let gamma = if floating {
        [rot[2][0], rot[2][1], rot[2][2]]
    } else {
        sp::unit(2)
    };
    let gp = rnea::gravity(model, a, &kin, &bf, gamma, model.gravity);
    let h = rnea::body_momenta(a, &kin, &own);
    let hc = momentum::composite(model, a, &kin, &h);
    let pp = momentum::momentum(a, &kin, &hc);
    let xp = momentum::coriolis_transpose_v(a, &kin, &hc, &pp, floating);
    let gk = a.constant(model.gravity);
    let gg = sp::scale3(a, gk, gamma);
    let mut a0 = Sv {
        top: sp::Z3,
        bottom: gg,
    };
    if floating {
        let w = [kin.vp[0], kin.vp[1], kin.vp[2]];
        let u = [kin.vp[3], kin.vp[4], kin.vp[5]];
        let wxu = sp::cross(a, w, u);
        a0.bottom = sp::sub3(a, gg, wxu);
    }
    let yp = rnea::bias(model, a, &kin, &own, &h, a0);

    let total_mass = model.total_mass();
    let (mass, coriolis, gravity, momentum, observer_vector, bias);
    if floating {
        // C' = C'_§4 − M' Ω: the u columns gain −M'_{:,u} S(ω_B).
        let w = [kin.vp[0], kin.vp[1], kin.vp[2]];
        for row in cp.iter_mut().zip(&mp) {
            let (c, m) = row;
            let mu = [m[3], m[4], m[5]];
            // (M'_{i,u} S(ω))_k = Σ_l M'_{i,3+l} S(ω)_{lk} = (M'_{i,u} × ω)_k.
            let t = sp::cross(a, mu, w);
            for k in 0..3 {
                c[3 + k] = a.sub(c[3 + k], t[k]);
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
        let mut c = rotate_rows(a, &rot, &cp);
        c = rotate_cols(a, &rot, &c);
        let mut gv = rotate_vec(a, &rot, &gp);
        gv[3] = ZERO;
        gv[4] = ZERO;
        gv[5] = a.constant(total_mass * model.gravity);
        let pv = rotate_vec(a, &rot, &pp);
        let mut xv = rotate_vec(a, &rot, &xp);
        for i in 0..nv {
            xv[i] = a.sub(xv[i], gv[i]);
        }
        let yv = rotate_vec(a, &rot, &yp);
        mass = m;
        coriolis = c;
        gravity = gv;
        momentum = pv;
        observer_vector = xv;
        bias = yv;
    } else {
        for i in 0..nv {
            for j in 0..i {
                mp[i][j] = mp[j][i];
            }
        }
        let xv: Vec<Id> = (0..nv).map(|i| a.sub(xp[i], gp[i])).collect();
        mass = mp;
        coriolis = cp;
        gravity = gp;
        momentum = pp;
        observer_vector = xv;
        bias = yp;
    }
    Traced {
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
    }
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
