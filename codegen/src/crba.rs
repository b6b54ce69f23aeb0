//! Composite-rigid-body algorithm (CRBA) for the mass matrix, traced on symbolic scalars.
//!
//! With every column S_j in one frame (see [`crate::kinematics`]),
//! `M'_ij = S_iᵀ Ic_b(j) S_j` for i ⪯ j, where `Ic_b` is the composite spatial inertia of
//! the subtree rooted at the body b carrying the deeper column j. `G_j = Ic_b(j) S_j` is formed
//! once per column (also used by [`crate::coriolis`]); each entry is one pairing with an
//! ancestor column, so M costs O(N · depth) ≤ O(N²) operations, against O(N³) for the
//! per-body sums of observer/doc/DESIGN.md §4.

use crate::expr::{Arena, Id, ZERO};
use crate::kinematics::{BodyFrames, Kinematics};
use crate::model::Model;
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
