//! Stage 6: check the traced equations before anything is emitted.
//!
//! The DAG is evaluated by its interpreter at seeded random states. At each
//! state the checker verifies M = Mᵀ, M ≻ 0 (Cholesky), Ṁ = C + Cᵀ, and that
//! the directly traced vectors equal their matrix forms. Ṁ is the DAG's exact
//! symbolic time derivative along the motion (Ṙ_B = R_B S(ω_B), ṗ_B, θ̇), not a
//! finite difference. Each relative residual divides by the larger of the identity's own scale
//! and an absolute floor from the model's magnitudes at that state (|M||v| for Ṁ and C), so a
//! constant M or an identically zero C is judged against rounding, not against zero.
//!
//! [`agree`] compares two traces of one model output by output: the generator runs it between
//! the emitted recursive trace and the independent §4 trace ([`crate::trace`]).

use crate::expr::{Arena, Id};
use crate::trace::{Traced, VarKind};
use serde::Serialize;
use std::collections::HashMap;
use std::fmt;

/// Relative tolerance of every identity.
pub const TOLERANCE: f64 = 1e-9;

/// Default number of random states.
pub const DEFAULT_STATES: usize = 32;

/// Worst relative residual of each identity over all checked states.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Residuals {
    /// Number of random states checked.
    pub states: usize,
    /// Seed of the state generator.
    pub seed: u64,
    /// max |M − Mᵀ| / max |M|.
    pub symmetry: f64,
    /// Smallest Cholesky pivot of M divided by its largest diagonal entry (> 0 means M ≻ 0).
    pub min_pivot_ratio: f64,
    /// max |Ṁ − C − Cᵀ| / max(|Ṁ|, |C|).
    pub mdot_c_ct: f64,
    /// max |momentum − M v| / max_i Σ_j |M_ij v_j|.
    pub momentum: f64,
    /// max |observer_vector − (Cᵀv − G)| / scale.
    pub observer_vector: f64,
    /// max |bias − (Cv + G)| / scale.
    pub bias: f64,
}

/// A failed identity: names the model, the identity, the entry and the size of the violation.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckError {
    /// Model name.
    pub model: String,
    /// Which identity failed.
    pub identity: String,
    /// Entry (row, column); column 0 for vectors.
    pub entry: (usize, usize),
    /// Relative violation.
    pub relative: f64,
    /// Absolute violation.
    pub absolute: f64,
    /// Index of the random state.
    pub state: usize,
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "model '{}': check '{}' failed at entry ({}, {}) in random state {}: relative violation {:.3e} (absolute {:.3e}), tolerance {:.0e}",
            self.model,
            self.identity,
            self.entry.0,
            self.entry.1,
            self.state,
            self.relative,
            self.absolute,
            if self.identity.contains("§4 trace") {
                CROSS_CHECK_TOLERANCE
            } else {
                TOLERANCE
            }
        )
    }
}

impl std::error::Error for CheckError {}

/// SplitMix64: a tiny seeded generator (no dependency, identical everywhere).
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator with this seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// A random rotation matrix (row-major), from a normalized random quaternion.
pub fn random_rotation(rng: &mut Rng) -> [[f64; 3]; 3] {
    let mut q = [0.0; 4];
    loop {
        for x in q.iter_mut() {
            *x = rng.uniform(-1.0, 1.0);
        }
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 0.1 && n <= 1.0 {
            for x in q.iter_mut() {
                *x /= n;
            }
            break;
        }
    }
    crate::model::quaternion_matrix(q)
}

/// Variable values of one random state, in the traced variable order.
pub fn random_state(t: &Traced, rng: &mut Rng) -> Vec<f64> {
    let r = random_rotation(rng);
    t.vars
        .iter()
        .map(|v| match *v {
            VarKind::Rot(i, j) => r[i][j],
            VarKind::Pos(_) => rng.uniform(-1.0, 1.0),
            VarKind::Theta(_) => rng.uniform(-std::f64::consts::PI, std::f64::consts::PI),
            VarKind::Vel(_) => rng.uniform(-3.0, 3.0),
        })
        .collect()
}

/// Symbolic dM/dt along the motion, entry by entry (same layout as `t.mass`).
pub fn mass_derivative(t: &Traced, arena: &mut Arena) -> Option<Vec<Vec<Id>>> {
    let vars = t.vars.clone();
    let floating = t.floating;
    let vel_ids: Vec<Id> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v, VarKind::Vel(_)))
        .map(|(k, _)| arena.var_id(k as u32))
        .collect();
    let rot_ids: Vec<Id> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v, VarKind::Rot(..)))
        .map(|(k, _)| arena.var_id(k as u32))
        .collect();
    let dvar = move |a: &mut Arena, k: u32| -> Option<Id> {
        match vars[k as usize] {
            // Ṙ = R S(ω): (R S(ω))_ij = Σ_k R_ik S(ω)_kj.
            VarKind::Rot(i, j) => {
                let w = [vel_ids[0], vel_ids[1], vel_ids[2]];
                // S(ω) column j: e_j-th column of the skew matrix.
                let s_col: [Option<(f64, Id)>; 3] = match j {
                    0 => [None, Some((1.0, w[2])), Some((-1.0, w[1]))],
                    1 => [Some((-1.0, w[2])), None, Some((1.0, w[0]))],
                    _ => [Some((1.0, w[1])), Some((-1.0, w[0])), None],
                };
                let mut acc = crate::expr::ZERO;
                for (kk, e) in s_col.iter().enumerate() {
                    if let Some((sign, wid)) = *e {
                        let p = a.mul(rot_ids[3 * i + kk], wid);
                        let p = a.scale(sign, p);
                        acc = a.add(acc, p);
                    }
                }
                Some(acc)
            }
            VarKind::Pos(i) => Some(vel_ids[3 + i]),
            VarKind::Theta(c) => Some(vel_ids[if floating { 6 + c } else { c }]),
            VarKind::Vel(_) => None,
        }
    };
    let mut memo = HashMap::new();
    let mut out = Vec::with_capacity(t.nv);
    for row in &t.mass {
        let mut r = Vec::with_capacity(t.nv);
        for &e in row {
            r.push(arena.time_derivative(e, &dvar, &mut memo)?);
        }
        out.push(r);
    }
    Some(out)
}

/// Runs every check at `states` random states drawn from `seed`.
pub fn check(model: &str, t: &Traced, states: usize, seed: u64) -> Result<Residuals, CheckError> {
    let mut arena = t.arena.clone();
    let fail = |identity: &str, entry, relative, absolute, state| CheckError {
        model: model.to_string(),
        identity: identity.to_string(),
        entry,
        relative,
        absolute,
        state,
    };
    let mdot = mass_derivative(t, &mut arena).ok_or_else(|| {
        fail(
            "M depends on q only (no velocity)",
            (0, 0),
            f64::INFINITY,
            f64::INFINITY,
            0,
        )
    })?;
    let nv = t.nv;
    let vel_index: Vec<usize> = t
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v, VarKind::Vel(_)))
        .map(|(k, _)| k)
        .collect();
    let mut res = Residuals {
        states,
        seed,
        min_pivot_ratio: f64::INFINITY,
        ..Residuals::default()
    };
    let mut rng = Rng::new(seed);
    for s in 0..states {
        let x = random_state(t, &mut rng);
        let val = arena.eval(&x);
        let ev = |id: Id| val[id as usize];
        let m: Vec<Vec<f64>> = t
            .mass
            .iter()
            .map(|r| r.iter().map(|&e| ev(e)).collect())
            .collect();
        let c: Vec<Vec<f64>> = t
            .coriolis
            .iter()
            .map(|r| r.iter().map(|&e| ev(e)).collect())
            .collect();
        let md: Vec<Vec<f64>> = mdot
            .iter()
            .map(|r| r.iter().map(|&e| ev(e)).collect())
            .collect();
        let g: Vec<f64> = t.gravity.iter().map(|&e| ev(e)).collect();
        let v: Vec<f64> = vel_index.iter().map(|&k| x[k]).collect();
        let max_abs = |a: &[Vec<f64>]| a.iter().flatten().fold(0.0f64, |acc, x| acc.max(x.abs()));
        let tiny = 1e-300;
        // Absolute floors from the model's magnitudes at this state, so that an identity whose
        // terms all vanish (a constant M, a zero entry) is judged against rounding at the
        // scale of the model, not against zero: Ṁ and C scale as |M| |v|, Cv and Cᵀv as
        // |M| |v|², G as itself.
        let floors = Floors::new(&m, &v, &g);
        // Symmetry.
        let mscale = max_abs(&m).max(tiny);
        for i in 0..nv {
            for j in 0..nv {
                let d = (m[i][j] - m[j][i]).abs();
                let rel = d / mscale;
                res.symmetry = res.symmetry.max(rel);
                if !(rel <= TOLERANCE) {
                    return Err(fail("M = Mᵀ", (i, j), rel, d, s));
                }
            }
        }
        // Positive definiteness (Cholesky).
        let (ok, ratio, k) = cholesky_min_pivot(&m);
        res.min_pivot_ratio = res.min_pivot_ratio.min(ratio);
        if !ok {
            return Err(fail("M positive definite", (k, k), ratio, ratio, s));
        }
        // Ṁ = C + Cᵀ.
        let scale = max_abs(&md).max(max_abs(&c)).max(floors.mat);
        for i in 0..nv {
            for j in 0..nv {
                let d = (md[i][j] - c[i][j] - c[j][i]).abs();
                let rel = d / scale;
                res.mdot_c_ct = res.mdot_c_ct.max(rel);
                if !(rel <= TOLERANCE) {
                    return Err(fail("Ṁ = C + Cᵀ", (i, j), rel, d, s));
                }
            }
        }
        // Vectors against their matrix forms.
        let vec_check = |name: &str,
                         got: &[Id],
                         expect: &dyn Fn(usize) -> (f64, f64),
                         floor: f64,
                         slot: &mut f64| {
            let parts: Vec<(f64, f64)> = (0..nv).map(expect).collect();
            let scale = parts.iter().fold(floor.max(tiny), |a, p| a.max(p.1));
            for (i, &id) in got.iter().enumerate() {
                let d = (ev(id) - parts[i].0).abs();
                let rel = d / scale;
                *slot = slot.max(rel);
                if !(rel <= TOLERANCE) {
                    return Err(fail(name, (i, 0), rel, d, s));
                }
            }
            Ok(())
        };
        let mv = |i: usize| {
            let x: f64 = (0..nv).map(|j| m[i][j] * v[j]).sum();
            let sc: f64 = (0..nv).map(|j| (m[i][j] * v[j]).abs()).sum();
            (x, sc)
        };
        let ctv = |i: usize| {
            let x: f64 = (0..nv).map(|j| c[j][i] * v[j]).sum::<f64>() - g[i];
            let sc: f64 = (0..nv).map(|j| (c[j][i] * v[j]).abs()).sum::<f64>() + g[i].abs();
            (x, sc)
        };
        let cv = |i: usize| {
            let x: f64 = (0..nv).map(|j| c[i][j] * v[j]).sum::<f64>() + g[i];
            let sc: f64 = (0..nv).map(|j| (c[i][j] * v[j]).abs()).sum::<f64>() + g[i].abs();
            (x, sc)
        };
        vec_check(
            "momentum = M v",
            &t.momentum,
            &mv,
            floors.momentum,
            &mut res.momentum,
        )?;
        vec_check(
            "observer_vector = Cᵀ v − G",
            &t.observer_vector,
            &ctv,
            floors.force,
            &mut res.observer_vector,
        )?;
        vec_check("bias = C v + G", &t.bias, &cv, floors.force, &mut res.bias)?;
    }
    Ok(res)
}

/// Absolute floors of the relative residuals at one state (see [`check`]).
#[derive(Clone, Copy, Debug)]
struct Floors {
    /// Ṁ and C: max|M| · max|v|.
    mat: f64,
    /// M v: max|M| · max|v|.
    momentum: f64,
    /// C v + G and Cᵀ v − G: max|M| · max|v|² + max|G|.
    force: f64,
    /// G alone: max|G|, or max|M| when G vanishes (zero gravity).
    gravity: f64,
}

impl Floors {
    fn new(m: &[Vec<f64>], v: &[f64], g: &[f64]) -> Floors {
        let mm = m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
        let vm = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let gm = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        Floors {
            mat: (mm * vm).max(1e-300),
            momentum: (mm * vm).max(1e-300),
            force: (mm * vm * vm + gm).max(1e-300),
            gravity: gm.max(mm).max(1e-300),
        }
    }
}

/// Number of random states at which the emitted trace is compared with the §4 trace.
pub const CROSS_CHECK_STATES: usize = 8;

/// Tolerance of that comparison (relative to each output's scale, with the floors above).
pub const CROSS_CHECK_TOLERANCE: f64 = 1e-12;

/// How the emitted trace was cross-checked against the independent §4 trace.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CrossCheck {
    /// `"section4_trace"`, or `"skipped"` for a model above the size limit.
    pub against: String,
    /// Random states compared.
    pub states: usize,
    /// Worst relative difference over every output (M, C, G, M v, Cᵀv − G, C v + G).
    pub max_relative: f64,
    /// Why the comparison was skipped, if it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl CrossCheck {
    /// The record of a skipped comparison.
    pub fn skipped(bodies: usize, limit: usize) -> CrossCheck {
        CrossCheck {
            against: "skipped".into(),
            states: 0,
            max_relative: 0.0,
            note: Some(format!(
                "{bodies} bodies exceed the §4 cross-check's limit of {limit} (its cost grows as N³); the identity checks still ran"
            )),
        }
    }
}

/// Compares two traces of one model (same variables) at `states` random states: every output
/// must agree to [`CROSS_CHECK_TOLERANCE`] relative to the largest entry of that output (or
/// the model-scaled floor of [`check`]).
pub fn agree(
    model: &str,
    emitted: &Traced,
    reference: &Traced,
    states: usize,
    seed: u64,
) -> Result<CrossCheck, CheckError> {
    let mut rng = Rng::new(seed ^ 0x5EC4);
    let mut worst = 0.0f64;
    for s in 0..states {
        let x = random_state(emitted, &mut rng);
        let a = evaluate(emitted, &x);
        let b = evaluate(reference, &x);
        let v: Vec<f64> = emitted
            .vars
            .iter()
            .zip(&x)
            .filter(|(k, _)| matches!(k, VarKind::Vel(_)))
            .map(|(_, &val)| val)
            .collect();
        let floors = Floors::new(&b.mass, &v, &b.gravity);
        let groups: [(&str, Vec<f64>, Vec<f64>, f64); 6] = [
            ("M", flat(&a.mass), flat(&b.mass), 1e-300),
            ("C", flat(&a.coriolis), flat(&b.coriolis), floors.mat),
            ("G", a.gravity.clone(), b.gravity.clone(), floors.gravity),
            (
                "M v",
                a.momentum.clone(),
                b.momentum.clone(),
                floors.momentum,
            ),
            (
                "Cᵀv − G",
                a.observer_vector.clone(),
                b.observer_vector.clone(),
                floors.force,
            ),
            ("C v + G", a.bias.clone(), b.bias.clone(), floors.force),
        ];
        let nv = emitted.nv;
        for (name, x, y, floor) in &groups {
            let scale = y.iter().fold(*floor, |acc, e| acc.max(e.abs()));
            for (k, (p, q)) in x.iter().zip(y).enumerate() {
                let d = (p - q).abs();
                let rel = d / scale;
                worst = worst.max(rel);
                if !(rel <= CROSS_CHECK_TOLERANCE) {
                    let entry = if x.len() == nv * nv {
                        (k / nv, k % nv)
                    } else {
                        (k, 0)
                    };
                    return Err(CheckError {
                        model: model.to_string(),
                        identity: format!("{name}: recursive trace = §4 trace"),
                        entry,
                        relative: rel,
                        absolute: d,
                        state: s,
                    });
                }
            }
        }
    }
    Ok(CrossCheck {
        against: "section4_trace".into(),
        states,
        max_relative: worst,
        note: None,
    })
}

fn flat(m: &[Vec<f64>]) -> Vec<f64> {
    m.iter().flatten().copied().collect()
}

/// Cholesky factorization; returns (positive definite, min pivot / max diagonal, failing index).
fn cholesky_min_pivot(m: &[Vec<f64>]) -> (bool, f64, usize) {
    let n = m.len();
    if n == 0 {
        return (true, 1.0, 0);
    }
    let dmax = (0..n).fold(0.0f64, |a, i| a.max(m[i][i]));
    let mut l = vec![vec![0.0; n]; n];
    let mut ratio = f64::INFINITY;
    for j in 0..n {
        let mut d = m[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        let r = d / dmax.max(1e-300);
        ratio = ratio.min(r);
        if !(d > 0.0) || !(r > 1e-14) {
            return (false, r, j);
        }
        let dj = d.sqrt();
        l[j][j] = dj;
        for i in j + 1..n {
            let mut x = m[i][j];
            for k in 0..j {
                x -= l[i][k] * l[j][k];
            }
            l[i][j] = x / dj;
        }
    }
    (true, ratio, 0)
}

/// Numeric values of every traced output at one state (row-major matrices).
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    /// M(q).
    pub mass: Vec<Vec<f64>>,
    /// C(q, v).
    pub coriolis: Vec<Vec<f64>>,
    /// G(q).
    pub gravity: Vec<f64>,
    /// M v.
    pub momentum: Vec<f64>,
    /// Cᵀ v − G.
    pub observer_vector: Vec<f64>,
    /// C v + G.
    pub bias: Vec<f64>,
}

/// Variable vector of a state: `rotation` row-major (ignored for a fixed base), `position`,
/// joint angles `theta` and velocity `v`. None on wrong lengths.
pub fn state_vars(
    t: &Traced,
    rotation: &[[f64; 3]; 3],
    position: &[f64; 3],
    theta: &[f64],
    v: &[f64],
) -> Option<Vec<f64>> {
    if theta.len() != t.nj || v.len() != t.nv {
        return None;
    }
    Some(
        t.vars
            .iter()
            .map(|k| match *k {
                VarKind::Rot(i, j) => rotation[i][j],
                VarKind::Pos(i) => position[i],
                VarKind::Theta(c) => theta[c],
                VarKind::Vel(i) => v[i],
            })
            .collect(),
    )
}

/// Evaluates every output with the DAG interpreter.
pub fn evaluate(t: &Traced, vars: &[f64]) -> Values {
    let val = t.arena.eval(vars);
    let ev = |id: Id| val[id as usize];
    let mat = |m: &Vec<Vec<Id>>| {
        m.iter()
            .map(|r| r.iter().map(|&e| ev(e)).collect())
            .collect()
    };
    let vecv = |x: &Vec<Id>| x.iter().map(|&e| ev(e)).collect();
    Values {
        mass: mat(&t.mass),
        coriolis: mat(&t.coriolis),
        gravity: vecv(&t.gravity),
        momentum: vecv(&t.momentum),
        observer_vector: vecv(&t.observer_vector),
        bias: vecv(&t.bias),
    }
}
