//! Stage 2: the kinematic tree.
//!
//! A validated [`Model`] lists bodies parents-first. This stage first merges every welded
//! body (no joints: none in the file, or a `fixed` joint) into the body it is welded to
//! ([`merge_welded`]), so that it costs no recursion step, turns each body's first joint onto
//! a coordinate axis of a re-oriented body frame ([`align_axes`]), then adds what the tracer needs
//! about the topology: each body's children, its ancestor chain, and its *support*, the joint
//! coordinates that move it. Columns outside a body's support are structurally zero, so the
//! tracer never builds them.

use crate::model::{Base, IDENTITY, Model};

type Mat = [[f64; 3]; 3];

fn mat_mul(a: &Mat, b: &Mat) -> Mat {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            *o = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    out
}

fn mat_vec(a: &Mat, x: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
        a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
        a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
    ]
}

/// The rigid placement of a frame in another: `x_outer = p + R x_inner`.
#[derive(Clone, Copy)]
struct Pose {
    p: [f64; 3],
    r: Mat,
}

impl Pose {
    const IDENTITY: Pose = Pose {
        p: [0.0; 3],
        r: IDENTITY,
    };

    /// This pose followed by Trans(origin) · Rot(rotation).
    fn then(&self, origin: [f64; 3], rotation: &Mat) -> Pose {
        // An identity rotation is passed through exactly (no rounding from the product).
        let ro = mat_vec(&self.r, origin);
        Pose {
            p: [self.p[0] + ro[0], self.p[1] + ro[1], self.p[2] + ro[2]],
            r: if *rotation == IDENTITY {
                self.r
            } else if self.r == IDENTITY {
                *rotation
            } else {
                mat_mul(&self.r, rotation)
            },
        }
    }
}

/// The same dynamics with every welded body merged into the body it is welded to.
///
/// A non-root body without joints moves rigidly with its nearest ancestor that has joints (or
/// the root). Its mass, centre of mass and inertia are added to that body's, in that body's
/// frame: with member k at pose (p_k, R_k), mass m_k, CoM c_k and inertia I_k about it,
/// `m = Σ m_k`, `c = Σ m_k (p_k + R_k c_k) / m` and, by the parallel-axis theorem,
/// `I = Σ R_k I_k R_kᵀ + m_k (|d_k|² 1 − d_k d_kᵀ)` with `d_k = p_k + R_k c_k − c`. The
/// welded body's children are re-attached to that body with their origins and rotations
/// composed through the welded frames. Coordinates, their order and the body order of the
/// kept bodies are unchanged, so M, C and G are the same functions of the same (q, v). A model
/// with no welded body comes back unchanged.
///
/// M, G, C v and the momentum of the merged tree equal those of the tree as written. The §4
/// Coriolis matrix is a sum over bodies, and the merged body's term differs from its parts'
/// sum by a skew term (see [`Merged::spread`]); [`crate::coriolis`] adds it back, so C is
/// entry for entry the C of the model as written.
pub fn merge_welded(model: &Model) -> Merged {
    let n = model.bodies.len();
    let welded = |i: usize| model.bodies[i].parent.is_some() && model.bodies[i].joints.is_empty();
    if !(0..n).any(welded) {
        return Merged {
            model: model.clone(),
            spread: vec![0.0; n],
        };
    }
    // For each body: the kept body it moves with, and its frame's pose in that body's frame.
    let mut keeper = vec![0usize; n];
    let mut pose = vec![Pose::IDENTITY; n];
    let mut index = vec![usize::MAX; n];
    let mut bodies = Vec::with_capacity(n);
    for (i, b) in model.bodies.iter().enumerate() {
        match b.parent {
            Some(p) if welded(i) => {
                keeper[i] = keeper[p];
                pose[i] = pose[p].then(b.origin, &b.rotation);
            }
            parent => {
                keeper[i] = i;
                let mut kept = b.clone();
                if let Some(p) = parent {
                    let placed = pose[p].then(b.origin, &b.rotation);
                    kept.parent = Some(index[keeper[p]]);
                    kept.origin = placed.p;
                    kept.rotation = placed.r;
                }
                index[i] = bodies.len();
                bodies.push(kept);
            }
        }
    }
    let mut spread = vec![0.0; bodies.len()];
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); bodies.len()];
    for i in 0..n {
        groups[index[keeper[i]]].push(i);
    }
    for ((kept, members), kappa) in bodies.iter_mut().zip(&groups).zip(spread.iter_mut()) {
        if members.len() == 1 {
            continue;
        }
        // Each member's CoM in the kept body's frame.
        let parts: Vec<(f64, [f64; 3], Mat)> = members
            .iter()
            .map(|&i| {
                let b = &model.bodies[i];
                let rc = mat_vec(&pose[i].r, b.com);
                let c = [
                    pose[i].p[0] + rc[0],
                    pose[i].p[1] + rc[1],
                    pose[i].p[2] + rc[2],
                ];
                let rot = &pose[i].r;
                let rt = [
                    [rot[0][0], rot[1][0], rot[2][0]],
                    [rot[0][1], rot[1][1], rot[2][1]],
                    [rot[0][2], rot[1][2], rot[2][2]],
                ];
                (b.mass, c, mat_mul(&mat_mul(rot, &b.inertia), &rt))
            })
            .collect();
        let m: f64 = parts.iter().map(|x| x.0).sum();
        let mut c = [0.0; 3];
        for (mk, ck, _) in &parts {
            for a in 0..3 {
                c[a] += mk * ck[a] / m;
            }
        }
        let mut inertia = [[0.0; 3]; 3];
        for (mk, ck, ik) in &parts {
            let d = [ck[0] - c[0], ck[1] - c[1], ck[2] - c[2]];
            let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            *kappa += mk * dd;
            for r in 0..3 {
                for col in 0..3 {
                    let delta = if r == col { dd } else { 0.0 };
                    inertia[r][col] += ik[r][col] + mk * (delta - d[r] * d[col]);
                }
            }
        }
        symmetrize(&mut inertia);
        kept.mass = m;
        kept.com = c;
        kept.inertia = inertia;
    }
    Merged {
        model: Model {
            bodies,
            ..model.clone()
        },
        spread,
    }
}

/// The same dynamics with every body's first joint about (or along) a principal axis of its
/// frame, by re-orienting body frames.
///
/// A body frame is `F = P · Trans(o) · R₀ · J₁(q₁) · J₂(q₂) …`. For a unit axis a₁ that is not
/// a coordinate axis, take the constant rotation Q with `Q e = a₁` for the signed coordinate
/// axis e nearest to a₁ (the smallest such rotation, about `e × a₁`). Then `Rot(a₁, q) =
/// Q Rot(e, q) Qᵀ` and `Trans(q a₁) = Q Trans(q e) Qᵀ`, and for every later joint
/// `Qᵀ Rot(a, q) = Rot(Qᵀ a, q) Qᵀ`, so `F · Q = P · Trans(o) · (R₀ Q) · J₁'(q₁) · J₂'(q₂) …`
/// with `a₁' = e` and `a_i' = Qᵀ a_i`. The new frame `F' = F Q` carries the body's constants
/// as `c' = Qᵀ c`, `I' = Qᵀ I Q`, and each child's placement as `o' = Qᵀ o`, `R₀' = Qᵀ R₀`.
/// Coordinates and bodies are unchanged and every body moves exactly as before, so M, G, the
/// momentum and the vectors are the same functions of (q, v); observer/doc/DESIGN.md §4's C is
/// too, since it is invariant under a constant rotation of a body frame
/// (`Wᵀ Q (Qᵀ I Q Qᵀ Ẇ − S(Qᵀ I ω) Qᵀ W) = Wᵀ (I Ẇ − S(I ω) W)` by `Q S(x) Qᵀ = S(Q x)`).
///
/// Why: an elementary rotation about a coordinate axis is sparse (4 products to apply), about
/// a general axis dense (9, plus forming it from sin and cos), while the fixed rotation R₀ Q
/// is numeric and folds into the constants it meets. On `urdf_quadruped` in models/ (every
/// axis unaligned, every origin rotated) this takes the fused M + C + G from 7,438 to 6,966
/// operations, G from 894 to 479 and the fused momentum + observer_vector from 3,330 to 2,470.
/// A model whose first joints all lie on coordinate axes comes back unchanged (Aerobat's code
/// is the same).
///
/// The trace runs on the aligned model and the §4 cross-check on the model as written, so the
/// build-time agreement check covers this transformation too.
pub fn align_axes(model: &Model) -> Model {
    let mut out = model.clone();
    for b in 0..out.bodies.len() {
        if out.bodies[b].parent.is_none() {
            continue;
        }
        let Some(first) = out.bodies[b].joints.first() else {
            continue;
        };
        let a = first.axis;
        if a.iter().filter(|x| **x == 0.0).count() == 2 {
            continue;
        }
        let k = (0..3)
            .max_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
            .unwrap_or(0);
        let mut e = [0.0; 3];
        e[k] = a[k].signum();
        let q = rotation_between(e, a);
        let qt = transpose(&q);
        let body = &mut out.bodies[b];
        body.rotation = if body.rotation == IDENTITY {
            q
        } else {
            mat_mul(&body.rotation, &q)
        };
        for (i, jt) in body.joints.iter_mut().enumerate() {
            jt.axis = if i == 0 { e } else { mat_vec(&qt, jt.axis) };
        }
        body.com = mat_vec(&qt, body.com);
        let mut inertia = mat_mul(&mat_mul(&qt, &body.inertia), &q);
        symmetrize(&mut inertia);
        body.inertia = inertia;
        for child in out.bodies.iter_mut().skip(b + 1) {
            if child.parent == Some(b) {
                child.origin = mat_vec(&qt, child.origin);
                child.rotation = mat_mul(&qt, &child.rotation);
            }
        }
    }
    out
}

fn transpose(m: &Mat) -> Mat {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

/// The smallest rotation taking unit vector `e` to unit vector `a` (Rodrigues about e × a;
/// e is never −a here, since e is the coordinate axis nearest to a).
fn rotation_between(e: [f64; 3], a: [f64; 3]) -> Mat {
    let w = [
        e[1] * a[2] - e[2] * a[1],
        e[2] * a[0] - e[0] * a[2],
        e[0] * a[1] - e[1] * a[0],
    ];
    let c = e[0] * a[0] + e[1] * a[1] + e[2] * a[2];
    // R = c 1 + S(w) + w wᵀ / (1 + c).
    let k = 1.0 / (1.0 + c);
    let sk = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = if i == j { c } else { 0.0 } + sk[i][j] + k * w[i] * w[j];
        }
    }
    r
}

/// A model with its welded bodies merged ([`merge_welded`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    /// The merged model: only the root and bodies with joints.
    pub model: Model,
    /// Per merged body, `κ = Σ_k m_k |d_k|²` over its parts (d_k: part k's CoM from the
    /// merged CoM); 0 for a body that absorbed nothing.
    ///
    /// Why it is needed: for parts moving rigidly with angular velocity ω, the per-body
    /// matrices Q of [`crate::coriolis`] add up to the merged body's Q plus `κ S(ω)`. With
    /// `D = Σ m_k d_k d_kᵀ`, the parts' parallel-axis inertia is `tr D 1 − D`,
    /// `Σ m_k ċ_k c_kᵀ = m ċ cᵀ + S(ω) D` and `Σ c_k · p_k = c · p` (since Σ m_k d_k = 0), so
    /// `Σ Q_k − Q = (tr D − D) S(ω) + S((tr D − D) ω) − S(ω) D = tr D S(ω)` by the identity
    /// `D S(ω) + S(ω) D = S((tr D) ω − D ω)` for a symmetric D.
    pub spread: Vec<f64>,
}

/// Topology of a model's body tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    /// Parent of each body (None for the root).
    pub parent: Vec<Option<usize>>,
    /// Children of each body, in model order.
    pub children: Vec<Vec<usize>>,
    /// Coordinates (indices into `Model::coordinates`) that move each body, root-first.
    pub support: Vec<Vec<usize>>,
    /// Depth of each body (root = 0).
    pub depth: Vec<usize>,
    /// True for a floating base.
    pub floating: bool,
    /// Number of joint coordinates.
    pub nj: usize,
    /// Number of generalized velocities.
    pub nv: usize,
}

impl Tree {
    /// Builds the tree of a validated model.
    pub fn new(model: &Model) -> Tree {
        let n = model.bodies.len();
        let parent: Vec<Option<usize>> = model.bodies.iter().map(|b| b.parent).collect();
        let mut children = vec![Vec::new(); n];
        let mut support: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut depth = vec![0; n];
        for (i, b) in model.bodies.iter().enumerate() {
            if let Some(p) = b.parent {
                children[p].push(i);
                support[i] = support[p].clone();
                depth[i] = depth[p] + 1;
            }
            support[i].extend(b.joints.iter().map(|j| j.coordinate));
        }
        Tree {
            parent,
            children,
            support,
            depth,
            floating: model.base == Base::Floating,
            nj: model.nj(),
            nv: model.nv(),
        }
    }

    /// True when two coordinates both move some common body, i.e. their
    /// mass-matrix entry can be non-zero.
    pub fn coupled(&self, a: usize, b: usize) -> bool {
        self.support
            .iter()
            .any(|s| s.contains(&a) && s.contains(&b))
    }
}

/// Makes a computed inertia exactly symmetric, as the model's inertias are (rounding in a
/// sum or a rotation leaves the two triangles a few ulps apart).
fn symmetrize(m: &mut [[f64; 3]; 3]) {
    for r in 0..3 {
        for c in 0..r {
            let x = 0.5 * (m[r][c] + m[c][r]);
            m[r][c] = x;
            m[c][r] = x;
        }
    }
}
