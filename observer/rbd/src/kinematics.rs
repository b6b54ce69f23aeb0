//! Forward kinematics of a model's body tree, specialised for the simulator and the
//! aerodynamics: world poses and velocities of every body frame, and the generalized force of
//! a world-frame wrench (observer/doc/DESIGN.md §2, §4).
//!
//! This is deliberately small and allocation-free after construction: the rig simulator calls
//! it several times per step. It follows the conventions of observer/doc/DESIGN.md §2 and the
//! model schema: body frame = parent frame · Trans(origin) · Rot(rotation) · J₁(q₁) · J₂(q₂) …,
//! where a revolute joint rotates by q about its axis and a prismatic joint translates by q
//! along it, each axis given in the frame reached so far; `v = [ω_B (body), ṗ_B (world), θ̇]`
//! for a floating base.
//!
//! Callers that need a joint's effect on a point use [`Kinematics::joint_column`] (the motion
//! column of a coordinate) or [`Kinematics::add_point_wrench`] (the generalized force of a
//! force and moment applied at a point), which are right for both joint kinds.

use model::{Base, JointKind, Model};
use nalgebra::{Matrix3, Vector3};

/// Rotation by `angle` about the unit `axis` (Rodrigues), with the generated code's sin/cos:
/// the one rotation formula of every kinematics in the project (this layer, the numeric
/// reference, the rig's clamp).
pub fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = generated::sin_cos(angle);
    let k = skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// The skew (cross-product) matrix S(a), with S(a) b = a × b.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// R_y(angle): the rig's clamp orientation for a pitch angle (rad).
pub fn rot_y(angle: f64) -> Matrix3<f64> {
    axis_rotation(&Vector3::y(), angle)
}

/// Exponential map of so(3): exp(S(φ)).
pub fn exp_so3(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = skew(phi);
    if theta < 1e-6 {
        // Taylor series to the order that keeps the result orthogonal to ~1e-18.
        let t2 = theta * theta;
        Matrix3::identity() + k * (1.0 - t2 / 6.0) + k * k * (0.5 - t2 / 24.0)
    } else {
        let (s, c) = theta.sin_cos();
        Matrix3::identity() + k * (s / theta) + k * k * ((1.0 - c) / (theta * theta))
    }
}

/// One joint: a rotation about `axis` by the angle of coordinate `coord`, or (prismatic) a
/// translation along `axis` by it.
#[derive(Clone, Debug)]
struct KJoint {
    axis: Vector3<f64>,
    coord: usize,
    prismatic: bool,
    /// `Some((k, sign))` when the axis is exactly sign·e_k: the rotation then only mixes two
    /// columns of the frame (what every Aerobat joint is), instead of a full 3×3 product.
    elementary: Option<(usize, f64)>,
}

impl KJoint {
    fn new(axis: Vector3<f64>, coord: usize, prismatic: bool) -> Self {
        let elementary = (0..3).find_map(|k| {
            let others_zero = (0..3).all(|i| i == k || axis[i] == 0.0);
            (others_zero && axis[k].abs() == 1.0).then(|| (k, axis[k]))
        });
        KJoint {
            axis,
            coord,
            prismatic,
            elementary,
        }
    }

    /// The joint axis in the world, `r · axis`, for the frame `r` reached before this joint.
    #[inline]
    fn world_axis(&self, r: &Matrix3<f64>) -> Vector3<f64> {
        match self.elementary {
            Some((k, sign)) => r.column(k) * sign,
            None => r * self.axis,
        }
    }

    /// `r ← r · Rot(axis, angle)`.
    #[inline]
    fn rotate(&self, r: &mut Matrix3<f64>, angle: f64) {
        // The generated code's inlined sin/cos (within 1 ulp of std's, no libm call).
        let (s, c) = generated::sin_cos(angle);
        match self.elementary {
            Some((k, sign)) => {
                // Rot(e_k, θ) keeps column k; with (i, j) the next two axes cyclically,
                // col_i ← c col_i + s col_j and col_j ← c col_j − s col_i.
                let s = sign * s;
                let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                let ci = r.column(i).into_owned();
                let cj = r.column(j).into_owned();
                r.set_column(i, &(ci * c + cj * s));
                r.set_column(j, &(cj * c - ci * s));
            }
            None => *r *= axis_rotation(&self.axis, angle),
        }
    }
}

#[derive(Clone, Debug)]
struct KBody {
    parent: Option<usize>,
    origin: Vector3<f64>,
    /// The fixed rotation after `origin` (None for the identity, which then costs nothing).
    rotation: Option<Matrix3<f64>>,
    /// The body's joints in application order.
    joints: Vec<KJoint>,
    /// Coordinates of this body and all its ancestors (the joints that move it).
    chain: Vec<usize>,
}

/// The constant description of the tree, built once from a [`Model`].
#[derive(Clone, Debug)]
pub struct Kinematics {
    floating: bool,
    nj: usize,
    bodies: Vec<KBody>,
    /// Body that owns each coordinate's joint.
    coord_body: Vec<usize>,
    /// True for a prismatic coordinate.
    prismatic: Vec<bool>,
}

/// World-frame poses and velocities of every body (scratch; one per thread).
#[derive(Clone, Debug)]
pub struct Frames {
    /// R_F: body frame → world.
    pub rotation: Vec<Matrix3<f64>>,
    /// World position of each body's frame origin.
    pub origin: Vec<Vector3<f64>>,
    /// Angular velocity of each body, world frame.
    pub omega: Vec<Vector3<f64>>,
    /// Velocity of each body's frame origin, world frame.
    pub velocity: Vec<Vector3<f64>>,
    /// Each coordinate's joint axis, world frame.
    pub axis: Vec<Vector3<f64>>,
    /// World position of the joint frame's origin where each coordinate's joint acts: a point
    /// of a revolute joint's axis line (a body's joints after a prismatic one act at the slid
    /// origin, so this is not always the body's origin).
    pub joint_origin: Vec<Vector3<f64>>,
    /// R_B of the root.
    pub base_rotation: Matrix3<f64>,
    /// p_B of the root.
    pub base_position: Vector3<f64>,
}

impl Kinematics {
    /// Builds the tree description of a validated model.
    pub fn new(model: &Model) -> Self {
        let mut bodies: Vec<KBody> = Vec::with_capacity(model.bodies.len());
        let mut coord_body = vec![0; model.nj()];
        let mut prismatic = vec![false; model.nj()];
        for (i, b) in model.bodies.iter().enumerate() {
            let joints: Vec<KJoint> = b
                .joints
                .iter()
                .map(|j| {
                    let p = j.kind == JointKind::Prismatic;
                    prismatic[j.coordinate] = p;
                    KJoint::new(Vector3::from(j.axis), j.coordinate, p)
                })
                .collect();
            let mut chain = b
                .parent
                .map(|p| bodies[p].chain.clone())
                .unwrap_or_default();
            for j in &joints {
                chain.push(j.coord);
                coord_body[j.coord] = i;
            }
            let r = b.rotation;
            bodies.push(KBody {
                parent: b.parent,
                origin: Vector3::from(b.origin),
                rotation: (r != model::IDENTITY).then(|| {
                    Matrix3::new(
                        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1],
                        r[2][2],
                    )
                }),
                joints,
                chain,
            });
        }
        Kinematics {
            floating: model.base == Base::Floating,
            nj: model.nj(),
            bodies,
            coord_body,
            prismatic,
        }
    }

    /// Number of bodies.
    pub fn bodies(&self) -> usize {
        self.bodies.len()
    }

    /// Number of generalized velocities.
    pub fn nv(&self) -> usize {
        if self.floating { 6 + self.nj } else { self.nj }
    }

    /// Body owning the joint of coordinate `c`.
    pub fn coordinate_body(&self, c: usize) -> usize {
        self.coord_body[c]
    }

    /// True when coordinate `c` is a prismatic joint (a slide, in m) rather than a revolute
    /// one (an angle, in rad).
    pub fn is_prismatic(&self, c: usize) -> bool {
        self.prismatic[c]
    }

    /// True when coordinate `c` moves `body` (its joint belongs to the body or an ancestor).
    pub fn moves(&self, c: usize, body: usize) -> bool {
        self.bodies[body].chain.contains(&c)
    }

    /// Scratch frames sized for this tree.
    pub fn frames(&self) -> Frames {
        let n = self.bodies.len();
        Frames {
            rotation: vec![Matrix3::identity(); n],
            origin: vec![Vector3::zeros(); n],
            omega: vec![Vector3::zeros(); n],
            velocity: vec![Vector3::zeros(); n],
            axis: vec![Vector3::zeros(); self.nj],
            joint_origin: vec![Vector3::zeros(); self.nj],
            base_rotation: Matrix3::identity(),
            base_position: Vector3::zeros(),
        }
    }

    /// Forward kinematics. `rotation`/`position` are R_B, p_B (ignored for a fixed base);
    /// `joints` is θ and `v` the generalized velocity (length [`Kinematics::nv`]).
    pub fn update(
        &self,
        f: &mut Frames,
        rotation: &Matrix3<f64>,
        position: &Vector3<f64>,
        joints: &[f64],
        v: &[f64],
    ) {
        let (rb, pb, wb, vb, off) = if self.floating {
            let wb = rotation * Vector3::new(v[0], v[1], v[2]);
            (*rotation, *position, wb, Vector3::new(v[3], v[4], v[5]), 6)
        } else {
            (
                Matrix3::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                0,
            )
        };
        f.base_rotation = rb;
        f.base_position = pb;
        for (i, b) in self.bodies.iter().enumerate() {
            let (mut r, mut o, mut w, mut vel) = match b.parent {
                None => (rb, pb + rb * b.origin, wb, vb + wb.cross(&(rb * b.origin))),
                Some(p) => {
                    let lever = f.rotation[p] * b.origin;
                    (
                        f.rotation[p],
                        f.origin[p] + lever,
                        f.omega[p],
                        f.velocity[p] + f.omega[p].cross(&lever),
                    )
                }
            };
            if let Some(rot) = &b.rotation {
                r *= rot;
            }
            for j in &b.joints {
                let c = j.coord;
                let axis = j.world_axis(&r);
                f.axis[c] = axis;
                f.joint_origin[c] = o;
                if j.prismatic {
                    // The frame slides: its origin moves by q·axis, at ω × d + axis q̇ more.
                    let d = axis * joints[c];
                    vel += w.cross(&d) + axis * v[off + c];
                    o += d;
                } else {
                    w += axis * v[off + c];
                    j.rotate(&mut r, joints[c]);
                }
            }
            f.rotation[i] = r;
            f.origin[i] = o;
            f.omega[i] = w;
            f.velocity[i] = vel;
        }
    }

    /// World velocity of a point given in `body`'s frame (after [`Kinematics::update`]).
    pub fn point_velocity(&self, f: &Frames, body: usize, point: &Vector3<f64>) -> Vector3<f64> {
        f.velocity[body] + f.omega[body].cross(&(f.rotation[body] * point))
    }

    /// The motion column of coordinate `c` seen at the world point `point` (a point moved by
    /// `c`, after [`Kinematics::update`]): `(ω_c, u_c)`, the angular velocity and the point's
    /// world velocity per unit q̇_c. A revolute joint gives `(a, a × (x − x_c))` with `x_c` on
    /// its axis, a prismatic one `(0, a)`. The point's velocity is `Σ_c u_c q̇_c` plus the
    /// base's part, and a force F at the point with a moment n does `τ_c = u_c · F + ω_c · n`.
    pub fn joint_column(
        &self,
        f: &Frames,
        c: usize,
        point: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let a = f.axis[c];
        if self.prismatic[c] {
            (Vector3::zeros(), a)
        } else {
            (a, a.cross(&(point - f.joint_origin[c])))
        }
    }

    /// Adds to `tau` the generalized force of a wrench on `body`: `force` (world) applied at
    /// the world point `point` (moving with the body) plus `moment` (world), i.e.
    /// τ += J_xᵀ F + W_worldᵀ n, so that τ·v equals the wrench's power. Right for revolute and
    /// prismatic joints alike (see [`Kinematics::joint_column`]); allocation-free.
    pub fn add_point_wrench(
        &self,
        f: &Frames,
        body: usize,
        point: &Vector3<f64>,
        force: &Vector3<f64>,
        moment: &Vector3<f64>,
        tau: &mut [f64],
    ) {
        let off = if self.floating {
            // ω_B rows: torque about p_B in the body frame; ṗ_B rows: the force (world).
            let m_base =
                f.base_rotation.transpose() * ((point - f.base_position).cross(force) + moment);
            for k in 0..3 {
                tau[k] += m_base[k];
                tau[3 + k] += force[k];
            }
            6
        } else {
            0
        };
        for &c in &self.bodies[body].chain {
            let (w, u) = self.joint_column(f, c, point);
            tau[off + c] += u.dot(force) + w.dot(moment);
        }
    }

    /// Adds to `tau` the generalized force of a wrench on `body`: `force` (world) applied at the
    /// body's frame origin plus `moment` (world); [`Kinematics::add_point_wrench`] at that
    /// origin.
    pub fn add_wrench(
        &self,
        f: &Frames,
        body: usize,
        force: &Vector3<f64>,
        moment: &Vector3<f64>,
        tau: &mut [f64],
    ) {
        let o = f.origin[body];
        self.add_point_wrench(f, body, &o, force, moment, tau);
    }
}

/// Tolerance on max |RᵀR − I| and |det R − 1| for a rotation read from a file (a log row, a
/// `dynamics` input line): loose enough for values printed with 9+ digits, tight enough to
/// reject R = 0, R = 2I and reflections.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// A matrix that is not a rotation to [`ROTATION_TOLERANCE`], with by how much not.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "not a rotation matrix (max |RᵀR − I| = {ortho:e}, det = {det}; tolerance {tolerance:e})",
    tolerance = ROTATION_TOLERANCE
)]
pub struct RotationError {
    /// max |RᵀR − I|.
    pub ortho: f64,
    /// det R.
    pub det: f64,
}

/// Checks that `r` is a rotation to [`ROTATION_TOLERANCE`]; the error says by how much not.
pub fn check_rotation(r: &Matrix3<f64>) -> Result<(), RotationError> {
    let ortho = (r.transpose() * r - Matrix3::identity()).amax();
    let det = r.determinant();
    if ortho > ROTATION_TOLERANCE || (det - 1.0).abs() > ROTATION_TOLERANCE || !ortho.is_finite() {
        return Err(RotationError { ortho, det });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_orthogonal_and_matches_rodrigues() {
        let phi = Vector3::new(0.3, -1.2, 0.7);
        let r = exp_so3(&phi);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        let r2 = axis_rotation(&phi.normalize(), phi.norm());
        assert!((r - r2).norm() < 1e-14);
        let small = Vector3::new(1e-8, 2e-8, -3e-9);
        assert!((exp_so3(&small) - axis_rotation(&small.normalize(), small.norm())).norm() < 1e-15);
    }

    #[test]
    fn joint_rotation_matches_rodrigues() {
        let r0 = axis_rotation(&Vector3::new(0.2, 0.9, -0.4).normalize(), 1.1);
        let axes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
            Vector3::new(0.6, 0.0, 0.8),
        ];
        for (n, a) in axes.iter().enumerate() {
            let j = KJoint::new(*a, 0, false);
            assert_eq!(j.elementary.is_some(), n < 6);
            for angle in [-2.7, -0.3, 0.0, 0.8, 3.0] {
                let mut r = r0;
                j.rotate(&mut r, angle);
                let expect = r0 * axis_rotation(a, angle);
                assert!((r - expect).norm() < 1e-15, "axis {a:?}, angle {angle}");
                assert!((j.world_axis(&r0) - r0 * a).norm() < 1e-16);
            }
        }
    }
}
