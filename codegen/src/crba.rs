//! Composite-rigid-body algorithm (CRBA) for the mass matrix, traced on symbolic scalars.
//!
//! With every column S_j in one frame (see [`crate::kinematics`]),
//! `M'_ij = S_iᵀ Ic_b(j) S_j` for i ⪯ j, where `Ic_b` is the composite spatial inertia of
//! the subtree rooted at the body b carrying the deeper column j. `G_j = Ic_b(j) S_j` is formed
//! once per column (also used by [`crate::coriolis`]); each entry is one pairing with an
//! ancestor column, so M costs O(N · depth) ≤ O(N²) operations, against O(N³) for the
//! per-body sums of observer/doc/DESIGN.md §4.
//!
//! The entries between two columns of one leaf body are formed again in that body's own frame
//! ([`leaf_blocks`]), where its inertia and its last column are numbers: the last column's
//! diagonal entry folds to a constant (and with it C's, see [`crate::coriolis`]), the others
//! cost a few products of the later joints' sines and cosines.

use crate::expr::{Arena, Id, ZERO};
use crate::kinematics::{self, BodyFrames, Kinematics};
use crate::model::{JointKind, Model};
use crate::spatial::{self as sp, Inertia, M3, Sv};

/// The inertia of one body in the root frame.
#[derive(Clone, Copy, Debug)]
pub struct BodyInertia {
    /// Rotational inertia about the body's centre of mass, root axes: R I Rᵀ.
    pub ic: M3,
    /// The spatial inertia about the root origin.
    pub spatial: Inertia,
}

/// Spatial inertias of every body about the root origin.
pub fn body_inertias(
    model: &Model,
    a: &mut Arena,
    k: &Kinematics,
    bf: &BodyFrames,
) -> Vec<BodyInertia> {
    model
        .bodies
        .iter()
        .enumerate()
        .map(|(f, body)| {
            let ic = sp::rotate_inertia(a, &k.rot[f], &body.inertia);
            let c = bf.com[f];
            let m = bf.mass[f];
            let h = sp::scale3(a, m, c);
            // I_O = I_c + m (|c|² 1 − c cᵀ), entry by entry from h = m c.
            let mut i = [[ZERO; 3]; 3];
            for r in 0..3 {
                for col in r..3 {
                    let x = if r == col {
                        let (p, q) = ((r + 1) % 3, (r + 2) % 3);
                        let t1 = a.mul(h[p], c[p]);
                        let t2 = a.mul(h[q], c[q]);
                        a.add(t1, t2)
                    } else {
                        let t = a.mul(h[r], c[col]);
                        a.neg(t)
                    };
                    i[r][col] = a.add(ic[r][col], x);
                }
            }
            for r in 0..3 {
                for col in 0..r {
                    i[r][col] = i[col][r];
                }
            }
            BodyInertia {
                ic,
                spatial: Inertia { m, h, i },
            }
        })
        .collect()
}

/// Composite inertias: each body's own plus its descendants' (children before parents).
pub fn composite(model: &Model, a: &mut Arena, k: &Kinematics, own: &[Inertia]) -> Vec<Inertia> {
    let mut c: Vec<Inertia> = own.to_vec();
    for f in (0..model.bodies.len()).rev() {
        for &ch in &k.children[f] {
            let sum = sp::inertia_add(a, &c[f], &c[ch]);
            c[f] = sum;
        }
    }
    c
}

/// `G_j = Ic_b(j) S_j` for every column.
pub fn column_forces(a: &mut Arena, k: &Kinematics, ic: &[Inertia]) -> Vec<Sv> {
    (0..k.col.len())
        .map(|j| sp::inertia_mul(a, &ic[k.col_body[j]], k.col[j]))
        .collect()
}

/// M' (primed velocities), nv×nv row-major; the lower triangle reuses the upper's ids.
pub fn mass_matrix(a: &mut Arena, k: &Kinematics, g: &[Sv]) -> Vec<Vec<Id>> {
    let nv = k.col.len();
    let mut m = vec![vec![ZERO; nv]; nv];
    for j in 0..nv {
        for &i in k.ancestors(j) {
            let x = sp::sdot(a, k.col[i], g[j]);
            m[i][j] = x;
            m[j][i] = x;
        }
    }
    m
}

/// Replaces M' entries between two columns of the same leaf body by their values formed in
/// that body's own frame, where its inertia and its last column are constants: the last
/// column's diagonal entry folds to a number, and the others need only the later joints'
/// rotations. A constant entry also fixes C there (see [`crate::coriolis::coriolis_matrix`]).
pub fn leaf_blocks(model: &Model, a: &mut Arena, theta: &[Id], k: &Kinematics, m: &mut [Vec<Id>]) {
    let base = k.col.len() - model.nj();
    for (f, body) in model.bodies.iter().enumerate() {
        if body.parent.is_none() || !k.children[f].is_empty() {
            continue;
        }
        // Each joint's column carried through the later joints into the body frame (all of a
        // body's joints act at its frame's origin).
        let mut cols: Vec<Sv> = Vec::with_capacity(body.joints.len());
        for (i, jt) in body.joints.iter().enumerate() {
            let mut s = kinematics::local_column(a, jt);
            for later in &body.joints[i + 1..] {
                let e = match later.kind {
                    JointKind::Revolute => {
                        let q = theta[later.coordinate];
                        let (sn, cs) = (a.sin(q), a.cos(q));
                        sp::rot(a, later.axis, sn, cs)
                    }
                    JointKind::Prismatic => sp::identity(),
                };
                s = kinematics::motion_through_joint(a, theta, later, &e, s);
            }
            cols.push(s);
        }
        for j in 0..cols.len() {
            let is = kinematics::inertia_mul_local(a, body, cols[j]);
            for i in 0..=j {
                let x = sp::sdot(a, cols[i], is);
                let ci = base + body.joints[i].coordinate;
                let cj = base + body.joints[j].coordinate;
                m[ci][cj] = x;
                m[cj][ci] = x;
            }
        }
    }
}
