//! Recursive Coriolis matrix with Ṁ = C + Cᵀ, traced on symbolic scalars.
//!
//! The structure follows Echeandia and Wensing's algorithm (the one behind Pinocchio's
//! `computeCoriolisMatrix`): `C = Σ_b J_bᵀ (I_b J̇_b + B_b J_b)` with a per-body matrix B_b
//! such that `B_b + B_bᵀ = İ_b`, summed over subtrees. B is chosen here so that C is exactly
//! observer/doc/DESIGN.md §4's `C = Σ m J_cᵀ J̇_c + Wᵀ(I Ẇ − S(I ω) W)` (J_c: CoM velocity, world frame; W:
//! angular velocity, body frame), which the §4 trace ([`crate::trace`]) and the numeric
//! reference also use.
//!
//! # Derivation of B
//!
//! Spatial column S_j = (ω_j, v_j) about a fixed origin O; the CoM c of body b moves with
//! u_j = v_j + ω_j × c per unit velocity, and `ċ`, `p = m ċ`, `ω`, `h_c = I_c ω` are the body's
//! CoM velocity, linear momentum, angular velocity and angular momentum about its CoM (all in
//! one frame). Differentiating u_j, `u̇_j = v̇_j + ω̇_j × c + ω_j × ċ`, and rewriting the
//! rotational term in a frame with fixed axes (`R Ẇ = d(RW)/dt − ω × RW`, `R S(Iω) Rᵀ =
//! S(R I Rᵀ Rω)`), the body's §4 contribution is
//!
//! ```text
//! C_ij = S_iᵀ I Ṡ_j  +  ω_i · (−I_c (ω × ω_j) + ω_j × h_c)  +  u_i · (ω_j × p)
//! ```
//!
//! where the first term is the spatial `S_iᵀ I Ṡ_j` (I the spatial inertia about O). With
//! u_i = v_i + ω_i × c the last two terms are `S_iᵀ B S_j` for
//!
//! ```text
//! B S_j = ( Q ω_j ,  ω_j × p ),    Q = −I_c S(ω) − S(h_c) − p cᵀ + (c · p) 1
//! ```
//!
//! (`c × (ω_j × p) = ((c·p) 1 − p cᵀ) ω_j`). B acts on the angular part of a column only, and
//! `B + Bᵀ = İ` holds because the two C's differ by a skew form: `ω_iᵀ X ω_j` with X skew.
//!
//! Q is formed without h_c. For a symmetric I and any ω, `I S(ω) + S(ω) I = S(tr(I) ω − I ω)`
//! (check it on e_k: both sides are linear in ω and symmetric under transposition), so
//! `S(I ω) = tr(I) S(ω) − I S(ω) − S(ω) I` and `−I S(ω) − S(I ω) = S(ω) I − tr(I) S(ω)`. The
//! trace is invariant under rotation, `tr(R I Rᵀ) = tr I`, a number of the model, hence
//!
//! ```text
//! Q = S(ω) J − p cᵀ + (c · p) 1,    J = I_c − tr(I) 1
//! ```
//!
//! (a welded merge's `κ S(ω)`, see [`crate::tree::Merged::spread`], joins as
//! `J = I_c + (κ − tr I) 1`): three additions on I_c's diagonal and one cross product per
//! column of J, where the first form needed I_c ω and two matrix products (Aerobat's fused
//! M + C + G: 2,557 → 2,497 operations).
//!
//! # Recursion
//!
//! The subtree sums `Ic_b = Σ I`, `Qc_b = Σ Q` and `Pc_b = Σ p` are accumulated from the
//! leaves. For columns i ⪯ j (i an ancestor of j, or j itself) only the subtree of b(j) sees
//! both, so with `F_j = Ic_b(j) Ṡ_j + (Qc_b(j) ω_j, ω_j × Pc_b(j))`:
//!
//! ```text
//! C_ij = S_iᵀ F_j,        C_ji = Ṡ_iᵀ (Ic_b(j) S_j) + ω_i · (Qcᵀ_b(j) a_j + Pc_b(j) × b_j)
//! ```
//!
//! for S_j = (a_j, b_j). Per column this is a fixed number of spatial products, and per pair
//! one pairing: O(N · depth) ≤ O(N²) in all.
//!
//! # A leaf's last column
//!
//! When b = b(j) is a leaf and j its last joint, the subtree is one rigid body moving with its
//! own velocity V_b, and `Ṡ_j = V_b × S_j` (`S_j × S_j = 0`). For a rigid body
//! `I (V × S) = V ×* (I S) − İ S` with `İ = V ×* I − I V×`, and `İ = B + Bᵀ` as 6×6 matrices
//! (the off-diagonal blocks of both are ±S(p), and `Q + Qᵀ = İ_O` by
//! `S(x) S(y) = y xᵀ − (x·y) 1`; a merge's κ S(ω) is skew), while `Bᵀ S_j = (H_j, 0)`. Hence
//!
//! ```text
//! F_j = V_b ×* (I_b S_j) − (H_j, 0)
//! ```
//!
//! one force cross product with M's column `I_b S_j`, where the general form needs Ṡ_j, a
//! spatial inertia product and Qc ω_j (Aerobat's fused M + C + G: 2,430 → 2,298 operations).
//! A column whose Ṡ_j vanishes outright (a fixed base's first joint) keeps the general form,
//! which then costs nothing.
//!
//! # Constant entries of M
//!
//! Where M'_ij between two joint columns is a number (a leaf's last column against itself, and
//! whatever else folds in [`crate::crba::leaf_blocks`]), `Ṁ = C + Cᵀ` gives `C_ji = −C_ij`
//! and `C_jj = 0` outright (Aerobat's wing inertias make `M_ef` vanish too; fused M + C + G
//! 2,295 → 2,238 operations with the leaf blocks). The ṗ columns are left out: there C is not
//! C'. The frame is the root frame of
//! [`crate::kinematics`] with primed velocities; [`crate::recursive`] turns the result into
//! the C of the true velocities.

use crate::crba::BodyInertia;
use crate::expr::{Arena, Id, ZERO};
use crate::kinematics::{BodyFrames, Kinematics};
use crate::model::Model;
use crate::spatial::{self as sp, Inertia, M3, Sv, V3};

/// Per-body Q and linear momentum p (root frame). `spread` is each body's κ from merging
/// welded parts ([`crate::tree::Merged::spread`]): Q gains `κ S(ω)`, so that C is the sum of
/// the parts' §4 terms.
pub fn body_terms(
    model: &Model,
    a: &mut Arena,
    k: &Kinematics,
    bf: &BodyFrames,
    bi: &[BodyInertia],
    spread: &[f64],
) -> Vec<(M3, V3)> {
    (0..model.bodies.len())
        .map(|f| {
            let w = k.vel[f].top;
            let c = bf.com[f];
            let p = crate::momentum::linear_momentum(a, k, bf, f);
            let ic = &bi[f].ic;
            let cp = sp::dot3(a, c, p);
            // −I_c S(ω) − S(I_c ω) = S(ω) I_c − tr(I_c) S(ω) for a symmetric I_c (from
            // `I S(ω) + S(ω) I = S(tr(I) ω − I ω)`), and tr(I_c) = tr(R I Rᵀ) is the model's
            // number: h_c = I_c ω is never formed. With the spread term κ S(ω) this is
            // S(ω) J for J = I_c + (κ − tr I) 1: three additions on I_c's diagonal.
            let tr = model.bodies[f].inertia[0][0]
                + model.bodies[f].inertia[1][1]
                + model.bodies[f].inertia[2][2];
            let shift = a.constant(spread[f] - tr);
            let mut q = [[ZERO; 3]; 3];
            for col in 0..3 {
                // Column col of S(ω) J is ω × (column col of J).
                let mut jcol = [ic[0][col], ic[1][col], ic[2][col]];
                jcol[col] = a.add(jcol[col], shift);
                let wj = sp::cross(a, w, jcol);
                for r in 0..3 {
                    // −p cᵀ + (c·p) 1.
                    let pc = a.mul(p[r], c[col]);
                    let mut e = a.sub(wj[r], pc);
                    if r == col {
                        e = a.add(e, cp);
                    }
                    q[r][col] = e;
                }
            }
            (q, p)
        })
        .collect()
}

/// C'_§4 in the primed velocities (before the frame correction of [`crate::recursive`]).
pub fn coriolis_matrix(
    model: &Model,
    a: &mut Arena,
    k: &Kinematics,
    ic: &[Inertia],
    g: &[Sv],
    terms: &[(M3, V3)],
    mass: &[Vec<Id>],
) -> Vec<Vec<Id>> {
    let base = k.col.len() - model.nj();
    // Ṁ = C + Cᵀ: where M'_ij between two joint columns is a number, C_ji = −C_ij (and
    // C_jj = 0). Base columns are left out: C's ṗ columns are not those of C'.
    let constant: Vec<Vec<bool>> = (0..k.col.len())
        .map(|i| {
            (0..k.col.len())
                .map(|j| i >= base && j >= base && a.as_const(mass[i][j]).is_some())
                .collect()
        })
        .collect();
    let fixed = |i: usize, j: usize| constant[i][j];
    let nb = model.bodies.len();
    let nv = k.col.len();
    let mut qc: Vec<M3> = terms.iter().map(|t| t.0).collect();
    let mut pc: Vec<V3> = terms.iter().map(|t| t.1).collect();
    for f in (0..nb).rev() {
        for &ch in &k.children[f] {
            for r in 0..3 {
                for c in 0..3 {
                    qc[f][r][c] = a.add(qc[f][r][c], qc[ch][r][c]);
                }
            }
            pc[f] = sp::add3(a, pc[f], pc[ch]);
        }
    }
    let mut cm = vec![vec![ZERO; nv]; nv];
    for j in 0..nv {
        let b = k.col_body[j];
        let s = k.col[j];
        // H_j = Qcᵀ a_j + Pc × b_j.
        let qta = sp::mtv(a, &qc[b], s.top);
        let pxb = sp::cross(a, pc[b], s.bottom);
        let hj = sp::add3(a, qta, pxb);
        let rigid = k.children[b].is_empty()
            && model.bodies[b].parent.is_some()
            && k.support[b].last() == Some(&j)
            && k.col_dot[j] != Sv::ZERO;
        let fj = if rigid {
            // F_j = V_b ×* G_j − (H_j, 0) (module docs: a leaf's last column).
            let vg = sp::cross_force(a, k.vel[b], g[j]);
            Sv {
                top: sp::sub3(a, vg.top, hj),
                bottom: vg.bottom,
            }
        } else {
            // F_j = Ic Ṡ_j + (Qc ω_j, ω_j × Pc).
            let isd = sp::inertia_mul(a, &ic[b], k.col_dot[j]);
            let qw = sp::mv(a, &qc[b], s.top);
            let wp = sp::cross(a, s.top, pc[b]);
            Sv {
                top: sp::add3(a, isd.top, qw),
                bottom: sp::add3(a, isd.bottom, wp),
            }
        };
        let anc = k.ancestors(j);
        for &i in anc {
            cm[i][j] = if i == j && fixed(i, j) {
                ZERO
            } else {
                sp::sdot(a, k.col[i], fj)
            };
        }
        // C_ji = Ṡ_i · G_j + ω_i · H_j for strict ancestors i.
        for &i in &anc[..anc.len() - 1] {
            cm[j][i] = if fixed(i, j) {
                a.neg(cm[i][j])
            } else {
                let x = sp::sdot(a, k.col_dot[i], g[j]);
                let y = sp::dot3(a, k.col[i].top, hj);
                a.add(x, y)
            };
        }
    }
    cm
}
