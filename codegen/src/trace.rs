//! Stage 4: trace the equations of motion of observer/doc/DESIGN.md §4 with symbolic scalars.
//!
//! The code below is an ordinary numeric algorithm (forward kinematics, body
//! Jacobians, the sums M = Σ m JᵀJ + WᵀIW, C = Σ m JᵀJ̇ + Wᵀ(IẆ − S(Iω)W),
//! G = Σ m g Jᵀe3) executed on expression ids instead of numbers. The model's
//! constants fold away in the [`Arena`] constructors.
//!
//! Frames. Everything per body is computed in the root (base) frame, with the
//! base's linear velocity taken in body coordinates, `u = R_Bᵀ ṗ_B`
//! ("primed" velocities `v' = [ω_B, u, θ̇] = Tᵀ v`, `T = diag(I, R_B, I)`).
//! The primed Jacobians do not contain R_B at all: with `J_F = R_B Ĵ_F`,
//! `JᵀJ = ĴᵀĴ` and `JᵀJ̇ = Ĵᵀ(S(ω_B)Ĵ + dĴ/dt)`, so
//! `M = T M' Tᵀ`, `C = T C' Tᵀ` and `G = T G'` (gravity direction in the body
//! frame `γ = R_Bᵀ e3`, the third row of R_B). R_B therefore enters only
//! through one final rotation of the ṗ rows and columns. The two places where
//! the world-frame formula is R_B-free outright use it directly:
//! `M_ṗṗ = Σ m I₃` and `G_ṗ = Σ m g e3` (that is where `R_B R_Bᵀ = I` is used).

use crate::expr::{Arena, Id, ONE, ZERO};
use crate::model::{JointKind, Model};
use crate::spatial::{self as sp, M3, V3, identity};
use crate::tree::Tree;
use std::collections::HashMap;

/// The input variables of a trace, declared in the one order that the emitted functions take
/// and the checker's states follow: R_B row-major and p_B (floating base only), θ, v.
pub struct Inputs {
    /// R_B (the identity for a fixed base).
    pub rot: [[Id; 3]; 3],
    /// Joint angles.
    pub theta: Vec<Id>,
    /// Generalized velocity.
    pub vel: Vec<Id>,
    /// What each variable stands for, in declaration order.
    pub vars: Vec<VarKind>,
}

impl Inputs {
    /// Declares the inputs of a validated model in `arena` (which must hold no variables yet).
    pub fn declare(arena: &mut Arena, model: &Model) -> Inputs {
        let floating = model.base == crate::model::Base::Floating;
        let mut vars = Vec::new();
        let mut rot = identity();
        if floating {
            for (i, row) in rot.iter_mut().enumerate() {
                for (j, e) in row.iter_mut().enumerate() {
                    *e = arena.new_var(&format!("r{i}{j}"));
                    vars.push(VarKind::Rot(i, j));
                }
            }
            for i in 0..3 {
                arena.new_var(&format!("p{i}"));
                vars.push(VarKind::Pos(i));
            }
        }
        let theta: Vec<Id> = (0..model.nj())
            .map(|c| {
                vars.push(VarKind::Theta(c));
                arena.new_var(&model.coordinates[c])
            })
            .collect();
        let vel: Vec<Id> = (0..model.nv())
            .map(|i| {
                vars.push(VarKind::Vel(i));
                arena.new_var(&format!("v{i}"))
            })
            .collect();
        Inputs {
            rot,
            theta,
            vel,
            vars,
        }
    }
}

/// What an input variable of the DAG stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// Entry (row, column) of R_B.
    Rot(usize, usize),
    /// Component of p_B.
    Pos(usize),
    /// Joint angle, by coordinate index.
    Theta(usize),
    /// Generalized velocity component.
    Vel(usize),
}

/// The traced equations: one arena and the output ids of every function.
#[derive(Clone, Debug)]
pub struct Traced {
    /// All expressions.
    pub arena: Arena,
    /// Meaning of each variable, by variable index.
    pub vars: Vec<VarKind>,
    /// True for a floating base.
    pub floating: bool,
    /// Joint coordinates.
    pub nj: usize,
    /// Generalized velocities.
    pub nv: usize,
    /// M(q), nv×nv, row-major; symmetric entries share one id.
    pub mass: Vec<Vec<Id>>,
    /// C(q, v), nv×nv, row-major.
    pub coriolis: Vec<Vec<Id>>,
    /// G(q).
    pub gravity: Vec<Id>,
    /// M v, traced directly.
    pub momentum: Vec<Id>,
    /// Cᵀ v − G, traced directly.
    pub observer_vector: Vec<Id>,
    /// C v + G, traced directly.
    pub bias: Vec<Id>,
}

/// The 3-vector and 3×3 primitives of [`crate::spatial`] (shared arithmetic; the §4
/// algorithm above them stays independent of the recursive modules).
struct Ops<'a>(&'a mut Arena);

impl Ops<'_> {
    fn c(&mut self, x: f64) -> Id {
        self.0.constant(x)
    }
    fn add3(&mut self, x: V3, y: V3) -> V3 {
        sp::add3(self.0, x, y)
    }
    fn sub3(&mut self, x: V3, y: V3) -> V3 {
        sp::sub3(self.0, x, y)
    }
    fn scale3(&mut self, k: Id, x: V3) -> V3 {
        sp::scale3(self.0, k, x)
    }
    fn dot3(&mut self, x: V3, y: V3) -> Id {
        sp::dot3(self.0, x, y)
    }
    fn cross(&mut self, x: V3, y: V3) -> V3 {
        sp::cross(self.0, x, y)
    }
    /// m v.
    fn mv(&mut self, m: &M3, v: V3) -> V3 {
        sp::mv(self.0, m, v)
    }
    /// mᵀ v.
    fn mtv(&mut self, m: &M3, v: V3) -> V3 {
        sp::mtv(self.0, m, v)
    }
    /// x y.
    fn mm(&mut self, x: &M3, y: &M3) -> M3 {
        sp::mm(self.0, x, y)
    }
    /// Numeric 3×3 times symbolic vector.
    fn nmv(&mut self, m: &[[f64; 3]; 3], v: V3) -> V3 {
        sp::nmv(self.0, m, v)
    }
    fn const3(&mut self, v: [f64; 3]) -> V3 {
        sp::const3(self.0, v)
    }
    /// Rotation by angle θ (sin θ = s, cos θ = c) about a unit axis.
    fn rot(&mut self, a: [f64; 3], s: Id, c: Id) -> M3 {
        sp::rot(self.0, a, s, c)
    }
}

/// Per-body quantities in the base frame and primed velocities.
struct BodyTerms {
    mass: Id,
    /// Ĵ' columns: CoM velocity (base frame) per unit primed velocity.
    j: Vec<V3>,
    /// Their time derivatives (θ and the base's ω).
    jdot: Vec<V3>,
    /// W' columns: body angular velocity (body frame) per unit primed velocity.
    w: Vec<V3>,
    /// Their time derivatives (θ only: W' does not depend on R_B).
    wdot: Vec<V3>,
    /// I W' columns.
    iw: Vec<V3>,
    /// I Ẇ' columns.
    iwdot: Vec<V3>,
    /// ω_B × J_j.
    wxj: Vec<V3>,
    /// (I ω_F) × W_j.
    hxw: Vec<V3>,
    /// CoM velocity Ĵ' v'.
    vel: V3,
    /// Angular momentum I ω_F.
    h: V3,
    /// vel × ω_B.
    vel_x_w: V3,
    /// h × ω_F.
    h_x_w: V3,
    /// K v'.
    kv: V3,
    /// A v'.
    av: V3,
}

/// Traces M, C, G and the three vectors of a validated model.
pub fn trace(model: &Model) -> Traced {
    let tree = Tree::new(model);
    let (nj, nv, floating) = (tree.nj, tree.nv, tree.floating);
    let mut arena = Arena::new();
    let Inputs {
        rot,
        theta,
        vel,
        vars,
    } = Inputs::declare(&mut arena, model);
    let base = if floating { 6 } else { 0 };
    let jcol = |c: usize| base + c;
    let sin: Vec<Id> = theta.iter().map(|&t| arena.sin(t)).collect();
    let cos: Vec<Id> = theta.iter().map(|&t| arena.cos(t)).collect();

    // d/dt of functions of θ only (D, W): dθ_c/dt is velocity component base + c.
    let theta_var0 = if floating { 12 } else { 0 };
    let vel_var0 = theta_var0 + nj;
    let dtheta_nodes = move |a: &mut Arena, k: u32| -> Option<Id> {
        let k = k as usize;
        (k >= theta_var0 && k < theta_var0 + nj)
            .then(|| a.var_id((vel_var0 + base + (k - theta_var0)) as u32))
    };
    let mut memo = HashMap::new();

    let omega_b: V3 = if floating {
        [vel[0], vel[1], vel[2]]
    } else {
        [ZERO; 3]
    };
    // Primed velocity v' = [ω, u = R_Bᵀ ṗ, θ̇].
    let mut vp = vel.clone();
    if floating {
        let mut o = Ops(&mut arena);
        let u = o.mtv(&rot, [vel[3], vel[4], vel[5]]);
        vp[3..6].copy_from_slice(&u);
    }

    let nb = model.bodies.len();
    let mut rbf: Vec<M3> = Vec::with_capacity(nb); // base → body rotation
    let mut origin: Vec<V3> = Vec::with_capacity(nb); // body frame origin, base frame
    let mut wcols: Vec<Vec<V3>> = Vec::with_capacity(nb); // W' in the body's frame
    let mut axis_b: Vec<V3> = vec![[ZERO; 3]; nj]; // joint axis, base frame
    // Body owning each joint, and where each revolute axis passes: o_pre of that body plus
    // the slide of its earlier prismatic joints.
    let mut joint_body: Vec<usize> = vec![0; nj];
    let mut joint_pivot: Vec<(usize, V3)> = Vec::with_capacity(nj);
    let mut kind = vec![JointKind::Revolute; nj];
    for jt in model.bodies.iter().flat_map(|b| &b.joints) {
        kind[jt.coordinate] = jt.kind;
    }
    // o_F − o_pre,G for every ancestor G of F (and G = F): see the body loop.
    let mut orel: Vec<Vec<(usize, V3)>> = Vec::with_capacity(nb);
    let mut terms: Vec<BodyTerms> = Vec::with_capacity(nb);

    for (f, body) in model.bodies.iter().enumerate() {
        let mut o = Ops(&mut arena);
        let (r_parent, o_parent, w_parent) = match body.parent {
            Some(p) => (rbf[p], origin[p], wcols[p].clone()),
            None => {
                let mut w = vec![[ZERO; 3]; nv];
                if floating {
                    w[0] = [ONE, ZERO, ZERO];
                    w[1] = [ZERO, ONE, ZERO];
                    w[2] = [ZERO, ZERO, ONE];
                }
                (identity(), [ZERO; 3], w)
            }
        };
        let off = o.const3(body.origin);
        let off_b = o.mv(&r_parent, off);
        // The fixed rotation of the origin (numbers; skipped when it is the identity).
        let mut r_acc = r_parent;
        if body.rotation != crate::model::IDENTITY {
            let rc: M3 = body.rotation.map(|row| row.map(|x| o.c(x)));
            r_acc = o.mm(&r_parent, &rc);
        }
        // Elementary joints in order; axes of each joint in the base frame. A prismatic joint
        // slides the frame by q along its axis: `disp` is the slide so far, from the joint
        // frame's origin before any joint (o_pre), and `pivot[c]` where revolute joint c acts.
        let mut disp = [ZERO; 3];
        let mut pivot: Vec<(usize, V3)> = Vec::new();
        let mut locals: Vec<M3> = Vec::new();
        for jt in &body.joints {
            let c = jt.coordinate;
            let ax = o.const3(jt.axis);
            axis_b[c] = o.mv(&r_acc, ax);
            joint_body[c] = f;
            match jt.kind {
                JointKind::Revolute => {
                    pivot.push((c, disp));
                    let r = o.rot(jt.axis, sin[c], cos[c]);
                    r_acc = o.mm(&r_acc, &r);
                    locals.push(r);
                }
                JointKind::Prismatic => {
                    let d = o.scale3(theta[c], axis_b[c]);
                    disp = o.add3(disp, d);
                    locals.push(identity());
                }
            }
        }
        joint_pivot.extend(pivot);
        // o_F − o_pre,G for every ancestor G of F (and G = F), built along the path so that
        // the constant offsets never have to cancel symbolically.
        let mut rel: Vec<(usize, V3)> = vec![(f, disp)];
        if let Some(p) = body.parent {
            for &(g, d) in &orel[p] {
                let t = o.add3(d, off_b);
                rel.push((g, o.add3(t, disp)));
            }
        }
        let o_pre = o.add3(o_parent, off_b);
        let o_f = o.add3(o_pre, disp);
        // Relative rotation parent → body and the joint axes seen in the body frame.
        let mut r_rel = identity();
        if body.rotation != crate::model::IDENTITY {
            r_rel = body.rotation.map(|row| row.map(|x| o.c(x)));
        }
        for r in &locals {
            r_rel = o.mm(&r_rel, r);
        }
        let mut w: Vec<V3> = w_parent.iter().map(|&col| o.mtv(&r_rel, col)).collect();
        // Own revolute joints: axis a_k mapped through the rotations after it (a prismatic
        // joint turns nothing: its W column is zero).
        let mut suffix = identity();
        for (k, jt) in body.joints.iter().enumerate().rev() {
            if jt.kind == JointKind::Revolute {
                let ax = o.const3(jt.axis);
                w[jcol(jt.coordinate)] = o.mtv(&suffix, ax);
                suffix = o.mm(&locals[k], &suffix);
            }
        }
        // CoM in the base frame and its Jacobian columns.
        let com = o.const3(body.com);
        let com_b = o.mv(&r_acc, com);
        let s = o.add3(o_f, com_b);
        let mut j = vec![[ZERO; 3]; nv];
        if floating {
            for (i, col) in j.iter_mut().enumerate().take(3) {
                let mut e = [ZERO; 3];
                e[i] = ONE;
                *col = o.cross(e, s); // −S(s) e_i = e_i × s
            }
            j[3] = [ONE, ZERO, ZERO];
            j[4] = [ZERO, ONE, ZERO];
            j[5] = [ZERO, ZERO, ONE];
        }
        for &c in &tree.support[f] {
            if kind[c] == JointKind::Prismatic {
                // A slide moves every point of the subtree along the axis.
                j[jcol(c)] = axis_b[c];
                continue;
            }
            // s_F − x_c = (o_F − o_pre,G) + R_F com_F − (x_c − o_pre,G), x_c on the axis.
            let g = joint_body[c];
            let d = rel.iter().find(|(x, _)| *x == g).map_or([ZERO; 3], |x| x.1);
            let piv = joint_pivot
                .iter()
                .find(|(x, _)| *x == c)
                .map_or([ZERO; 3], |x| x.1);
            let t = o.add3(d, com_b);
            let lever = o.sub3(t, piv);
            j[jcol(c)] = o.cross(axis_b[c], lever);
        }
        rbf.push(r_acc);
        origin.push(o_f);
        orel.push(rel);
        wcols.push(w.clone());

        // Time derivatives of the θ-dependent columns (exact, symbolic).
        let mut jdot = vec![[ZERO; 3]; nv];
        let mut wdot = vec![[ZERO; 3]; nv];
        for col in 0..nv {
            for r in 0..3 {
                if col >= base {
                    jdot[col][r] = arena
                        .time_derivative(j[col][r], &dtheta_nodes, &mut memo)
                        .unwrap_or(ZERO);
                }
                wdot[col][r] = arena
                    .time_derivative(w[col][r], &dtheta_nodes, &mut memo)
                    .unwrap_or(ZERO);
            }
        }
        let mut o = Ops(&mut arena);
        let mass = o.c(body.mass);
        // ṡ relative to the base: D θ̇; the ω columns' derivative is d/dt(e_i × s) = e_i × ṡ.
        let mut sdot = [ZERO; 3];
        for &c in &tree.support[f] {
            let t = o.scale3(vel[jcol(c)], j[jcol(c)]);
            sdot = o.add3(sdot, t);
        }
        if floating {
            for (i, col) in jdot.iter_mut().enumerate().take(3) {
                let mut e = [ZERO; 3];
                e[i] = ONE;
                *col = o.cross(e, sdot);
            }
        }
        let inertia = body.inertia;
        let iw: Vec<V3> = w.iter().map(|&col| o.nmv(&inertia, col)).collect();
        let iwdot: Vec<V3> = wdot.iter().map(|&col| o.nmv(&inertia, col)).collect();
        let mut omega = [ZERO; 3];
        let mut velf = [ZERO; 3];
        let mut jdv = [ZERO; 3];
        let mut wdv = [ZERO; 3];
        for col in 0..nv {
            let t = o.scale3(vp[col], w[col]);
            omega = o.add3(omega, t);
            let t = o.scale3(vp[col], j[col]);
            velf = o.add3(velf, t);
            let t = o.scale3(vp[col], jdot[col]);
            jdv = o.add3(jdv, t);
            let t = o.scale3(vp[col], wdot[col]);
            wdv = o.add3(wdv, t);
        }
        let h = o.nmv(&inertia, omega);
        // Skew helpers: ω_B × J_j (translational) and h × W_j (rotational).
        let wxj: Vec<V3> = j.iter().map(|&col| o.cross(omega_b, col)).collect();
        let hxw: Vec<V3> = w.iter().map(|&col| o.cross(h, col)).collect();
        // Vectors for Cᵀv and Cv without forming C:
        //   K_i·vel = J_i·(vel × ω_B) + J̇_i·vel,  A_i·ω_F = Ẇ_i·h + W_i·(h × ω_F),
        //   K v' = ω_B × (vel − u) + J̇ v',          A v' = I Ẇ v' − h × ω_F.
        let vel_x_w = o.cross(velf, omega_b);
        let h_x_w = o.cross(h, omega);
        let u = if floating {
            [vp[3], vp[4], vp[5]]
        } else {
            [ZERO; 3]
        };
        let rel = o.sub3(velf, u);
        let t = o.cross(omega_b, rel);
        let kv = o.add3(t, jdv);
        let t = o.nmv(&inertia, wdv);
        let av = o.sub3(t, h_x_w);
        terms.push(BodyTerms {
            mass,
            j,
            jdot,
            w,
            wdot,
            iw,
            iwdot,
            wxj,
            hxw,
            vel: velf,
            h,
            vel_x_w,
            h_x_w,
            kv,
            av,
        });
    }

    let mut o = Ops(&mut arena);
    // Gravity direction in the base frame: γ = R_Bᵀ e3.
    let gamma: V3 = if floating {
        [rot[2][0], rot[2][1], rot[2][2]]
    } else {
        [ZERO, ZERO, ONE]
    };
    let g = o.c(model.gravity);

    // Primed matrices and vectors. `is_u(i)`: a column of the base's linear velocity u.
    let is_u = |i: usize| floating && (3..6).contains(&i);
    let mut mp = vec![vec![ZERO; nv]; nv];
    let mut cp = vec![vec![ZERO; nv]; nv];
    let mut gp = vec![ZERO; nv];
    let mut pp = vec![ZERO; nv];
    let mut xp = vec![ZERO; nv]; // C'ᵀ v'
    let mut yp = vec![ZERO; nv]; // C' v'
    for t in &terms {
        let mj: Vec<V3> = t.j.iter().map(|&col| o.scale3(t.mass, col)).collect();
        let kcols: Vec<V3> = (0..nv).map(|c| o.add3(t.wxj[c], t.jdot[c])).collect();
        let acols: Vec<V3> = (0..nv).map(|c| o.sub3(t.iwdot[c], t.hxw[c])).collect();
        for i in 0..nv {
            for jx in i..nv {
                let a = o.dot3(mj[i], t.j[jx]);
                let b = o.dot3(t.w[i], t.iw[jx]);
                let s = o.0.add(a, b);
                mp[i][jx] = o.0.add(mp[i][jx], s);
            }
            // C'_ij = m J_i·K_j + W_i·A_j with K_j = ω_B × J_j + J̇_j (0 for u columns)
            // and A_j = I Ẇ_j − h × W_j.
            for jx in 0..nv {
                if is_u(jx) {
                    continue;
                }
                let a = o.dot3(mj[i], kcols[jx]);
                let b = o.dot3(t.w[i], acols[jx]);
                let s = o.0.add(a, b);
                cp[i][jx] = o.0.add(cp[i][jx], s);
            }
            let gi = o.dot3(mj[i], gamma);
            let gi = o.0.mul(g, gi);
            gp[i] = o.0.add(gp[i], gi);
            // Vectors, traced without forming the matrices.
            let a = o.dot3(mj[i], t.vel);
            let b = o.dot3(t.w[i], t.h);
            let s = o.0.add(a, b);
            pp[i] = o.0.add(pp[i], s);
            if !is_u(i) {
                let a1 = o.dot3(t.j[i], t.vel_x_w);
                let a2 = o.dot3(t.jdot[i], t.vel);
                let a = o.0.add(a1, a2);
                let a = o.0.mul(t.mass, a);
                let b1 = o.dot3(t.wdot[i], t.h);
                let b2 = o.dot3(t.w[i], t.h_x_w);
                let b = o.0.add(b1, b2);
                let s = o.0.add(a, b);
                xp[i] = o.0.add(xp[i], s);
            }
            let a = o.dot3(mj[i], t.kv);
            let b = o.dot3(t.w[i], t.av);
            let s = o.0.add(a, b);
            yp[i] = o.0.add(yp[i], s);
        }
    }
    for i in 0..nv {
        for jx in 0..i {
            mp[i][jx] = mp[jx][i];
        }
    }

    // Back to world-frame ṗ: M = T M' Tᵀ, C = T C' Tᵀ, G = T G', vectors = T (·)'.
    let total_mass: f64 = model.bodies.iter().map(|b| b.mass).sum();
    let (mass, coriolis, gravity, momentum, observer_vector, bias);
    if floating {
        let mut m = rotate_rows(&mut o, &rot, &mp);
        m = rotate_cols(&mut o, &rot, &m);
        // ṗ–ṗ block: J_ṗ = I₃ in the world frame, so it is Σ m I₃ without R_B.
        let mt = o.c(total_mass);
        for r in 0..3 {
            for c in 0..3 {
                m[3 + r][3 + c] = if r == c { mt } else { ZERO };
            }
        }
        // Keep exact symmetry of ids after the rotation.
        for i in 0..nv {
            for jx in 0..i {
                m[i][jx] = m[jx][i];
            }
        }
        let mut cm = rotate_rows(&mut o, &rot, &cp);
        cm = rotate_cols(&mut o, &rot, &cm);
        let mut gv = rotate_vec(&mut o, &rot, &gp);
        let gz = o.c(total_mass * model.gravity);
        gv[3] = ZERO;
        gv[4] = ZERO;
        gv[5] = gz;
        let pv = rotate_vec(&mut o, &rot, &pp);
        let mut xv = rotate_vec(&mut o, &rot, &xp);
        let mut yv = rotate_vec(&mut o, &rot, &yp);
        for i in 0..nv {
            xv[i] = o.0.sub(xv[i], gv[i]);
            yv[i] = o.0.add(yv[i], gv[i]);
        }
        mass = m;
        coriolis = cm;
        gravity = gv;
        momentum = pv;
        observer_vector = xv;
        bias = yv;
    } else {
        let xv: Vec<Id> = (0..nv).map(|i| o.0.sub(xp[i], gp[i])).collect();
        let yv: Vec<Id> = (0..nv).map(|i| o.0.add(yp[i], gp[i])).collect();
        mass = mp;
        coriolis = cp;
        gravity = gp;
        momentum = pp;
        observer_vector = xv;
        bias = yv;
    }
    Traced {
        arena,
        vars,
        floating,
        nj,
        nv,
        mass,
        coriolis,
        gravity,
        momentum,
        observer_vector,
        bias,
    }
}

/// Rows 3..6 ← R · rows 3..6.
fn rotate_rows(o: &mut Ops<'_>, r: &M3, m: &[Vec<Id>]) -> Vec<Vec<Id>> {
    let mut out = m.to_vec();
    for c in 0..m[0].len() {
        let col = [m[3][c], m[4][c], m[5][c]];
        let rc = o.mv(r, col);
        for k in 0..3 {
            out[3 + k][c] = rc[k];
        }
    }
    out
}

/// Columns 3..6 ← columns 3..6 · Rᵀ.
fn rotate_cols(o: &mut Ops<'_>, r: &M3, m: &[Vec<Id>]) -> Vec<Vec<Id>> {
    let mut out = m.to_vec();
    for (i, row) in m.iter().enumerate() {
        let x = [row[3], row[4], row[5]];
        let rx = o.mv(r, x);
        out[i][3..6].copy_from_slice(&rx);
    }
    out
}

fn rotate_vec(o: &mut Ops<'_>, r: &M3, v: &[Id]) -> Vec<Id> {
    let mut out = v.to_vec();
    let x = o.mv(r, [v[3], v[4], v[5]]);
    out[3..6].copy_from_slice(&x);
    out
}
