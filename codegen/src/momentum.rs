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
//! The generator checks all of this at build time: the traced vectors against M v and Cᵀv − G
//! formed from the traced matrices ([`crate::check`]), and against the §4 trace.

use crate::expr::{Arena, Id};
use crate::kinematics::Kinematics;
use crate::model::Model;
use crate::spatial::{self as sp, Sv};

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
