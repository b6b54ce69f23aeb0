//! Independent numeric rigid-body dynamics, evaluated at run time from a parsed [`Model`].
//!
//! This is the project's check on the generator (observer/doc/DESIGN.md §9) and the "interpreted" engine behind
//! `aerobat dynamics --model-file`. It shares no code with the symbolic derivation in `codegen`:
//! it uses spatial algebra (Featherstone) evaluated with `f64` and nalgebra.
//!
//! # Formulation
//!
//! All spatial vectors are expressed in a frame with world axes whose origin is a *fixed* point
//! that coincides, at the current instant, with the root frame origin p_B. This frame is inertial
//! (it does not move; it only happens to sit at p_B now), so the textbook world-frame equations
//! hold unchanged, while positions stay small numbers (no cancellation for a large p_B). Because
//! every quantity lives in one frame, rigidly attached bodies share spatial velocity and
//! acceleration vectors and no spatial transforms are needed.
//!
//! - A body with k joints is a chain of k elementary joints (massless intermediate links)
//!   after its fixed origin offset and rotation; the body's inertia sits after the last one. A
//!   body without joints is welded to its parent (kept as a body here: the generator merges it,
//!   this reference does not, so the two are independent on that point too).
//! - Each velocity coordinate k has a motion-subspace column S_k = [s_ω; s_v] (a twist about the
//!   frame origin). For a revolute joint with world axis ω̂ through the point x where the joint
//!   acts: S = [ω̂; x × ω̂]; for a prismatic joint along â: S = [0; â]. For the floating base (v = [ω_B body, ṗ_B world, θ̇], observer/doc/DESIGN.md §2): the
//!   angular columns are [R_B e_i; 0] and the linear columns [0; e_i].
//! - Ṡ_k = V_k × S_k (V_k the spatial velocity of the link carrying joint k) for body-attached
//!   columns; the base's linear columns are fixed in the world, so their Ṡ is 0.
//! - **RNEA**: V_b = V_parent + Σ S q̇, A_b = A_parent + Σ (S q̈ + Ṡ q̇) with A_root offset by
//!   [0; g e3] for gravity; f_b = I_b A_b + V_b ×* I_b V_b; forces summed up the tree; τ_k = S_kᵀ f.
//! - **CRBA**: M_ij = S_iᵀ Ic_b S_j with Ic_b the composite inertia of the subtree of the body
//!   carrying the deeper of the two joints.
//! - **Coriolis matrix**: observer/doc/DESIGN.md §4's formula
//!   C = Σ_F m_F J_Fᵀ J̇_F + W_Fᵀ (I_F Ẇ_F − S(I_F ω_F) W_F), with J̇ and Ẇ analytic:
//!   J̇_k = ṡ_v + ṡ_ω × x + s_ω × ẋ and Ẇ_k = R_Fᵀ ṡ_ω − ω_F × W_k, so Ṁ = C + Cᵀ exactly.
//!
//! # Usage (Pinocchio-style split)
//!
//! [`Reference`] holds the constant model description; [`Data`] is per-caller scratch created once
//! with [`Data::new`] so that repeated calls do not allocate. Every `*_into` method and all
//! kinematics and Jacobian methods are allocation-free; the methods returning a fresh
//! `DMatrix`/`DVector` allocate only their result.
//!
//! Kinematics: call [`Reference::forward_kinematics`] (or [`Reference::forward_kinematics_position`])
//! first; then [`Reference::body_rotation`], [`Reference::body_position`],
//! [`Reference::body_velocity_world`], [`Reference::body_angular_velocity_world`],
//! [`Reference::point_position_world`], [`Reference::point_velocity_world`],
//! [`Reference::point_jacobian`] (ṗ_x = J v, world frame, τ = Jᵀ f) and
//! [`Reference::angular_jacobian_body`] (ω_F in F's frame = W v, τ = Wᵀ n) read the result.

use model::{Base, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

#[cfg(test)]
mod tests;

/// A configuration q = (R_B, p_B, θ). For a fixed base `rotation` and `position` are ignored.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// R_B: maps root-body-frame vectors to the world frame.
    pub rotation: Matrix3<f64>,
    /// p_B: world position of the root body's frame origin.
    pub position: Vector3<f64>,
    /// θ: joint angles in the model's coordinate order.
    pub joints: DVector<f64>,
}

impl State {
    /// The configuration with R_B = I, p_B = 0 and the given joint angles.
    pub fn from_joints(joints: DVector<f64>) -> Self {
        State {
            rotation: Matrix3::identity(),
            position: Vector3::zeros(),
            joints,
        }
    }

    /// The zero configuration of a model (R_B = I, p_B = 0, θ = 0).
    pub fn zero(model: &Model) -> Self {
        Self::from_joints(DVector::zeros(model.nj()))
    }
}

/// One elementary joint, flattened from the model.
#[derive(Clone, Debug)]
struct JointInfo {
    /// Index of the angle (or slide) in θ.
    coordinate: usize,
    /// A translation along the axis rather than a rotation about it.
    prismatic: bool,
    /// Index in v.
    vidx: usize,
}

/// Constant per-body description.
#[derive(Clone, Debug)]
struct BodyInfo {
    parent: Option<usize>,
    joints: Vec<JointInfo>,
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    /// Velocity indices that move this body: the base's, its ancestors' joints', its own.
    support: Vec<usize>,
    /// Children, for the backward passes.
    children: Vec<usize>,
}

/// Spatial inertia about the frame origin: mass, first moment h = m c, rotational inertia.
#[derive(Clone, Copy, Debug)]
struct SpatialInertia {
    m: f64,
    h: Vector3<f64>,
    i: Matrix3<f64>,
}

impl SpatialInertia {
    const ZERO: SpatialInertia = SpatialInertia {
        m: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// I·[ω; v] = [Ī ω + h × v; m v − h × ω].
    fn mul(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (self.i * w + self.h.cross(v), v * self.m - self.h.cross(w))
    }

    fn add(&mut self, o: &SpatialInertia) {
        self.m += o.m;
        self.h += o.h;
        self.i += o.i;
    }
}

/// The numeric reference for one model: constants only, shareable between threads.
#[derive(Clone, Debug)]
pub struct Reference {
    model: Model,
    /// The shared kinematics layer (poses, velocities, joint axes).
    kin: crate::kinematics::Kinematics,
    bodies: Vec<BodyInfo>,
    floating: bool,
    nv: usize,
    gravity: f64,
}

/// Per-call scratch of a [`Reference`]: kinematics results and work buffers.
#[derive(Clone, Debug)]
pub struct Data {
    frames: crate::kinematics::Frames,
    base_position: Vector3<f64>,
    // Per body, world axes, positions relative to p_B.
    rot: Vec<Matrix3<f64>>,
    pos: Vec<Vector3<f64>>,
    omega: Vec<Vector3<f64>>,
    vel: Vec<Vector3<f64>>,
    acc_w: Vec<Vector3<f64>>,
    acc_v: Vec<Vector3<f64>>,
    f_n: Vec<Vector3<f64>>,
    f_f: Vec<Vector3<f64>>,
    inertia: Vec<SpatialInertia>,
    composite: Vec<SpatialInertia>,
    // Per velocity coordinate: S and Ṡ columns.
    s_w: Vec<Vector3<f64>>,
    s_v: Vec<Vector3<f64>>,
    sd_w: Vec<Vector3<f64>>,
    sd_v: Vec<Vector3<f64>>,
    // Work buffers.
    zero: DVector<f64>,
    work: DVector<f64>,
    chol: DMatrix<f64>,
    jac: Vec<Vector3<f64>>,
    jacd: Vec<Vector3<f64>>,
    wj: Vec<Vector3<f64>>,
    wjd: Vec<Vector3<f64>>,
}

impl Data {
    /// Scratch sized for `r`'s model.
    pub fn new(r: &Reference) -> Self {
        let nb = r.bodies.len();
        let nv = r.nv;
        let z3 = Vector3::zeros();
        Data {
            frames: r.kin.frames(),
            base_position: z3,
            rot: vec![Matrix3::identity(); nb],
            pos: vec![z3; nb],
            omega: vec![z3; nb],
            vel: vec![z3; nb],
            acc_w: vec![z3; nb],
            acc_v: vec![z3; nb],
            f_n: vec![z3; nb],
            f_f: vec![z3; nb],
            inertia: vec![SpatialInertia::ZERO; nb],
            composite: vec![SpatialInertia::ZERO; nb],
            s_w: vec![z3; nv],
            s_v: vec![z3; nv],
            sd_w: vec![z3; nv],
            sd_v: vec![z3; nv],
            zero: DVector::zeros(nv),
            work: DVector::zeros(nv),
            chol: DMatrix::zeros(nv, nv),
            jac: vec![z3; nv],
            jacd: vec![z3; nv],
            wj: vec![z3; nv],
            wjd: vec![z3; nv],
        }
    }
}

/// Errors of [`Reference::forward_dynamics_into`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DynamicsError {
    /// The mass matrix was not positive definite at this configuration (numerically).
    #[error("mass matrix is not positive definite")]
    SingularMassMatrix,
}

impl Reference {
    /// Builds the constant description of `model`.
    pub fn new(model: &Model) -> Self {
        let floating = model.base == Base::Floating;
        let mut bodies: Vec<BodyInfo> = Vec::with_capacity(model.bodies.len());
        for (b, body) in model.bodies.iter().enumerate() {
            let joints: Vec<JointInfo> = body
                .joints
                .iter()
                .map(|j| JointInfo {
                    coordinate: j.coordinate,
                    prismatic: j.kind == model::JointKind::Prismatic,
                    vidx: model.velocity_index(j.coordinate),
                })
                .collect();
            let mut support = match body.parent {
                Some(p) => bodies[p].support.clone(),
                None if floating => (0..6).collect(),
                None => Vec::new(),
            };
            support.extend(joints.iter().map(|j| j.vidx));
            if let Some(p) = body.parent {
                bodies[p].children.push(b);
            }
            let i = body.inertia;
            bodies.push(BodyInfo {
                parent: body.parent,
                joints,
                mass: body.mass,
                com: Vector3::from(body.com),
                inertia: Matrix3::new(
                    i[0][0], i[0][1], i[0][2], i[1][0], i[1][1], i[1][2], i[2][0], i[2][1], i[2][2],
                ),
                support,
                children: Vec::new(),
            });
        }
        Reference {
            model: model.clone(),
            kin: crate::kinematics::Kinematics::new(model),
            bodies,
            floating,
            nv: model.nv(),
            gravity: model.gravity,
        }
    }

    /// The model this reference evaluates.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Number of generalized velocities.
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// Number of bodies (indices as in `model().bodies`).
    pub fn num_bodies(&self) -> usize {
        self.bodies.len()
    }

    /// True when the root body has mass that the dynamics sees (floating base).
    fn body_counts(&self, b: usize) -> bool {
        self.floating || b != 0
    }

    /// Position-level kinematics: per-body world placement, motion subspace columns S and the
    /// per-body world-frame spatial inertias. Allocation-free.
    pub fn forward_kinematics_position(&self, d: &mut Data, q: &State) {
        self.kinematics(d, q, None);
    }

    /// Full kinematics: placements, S, and with the velocity v the per-body angular velocity and
    /// origin velocity (world frame) and the Ṡ columns. Allocation-free.
    pub fn forward_kinematics(&self, d: &mut Data, q: &State, v: &DVector<f64>) {
        self.kinematics(d, q, Some(v));
    }

    fn kinematics(&self, d: &mut Data, q: &State, v: Option<&DVector<f64>>) {
        let z3 = Vector3::zeros();
        // Poses, velocities and world joint axes come from the one kinematics layer, placed
        // about p_B (position zero): exactly this module's frame.
        let vs = match v {
            Some(v) => v.as_slice(),
            None => d.zero.as_slice(),
        };
        self.kin
            .update(&mut d.frames, &q.rotation, &z3, q.joints.as_slice(), vs);
        if self.floating {
            d.base_position = q.position;
            let r = q.rotation;
            for i in 0..3 {
                d.s_w[i] = r.column(i).into_owned();
                d.s_v[i] = z3;
                d.s_w[3 + i] = z3;
                d.s_v[3 + i] = Vector3::ith(i, 1.0);
            }
            if let Some(v) = v {
                let w = r * Vector3::new(v[0], v[1], v[2]);
                let pd = Vector3::new(v[3], v[4], v[5]);
                for i in 0..3 {
                    // Body-attached axis through p_B: Ṡ = V × S with V = [w; ṗ].
                    d.sd_w[i] = w.cross(&d.s_w[i]);
                    d.sd_v[i] = pd.cross(&d.s_w[i]);
                    d.sd_w[3 + i] = z3;
                    d.sd_v[3 + i] = z3;
                }
            }
        } else {
            d.base_position = z3;
        }
        for (b, body) in self.bodies.iter().enumerate() {
            let f = &d.frames;
            let (rot, pos, vel) = (f.rotation[b], f.origin[b], f.velocity[b]);
            // Spatial velocity (ω, velocity of the point at the frame origin) before each of
            // the body's joints, starting from the parent's.
            let q = body.parent.unwrap_or(b);
            let mut vw = f.omega[q];
            let mut vv = f.velocity[q] - vw.cross(&f.origin[q]);
            for j in &body.joints {
                let axis_w = f.axis[j.coordinate];
                let k = j.vidx;
                if j.prismatic {
                    // A slide along the world axis: S = [0; â].
                    d.s_w[k] = z3;
                    d.s_v[k] = axis_w;
                } else {
                    // A line through the joint frame's origin x_j: S = [â; x_j × â].
                    d.s_w[k] = axis_w;
                    d.s_v[k] = f.joint_origin[j.coordinate].cross(&axis_w);
                }
                if let Some(v) = v {
                    // Ṡ = V × S with V the link's velocity before the joint (S × S = 0, so
                    // either side works).
                    d.sd_w[k] = vw.cross(&d.s_w[k]);
                    d.sd_v[k] = vw.cross(&d.s_v[k]) + vv.cross(&d.s_w[k]);
                    vw += d.s_w[k] * v[k];
                    vv += d.s_v[k] * v[k];
                }
            }
            d.rot[b] = rot;
            d.pos[b] = pos;
            d.omega[b] = f.omega[b];
            d.vel[b] = vel;
            let c = pos + rot * body.com;
            let h = c * body.mass;
            d.inertia[b] = if self.body_counts(b) {
                SpatialInertia {
                    m: body.mass,
                    h,
                    i: rot * body.inertia * rot.transpose() + Matrix3::identity() * h.dot(&c)
                        - h * c.transpose(),
                }
            } else {
                SpatialInertia::ZERO
            };
        }
    }

    /// World rotation R_F of body `body` (body frame → world). After forward kinematics.
    pub fn body_rotation(&self, d: &Data, body: usize) -> Matrix3<f64> {
        d.rot[body]
    }

    /// World position of body `body`'s frame origin. After forward kinematics.
    pub fn body_position(&self, d: &Data, body: usize) -> Vector3<f64> {
        d.base_position + d.pos[body]
    }

    /// World velocity of body `body`'s frame origin. After [`Reference::forward_kinematics`].
    pub fn body_velocity_world(&self, d: &Data, body: usize) -> Vector3<f64> {
        d.vel[body]
    }

    /// Angular velocity of body `body`, world frame. After [`Reference::forward_kinematics`].
    pub fn body_angular_velocity_world(&self, d: &Data, body: usize) -> Vector3<f64> {
        d.omega[body]
    }

    /// Angular velocity of body `body` in its own frame. After [`Reference::forward_kinematics`].
    pub fn body_angular_velocity_body(&self, d: &Data, body: usize) -> Vector3<f64> {
        d.rot[body].transpose() * d.omega[body]
    }

    /// World position of a point fixed in `body` (given in the body's frame).
    pub fn point_position_world(
        &self,
        d: &Data,
        body: usize,
        point: &Vector3<f64>,
    ) -> Vector3<f64> {
        d.base_position + d.pos[body] + d.rot[body] * point
    }

    /// World velocity of a point fixed in `body`. After [`Reference::forward_kinematics`].
    pub fn point_velocity_world(
        &self,
        d: &Data,
        body: usize,
        point: &Vector3<f64>,
    ) -> Vector3<f64> {
        d.vel[body] + d.omega[body].cross(&(d.rot[body] * point))
    }

    /// Point Jacobian (3 × nv, world frame) of a point fixed in `body`: ṗ_x = J v, τ = Jᵀ f.
    /// Overwrites all of `out`. Needs only position kinematics. Allocation-free.
    ///
    /// # Panics
    /// If `out` is not 3 × nv (a programming error, never user input).
    pub fn point_jacobian(
        &self,
        d: &Data,
        body: usize,
        point: &Vector3<f64>,
        out: &mut DMatrix<f64>,
    ) {
        assert_eq!(
            out.shape(),
            (3, self.nv),
            "point_jacobian: out must be 3 x nv"
        );
        out.fill(0.0);
        let x = d.pos[body] + d.rot[body] * point;
        for &k in &self.bodies[body].support {
            let col = d.s_v[k] + d.s_w[k].cross(&x);
            out.fixed_view_mut::<3, 1>(0, k).copy_from(&col);
        }
    }

    /// Angular Jacobian in the body's own frame (3 × nv): ω_F = W v, τ = Wᵀ n for a torque n in
    /// F's frame. Overwrites all of `out`. Needs only position kinematics. Allocation-free.
    ///
    /// # Panics
    /// If `out` is not 3 × nv.
    pub fn angular_jacobian_body(&self, d: &Data, body: usize, out: &mut DMatrix<f64>) {
        assert_eq!(
            out.shape(),
            (3, self.nv),
            "angular_jacobian_body: out must be 3 x nv"
        );
        out.fill(0.0);
        let rt = d.rot[body].transpose();
        for &k in &self.bodies[body].support {
            let col = rt * d.s_w[k];
            out.fixed_view_mut::<3, 1>(0, k).copy_from(&col);
        }
    }

    /// Mass matrix M(q) by the composite-rigid-body algorithm, into `out` (nv × nv).
    pub fn mass_matrix_into(&self, d: &mut Data, q: &State, out: &mut DMatrix<f64>) {
        self.kinematics(d, q, None);
        self.crba_from_kinematics(d, out);
    }

    fn crba_from_kinematics(&self, d: &mut Data, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        for b in (0..self.bodies.len()).rev() {
            let mut ic = d.inertia[b];
            for &c in &self.bodies[b].children {
                ic.add(&d.composite[c]);
            }
            d.composite[b] = ic;
        }
        for (b, body) in self.bodies.iter().enumerate() {
            let own: &[usize] = if body.parent.is_none() {
                &body.support // the base's six coordinates (empty when fixed)
            } else {
                &body.support[body.support.len() - body.joints.len()..]
            };
            let ic = &d.composite[b];
            for &j in own {
                let (n, f) = ic.mul(&d.s_w[j], &d.s_v[j]);
                for &i in &body.support {
                    let mij = d.s_w[i].dot(&n) + d.s_v[i].dot(&f);
                    out[(i, j)] = mij;
                    out[(j, i)] = mij;
                }
            }
        }
    }

    /// Mass matrix M(q) (CRBA). Allocates the result only.
    pub fn mass_matrix(&self, d: &mut Data, q: &State) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.nv, self.nv);
        self.mass_matrix_into(d, q, &mut m);
        m
    }

    /// Inverse dynamics τ = M(q) a + C(q, v) v + G(q) by recursive Newton–Euler, into `out`.
    pub fn rnea_into(
        &self,
        d: &mut Data,
        q: &State,
        v: &DVector<f64>,
        a: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        self.kinematics(d, q, Some(v));
        self.rnea_from_kinematics(d, v, a, out);
    }

    fn rnea_from_kinematics(
        &self,
        d: &mut Data,
        v: &DVector<f64>,
        a: &DVector<f64>,
        out: &mut DVector<f64>,
    ) {
        let ge3 = Vector3::new(0.0, 0.0, self.gravity);
        for (b, body) in self.bodies.iter().enumerate() {
            let (mut aw, mut av) = match body.parent {
                Some(p) => (d.acc_w[p], d.acc_v[p]),
                None => {
                    // Gravity as a fictitious upward acceleration of the root.
                    let (mut aw, mut av) = (Vector3::zeros(), ge3);
                    if self.floating {
                        for k in 0..6 {
                            aw += d.s_w[k] * a[k] + d.sd_w[k] * v[k];
                            av += d.s_v[k] * a[k] + d.sd_v[k] * v[k];
                        }
                    }
                    (aw, av)
                }
            };
            for j in &body.joints {
                let k = j.vidx;
                aw += d.s_w[k] * a[k] + d.sd_w[k] * v[k];
                av += d.s_v[k] * a[k] + d.sd_v[k] * v[k];
            }
            d.acc_w[b] = aw;
            d.acc_v[b] = av;
            // Spatial velocity [Ω; v_O] about the frame origin.
            let w = d.omega[b];
            let lin = d.vel[b] - w.cross(&d.pos[b]);
            let ine = &d.inertia[b];
            let (n_a, f_a) = ine.mul(&aw, &av);
            let (hn, hf) = ine.mul(&w, &lin);
            // V ×* (I V) = [ω × n + v × f; ω × f].
            d.f_n[b] = n_a + w.cross(&hn) + lin.cross(&hf);
            d.f_f[b] = f_a + w.cross(&hf);
        }
        for b in (0..self.bodies.len()).rev() {
            let body = &self.bodies[b];
            let (n, f) = (d.f_n[b], d.f_f[b]);
            for j in &body.joints {
                out[j.vidx] = d.s_w[j.vidx].dot(&n) + d.s_v[j.vidx].dot(&f);
            }
            match body.parent {
                Some(p) => {
                    d.f_n[p] += n;
                    d.f_f[p] += f;
                }
                None if self.floating => {
                    for k in 0..6 {
                        out[k] = d.s_w[k].dot(&n) + d.s_v[k].dot(&f);
                    }
                }
                None => {}
            }
        }
    }

    /// Inverse dynamics τ = M a + C v + G (RNEA). Allocates the result only.
    pub fn rnea(
        &self,
        d: &mut Data,
        q: &State,
        v: &DVector<f64>,
        a: &DVector<f64>,
    ) -> DVector<f64> {
        let mut out = DVector::zeros(self.nv);
        self.rnea_into(d, q, v, a, &mut out);
        out
    }

    /// Bias forces C(q, v) v + G(q) = RNEA(q, v, 0), into `out`.
    pub fn bias_into(&self, d: &mut Data, q: &State, v: &DVector<f64>, out: &mut DVector<f64>) {
        let zero = std::mem::take(&mut d.zero);
        self.rnea_into(d, q, v, &zero, out);
        d.zero = zero;
    }

    /// Bias forces C(q, v) v + G(q). Allocates the result only.
    pub fn bias(&self, d: &mut Data, q: &State, v: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.nv);
        self.bias_into(d, q, v, &mut out);
        out
    }

    /// Generalized gravity G(q) = RNEA(q, 0, 0), into `out`.
    pub fn gravity_into(&self, d: &mut Data, q: &State, out: &mut DVector<f64>) {
        let zero = std::mem::take(&mut d.zero);
        self.rnea_into(d, q, &zero, &zero, out);
        d.zero = zero;
    }

    /// Generalized gravity G(q). Allocates the result only.
    pub fn gravity(&self, d: &mut Data, q: &State) -> DVector<f64> {
        let mut out = DVector::zeros(self.nv);
        self.gravity_into(d, q, &mut out);
        out
    }

    /// Coriolis matrix C(q, v) by observer/doc/DESIGN.md §4's formula (Ṁ = C + Cᵀ exactly), into `out`.
    pub fn coriolis_matrix_into(
        &self,
        d: &mut Data,
        q: &State,
        v: &DVector<f64>,
        out: &mut DMatrix<f64>,
    ) {
        self.kinematics(d, q, Some(v));
        out.fill(0.0);
        for (b, body) in self.bodies.iter().enumerate() {
            if !self.body_counts(b) {
                continue;
            }
            let r = d.rot[b];
            let rt = r.transpose();
            let arm = r * body.com;
            let x = d.pos[b] + arm;
            let xd = d.vel[b] + d.omega[b].cross(&arm);
            let wb = rt * d.omega[b];
            let iw = body.inertia * wb;
            for (n, &k) in body.support.iter().enumerate() {
                d.jac[n] = d.s_v[k] + d.s_w[k].cross(&x);
                d.jacd[n] = d.sd_v[k] + d.sd_w[k].cross(&x) + d.s_w[k].cross(&xd);
                let wk = rt * d.s_w[k];
                d.wjd[n] = rt * d.sd_w[k] - wb.cross(&wk);
                d.wj[n] = wk;
            }
            let s = body.support.len();
            for nk in 0..s {
                // I Ẇ_k − S(I ω) W_k, shared by every row i.
                let t = body.inertia * d.wjd[nk] - iw.cross(&d.wj[nk]);
                let col = body.support[nk];
                for ni in 0..s {
                    let row = body.support[ni];
                    out[(row, col)] += body.mass * d.jac[ni].dot(&d.jacd[nk]) + d.wj[ni].dot(&t);
                }
            }
        }
    }

    /// Coriolis matrix C(q, v) (observer/doc/DESIGN.md §4). Allocates the result only.
    pub fn coriolis_matrix(&self, d: &mut Data, q: &State, v: &DVector<f64>) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(self.nv, self.nv);
        self.coriolis_matrix_into(d, q, v, &mut out);
        out
    }

    /// Forward dynamics v̇ = M⁻¹ (τ − C v − G), into `out`; allocation-free (Cholesky in `d`).
    pub fn forward_dynamics_into(
        &self,
        d: &mut Data,
        q: &State,
        v: &DVector<f64>,
        tau: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<(), DynamicsError> {
        let mut chol = std::mem::take(&mut d.chol);
        let mut bias = std::mem::take(&mut d.work);
        self.kinematics(d, q, Some(v));
        self.crba_from_kinematics(d, &mut chol);
        let zero = std::mem::take(&mut d.zero);
        self.rnea_from_kinematics(d, v, &zero, &mut bias);
        d.zero = zero;
        out.copy_from(tau);
        *out -= &bias;
        let ok = cholesky_solve_in_place(&mut chol, out);
        d.chol = chol;
        d.work = bias;
        if ok {
            Ok(())
        } else {
            Err(DynamicsError::SingularMassMatrix)
        }
    }

    /// Forward dynamics v̇ = M⁻¹ (τ − C v − G). Allocates the result only.
    pub fn forward_dynamics(
        &self,
        d: &mut Data,
        q: &State,
        v: &DVector<f64>,
        tau: &DVector<f64>,
    ) -> Result<DVector<f64>, DynamicsError> {
        let mut out = DVector::zeros(self.nv);
        self.forward_dynamics_into(d, q, v, tau, &mut out)?;
        Ok(out)
    }

    /// Generalized momentum M(q) v, into `out`.
    pub fn momentum_into(&self, d: &mut Data, q: &State, v: &DVector<f64>, out: &mut DVector<f64>) {
        let mut m = std::mem::take(&mut d.chol);
        self.mass_matrix_into(d, q, &mut m);
        m.mul_to(v, out);
        d.chol = m;
    }

    /// Kinetic energy ½ Σ (m |ẋ_c|² + ω_Fᵀ I_F ω_F), from the body velocities (not from M).
    pub fn kinetic_energy(&self, d: &mut Data, q: &State, v: &DVector<f64>) -> f64 {
        self.kinematics(d, q, Some(v));
        let mut t = 0.0;
        for (b, body) in self.bodies.iter().enumerate() {
            if !self.body_counts(b) {
                continue;
            }
            let arm = d.rot[b] * body.com;
            let xd = d.vel[b] + d.omega[b].cross(&arm);
            let wb = d.rot[b].transpose() * d.omega[b];
            t += 0.5 * (body.mass * xd.norm_squared() + wb.dot(&(body.inertia * wb)));
        }
        t
    }

    /// Potential energy Σ m g z_c (world height of each centre of mass).
    pub fn potential_energy(&self, d: &mut Data, q: &State) -> f64 {
        self.kinematics(d, q, None);
        let mut u = 0.0;
        for (b, body) in self.bodies.iter().enumerate() {
            if !self.body_counts(b) {
                continue;
            }
            let z = d.base_position[2] + d.pos[b][2] + (d.rot[b] * body.com)[2];
            u += body.mass * self.gravity * z;
        }
        u
    }
}

/// Solves `a x = b` for symmetric positive definite `a` in place (a is overwritten by its
/// Cholesky factor, b by x). Returns false when `a` is not numerically positive definite.
fn cholesky_solve_in_place(a: &mut DMatrix<f64>, b: &mut DVector<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut s = a[(j, j)];
        for k in 0..j {
            s -= a[(j, k)] * a[(j, k)];
        }
        // Written so that NaN also fails.
        if s.is_nan() || s <= 0.0 || !s.is_finite() {
            return false;
        }
        let l = s.sqrt();
        a[(j, j)] = l;
        for i in j + 1..n {
            let mut t = a[(i, j)];
            for k in 0..j {
                t -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = t / l;
        }
    }
    for i in 0..n {
        let mut t = b[i];
        for k in 0..i {
            t -= a[(i, k)] * b[k];
        }
        b[i] = t / a[(i, i)];
    }
    for i in (0..n).rev() {
        let mut t = b[i];
        for k in i + 1..n {
            t -= a[(k, i)] * b[k];
        }
        b[i] = t / a[(i, i)];
    }
    true
}
