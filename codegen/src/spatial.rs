//! Symbolic 3-vectors, rotations and spatial (6-D) vectors on the arena's expression ids.
//!
//! The recursive algorithms ([`crate::kinematics`], [`crate::crba`], [`crate::rnea`],
//! [`crate::coriolis`], [`crate::momentum`]) are ordinary numeric algorithms run on these
//! helpers. Every operation goes through the [`Arena`] constructors, so the model's constants
//! fold (zero offsets vanish, unit axis components become picks) and repeated subexpressions
//! are stored once.
//!
//! Spatial vectors follow Featherstone: a motion vector is `(ω, v)` (angular velocity, velocity
//! of the point at the frame origin), a force vector `(n, f)` (moment about the origin, force).
//! All spatial quantities of the generator live in one frame: the axes of the root body, with
//! the origin at the root's origin at the current instant (a fixed point of space).

use crate::expr::{Arena, Id, ONE, ZERO};

/// A symbolic 3-vector.
pub type V3 = [Id; 3];
/// A symbolic 3×3 matrix, row-major.
pub type M3 = [[Id; 3]; 3];

/// A spatial vector: `top` is the angular part (ω or n), `bottom` the linear part (v or f).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sv {
    /// Angular part.
    pub top: V3,
    /// Linear part.
    pub bottom: V3,
}

impl Sv {
    /// The zero spatial vector.
    pub const ZERO: Sv = Sv {
        top: [ZERO; 3],
        bottom: [ZERO; 3],
    };
}

/// A spatial inertia about the frame origin: mass `m`, first moment `h = m c` and the
/// rotational inertia `i` about the origin (symmetric; stored in full).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inertia {
    /// Mass.
    pub m: Id,
    /// First mass moment m c.
    pub h: V3,
    /// Rotational inertia about the origin, I_c + m S(c) S(c)ᵀ.
    pub i: M3,
}

/// The zero 3-vector.
pub const Z3: V3 = [ZERO; 3];

/// The identity matrix.
pub fn identity() -> M3 {
    [[ONE, ZERO, ZERO], [ZERO, ONE, ZERO], [ZERO, ZERO, ONE]]
}

/// Unit vector e_k.
pub fn unit(k: usize) -> V3 {
    let mut e = Z3;
    e[k] = ONE;
    e
}

/// Transpose.
pub fn transpose(m: &M3) -> M3 {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

/// Numeric constants as a vector.
pub fn const3(a: &mut Arena, v: [f64; 3]) -> V3 {
    [a.constant(v[0]), a.constant(v[1]), a.constant(v[2])]
}

/// x + y.
pub fn add3(a: &mut Arena, x: V3, y: V3) -> V3 {
    [a.add(x[0], y[0]), a.add(x[1], y[1]), a.add(x[2], y[2])]
}

/// x − y.
pub fn sub3(a: &mut Arena, x: V3, y: V3) -> V3 {
    [a.sub(x[0], y[0]), a.sub(x[1], y[1]), a.sub(x[2], y[2])]
}

/// −x.
pub fn neg3(a: &mut Arena, x: V3) -> V3 {
    [a.neg(x[0]), a.neg(x[1]), a.neg(x[2])]
}

/// k x.
pub fn scale3(a: &mut Arena, k: Id, x: V3) -> V3 {
    [a.mul(k, x[0]), a.mul(k, x[1]), a.mul(k, x[2])]
}

/// x · y.
pub fn dot3(a: &mut Arena, x: V3, y: V3) -> Id {
    a.dot(&x, &y)
}

/// x × y.
pub fn cross(a: &mut Arena, x: V3, y: V3) -> V3 {
    let t0 = a.mul(x[1], y[2]);
    let t1 = a.mul(x[2], y[1]);
    let t2 = a.mul(x[2], y[0]);
    let t3 = a.mul(x[0], y[2]);
    let t4 = a.mul(x[0], y[1]);
    let t5 = a.mul(x[1], y[0]);
    [a.sub(t0, t1), a.sub(t2, t3), a.sub(t4, t5)]
}

/// m x.
pub fn mv(a: &mut Arena, m: &M3, x: V3) -> V3 {
    [a.dot(&m[0], &x), a.dot(&m[1], &x), a.dot(&m[2], &x)]
}

/// mᵀ x.
pub fn mtv(a: &mut Arena, m: &M3, x: V3) -> V3 {
    mv(a, &transpose(m), x)
}

/// x y.
pub fn mm(a: &mut Arena, x: &M3, y: &M3) -> M3 {
    let mut out = [[ZERO; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            let col = [y[0][c], y[1][c], y[2][c]];
            *o = a.dot(&x[r], &col);
        }
    }
    out
}

/// A numeric matrix times a symbolic vector (zero entries fold away).
pub fn nmv(a: &mut Arena, m: &[[f64; 3]; 3], x: V3) -> V3 {
    let mut out = Z3;
    for (o, row) in out.iter_mut().zip(m) {
        let k = const3(a, *row);
        *o = a.dot(&k, &x);
    }
    out
}

/// A numeric matrix transposed times a symbolic vector, mᵀ x.
pub fn ntmv(a: &mut Arena, m: &[[f64; 3]; 3], x: V3) -> V3 {
    let t = [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ];
    nmv(a, &t, x)
}

/// A symbolic matrix times a numeric one, x m (a fixed rotation of a body's origin; zero
/// entries fold away).
pub fn mnm(a: &mut Arena, x: &M3, m: &[[f64; 3]; 3]) -> M3 {
    let mut out = [[ZERO; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, o) in row.iter_mut().enumerate() {
            let col = const3(a, [m[0][c], m[1][c], m[2][c]]);
            *o = a.dot(&x[r], &col);
        }
    }
    out
}

/// Rotation by θ (given as s = sin θ, c = cos θ) about the unit axis `axis`:
/// R = (I − aaᵀ) c + S(a) s + aaᵀ, numeric coefficients folded first so that a principal
/// axis gives the familiar sparse matrix exactly.
pub fn rot(a: &mut Arena, axis: [f64; 3], s: Id, c: Id) -> M3 {
    let sk = [
        [0.0, -axis[2], axis[1]],
        [axis[2], 0.0, -axis[0]],
        [-axis[1], axis[0], 0.0],
    ];
    let mut out = [[ZERO; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, o) in row.iter_mut().enumerate() {
            let aa = axis[i] * axis[j];
            let delta = if i == j { 1.0 } else { 0.0 };
            let t1 = a.scale(delta - aa, c);
            let t2 = a.scale(sk[i][j], s);
            let k = a.constant(aa);
            let t = a.add(t1, t2);
            *o = a.add(t, k);
        }
    }
    out
}

/// x + y (spatial).
pub fn sadd(a: &mut Arena, x: Sv, y: Sv) -> Sv {
    Sv {
        top: add3(a, x.top, y.top),
        bottom: add3(a, x.bottom, y.bottom),
    }
}

/// k x (spatial).
pub fn sscale(a: &mut Arena, k: Id, x: Sv) -> Sv {
    Sv {
        top: scale3(a, k, x.top),
        bottom: scale3(a, k, x.bottom),
    }
}

/// The pairing xᵀ y of a motion and a force vector (or two spatial vectors).
pub fn sdot(a: &mut Arena, x: Sv, y: Sv) -> Id {
    let t = dot3(a, x.top, y.top);
    let b = dot3(a, x.bottom, y.bottom);
    a.add(t, b)
}

/// Motion cross product V × S = (ω × a, ω × b + v × a) for V = (ω, v), S = (a, b):
/// the time derivative of a motion vector S attached to a body moving with V.
pub fn cross_motion(a: &mut Arena, v: Sv, s: Sv) -> Sv {
    let top = cross(a, v.top, s.top);
    let b1 = cross(a, v.top, s.bottom);
    let b2 = cross(a, v.bottom, s.top);
    Sv {
        top,
        bottom: add3(a, b1, b2),
    }
}

/// Force cross product V ×* f = (ω × n + v × f, ω × f) for V = (ω, v), f = (n, f).
pub fn cross_force(a: &mut Arena, v: Sv, f: Sv) -> Sv {
    let t1 = cross(a, v.top, f.top);
    let t2 = cross(a, v.bottom, f.bottom);
    Sv {
        top: add3(a, t1, t2),
        bottom: cross(a, v.top, f.bottom),
    }
}

/// I S = (I_O a + h × b, m b − h × a) for S = (a, b).
pub fn inertia_mul(a: &mut Arena, i: &Inertia, s: Sv) -> Sv {
    let ia = mv(a, &i.i, s.top);
    let hb = cross(a, i.h, s.bottom);
    let mb = scale3(a, i.m, s.bottom);
    let ha = cross(a, i.h, s.top);
    Sv {
        top: add3(a, ia, hb),
        bottom: sub3(a, mb, ha),
    }
}

/// Sum of two spatial inertias (both about the same origin).
pub fn inertia_add(a: &mut Arena, x: &Inertia, y: &Inertia) -> Inertia {
    let mut i = [[ZERO; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            i[r][c] = if c < r {
                i[c][r]
            } else {
                a.add(x.i[r][c], y.i[r][c])
            };
        }
    }
    Inertia {
        m: a.add(x.m, y.m),
        h: add3(a, x.h, y.h),
        i,
    }
}

/// R I Rᵀ for a numeric symmetric I (the body's inertia about its CoM, in its frame), kept
/// exactly symmetric (the lower triangle reuses the upper triangle's ids).
///
/// A diagonal I uses `R I Rᵀ = I_k 1 + Σ_{l≠k} (I_l − I_k) r_l r_lᵀ` (r_l the columns of R,
/// `Σ r_l r_lᵀ = 1`), with k the column that costs most to form: two rank-one terms instead
/// of three.
pub fn rotate_inertia(a: &mut Arena, r: &M3, inertia: &[[f64; 3]; 3]) -> M3 {
    let diagonal = (0..3).all(|i| (0..3).all(|j| i == j || inertia[i][j] == 0.0));
    let mut out = [[ZERO; 3]; 3];
    if diagonal {
        let cols: [V3; 3] = [
            [r[0][0], r[1][0], r[2][0]],
            [r[0][1], r[1][1], r[2][1]],
            [r[0][2], r[1][2], r[2][2]],
        ];
        // Drop the column with the most non-constant entries.
        let cost = |c: &V3| c.iter().filter(|&&x| a.as_const(x).is_none()).count();
        let k = (0..3).max_by_key(|&l| (cost(&cols[l]), l)).unwrap_or(0);
        let base = inertia[k][k];
        for i in 0..3 {
            for j in i..3 {
                let mut acc = if i == j { a.constant(base) } else { ZERO };
                for l in 0..3 {
                    if l == k {
                        continue;
                    }
                    let d = a.constant(inertia[l][l] - base);
                    let s = a.mul(d, cols[l][i]);
                    let t = a.mul(s, cols[l][j]);
                    acc = a.add(acc, t);
                }
                out[i][j] = acc;
            }
        }
    } else {
        // (R I) first: a numeric I folds into few products.
        let mut ri = [[ZERO; 3]; 3];
        for (row, o) in r.iter().zip(ri.iter_mut()) {
            for (c, e) in o.iter_mut().enumerate() {
                let col = const3(a, [inertia[0][c], inertia[1][c], inertia[2][c]]);
                *e = a.dot(row, &col);
            }
        }
        for i in 0..3 {
            for j in i..3 {
                out[i][j] = a.dot(&ri[i], &r[j]);
            }
        }
    }
    for i in 0..3 {
        for j in 0..i {
            out[i][j] = out[j][i];
        }
    }
    out
}
