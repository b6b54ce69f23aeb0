//! Small 3×3 helpers shared by the importer and the exporters (row-major `[[f64; 3]; 3]`, the
//! layout of `model::Body::rotation`).

// Index loops read as the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// `a · b`.
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    out
}

/// `aᵀ`.
pub fn transpose(a: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = a[c][r];
        }
    }
    out
}

/// `a · v`.
pub fn apply(a: &Mat3, v: &[f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// `R I Rᵀ`: an inertia tensor given in a frame rotated by `r`, expressed in the outer frame.
/// The result is symmetrized so that rounding cannot make it asymmetric.
pub fn rotate_inertia(r: &Mat3, i: &Mat3) -> Mat3 {
    let mut out = mul(&mul(r, i), &transpose(r));
    for a in 0..3 {
        for b in (a + 1)..3 {
            let s = 0.5 * (out[a][b] + out[b][a]);
            out[a][b] = s;
            out[b][a] = s;
        }
    }
    out
}

/// URDF roll-pitch-yaw of a rotation matrix, the inverse of `model::rpy_matrix`
/// (`R = Rz(yaw) Ry(pitch) Rx(roll)`). At gimbal lock (pitch = ±π/2) roll is set to 0.
pub fn matrix_rpy(r: &Mat3) -> [f64; 3] {
    let sp = (-r[2][0]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    let cp = (r[2][1] * r[2][1] + r[2][2] * r[2][2]).sqrt();
    if cp > 1e-9 {
        [r[2][1].atan2(r[2][2]), pitch, r[1][0].atan2(r[0][0])]
    } else {
        [0.0, pitch, (-r[0][1]).atan2(r[1][1])]
    }
}

/// Unit quaternion `[w, x, y, z]` of a rotation matrix (Shepperd's method: divide by the
/// largest of the four candidates, so that no branch loses precision).
pub fn matrix_quaternion(r: &Mat3) -> [f64; 4] {
    let t = r[0][0] + r[1][1] + r[2][2];
    let q = if t > r[0][0].max(r[1][1]).max(r[2][2]) {
        let s = 2.0 * (1.0 + t).sqrt();
        [
            0.25 * s,
            (r[2][1] - r[1][2]) / s,
            (r[0][2] - r[2][0]) / s,
            (r[1][0] - r[0][1]) / s,
        ]
    } else if r[0][0] >= r[1][1] && r[0][0] >= r[2][2] {
        let s = 2.0 * (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt();
        [
            (r[2][1] - r[1][2]) / s,
            0.25 * s,
            (r[0][1] + r[1][0]) / s,
            (r[0][2] + r[2][0]) / s,
        ]
    } else if r[1][1] >= r[2][2] {
        let s = 2.0 * (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt();
        [
            (r[0][2] - r[2][0]) / s,
            (r[0][1] + r[1][0]) / s,
            0.25 * s,
            (r[1][2] + r[2][1]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt();
        [
            (r[1][0] - r[0][1]) / s,
            (r[0][2] + r[2][0]) / s,
            (r[1][2] + r[2][1]) / s,
            0.25 * s,
        ]
    };
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    q.map(|x| sign * x / n)
}

/// Mass, centre of mass and inertia about the centre of mass, all in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProps {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass.
    pub com: [f64; 3],
    /// Inertia about the centre of mass.
    pub inertia: Mat3,
}

impl MassProps {
    /// No mass at all.
    pub const ZERO: MassProps = MassProps {
        mass: 0.0,
        com: [0.0; 3],
        inertia: [[0.0; 3]; 3],
    };

    /// The same body seen from a frame in which this one sits at `xyz` rotated by `rot`.
    pub fn transformed(&self, xyz: &[f64; 3], rot: &Mat3) -> MassProps {
        let c = apply(rot, &self.com);
        MassProps {
            mass: self.mass,
            com: [xyz[0] + c[0], xyz[1] + c[1], xyz[2] + c[2]],
            inertia: rotate_inertia(rot, &self.inertia),
        }
    }

    /// The composite of two bodies rigidly joined (parallel-axis theorem).
    pub fn combined(&self, o: &MassProps) -> MassProps {
        let m = self.mass + o.mass;
        if m == 0.0 {
            return MassProps::ZERO;
        }
        let c: [f64; 3] =
            std::array::from_fn(|k| (self.mass * self.com[k] + o.mass * o.com[k]) / m);
        let mut inertia = [[0.0; 3]; 3];
        for p in [self, o] {
            let d: [f64; 3] = std::array::from_fn(|k| p.com[k] - c[k]);
            let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            for a in 0..3 {
                for b in 0..3 {
                    let delta = if a == b { dd } else { 0.0 };
                    inertia[a][b] += p.inertia[a][b] + p.mass * (delta - d[a] * d[b]);
                }
            }
        }
        MassProps {
            mass: m,
            com: c,
            inertia,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat3, b: &Mat3) -> bool {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .all(|(x, y)| (x - y).abs() < 1e-14)
    }

    #[test]
    fn rpy_inverts_the_model_rpy_matrix() {
        for rpy in [
            [0.3, -0.7, 2.9],
            [-3.0, 1.2, -0.1],
            [0.0, std::f64::consts::FRAC_PI_2, 0.4],
            [0.0, -std::f64::consts::FRAC_PI_2, -1.4],
        ] {
            let r = model::rpy_matrix(rpy);
            assert!(close(&model::rpy_matrix(matrix_rpy(&r)), &r), "{rpy:?}");
        }
    }

    #[test]
    fn quaternion_inverts_the_model_quaternion_matrix() {
        for rpy in [
            [0.3, -0.7, 2.9],
            [3.1, 0.1, -3.1],
            [0.0, 3.0, 0.0],
            [1.5, 0.0, 0.0],
        ] {
            let r = model::rpy_matrix(rpy);
            assert!(close(&model::quaternion_matrix(matrix_quaternion(&r)), &r));
        }
    }

    #[test]
    fn combining_two_point_masses_gives_the_dumbbell_inertia() {
        let p = |x: f64| MassProps {
            mass: 2.0,
            com: [x, 0.0, 0.0],
            inertia: [[0.0; 3]; 3],
        };
        let c = p(1.0).combined(&p(-1.0));
        assert_eq!(c.mass, 4.0);
        assert_eq!(c.com, [0.0; 3]);
        assert_eq!(
            c.inertia,
            [[0.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 4.0]]
        );
    }
}
