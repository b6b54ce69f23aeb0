//! Forward kinematics on symbolic scalars: the first pass of every recursive algorithm.
//!
//! Frame. [`kinematics`] expresses every spatial quantity in the root body's axes, about the
//! root's origin at the current instant (a point fixed in space that the root's origin passes
//! through now). The root's rotation R_B then never enters the recursion: it appears only when
//! the floating-base rows are rotated back at the end (see [`crate::recursive`]). CRBA and the
//! Coriolis matrix run in that frame. The vector passes (momentum, Cᵀv, C v) run instead in
//! each body's own frame ([`local`], Featherstone style), where a body's spatial inertia and
//! its joints' columns are constants: their rows are pairings of motion and force vectors, the
//! same numbers in any frame, and the root's own frame is the root frame, so both meet at the
//! floating base with the same meaning.
//!
//! Velocities. The recursion runs on the *primed* velocity `v' = [ω_B, u, θ̇]` with
//! `u = R_Bᵀ ṗ_B` (the base's linear velocity in its own axes). In this frame every velocity
//! column is a motion vector attached to a body, so its time derivative is `Ṡ = V × S` with V
//! the velocity of the body carrying it (before the column's own joint; `S × S = 0`, so either).
//!
//! Joints. Body frame = parent frame · Trans(origin) · Rot(rotation) · J₁(q₁) · J₂(q₂) … A
//! revolute joint rotates by q about its axis: its column is the line `(a, o × a)` through the
//! current origin o, and sin q, cos q are formed once (one `sin_cos` in the emitted code). A
//! prismatic joint translates by q along its axis: its column is `(0, a)` and it moves the
//! origin by q a for the joints and bodies after it. `Ṡ = V × S` holds for both. The constant
//! offset, the fixed rotation and the axes enter as numbers, so zero offsets and axis
//! components vanish in the [`crate::expr::Arena`], and an identity rotation is skipped
//! outright: a model without rotations traces to the same DAG as before they existed.

use crate::expr::{Arena, Id};
use crate::model::{self as model, JointKind, Model};
use crate::spatial::{self as sp, M3, Sv, V3};
use crate::trace::{Inputs, VarKind};

/// Input variables of the DAG, created in the same order as [`crate::trace::trace`] does (so
/// that one state vector evaluates both traces).
#[derive(Clone, Debug)]
pub struct Symbols {
    /// The arena holding every expression.
    pub arena: Arena,
    /// Meaning of each variable.
    pub vars: Vec<VarKind>,
    /// R_B (identity for a fixed base).
    pub rot: M3,
    /// Joint angles.
    pub theta: Vec<Id>,
    /// Generalized velocity v.
    pub vel: Vec<Id>,
    /// The primed velocity v' = [ω_B, R_Bᵀ ṗ_B, θ̇] (equal to v for a fixed base).
    pub vel_primed: Vec<Id>,
    /// True for a floating base.
    pub floating: bool,
}

impl Symbols {
    /// Creates the variables of a validated model.
    pub fn new(model: &Model) -> Symbols {
        let floating = model.base == crate::model::Base::Floating;
        let mut arena = Arena::new();
        let Inputs {
            rot,
            theta,
            vel,
            vars,
        } = Inputs::declare(&mut arena, model);
        let mut vel_primed = vel.clone();
        if floating {
            let u = sp::mtv(&mut arena, &rot, [vel[3], vel[4], vel[5]]);
            vel_primed[3..6].copy_from_slice(&u);
        }
        Symbols {
            arena,
            vars,
            rot,
            theta,
            vel,
            vel_primed,
            floating,
        }
    }

    /// Number of floating-base velocity columns (6 or 0).
    pub fn base_columns(&self) -> usize {
        if self.floating { 6 } else { 0 }
    }
}

/// Result of the kinematics pass (root frame, primed velocities).
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Rotation of each body frame into the root frame.
    pub rot: Vec<M3>,
    /// Origin of each body frame.
    pub origin: Vec<V3>,
    /// Spatial velocity of each body.
    pub vel: Vec<Sv>,
    /// Motion-subspace column of each velocity coordinate (length nv).
    pub col: Vec<Sv>,
    /// Its time derivative V × S.
    pub col_dot: Vec<Sv>,
    /// A point on each revolute column's axis line (the joint frame's origin when the joint
    /// acts; zero for the base columns). A prismatic column has no line; its entry is the
    /// origin before the slide.
    pub col_origin: Vec<V3>,
    /// Body carrying each column (the root for the base columns).
    pub col_body: Vec<usize>,
    /// Columns that move each body, root first (a column's ancestors precede it).
    pub support: Vec<Vec<usize>>,
    /// Children of each body.
    pub children: Vec<Vec<usize>>,
    /// The primed velocity v' (see [`Symbols::vel_primed`]).
    pub vp: Vec<Id>,
    /// Angular velocity of each body in its own frame (through the elementary rotations and
    /// the numeric fixed rotations, so cheaper than rotating the root-frame ω back).
    pub omega_local: Vec<V3>,
}

impl Kinematics {
    /// Columns i ⪯ j: j's ancestors and j itself, root first.
    pub fn ancestors(&self, j: usize) -> &[usize] {
        let s = &self.support[self.col_body[j]];
        let k = s.iter().position(|&c| c == j).unwrap_or(s.len() - 1);
        &s[..=k]
    }
}

/// Runs forward kinematics: rotations, origins, velocities and the columns S, Ṡ.
///
/// With `with_u` false the base's linear velocity u is taken as zero. M, C, G and C v + G do
/// not depend on ṗ_B (observer/doc/DESIGN.md §4's J_c and W depend on (R_B, θ) only, J̇_c, Ẇ and ω_F on
/// (ω_B, θ̇) only, and a uniform translation changes no force), so their passes run without
/// it; only the momentum and Cᵀv need it.
pub fn kinematics(model: &Model, sym: &mut Symbols, with_u: bool) -> Kinematics {
    let nb = model.bodies.len();
    let nv = model.nv();
    let base = sym.base_columns();
    let a = &mut sym.arena;
    // sin/cos of every coordinate (a prismatic one's are never used, so never emitted).
    let sin: Vec<Id> = sym.theta.iter().map(|&t| a.sin(t)).collect();
    let cos: Vec<Id> = sym.theta.iter().map(|&t| a.cos(t)).collect();
    let mut k = Kinematics {
        rot: Vec::with_capacity(nb),
        origin: Vec::with_capacity(nb),
        vel: Vec::with_capacity(nb),
        col: vec![Sv::ZERO; nv],
        col_dot: vec![Sv::ZERO; nv],
        col_origin: vec![sp::Z3; nv],
        col_body: vec![0; nv],
        support: Vec::with_capacity(nb),
        children: vec![Vec::new(); nb],
        vp: sym.vel_primed.clone(),
        omega_local: Vec::with_capacity(nb),
    };
    if !with_u && base == 6 {
        for x in &mut k.vp[3..6] {
            *x = crate::expr::ZERO;
        }
    }
    let vp = &k.vp.clone();
    for (f, body) in model.bodies.iter().enumerate() {
        let Some(p) = body.parent else {
            // Root: identity frame; the floating base's six columns are (e_i, 0) and (0, e_i).
            k.rot.push(sp::identity());
            k.origin.push(sp::Z3);
            let mut v = Sv::ZERO;
            let mut support = Vec::new();
            if base == 6 {
                v = Sv {
                    top: [vp[0], vp[1], vp[2]],
                    bottom: [vp[3], vp[4], vp[5]],
                };
                for i in 0..6 {
                    let s = if i < 3 {
                        Sv {
                            top: sp::unit(i),
                            bottom: sp::Z3,
                        }
                    } else {
                        Sv {
                            top: sp::Z3,
                            bottom: sp::unit(i - 3),
                        }
                    };
                    k.col[i] = s;
                    k.col_dot[i] = sp::cross_motion(a, v, s);
                    support.push(i);
                }
            }
            k.omega_local.push(v.top);
            k.vel.push(v);
            k.support.push(support);
            continue;
        };
        k.children[p].push(f);
        let off = sp::const3(a, body.origin);
        let off_b = sp::mv(a, &k.rot[p], off);
        let mut o = sp::add3(a, k.origin[p], off_b);
        let mut r = k.rot[p];
        let mut wl = k.omega_local[p];
        // The fixed rotation enters as numbers; the identity (every origin without rpy or a
        // quaternion) is skipped, so it costs nothing.
        if body.rotation != model::IDENTITY {
            r = sp::mnm(a, &r, &body.rotation);
            wl = sp::ntmv(a, &body.rotation, wl);
        }
        let mut v = k.vel[p];
        let mut support = k.support[p].clone();
        for jt in &body.joints {
            let c = base + jt.coordinate;
            let ax = sp::const3(a, jt.axis);
            let axis = sp::mv(a, &r, ax);
            let s = match jt.kind {
                // A line through the current origin o: (a, o × a).
                JointKind::Revolute => Sv {
                    top: axis,
                    bottom: sp::cross(a, o, axis),
                },
                // A pure translation: (0, a), wherever the origin is.
                JointKind::Prismatic => Sv {
                    top: sp::Z3,
                    bottom: axis,
                },
            };
            k.col[c] = s;
            k.col_origin[c] = o;
            k.col_dot[c] = sp::cross_motion(a, v, s);
            k.col_body[c] = f;
            let sv = sp::sscale(a, vp[c], s);
            v = sp::sadd(a, v, sv);
            match jt.kind {
                JointKind::Revolute => {
                    let e = sp::rot(a, jt.axis, sin[jt.coordinate], cos[jt.coordinate]);
                    r = sp::mm(a, &r, &e);
                    // ω in the frame after the joint: Eᵀ ω + axis θ̇ (the axis is fixed by E).
                    let wr = sp::mtv(a, &e, wl);
                    let aw = sp::scale3(a, vp[c], ax);
                    wl = sp::add3(a, wr, aw);
                }
                JointKind::Prismatic => {
                    // The frame slides by q along the axis; its axes and ω stay.
                    let d = sp::scale3(a, sym.theta[jt.coordinate], axis);
                    o = sp::add3(a, o, d);
                }
            }
            support.push(c);
        }
        k.rot.push(r);
        k.origin.push(o);
        k.omega_local.push(wl);
        k.vel.push(v);
        k.support.push(support);
    }
    k
}

/// Body-wise quantities shared by the dynamics passes.
#[derive(Clone, Debug)]
pub struct BodyFrames {
    /// Centre of mass of each body (root frame).
    pub com: Vec<V3>,
    /// Mass of each body (a constant node).
    pub mass: Vec<Id>,
}

/// Centres of mass and masses.
pub fn body_frames(model: &Model, a: &mut Arena, k: &Kinematics) -> BodyFrames {
    let mut com = Vec::with_capacity(model.bodies.len());
    let mut mass = Vec::with_capacity(model.bodies.len());
    for (f, body) in model.bodies.iter().enumerate() {
        let c = sp::const3(a, body.com);
        let cb = sp::mv(a, &k.rot[f], c);
        com.push(sp::add3(a, k.origin[f], cb));
        mass.push(a.constant(body.mass));
    }
    BodyFrames { com, mass }
}

/// Velocities in the bodies' own frames (Featherstone style), for the passes that form their
/// rows in each joint's frame ([`crate::momentum::observer_terms`], [`crate::rnea::bias_local`]).
///
/// The frame of body f is its parent's · Trans(origin) · Rot(rotation) · J₁ · J₂ …; a motion
/// vector is carried into it by `ω ← Rᵀ ω`, `v ← Rᵀ (v + ω × o)` for the fixed placement, by
/// `Eᵀ(q)` on both parts for a revolute joint and by `v ← v + ω × (q a)` for a prismatic one.
/// The offsets, fixed rotations and axes are numbers, so they fold in the arena. The root's
/// frame is the root frame of [`kinematics`].
#[derive(Clone, Debug)]
pub struct LocalKinematics {
    /// Spatial velocity of each body in its own frame.
    pub body_vel: Vec<Sv>,
    /// Velocity in the frame just after each joint of each body (the last is `body_vel`).
    pub joint_vel: Vec<Vec<Sv>>,
    /// Elementary rotation E(q) of each joint (the identity for a prismatic joint).
    pub joint_rot: Vec<Vec<M3>>,
    /// Velocity-product acceleration `Σ (V × S) q̇` added after each joint, same frames.
    pub joint_acc: Vec<Vec<Sv>>,
}

/// The constant column of a joint in its own frame: `(a, 0)` revolute, `(0, a)` prismatic.
pub fn local_column(a: &mut Arena, jt: &model::Joint) -> Sv {
    let ax = sp::const3(a, jt.axis);
    match jt.kind {
        JointKind::Revolute => Sv {
            top: ax,
            bottom: sp::Z3,
        },
        JointKind::Prismatic => Sv {
            top: sp::Z3,
            bottom: ax,
        },
    }
}

/// A motion vector of the parent's frame in the frame of a body's placement (before its joints).
fn motion_from_parent(a: &mut Arena, body: &model::Body, m: Sv) -> Sv {
    let o = sp::const3(a, body.origin);
    let wxo = sp::cross(a, m.top, o);
    let mut v = sp::add3(a, m.bottom, wxo);
    let mut w = m.top;
    if body.rotation != model::IDENTITY {
        w = sp::ntmv(a, &body.rotation, w);
        v = sp::ntmv(a, &body.rotation, v);
    }
    Sv { top: w, bottom: v }
}

/// A force vector of a body's placement frame (before its joints) in its parent's frame.
pub fn force_to_parent(a: &mut Arena, body: &model::Body, mut h: Sv) -> Sv {
    if body.rotation != model::IDENTITY {
        h = Sv {
            top: sp::nmv(a, &body.rotation, h.top),
            bottom: sp::nmv(a, &body.rotation, h.bottom),
        };
    }
    let o = sp::const3(a, body.origin);
    let oxf = sp::cross(a, o, h.bottom);
    h.top = sp::add3(a, h.top, oxf);
    h
}

/// `I V` for a body's constant spatial inertia about its own origin: `f = m (v + ω × c)`,
/// `n = I_c ω + c × f` (the same product gives I a for an acceleration).
pub fn inertia_mul_local(a: &mut Arena, body: &model::Body, m: Sv) -> Sv {
    let c = sp::const3(a, body.com);
    let wxc = sp::cross(a, m.top, c);
    let cdot = sp::add3(a, m.bottom, wxc);
    let f = cdot.map(|x| a.scale(body.mass, x));
    let iw = sp::nmv(a, &body.inertia, m.top);
    let cxf = sp::cross(a, c, f);
    Sv {
        top: sp::add3(a, iw, cxf),
        bottom: f,
    }
}

impl LocalKinematics {
    /// A force vector of the frame after joint k of body f, in the frame before that joint.
    pub fn force_through_joint(
        &self,
        a: &mut Arena,
        theta: &[Id],
        f: usize,
        k: usize,
        h: Sv,
        jt: &model::Joint,
    ) -> Sv {
        match jt.kind {
            JointKind::Revolute => {
                let e = &self.joint_rot[f][k];
                Sv {
                    top: sp::mv(a, e, h.top),
                    bottom: sp::mv(a, e, h.bottom),
                }
            }
            JointKind::Prismatic => {
                let ax = sp::const3(a, jt.axis);
                let d = sp::scale3(a, theta[jt.coordinate], ax);
                let dxf = sp::cross(a, d, h.bottom);
                Sv {
                    top: sp::add3(a, h.top, dxf),
                    bottom: h.bottom,
                }
            }
        }
    }
}

/// A motion vector of the frame before a joint in the frame after it (`e` is the joint's
/// elementary rotation, the identity for a prismatic joint).
pub fn motion_through_joint(a: &mut Arena, theta: &[Id], jt: &model::Joint, e: &M3, m: Sv) -> Sv {
    match jt.kind {
        JointKind::Revolute => Sv {
            top: sp::mtv(a, e, m.top),
            bottom: sp::mtv(a, e, m.bottom),
        },
        JointKind::Prismatic => {
            let ax = sp::const3(a, jt.axis);
            let d = sp::scale3(a, theta[jt.coordinate], ax);
            let wxd = sp::cross(a, m.top, d);
            Sv {
                top: m.top,
                bottom: sp::add3(a, m.bottom, wxd),
            }
        }
    }
}

/// Runs the body-frame velocity pass on the velocity `vp` (v', or v' with u = 0).
pub fn local(
    model: &Model,
    a: &mut Arena,
    theta: &[Id],
    vp: &[Id],
    floating: bool,
) -> LocalKinematics {
    let nb = model.bodies.len();
    let base = if floating { 6 } else { 0 };
    let mut lk = LocalKinematics {
        body_vel: Vec::with_capacity(nb),
        joint_vel: Vec::with_capacity(nb),
        joint_rot: Vec::with_capacity(nb),
        joint_acc: Vec::with_capacity(nb),
    };
    for body in &model.bodies {
        let mut vel = match body.parent {
            Some(p) => motion_from_parent(a, body, lk.body_vel[p]),
            None if floating => Sv {
                top: [vp[0], vp[1], vp[2]],
                bottom: [vp[3], vp[4], vp[5]],
            },
            None => Sv::ZERO,
        };
        let (mut jv, mut jr, mut ja) = (Vec::new(), Vec::new(), Vec::new());
        if body.parent.is_some() {
            for jt in &body.joints {
                let c = base + jt.coordinate;
                let e = match jt.kind {
                    JointKind::Revolute => {
                        let q = theta[jt.coordinate];
                        let (s, co) = (a.sin(q), a.cos(q));
                        sp::rot(a, jt.axis, s, co)
                    }
                    JointKind::Prismatic => sp::identity(),
                };
                vel = motion_through_joint(a, theta, jt, &e, vel);
                let s = local_column(a, jt);
                // (V × S) q̇ with V before or after adding S q̇ (S × S = 0).
                let vxs = sp::cross_motion(a, vel, s);
                ja.push(sp::sscale(a, vp[c], vxs));
                let rate = sp::sscale(a, vp[c], s);
                vel = sp::sadd(a, vel, rate);
                jv.push(vel);
                jr.push(e);
            }
        }
        lk.body_vel.push(vel);
        lk.joint_vel.push(jv);
        lk.joint_rot.push(jr);
        lk.joint_acc.push(ja);
    }
    lk
}

/// Carries an acceleration (a motion vector) of the parent's frame into body f's frame,
/// adding each joint's velocity-product term.
pub fn acceleration_local(
    model: &Model,
    a: &mut Arena,
    theta: &[Id],
    lk: &LocalKinematics,
    f: usize,
    parent_acc: Sv,
) -> Sv {
    let body = &model.bodies[f];
    let mut acc = motion_from_parent(a, body, parent_acc);
    for (k, jt) in body.joints.iter().enumerate() {
        acc = motion_through_joint(a, theta, jt, &lk.joint_rot[f][k], acc);
        acc = sp::sadd(a, acc, lk.joint_acc[f][k]);
    }
    acc
}
