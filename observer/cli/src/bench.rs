//! Benchmarks behind `aerobat bench`: the compiled dynamics against the numeric reference.
//!
//! Each benchmark cycles through a pool of seeded random states (so inputs vary per call and
//! nothing can be constant-folded), passes inputs and outputs through
//! [`std::hint::black_box`], and times batches of calls. A batch is sized to take about
//! [`Options::batch_seconds`]; the reported figure is the median over [`Options::batches`]
//! batches of (batch time / calls), which shrugs off the interference of other processes on a
//! shared machine better than a mean: batches are short (0.1 ms by default) so that most of them
//! run inside one scheduler time slice, and the median is an uninterrupted batch. The fastest
//! batch is reported too (`min_ns`).
//!
//! Names: `mcg` is M+C+G from the fused `mass_coriolis_gravity` (what a caller wanting all three
//! uses), `mcg_separate` three separate calls; likewise `momentum_observer_vector` (fused) and
//! `…_separate`. The slice interface has no fused entry, so there `mcg` is three calls.
//!
//! The `vs reference` column divides medians measured one after the other; the M+C+G
//! speed-up target is measured side by side instead ([`ratio_interleaved`]: alternating
//! batches, median of per-round ratios), which load changes on a shared machine cannot skew.
//!
//! The pipeline models (`generated::for_each_pipeline_model!`: Aerobat, the flapper) are timed
//! through their typed modules (nalgebra static types, what the observer calls). Other built-in
//! models go through the registry's slice interface, which adds the copy of q, v and the
//! outputs (reported as `interface: "slice"`).

use generated::{Dynamics, FloatingConfig};
use model::Model;
use nalgebra::{DMatrix, DVector, Rotation3, SVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rbd::reference::{Data, Reference, State};
use serde::Serialize;
use std::hint::black_box;
use std::time::Instant;
/// Timing options.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Number of timed batches (the median is taken over them).
    pub batches: usize,
    /// Target duration of one batch (s).
    pub batch_seconds: f64,
    /// Number of distinct random input states cycled through.
    pub pool: usize,
    /// Seed of the input states.
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            batches: 501,
            batch_seconds: 1e-4,
            pool: 64,
            seed: 7,
        }
    }
}

/// One timed function.
#[derive(Clone, Debug, Serialize)]
pub struct Timing {
    /// Benchmark name (`mass_matrix`, `reference_mass_matrix`, …).
    pub name: String,
    /// Median time per call over the batches (ns).
    pub median_ns: f64,
    /// Fastest batch (ns per call).
    pub min_ns: f64,
    /// Calls per batch.
    pub calls_per_batch: usize,
    /// Name of the reference benchmark this one is compared with, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<String>,
    /// reference median / this median: how many times faster the compiled code is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speedup_vs_reference: Option<f64>,
}

/// A performance target and whether this run met it.
#[derive(Clone, Debug, Serialize)]
pub struct Target {
    /// What is compared.
    pub what: String,
    /// Measured value.
    pub measured: f64,
    /// The target.
    pub target: String,
    /// True when met.
    pub met: bool,
}

/// Result of `aerobat bench`.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Model name.
    pub model: String,
    /// Generalized velocities.
    pub nv: usize,
    /// `typed` (nalgebra static types) or `slice` (registry function pointers).
    pub interface: String,
    /// Batches per benchmark.
    pub batches: usize,
    /// Distinct input states.
    pub pool: usize,
    /// Every benchmark.
    pub results: Vec<Timing>,
    /// The targets (Aerobat only).
    pub targets: Vec<Target>,
}

/// Times `f(i)` for i = 0, 1, 2, …: median ns per call over batches.
pub fn measure(name: &str, opts: &Options, mut f: impl FnMut(usize)) -> Timing {
    let start = Instant::now();
    let now = || start.elapsed().as_secs_f64() * 1e9;
    let calls = calibrate(opts, &mut f);
    let mut i = 0usize;
    let mut samples = Vec::with_capacity(opts.batches.max(1));
    for _ in 0..opts.batches.max(1) {
        let t = now();
        for _ in 0..calls {
            f(i);
            i = i.wrapping_add(1);
        }
        samples.push((now() - t) / calls as f64);
    }
    samples.sort_by(f64::total_cmp);
    Timing {
        name: name.to_string(),
        median_ns: samples[samples.len() / 2],
        min_ns: samples[0],
        calls_per_batch: calls,
        reference: None,
        speedup_vs_reference: None,
    }
}

/// Calls per batch so that a batch of `f` takes about `opts.batch_seconds` (also warms up).
fn calibrate(opts: &Options, f: &mut impl FnMut(usize)) -> usize {
    let target = opts.batch_seconds * 1e9;
    let mut calls = 1usize;
    loop {
        let t = Instant::now();
        for i in 0..calls {
            f(i);
        }
        if t.elapsed().as_secs_f64() * 1e9 >= target || calls >= 1 << 24 {
            return calls;
        }
        calls *= 2;
    }
}

/// The speed ratio of `slow` over `fast` measured side by side: batches of the two alternate,
/// and the result is the median over rounds of (ns per call of `slow`) / (ns per call of
/// `fast`) within one round, so that load changes during the run affect both alike.
pub fn ratio_interleaved(
    opts: &Options,
    mut fast: impl FnMut(usize),
    mut slow: impl FnMut(usize),
) -> f64 {
    let (ca, cb) = (calibrate(opts, &mut fast), calibrate(opts, &mut slow));
    let mut ratios = Vec::with_capacity(opts.batches.max(1));
    let mut i = 0usize;
    for _ in 0..opts.batches.max(1) {
        let t = Instant::now();
        for _ in 0..ca {
            fast(i);
            i = i.wrapping_add(1);
        }
        let ta = t.elapsed().as_secs_f64() / ca as f64;
        let t = Instant::now();
        for _ in 0..cb {
            slow(i);
            i = i.wrapping_add(1);
        }
        let tb = t.elapsed().as_secs_f64() / cb as f64;
        ratios.push(tb / ta);
    }
    ratios.sort_by(f64::total_cmp);
    ratios[ratios.len() / 2]
}

/// Side-by-side speed-up of the compiled fused M+C+G of model `D` over the reference's three
/// calls ([`ratio_interleaved`]).
fn typed_mcg_speedup<D, const NJ: usize, const NV: usize>(
    model: &Model,
    opts: &Options,
) -> Result<f64, String>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    let states = random_states(model, opts.pool, opts.seed);
    let typed = typed_pool::<NJ, NV>(D::NAME, &states)?;
    let r = Reference::new(model);
    let mut d = Data::new(&r);
    let nv = r.nv();
    let (mut m, mut c, mut g) = (
        DMatrix::zeros(nv, nv),
        DMatrix::zeros(nv, nv),
        DVector::zeros(nv),
    );
    let n = states.len();
    Ok(ratio_interleaved(
        opts,
        |i| {
            let (q, v) = black_box(&typed[i % n]);
            black_box(D::mass_coriolis_gravity(q, v));
        },
        |i| {
            let (s, v) = black_box(&states[i % n]);
            r.mass_matrix_into(&mut d, s, &mut m);
            r.coriolis_matrix_into(&mut d, s, v, &mut c);
            r.gravity_into(&mut d, s, &mut g);
            black_box((&m, &c, &g));
        },
    ))
}

/// Seeded random states in the reference layout: any rotation, |p| ≤ 1, θ ∈ [−π, π], velocities
/// at flapping scale (body 5 rad/s, linear 2 m/s, joints 33 rad/s).
pub fn random_states(model: &Model, n: usize, seed: u64) -> Vec<(State, DVector<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let floating = model.base == model::Base::Floating;
    (0..n.max(1))
        .map(|_| {
            let w = Vector3::from_fn(|_, _| rng.random_range(-3.0..3.0));
            let mut s = State::from_joints(DVector::from_fn(model.nj(), |_, _| {
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI)
            }));
            if floating {
                s.rotation = Rotation3::new(w).into_inner();
                s.position = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            }
            let v = DVector::from_fn(model.nv(), |k, _| {
                let scale = match (floating, k) {
                    (true, 0..3) => 5.0,
                    (true, 3..6) => 2.0,
                    _ => 33.0,
                };
                scale * rng.random_range(-1.0..1.0)
            });
            (s, v)
        })
        .collect()
}

/// The registry's flat q of a reference state.
pub fn flat_q(s: &State, floating: bool) -> Vec<f64> {
    let mut q = Vec::with_capacity(12 + s.joints.len());
    if floating {
        for i in 0..3 {
            for j in 0..3 {
                q.push(s.rotation[(i, j)]);
            }
        }
        q.extend(s.position.iter());
    }
    q.extend(s.joints.iter());
    q
}

/// Times the numeric reference: M, C, G, M+C+G and C v + G.
pub fn reference_timings(model: &Model, opts: &Options) -> Vec<Timing> {
    let r = Reference::new(model);
    let mut d = Data::new(&r);
    let pool = random_states(model, opts.pool, opts.seed);
    let n = pool.len();
    let nv = r.nv();
    let mut m = DMatrix::zeros(nv, nv);
    let mut c = DMatrix::zeros(nv, nv);
    let mut g = DVector::zeros(nv);
    let mut out = Vec::new();
    out.push(measure("reference_mass_matrix", opts, |i| {
        r.mass_matrix_into(&mut d, black_box(&pool[i % n].0), &mut m);
        black_box(&m);
    }));
    out.push(measure("reference_coriolis_matrix", opts, |i| {
        let (s, v) = black_box(&pool[i % n]);
        r.coriolis_matrix_into(&mut d, s, v, &mut c);
        black_box(&c);
    }));
    out.push(measure("reference_gravity", opts, |i| {
        r.gravity_into(&mut d, black_box(&pool[i % n].0), &mut g);
        black_box(&g);
    }));
    out.push(measure("reference_mcg", opts, |i| {
        let (s, v) = black_box(&pool[i % n]);
        r.mass_matrix_into(&mut d, s, &mut m);
        r.coriolis_matrix_into(&mut d, s, v, &mut c);
        r.gravity_into(&mut d, s, &mut g);
        black_box((&m, &c, &g));
    }));
    out.push(measure("reference_bias", opts, |i| {
        let (s, v) = black_box(&pool[i % n]);
        r.bias_into(&mut d, s, v, &mut g);
        black_box(&g);
    }));
    out
}

/// One typed input of a floating compiled model: configuration and velocity.
type TypedInput<const NJ: usize, const NV: usize> = (FloatingConfig<NJ>, SVector<f64, NV>);

/// Reference states as the typed inputs of a floating compiled model.
fn typed_pool<const NJ: usize, const NV: usize>(
    name: &str,
    states: &[(State, DVector<f64>)],
) -> Result<Vec<TypedInput<NJ, NV>>, String> {
    states
        .iter()
        .map(|(s, v)| {
            let ok = s.joints.len() == NJ && v.len() == NV;
            ok.then(|| {
                (
                    FloatingConfig {
                        rotation: s.rotation,
                        position: s.position,
                        joints: SVector::<f64, NJ>::from_fn(|i, _| s.joints[i]),
                    },
                    SVector::<f64, NV>::from_fn(|i, _| v[i]),
                )
            })
            .ok_or_else(|| format!("{name}: model file and compiled module disagree on sizes"))
        })
        .collect()
}

/// Times a floating compiled model through its typed module (the observer's interface).
fn typed_timings<D, const NJ: usize, const NV: usize>(
    model: &Model,
    opts: &Options,
) -> Result<Vec<Timing>, String>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    let pool = typed_pool::<NJ, NV>(D::NAME, &random_states(model, opts.pool, opts.seed))?;
    let n = pool.len();
    let mut out = Vec::new();
    out.push(measure("mass_matrix", opts, |i| {
        black_box(D::mass_matrix(black_box(&pool[i % n].0)));
    }));
    out.push(measure("coriolis_matrix", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::coriolis_matrix(q, v));
    }));
    out.push(measure("gravity", opts, |i| {
        black_box(D::gravity(black_box(&pool[i % n].0)));
    }));
    out.push(measure("mcg", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::mass_coriolis_gravity(q, v));
    }));
    out.push(measure("mcg_separate", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::mass_matrix(q));
        black_box(D::coriolis_matrix(q, v));
        black_box(D::gravity(q));
    }));
    out.push(measure("momentum", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::momentum(q, v));
    }));
    out.push(measure("observer_vector", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::observer_vector(q, v));
    }));
    out.push(measure("momentum_observer_vector", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::momentum_observer_vector(q, v));
    }));
    out.push(measure("momentum_observer_vector_separate", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::momentum(q, v));
        black_box(D::observer_vector(q, v));
    }));
    out.push(measure("bias", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box(D::bias(q, v));
    }));
    // One full observer update (momentum, drift, finiteness checks, filter), as run per sample.
    let mut obs = observer::momentum::MomentumObserver::<D, NV>::uniform(
        observer::estimate::DEFAULT_GAIN,
        7000.0,
    )
    .map_err(|e| e.to_string())?;
    let tau = SVector::<f64, NV>::zeros();
    out.push(measure("observer_step", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        let _ = black_box(obs.step(q, v, black_box(&tau)).map(|r| r[0]));
    }));
    out.push(simulate_timing::<D, NJ, NV>(model)?);
    Ok(out)
}

/// The typed timings and the side-by-side M+C+G speed-up of pipeline model `name`, or `None`
/// when it is not one (the other models are timed through the slice interface).
fn typed_dispatch(
    name: &str,
    model: &Model,
    opts: &Options,
) -> Result<Option<(Vec<Timing>, f64)>, String> {
    macro_rules! dispatch {
        ($(($m:ident, $nj:literal, $nv:literal))*) => {
            match name {
                $(stringify!($m) => Ok(Some((
                    typed_timings::<generated::$m::Model, $nj, $nv>(model, opts)?,
                    typed_mcg_speedup::<generated::$m::Model, $nj, $nv>(model, opts)?,
                ))),)*
                _ => Ok(None),
            }
        };
    }
    generated::for_each_pipeline_model!(dispatch)
}

/// Runs of [`simulate_timing`] (the median is reported).
const SIMULATE_RUNS: usize = 3;

/// `simulate_10s_tethered`: one whole 10 s tethered condition at 7 kHz (f = 3 Hz, 1 m/s,
/// −10°, aerodynamics on), timed end to end; median (and fastest) of [`SIMULATE_RUNS`] runs,
/// in ns per run.
fn simulate_timing<D, const NJ: usize, const NV: usize>(model: &Model) -> Result<Timing, String>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    use sim::{Condition, SimOptions, Simulator, SineGait};
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 1.0,
        pitch_deg: -10.0,
    };
    let opts = SimOptions {
        seconds: 10.0,
        ..SimOptions::default()
    };
    let gait = SineGait::from_model(model, cond.freq_hz).map_err(|e| e.to_string())?;
    let mut sim = Simulator::<D, NJ, NV>::new(model).map_err(|e| e.to_string())?;
    let mut runs = Vec::with_capacity(SIMULATE_RUNS);
    for _ in 0..SIMULATE_RUNS {
        let t = Instant::now();
        let mut samples = 0usize;
        sim.run(black_box(&cond), &opts, &gait, |s| {
            samples += 1;
            black_box(s.load_cell[0]);
        })
        .map_err(|e| e.to_string())?;
        black_box(samples);
        runs.push(t.elapsed().as_secs_f64() * 1e9);
    }
    runs.sort_by(f64::total_cmp);
    Ok(Timing {
        name: "simulate_10s_tethered".into(),
        median_ns: runs[runs.len() / 2],
        min_ns: runs[0],
        calls_per_batch: 1,
        reference: None,
        speedup_vs_reference: None,
    })
}

/// Rows per call of the batched MLP benchmark.
const MLP_BATCH_ROWS: usize = 256;

/// MLP inference of the default preset (`paper-results`, 3×128 SiLU, `paper` features; seeded
/// random weights, the cost does not depend on their values): `mlp_predict` is one sample
/// through the allocation-free path, `mlp_predict_batch_per_sample` the cost per sample of
/// [`learn::Trained::predict_batch`] on 256 rows (short enough
/// for a batch to run inside one time slice, see the module docs).
fn mlp_timings(opts: &Options) -> Result<Vec<Timing>, String> {
    use learn::{Features, TrainConfig, Trained};
    let cfg = TrainConfig::default();
    let set = cfg.features;
    let mut model = Trained::untrained(cfg, opts.seed).map_err(|e| e.to_string())?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let rows: Vec<Vec<f64>> = (0..opts.pool.max(1))
        .map(|_| {
            (0..set.len())
                .map(|_| rng.random_range(-2.0..2.0))
                .collect()
        })
        .collect();
    let mut out = [0.0; 3];
    let single = measure("mlp_predict", opts, |i| {
        model.predict(black_box(&rows[i % rows.len()]), &mut out);
        black_box(&out);
    });
    let feats = Features {
        set,
        data: (0..MLP_BATCH_ROWS * set.len())
            .map(|_| rng.random_range(-2.0..2.0))
            .collect(),
    };
    let mut failed = None;
    let mut batch = measure("mlp_predict_batch_per_sample", opts, |_| {
        match model.predict_batch(black_box(&feats)) {
            Ok(y) => drop(black_box(y)),
            Err(e) => failed = Some(e.to_string()),
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    batch.median_ns /= MLP_BATCH_ROWS as f64;
    batch.min_ns /= MLP_BATCH_ROWS as f64;
    Ok(vec![single, batch])
}

/// Times any built-in model through the registry's slice interface.
fn slice_timings(entry: &generated::ModelEntry, model: &Model, opts: &Options) -> Vec<Timing> {
    let pool: Vec<(Vec<f64>, Vec<f64>)> = random_states(model, opts.pool, opts.seed)
        .iter()
        .map(|(s, v)| (flat_q(s, entry.floating), v.as_slice().to_vec()))
        .collect();
    let n = pool.len();
    let nv = entry.nv;
    let (mut m, mut c, mut g, mut x) = (
        vec![0.0; nv * nv],
        vec![0.0; nv * nv],
        vec![0.0; nv],
        vec![0.0; nv],
    );
    let mut out = Vec::new();
    out.push(measure("mass_matrix", opts, |i| {
        black_box((entry.mass_matrix)(black_box(&pool[i % n].0), &mut m));
        black_box(&m);
    }));
    out.push(measure("coriolis_matrix", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box((entry.coriolis_matrix)(q, v, &mut c));
        black_box(&c);
    }));
    out.push(measure("gravity", opts, |i| {
        black_box((entry.gravity)(black_box(&pool[i % n].0), &mut g));
        black_box(&g);
    }));
    out.push(measure("mcg", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box((entry.mass_matrix)(q, &mut m));
        black_box((entry.coriolis_matrix)(q, v, &mut c));
        black_box((entry.gravity)(q, &mut g));
        black_box((&m, &c, &g));
    }));
    out.push(measure("momentum", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box((entry.momentum)(q, v, &mut x));
        black_box(&x);
    }));
    out.push(measure("observer_vector", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box((entry.observer_vector)(q, v, &mut x));
        black_box(&x);
    }));
    out.push(measure("momentum_observer_vector", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box((entry.momentum)(q, v, &mut x));
        black_box((entry.observer_vector)(q, v, &mut g));
        black_box((&x, &g));
    }));
    out.push(measure("bias", opts, |i| {
        let (q, v) = black_box(&pool[i % n]);
        black_box((entry.bias)(q, v, &mut x));
        black_box(&x);
    }));
    out
}

/// Runs every benchmark of built-in model `entry` (whose parsed file is `model`).
pub fn run(entry: &generated::ModelEntry, model: &Model, opts: &Options) -> Result<Report, String> {
    if entry.nv != model.nv() || entry.floating != (model.base == model::Base::Floating) {
        return Err(format!(
            "model '{}': the compiled module and the model file disagree (nv {} vs {})",
            entry.name,
            entry.nv,
            model.nv()
        ));
    }
    let (mut results, speedup) = match typed_dispatch(entry.name, model, opts)? {
        Some((t, speedup)) => (t, Some(speedup)),
        None => (slice_timings(entry, model, opts), None),
    };
    let typed = speedup.is_some();
    if typed {
        results.extend(mlp_timings(opts)?);
    }
    let reference = reference_timings(model, opts);
    let find = |name: &str| {
        reference
            .iter()
            .find(|t| t.name == name)
            .map(|t| t.median_ns)
    };
    let pairs = [
        ("mass_matrix", "reference_mass_matrix"),
        ("coriolis_matrix", "reference_coriolis_matrix"),
        ("gravity", "reference_gravity"),
        ("mcg", "reference_mcg"),
        ("mcg_separate", "reference_mcg"),
        ("bias", "reference_bias"),
    ];
    for t in &mut results {
        if let Some((_, r)) = pairs.iter().find(|(c, _)| *c == t.name)
            && let Some(rn) = find(r)
        {
            t.reference = Some((*r).to_string());
            t.speedup_vs_reference = Some(rn / t.median_ns);
        }
    }
    let mut targets = Vec::new();
    // The targets are Aerobat's figures.
    if let Some(speedup) = speedup.filter(|_| entry.name == "aerobat") {
        let get = |name: &str| results.iter().find(|t| t.name == name);
        if let Some(mcg) = get("mcg") {
            targets.push(Target {
                what: "compiled M+C+G speed-up over the reference (interleaved batches)".into(),
                measured: speedup,
                target: ">= 15x".into(),
                met: speedup >= 15.0,
            });
            targets.push(Target {
                what: "compiled M+C+G (ns)".into(),
                measured: mcg.median_ns,
                target: "<= ~450 ns".into(),
                met: mcg.median_ns <= 450.0,
            });
        }
        if let Some(mo) = get("momentum_observer_vector") {
            targets.push(Target {
                what: "compiled momentum + observer_vector (ns)".into(),
                measured: mo.median_ns,
                target: "<= ~250 ns".into(),
                met: mo.median_ns <= 250.0,
            });
        }
        for (name, what) in [
            ("mlp_predict", "MLP 3x128 inference, one sample (ns)"),
            (
                "mlp_predict_batch_per_sample",
                "MLP 3x128 inference, batched, per sample (ns)",
            ),
        ] {
            if let Some(t) = get(name) {
                targets.push(Target {
                    what: what.into(),
                    measured: t.median_ns,
                    target: "<= 2000 ns".into(),
                    met: t.median_ns <= 2000.0,
                });
            }
        }
        if let Some(sim) = get("simulate_10s_tethered") {
            targets.push(Target {
                what: "simulate one 10 s tethered condition at 7 kHz (s)".into(),
                measured: sim.median_ns * 1e-9,
                target: "<= 1 s".into(),
                met: sim.median_ns <= 1e9,
            });
        }
        if let Some(st) = get("observer_step") {
            targets.push(Target {
                what: "observer step: momentum + observer_vector + update (ns)".into(),
                measured: st.median_ns,
                target: "<= 150 ns".into(),
                met: st.median_ns <= 150.0,
            });
        }
    }
    results.extend(reference);
    Ok(Report {
        model: entry.name.to_string(),
        nv: entry.nv,
        interface: if typed { "typed" } else { "slice" }.into(),
        batches: opts.batches,
        pool: opts.pool,
        results,
        targets,
    })
}

/// A fixed-width table of a report (for the terminal).
pub fn table(r: &Report) -> String {
    let mut s = format!(
        "model {} (nv = {}, {} interface; median of {} batches, {} input states)\n",
        r.model, r.nv, r.interface, r.batches, r.pool
    );
    s.push_str(&format!(
        "{:<28} {:>12} {:>14}\n",
        "function", "median ns", "vs reference"
    ));
    for t in &r.results {
        let ratio = t
            .speedup_vs_reference
            .map(|x| format!("{x:.1}x faster"))
            .unwrap_or_default();
        s.push_str(&format!(
            "{:<28} {:>12.1} {:>14}\n",
            t.name, t.median_ns, ratio
        ));
    }
    for t in &r.targets {
        s.push_str(&format!(
            "target: {}: {:.1} ({}) {}\n",
            t.what,
            t.measured,
            t.target,
            if t.met { "MET" } else { "NOT MET" }
        ));
    }
    s
}
