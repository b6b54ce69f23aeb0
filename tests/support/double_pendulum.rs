// The planar double pendulum's M, C and G in closed form: one copy of the textbook oracle that
// `codegen/tests/dynamics.rs` (against the traced expressions) and `generated/tests/agreement.rs`
// (against the compiled code) both check against. Included with `include!`, so it names no
// crate.

/// The parameters of a planar double pendulum (Spong): joints rotate about y, links lie along
/// x, gravity is −z.
struct DoublePendulum {
    /// Link masses (kg).
    m1: f64,
    m2: f64,
    /// Joint-to-CoM distances along x (m).
    lc1: f64,
    lc2: f64,
    /// Length of link 1: joint 1 to joint 2 (m).
    l1: f64,
    /// Link inertias about y at the CoM (kg m²).
    i1: f64,
    i2: f64,
    /// Gravity (m/s²).
    g: f64,
}

impl DoublePendulum {
    /// `(M, C, G)` at angles `q` and rates `qd`, with Ṁ = C + Cᵀ.
    fn closed_form(&self, q: [f64; 2], qd: [f64; 2]) -> ([[f64; 2]; 2], [[f64; 2]; 2], [f64; 2]) {
        let DoublePendulum {
            m1,
            m2,
            lc1,
            lc2,
            l1,
            i1,
            i2,
            g,
        } = *self;
        let c2 = q[1].cos();
        let m11 = m1 * lc1 * lc1 + i1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let h = -m2 * l1 * lc2 * q[1].sin();
        let c = [[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]];
        // U = m g z with z = −lc sin(angle) for a rotation about +y.
        let g1 = -(m1 * lc1 + m2 * l1) * g * q[0].cos() - m2 * g * lc2 * (q[0] + q[1]).cos();
        let g2 = -m2 * g * lc2 * (q[0] + q[1]).cos();
        ([[m11, m12], [m12, m22]], c, [g1, g2])
    }
}
