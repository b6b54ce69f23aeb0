//! Build-time generator: a rigid-body model file in, checked and optimized Rust dynamics out.
//!
//! Pipeline (one module per stage): [`model`] parse and validate → [`tree`] kinematic tree →
//! [`expr`] expression DAG ← [`recursive`] the recursive algorithms traced on symbolic scalars
//! (one module each: [`spatial`] helpers, [`kinematics`], [`crba`], [`rnea`], [`coriolis`],
//! [`momentum`]) → [`check`] identities at random states, and agreement with the independent
//! [`trace`] of observer/doc/DESIGN.md §4's per-body sums → [`optimize`] algebraic factoring (verified) and
//! dead-code removal → [`emit`] Rust source.
#![forbid(unsafe_code)]
#![warn(missing_docs)]
// `!(x <= tol)` is deliberate: it also rejects NaN. Index loops mirror the matrix formulas.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod check;
pub mod coriolis;
pub mod crba;
pub mod emit;
pub mod expr;
pub mod kinematics;
pub mod lanes;
/// The model file (schema, parse, validate) lives in its own crate, `model`; re-exported so that
/// `codegen::model::Model` keeps working.
pub use model;
pub mod momentum;
pub mod optimize;
pub mod recursive;
pub mod rnea;
pub mod spatial;
pub mod trace;
pub mod tree;

use serde::Serialize;
use std::fmt;

/// Version of the generator, written into every generated file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Seed of the checker's random states (fixed, so that builds are reproducible).
pub const CHECK_SEED: u64 = 0x00AE_40BA_7000_0001;

/// Result of a successful generation.
#[derive(Clone, Debug)]
pub struct Generated {
    /// Formatted Rust source of the model's module (to be `include!`d inside a `mod`).
    pub source: String,
    /// What was generated and how it was checked.
    pub report: Report,
}

/// Operation counts of one generated function.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FunctionReport {
    /// Function name, one of [`FUNCTIONS`].
    pub name: String,
    /// Emitted operations.
    pub ops: optimize::OpCounts,
    /// Number of `let` temporaries.
    pub lets: usize,
    /// Mirrored pairs of nodes computed in two lanes ([`lanes`]; 0 where the function is
    /// chunked or the model has no mirrored subtrees).
    pub pairs: usize,
}

/// Report of one generation (serializable; field names are stable).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Generator version.
    pub generator_version: String,
    /// Model name.
    pub model: String,
    /// True for a floating base.
    pub floating: bool,
    /// Joint coordinates.
    pub nj: usize,
    /// Generalized velocities.
    pub nv: usize,
    /// Bodies in the tree, as written in the model file.
    pub bodies: usize,
    /// Of these, welded bodies merged into their parent's inertia at generation time (they
    /// cost no recursion step).
    pub welded: usize,
    /// Nodes in the expression DAG after tracing (all functions).
    pub dag_nodes: usize,
    /// Per-function operation counts, in the order above.
    pub functions: Vec<FunctionReport>,
    /// adds + muls + negs of mass_matrix, coriolis_matrix and gravity, summed over the three
    /// separate functions.
    pub ops_mcg: usize,
    /// adds + muls + negs of the fused `mass_coriolis_gravity` (shared subexpressions counted once).
    pub ops_mcg_fused: usize,
    /// adds + muls + negs of momentum and observer_vector, summed over the two functions.
    pub ops_observer: usize,
    /// adds + muls + negs of the fused `momentum_observer_vector`.
    pub ops_observer_fused: usize,
    /// Worst residuals of the identity checks.
    pub check: check::Residuals,
    /// Agreement of the emitted (recursive) trace with the independent §4 trace.
    pub cross_check: check::CrossCheck,
    /// Warnings from model validation.
    pub warnings: Vec<String>,
}

/// Why generation failed.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// The model file was rejected.
    Model(model::ModelError),
    /// An identity check failed; nothing may be written.
    Check(check::CheckError),
    /// Emission failed (for example the code did not parse).
    Emit(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Model(e) => write!(f, "{e}"),
            Error::Check(e) => write!(f, "{e}"),
            Error::Emit(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<model::ModelError> for Error {
    fn from(e: model::ModelError) -> Self {
        Error::Model(e)
    }
}

/// Names and doc lines of the emitted functions, in emission order (the first six are the
/// entry points; the last two fuse them for callers that need several
/// outputs at once, sharing trigonometry and every common subexpression).
pub const FUNCTIONS: [(&str, &str); 8] = [
    (
        "mass_matrix",
        " Mass matrix M(q) (symmetric; upper triangle computed, mirrored).",
    ),
    (
        "coriolis_matrix",
        " Coriolis matrix C(q, v), with Ṁ = C + Cᵀ.",
    ),
    ("gravity", " Generalized gravity G(q)."),
    (
        "momentum",
        " Generalized momentum M(q) v, computed without forming M.",
    ),
    (
        "observer_vector",
        " Observer drift term Cᵀ(q, v) v − G(q), computed without forming C.",
    ),
    (
        "bias",
        " Bias forces C(q, v) v + G(q), computed without forming C.",
    ),
    (
        "mass_coriolis_gravity",
        " (M, C, G) in one pass: the three matrices share trigonometry and subexpressions.",
    ),
    (
        "momentum_observer_vector",
        " (M v, Cᵀ v − G) in one pass, as the momentum observer needs them each step.",
    ),
];

/// Output shapes of each entry of [`FUNCTIONS`] (true = nv×nv matrix, false = vector).
const OUTPUTS: [&[bool]; 8] = [
    &[true],
    &[true],
    &[false],
    &[false],
    &[false],
    &[false],
    &[true, true, false],
    &[false, false],
];

/// Largest model the generator accepts (bodies, root included). Emitted code is straight-line,
/// and M and C have O(N²) entries each. Measured on a floating chain (2-core machine): 64
/// bodies generate in about 5 s with 1.0 GB of memory (16 MB of source); 100 bodies took 19 s
/// and 2.2 GB. Larger trees are refused at once, before any work.
pub const MAX_BODIES: usize = 64;

/// Largest model cross-checked against the §4 trace at build time (its cost grows as N³);
/// larger models are checked by the identities alone, and the report says so.
pub const CROSS_CHECK_MAX_BODIES: usize = 24;

/// Largest model for which the alternative forms of G ([`recursive::Alternative`]) are
/// optimized too (it doubles the optimizer's time on the fused functions).
pub const ALTERNATIVES_MAX_BODIES: usize = 16;

/// From this many bodies on, `coriolis_matrix` returns the C of the fused
/// `mass_coriolis_gravity` instead of carrying a second copy of the O(N²) Coriolis code: a
/// quarter less code to compile (N = 32: C is about 80 % of the fused function's operations),
/// for about a quarter more work per separate `coriolis_matrix` call. The report then gives
/// `coriolis_matrix` the fused function's counts.
pub const SHARED_CORIOLIS_MIN_BODIES: usize = 24;

/// Fraction of a function's emitted operations that the mirror-keyed rewrite
/// ([`optimize::MirrorKeys`]) must save to replace the plain one. Below it the change is within
/// what the order and the placement of the code move (identical code measured up to 4 % apart
/// in `generated/bench/compare.sh`), and Aerobat's fused M+C+G, 2.3 % fewer, came out 0.8 KB
/// longer and no faster; its coriolis_matrix, 31 % fewer, runs 1.5× faster.
pub const MIRROR_KEYS_MIN_GAIN: f64 = 0.05;

/// The factoring variant of [`optimize::rewrite`] used alone above
/// [`ALTERNATIVES_MAX_BODIES`] (on a 32-body chain it gives the same op count as trying both
/// variants, in about 60 % of the time).
pub const VARIANT_LARGE: u8 = 0;

/// Traces, checks and emits one validated model.
///
/// Welded bodies are merged into the body they are welded to first ([`tree::merge_welded`]):
/// the emitted recursive trace runs on the merged tree, and the §4 cross-check on the model as
/// written, so the merge is checked too.
pub fn generate(model_as_written: &model::Model) -> Result<Generated, Error> {
    let merged = tree::merge_welded(model_as_written).model;
    let model = &merged;
    if model.bodies.len() > MAX_BODIES {
        return Err(Error::Emit(format!(
            "model '{}': {} bodies (welded ones merged) exceed the generator's limit of \
             {MAX_BODIES} bodies (straight-line code for M and C grows as N²; see \
             codegen::MAX_BODIES)",
            model.name,
            model.bodies.len()
        )));
    }
    let (mut traced, alt) = recursive::trace(model_as_written);
    let dag_nodes = traced.arena.len();
    let residuals = check::check(&model.name, &traced, check::DEFAULT_STATES, CHECK_SEED)
        .map_err(Error::Check)?;
    // Alternatives are tried only on small models (each doubles the optimizer's work).
    let try_alternatives = model.bodies.len() <= ALTERNATIVES_MAX_BODIES;
    // Every alternative form (the vectors with G, G from M, the root-frame vectors) must have
    // the traced values.
    if try_alternatives {
        let agree = |alternative: &trace::Traced| {
            check::agree(
                &model.name,
                alternative,
                &traced,
                check::CROSS_CHECK_STATES,
                CHECK_SEED,
            )
            .map_err(Error::Check)
        };
        let mut alt_traced = traced.clone();
        alt_traced.gravity.clone_from(&alt.gravity);
        alt_traced.observer_vector.clone_from(&alt.observer_vector);
        alt_traced.bias.clone_from(&alt.bias);
        agree(&alt_traced)?;
        alt_traced.gravity.clone_from(&alt.gravity_from_mass);
        agree(&alt_traced)?;
        let mut root_traced = traced.clone();
        root_traced.momentum.clone_from(&alt.momentum_root);
        root_traced
            .observer_vector
            .clone_from(&alt.observer_vector_root);
        root_traced.bias.clone_from(&alt.bias_root[0]);
        agree(&root_traced)?;
    }
    let cross_check = if model_as_written.bodies.len() <= CROSS_CHECK_MAX_BODIES {
        let reference = trace::trace(model_as_written);
        check::agree(
            &model.name,
            &traced,
            &reference,
            check::CROSS_CHECK_STATES,
            CHECK_SEED,
        )
        .map_err(Error::Check)?
    } else {
        check::CrossCheck::skipped(model_as_written.bodies.len(), CROSS_CHECK_MAX_BODIES)
    };
    let flat = |m: &Vec<Vec<expr::Id>>| -> Vec<expr::Id> { m.iter().flatten().copied().collect() };
    let cat = |parts: &[&[expr::Id]]| -> Vec<expr::Id> { parts.concat() };
    let (m, c) = (flat(&traced.mass), flat(&traced.coriolis));
    // Candidate roots of each function (every candidate computes the same values).
    let candidates: [Vec<Vec<expr::Id>>; 8] = [
        vec![m.clone()],
        vec![c.clone()],
        vec![traced.gravity.clone(), alt.gravity.clone()],
        vec![traced.momentum.clone(), alt.momentum_root.clone()],
        vec![
            traced.observer_vector.clone(),
            alt.observer_vector.clone(),
            alt.observer_vector_root.clone(),
        ],
        vec![
            traced.bias.clone(),
            alt.bias.clone(),
            alt.bias_root[0].clone(),
            alt.bias_root[1].clone(),
        ],
        vec![
            cat(&[&m, &c, &traced.gravity]),
            cat(&[&m, &c, &alt.gravity]),
            cat(&[&m, &c, &alt.gravity_from_mass]),
        ],
        vec![
            cat(&[&traced.momentum, &traced.observer_vector]),
            cat(&[&traced.momentum, &alt.observer_vector]),
            cat(&[&alt.momentum_root, &alt.observer_vector_root]),
        ],
    ];
    let share_coriolis = model.bodies.len() >= SHARED_CORIOLIS_MIN_BODIES;
    // Large models try one factoring variant only (the optimizer's time is most of theirs).
    let variants: &[u8] = if try_alternatives {
        &[0, 2, optimize::REUSE_EVERY_PASS]
    } else {
        &[VARIANT_LARGE]
    };
    let var_pairs = lanes::mirrored_variables(model, &traced.vars, traced.floating);
    let mirror = optimize::MirrorKeys::new(traced.arena.var_names.len(), &var_pairs);
    let plain = optimize::MirrorKeys::new(traced.arena.var_names.len(), &[]);
    let mut programs: Vec<optimize::Program> = Vec::with_capacity(candidates.len());
    // Each candidate is optimized in its own copy of the traced arena, so that its rewrite
    // does not depend on the nodes other functions' rewrites created (they shift the ids that
    // break the factoring's ties); the winner is copied back node for node.
    let traced_arena = traced.arena.clone();
    for (k, cands) in candidates.iter().enumerate() {
        if k == 1 && share_coriolis {
            // Placeholder, replaced by the fused program below (never emitted).
            programs.push(optimize::schedule(&traced.arena, &[]));
            continue;
        }
        let mut best: Option<(expr::Arena, optimize::Program, usize)> = None;
        let n = if try_alternatives { cands.len() } else { 1 };
        for (c, r) in cands[..n].iter().enumerate() {
            let mut arena = traced_arena.clone();
            let p = optimize::optimize_with(&mut arena, r, CHECK_SEED, variants, &plain)
                .map_err(Error::Emit)?;
            if best
                .as_ref()
                .is_none_or(|b| p.counts.total() < b.1.counts.total())
            {
                best = Some((arena, p, c));
            }
        }
        // The winner again with the mirror's ties broken alike (see `optimize::MirrorKeys`),
        // kept when it emits at least `MIRROR_KEYS_MIN_GAIN` fewer operations, a two-lane pair
        // counting once.
        if let Some((b_arena, b_p, c)) = &mut best
            && !var_pairs.is_empty()
        {
            // Paired operations (not the leaf pairs of angles and velocities); functions long
            // enough to be chunked are emitted without lanes.
            let emitted = |a: &expr::Arena, p: &optimize::Program| {
                let paired = if p.lets.len() <= emit::RELEASE_CHUNK_LIMIT {
                    lanes::pair(a, p, &var_pairs).operands.len()
                } else {
                    0
                };
                p.counts.total().saturating_sub(paired)
            };
            let mut arena = traced_arena.clone();
            let p = optimize::optimize_with(&mut arena, &cands[*c], CHECK_SEED, variants, &mirror)
                .map_err(Error::Emit)?;
            let (new, old) = (emitted(&arena, &p), emitted(b_arena, b_p));
            if new as f64 <= old as f64 * (1.0 - MIRROR_KEYS_MIN_GAIN) {
                *b_arena = arena;
                *b_p = p;
            }
        }
        if let Some((arena, p, _)) = best {
            let roots = traced.arena.import(&arena, &p.roots);
            let program = optimize::schedule(&traced.arena, &roots);
            if program.counts != p.counts {
                return Err(Error::Emit(format!(
                    "codegen internal error: {} changed its operation count when copied back",
                    FUNCTIONS[k].0
                )));
            }
            programs.push(program);
        }
    }
    // Pairing reads a program's lets as a set, so it comes before their order, which then
    // emits a pair's two members together.
    let mut lanes: Vec<lanes::Lanes> = programs
        .iter()
        .map(|p| lanes::pair(&traced.arena, p, &var_pairs))
        .collect();
    for ((p, outputs), l) in programs.iter_mut().zip(OUTPUTS).zip(&lanes) {
        optimize::order_by_columns(&traced.arena, p, outputs, traced.nv, &l.pairs);
    }
    if share_coriolis {
        programs[1] = programs[6].clone();
        lanes[1] = lanes[6].clone();
    }
    let specs: Vec<emit::FunctionSpec<'_>> = FUNCTIONS
        .iter()
        .zip(&programs)
        .enumerate()
        .map(|(k, ((name, doc), program))| emit::FunctionSpec {
            name,
            doc,
            program,
            outputs: OUTPUTS[k],
            takes_v: k == 1 || k >= 3,
            delegate: (k == 1 && share_coriolis).then_some(("mass_coriolis_gravity", 1)),
            lanes: Some(&lanes[k]),
        })
        .collect();
    let source =
        emit::emit_module(model_as_written, &traced, &specs, VERSION).map_err(Error::Emit)?;
    let functions: Vec<FunctionReport> = specs
        .iter()
        .map(|s| FunctionReport {
            name: s.name.to_string(),
            ops: s.program.counts,
            lets: s.program.lets.len(),
            pairs: s.emitted_pairs(),
        })
        .collect();
    let ops_mcg = functions[..3].iter().map(|f| f.ops.total()).sum();
    let ops_observer = functions[3..5].iter().map(|f| f.ops.total()).sum();
    let ops_mcg_fused = functions[6].ops.total();
    let ops_observer_fused = functions[7].ops.total();
    Ok(Generated {
        source,
        report: Report {
            generator_version: VERSION.to_string(),
            model: model.name.clone(),
            floating: traced.floating,
            nj: traced.nj,
            nv: traced.nv,
            bodies: model_as_written.bodies.len(),
            welded: model_as_written.bodies.len() - model.bodies.len(),
            dag_nodes,
            functions,
            ops_mcg,
            ops_mcg_fused,
            ops_observer,
            ops_observer_fused,
            check: residuals,
            cross_check,
            warnings: model_as_written.warnings.clone(),
        },
    })
}

/// Loads, validates and generates a model file.
pub fn generate_file(path: &std::path::Path) -> Result<Generated, Error> {
    let m = model::load(path)?;
    generate(&m)
}
