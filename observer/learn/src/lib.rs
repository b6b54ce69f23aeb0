//! MLP force regression, trained and tested by condition (observer/doc/DESIGN.md §7).
//!
//! - [`features`]: the `paper` and `phase` input sets, computed from log columns;
//! - [`dataset`]: feature rows and target forces of many logs, built from a data directory;
//! - [`split_conditions`]: the seeded 80/20 split by condition (never by sample);
//! - [`mlp`] and [`adam`]: the network and its hand-written backward pass and optimizer;
//! - [`train`] → [`Trained`]: normalized, seeded, deterministic mini-batch training;
//! - [`Trained::predict`]: allocation-free single-sample inference;
//! - [`mod@file`]: the one-JSON-file model format.
//!
//! The target is whatever force the caller hands in: the CLI and the report use the
//! inertia-compensated load-cell measurement (what a real rig has); the synthetic truth is for
//! evaluation only.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod adam;
pub mod dataset;
pub mod features;
pub mod file;
pub mod hybrid;
pub mod mlp;
pub mod norm;
pub mod schedule;
pub mod split;

use std::time::Instant;

use observer::progress::Progress;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use dataset::{
    Dataset, ManifestEntry, Sampling, build_dataset, log_path, read_manifest, truth_target,
};
pub use features::{
    FeatureSet, Features, feature_row, features_from_columns, features_from_log, input_names,
    stroke_coordinates,
};
pub use mlp::Mlp;
pub use norm::Normalization;
pub use schedule::{
    DEFAULT_EPOCHS, MAX_BATCH_SIZE, MAX_DOWNSAMPLE, MAX_EPOCHS, MAX_LAYERS, MAX_WIDTH, Schedule,
};
pub use split::split_conditions;

use adam::Adam;
use mlp::Workspace;

/// A regression error: bad configuration, bad data, or a bad model file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Error(String);

impl Error {
    /// An error with this message.
    pub fn new(msg: impl Into<String>) -> Self {
        Error(msg.into())
    }
}

impl From<observer::Error> for Error {
    fn from(e: observer::Error) -> Self {
        Error(e.to_string())
    }
}

impl From<observer::log::LogError> for Error {
    fn from(e: observer::log::LogError) -> Self {
        Error(e.to_string())
    }
}

impl From<sim::Error> for Error {
    fn from(e: sim::Error) -> Self {
        Error(e.to_string())
    }
}

/// Names of the network's outputs: the force in N, world frame.
pub const OUTPUTS: [&str; 3] = ["fx", "fy", "fz"];

/// The paper's two architectures (both SiLU).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// 2 hidden layers of 64 (the paper's method section).
    PaperMethod,
    /// 3 hidden layers of 128 (the paper's results section); the default.
    #[default]
    PaperResults,
}

impl Preset {
    /// Hidden layer widths.
    pub fn hidden(self) -> Vec<usize> {
        match self {
            Preset::PaperMethod => vec![64, 64],
            Preset::PaperResults => vec![128, 128, 128],
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::PaperMethod => "paper-method",
            Preset::PaperResults => "paper-results",
        }
    }
}

/// Everything that defines a training run. Same configuration and data → same weights.
///
/// Serialized (in the model file's `training.config`) as one flat object: `hidden`,
/// `features`, the [`Schedule`]'s fields, `test_fraction`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Hidden layer widths (SiLU); see [`Preset::hidden`].
    pub hidden: Vec<usize>,
    /// Input features.
    pub features: FeatureSet,
    /// Epochs, batch, learning rate, seed (also the split's) and sampled rows.
    #[serde(flatten)]
    pub schedule: Schedule,
    /// Fraction of the conditions held out for testing.
    pub test_fraction: f64,
}

impl TrainConfig {
    /// The default protocol with a preset's architecture and a feature set.
    pub fn new(preset: Preset, features: FeatureSet) -> Self {
        TrainConfig {
            hidden: preset.hidden(),
            features,
            schedule: Schedule::default(),
            test_fraction: 0.2,
        }
    }

    /// Layer sizes: inputs, hidden…, 3 outputs.
    pub fn sizes(&self) -> Vec<usize> {
        let mut s = vec![self.features.len()];
        s.extend_from_slice(&self.hidden);
        s.push(OUTPUTS.len());
        s
    }

    /// Rejects configurations that cannot train.
    pub fn validate(&self) -> Result<(), Error> {
        schedule::validate_hidden(&self.hidden)?;
        self.schedule.validate()?;
        if !(self.test_fraction >= 0.0 && self.test_fraction < 1.0) {
            return Err(Error::new(format!(
                "test fraction must be in [0, 1) (some conditions must remain for training), \
                 got {}",
                self.test_fraction
            )));
        }
        Ok(())
    }
}

impl Default for TrainConfig {
    /// The default protocol: `paper-results` (3×128) on the paper's five features.
    fn default() -> Self {
        TrainConfig::new(Preset::default(), FeatureSet::Paper)
    }
}

/// What the model file records about how it was trained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainInfo {
    /// The configuration.
    pub config: TrainConfig,
    /// Training rows.
    pub samples: usize,
    /// Conditions trained on.
    pub train_conditions: Vec<usize>,
    /// Conditions held out (filled in by the caller that split).
    #[serde(default)]
    pub test_conditions: Vec<usize>,
    /// Mean training loss (normalized MSE) of each epoch.
    pub loss_history: Vec<f64>,
    /// Wall-clock training time (s). Not saved: a model file depends only on the data and the
    /// configuration, byte for byte (a loaded model reads 0).
    #[serde(skip)]
    pub seconds: f64,
}

/// Fixed buffers of single-sample inference, sized once, and the SIMD level detected then.
#[derive(Clone, Debug)]
struct Scratch {
    a: Vec<f64>,
    b: Vec<f64>,
    arch: mlp::Arch,
}

impl Scratch {
    fn new(mlp: &Mlp) -> Self {
        let w = mlp.sizes().iter().copied().max().unwrap_or(0);
        Scratch {
            a: vec![0.0; w],
            b: vec![0.0; w],
            arch: mlp::Arch::new(),
        }
    }
}

/// A trained network with its feature set and normalization.
#[derive(Clone, Debug)]
pub struct Trained {
    /// Input feature set.
    pub features: FeatureSet,
    /// Input names, in network order ([`features::input_names`] of the model it was
    /// trained for): the log columns `predict` reads.
    pub inputs: Vec<String>,
    /// The network (on normalized inputs and outputs).
    pub mlp: Mlp,
    /// Input normalization (training-set statistics).
    pub input_norm: Normalization,
    /// Output normalization (training-set statistics).
    pub output_norm: Normalization,
    /// How it was trained.
    pub info: TrainInfo,
    scratch: Scratch,
}

impl PartialEq for Trained {
    fn eq(&self, o: &Self) -> bool {
        self.features == o.features
            && self.inputs == o.inputs
            && self.mlp == o.mlp
            && self.input_norm == o.input_norm
            && self.output_norm == o.output_norm
            && self.info == o.info
    }
}

impl Trained {
    /// An untrained model of `config`'s architecture and feature set: seeded initial weights
    /// (as training starts from) and a fixed normalization (mean 0.1, scale 0.7 per column),
    /// for benchmarks and tests whose cost or checks do not depend on the weights.
    pub fn untrained(config: TrainConfig, seed: u64) -> Result<Self, Error> {
        let set = config.features;
        let mlp = Mlp::new(&config.sizes(), &mut ChaCha8Rng::seed_from_u64(seed));
        let norm = |n: usize| Normalization {
            mean: vec![0.1; n],
            std: vec![0.7; n],
        };
        let info = TrainInfo {
            config,
            samples: 0,
            train_conditions: vec![],
            test_conditions: vec![],
            loss_history: vec![],
            seconds: 0.0,
        };
        let inputs = set.inputs().iter().map(|s| s.to_string()).collect();
        Trained::from_parts(set, inputs, mlp, norm(set.len()), norm(OUTPUTS.len()), info)
    }

    /// Assembles a model; checks that the parts fit together.
    pub fn from_parts(
        features: FeatureSet,
        inputs: Vec<String>,
        mlp: Mlp,
        input_norm: Normalization,
        output_norm: Normalization,
        info: TrainInfo,
    ) -> Result<Self, Error> {
        if mlp.n_inputs() != features.len() {
            return Err(Error::new(format!(
                "feature set '{features}' has {} inputs but the network takes {}",
                features.len(),
                mlp.n_inputs()
            )));
        }
        features::check_inputs(features, &inputs)?;
        if mlp.n_outputs() != OUTPUTS.len() {
            return Err(Error::new(format!(
                "the network has {} outputs, expected 3 (fx, fy, fz)",
                mlp.n_outputs()
            )));
        }
        if input_norm.len() != mlp.n_inputs() || output_norm.len() != OUTPUTS.len() {
            return Err(Error::new("normalization sizes do not match the network"));
        }
        if !input_norm.is_valid() || !output_norm.is_valid() {
            return Err(Error::new(
                "normalization has a non-finite mean or a non-positive scale",
            ));
        }
        if mlp.params().iter().any(|p| !p.is_finite()) {
            return Err(Error::new("the network has a non-finite weight"));
        }
        let scratch = Scratch::new(&mlp);
        Ok(Trained {
            features,
            inputs,
            mlp,
            input_norm,
            output_norm,
            info,
            scratch,
        })
    }

    /// Force (N) for one row of features, without allocating: the fixed buffers were sized
    /// when the model was built or loaded. `features` must hold `self.features.len()` values.
    pub fn predict(&mut self, features: &[f64], out: &mut [f64; 3]) {
        let n0 = self.mlp.n_inputs();
        assert_eq!(features.len(), n0, "predict: wrong number of features");
        let Scratch { a, b, arch } = &mut self.scratch;
        for (i, x) in features.iter().enumerate() {
            a[i] = (x - self.input_norm.mean[i]) / self.input_norm.std[i];
        }
        let y = mlp::forward_one(&self.mlp, *arch, a, b);
        for (k, o) in out.iter_mut().enumerate() {
            *o = y[k] * self.output_norm.std[k] + self.output_norm.mean[k];
        }
    }

    /// Forces (N) for many rows, through the batched training-time forward pass.
    pub fn predict_batch(&self, features: &Features) -> Result<Vec<[f64; 3]>, Error> {
        if features.set != self.features {
            return Err(Error::new(format!(
                "the model uses feature set '{}', got '{}'",
                self.features, features.set
            )));
        }
        const CHUNK: usize = 1024;
        let n0 = self.features.len();
        // Buffers for the rows there are, not a whole chunk (zeroing them is not free).
        let mut ws = Workspace::new(&self.mlp, CHUNK.min(features.rows()).max(1));
        let mut out = Vec::with_capacity(features.rows());
        let mut buf = Vec::with_capacity(CHUNK * n0);
        for chunk in features.data.chunks(CHUNK * n0) {
            buf.clear();
            buf.extend_from_slice(chunk);
            self.input_norm.apply(&mut buf);
            let mut y = mlp::forward(&self.mlp, &buf, &mut ws).to_vec();
            self.output_norm.invert(&mut y);
            out.extend(y.chunks_exact(3).map(|r| [r[0], r[1], r[2]]));
        }
        Ok(out)
    }

    /// Forces (N) for every sample of a log.
    pub fn predict_log(&self, log: &observer::log::Log) -> Result<Vec<[f64; 3]>, Error> {
        self.predict_batch(&self.features_of(log)?)
    }

    /// The features of every sample of `log`, read from the columns this network was
    /// trained on ([`Trained::inputs`]).
    pub fn features_of(&self, log: &observer::log::Log) -> Result<Features, Error> {
        features_from_columns(log, self.features, &self.inputs)
    }
}

/// One half of a mini-batch: its gathered rows, pass buffers and gradient.
struct Shard {
    ws: Workspace,
    grad: Vec<f64>,
    bx: Vec<f64>,
    by: Vec<f64>,
}

impl Shard {
    fn new(net: &Mlp, rows: usize, n_in: usize) -> Self {
        Shard {
            ws: Workspace::new(net, rows),
            grad: vec![0.0; net.params().len()],
            bx: Vec::with_capacity(rows * n_in),
            by: Vec::with_capacity(rows * 3),
        }
    }

    /// Mean loss of rows `idx` of (`x`, `y`) and its gradient into `self.grad` (zero if no rows).
    fn gradient(&mut self, net: &Mlp, x: &[f64], y: &[f64], idx: &[usize]) -> f64 {
        if idx.is_empty() {
            self.grad.fill(0.0);
            return 0.0;
        }
        let n_in = net.n_inputs();
        self.bx.clear();
        self.by.clear();
        for &i in idx {
            self.bx.extend_from_slice(&x[i * n_in..(i + 1) * n_in]);
            self.by.extend_from_slice(&y[i * 3..i * 3 + 3]);
        }
        mlp::forward(net, &self.bx, &mut self.ws);
        mlp::backward(net, &self.bx, &self.by, &mut self.ws, &mut self.grad)
    }
}

/// Deterministic mini-batch Adam training on `data`, whose rows must all come from training
/// conditions: the normalization statistics are taken from `data`, so pass the training
/// subset only. Uses up to two threads (rayon) with a fixed split of every batch, so the
/// result depends only on the data and `cfg`, not on the thread count.
pub fn train(
    data: &Dataset,
    cfg: &TrainConfig,
    progress: Option<&dyn Progress>,
) -> Result<Trained, Error> {
    cfg.validate()?;
    if data.features != cfg.features {
        return Err(Error::new(format!(
            "dataset has feature set '{}', configuration asks for '{}'",
            data.features, cfg.features
        )));
    }
    if data.is_empty() {
        return Err(Error::new("no training rows"));
    }
    let start = Instant::now();
    let n_in = data.n_inputs();
    let input_norm = Normalization::fit(&data.x, n_in);
    let output_norm = Normalization::fit(&data.y, 3);
    let mut x = data.x.clone();
    input_norm.apply(&mut x);
    let mut y = data.y.clone();
    output_norm.apply(&mut y);

    let sch = &cfg.schedule;
    let mut rng = ChaCha8Rng::seed_from_u64(sch.seed);
    let mut net = Mlp::new(&cfg.sizes(), &mut rng);
    let n = data.len();
    let bs = sch.batch_size.min(n);
    // Each mini-batch is split into two fixed halves whose gradients are computed in
    // parallel and then combined in a fixed order: the result does not depend on the number
    // of threads, only on the data and the configuration.
    let mut halves = [
        Shard::new(&net, bs.div_ceil(2), n_in),
        Shard::new(&net, bs.div_ceil(2), n_in),
    ];
    let mut grad = vec![0.0; net.params().len()];
    let mut opt = Adam::new(grad.len());
    let mut order: Vec<usize> = (0..n).collect();
    let steps_per_epoch = n.div_ceil(bs);
    let total_steps = steps_per_epoch * sch.epochs;
    let mut step = 0usize;
    let mut history = Vec::with_capacity(sch.epochs);
    if let Some(pb) = progress {
        pb.start(sch.epochs as u64);
    }
    for _epoch in 0..sch.epochs {
        order.shuffle(&mut rng);
        let mut epoch_loss = 0.0;
        for batch in order.chunks(bs) {
            let (first, second) = batch.split_at(batch.len().div_ceil(2));
            let [h0, h1] = &mut halves;
            let (l0, l1) = rayon::join(
                || h0.gradient(&net, &x, &y, first),
                || h1.gradient(&net, &x, &y, second),
            );
            let (n0, n1) = (first.len() as f64, second.len() as f64);
            let nb = n0 + n1;
            for ((g, a), b) in grad.iter_mut().zip(&h0.grad).zip(&h1.grad) {
                *g = (n0 * a + n1 * b) / nb;
            }
            let loss = (n0 * l0 + n1 * l1) / nb;
            epoch_loss += loss * batch.len() as f64;
            opt.step(
                net.params_mut(),
                &grad,
                sch.learning_rate_at(step, total_steps),
            );
            step += 1;
        }
        schedule::finish_epoch(epoch_loss / n as f64, &mut history, progress)?;
    }
    let info = TrainInfo {
        config: cfg.clone(),
        samples: n,
        train_conditions: data.conditions(),
        test_conditions: Vec::new(),
        loss_history: history,
        seconds: start.elapsed().as_secs_f64(),
    };
    Trained::from_parts(
        cfg.features,
        data.inputs.clone(),
        net,
        input_norm,
        output_norm,
        info,
    )
}

/// Per-axis error accumulator: RMSE and NRMSE (RMSE over the RMS of the reference).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    sum_sq_err: [f64; 3],
    sum_sq_ref: [f64; 3],
    count: usize,
}

impl ErrorStats {
    /// Adds one prediction against its reference.
    pub fn add(&mut self, pred: &[f64; 3], reference: &[f64; 3]) {
        for k in 0..3 {
            let e = pred[k] - reference[k];
            self.sum_sq_err[k] += e * e;
            self.sum_sq_ref[k] += reference[k] * reference[k];
        }
        self.count += 1;
    }

    /// Adds the samples of a log from `from` on (e.g. after a warm-up).
    pub fn add_all(&mut self, pred: &[[f64; 3]], reference: &[[f64; 3]], from: usize) {
        for (p, r) in pred.iter().zip(reference).skip(from) {
            self.add(p, r);
        }
    }

    /// Pools another accumulator into this one.
    pub fn merge(&mut self, o: &ErrorStats) {
        for k in 0..3 {
            self.sum_sq_err[k] += o.sum_sq_err[k];
            self.sum_sq_ref[k] += o.sum_sq_ref[k];
        }
        self.count += o.count;
    }

    /// Number of samples.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Number of samples pooled (the same as [`ErrorStats::count`]).
    pub fn len(&self) -> usize {
        self.count
    }

    /// True when no sample was added.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Root mean square error per axis (N); NaN when empty (there is no error to speak of).
    pub fn rmse(&self) -> [f64; 3] {
        let n = self.count as f64;
        self.sum_sq_err.map(|s| (s / n).sqrt())
    }

    /// RMS of the reference per axis (N); NaN when empty.
    pub fn rms_reference(&self) -> [f64; 3] {
        let n = self.count as f64;
        self.sum_sq_ref.map(|s| (s / n).sqrt())
    }

    /// [`ErrorStats::rms_reference`].
    pub fn reference_rms(&self) -> [f64; 3] {
        self.rms_reference()
    }

    /// RMSE over the RMS of the reference, per axis (a fraction, not %). `None` on an axis
    /// whose reference is essentially zero (RMS below [`DEGENERATE_FRACTION`] of the largest
    /// axis's), where a ratio would only measure noise: the symmetric gait's net lateral force
    /// Fy is such an axis. Printed as `n/a`.
    pub fn nrmse(&self) -> [Option<f64>; 3] {
        let rms = self.rms_reference();
        let largest = rms.iter().copied().fold(0.0, f64::max);
        let mut out = [None; 3];
        for (k, o) in out.iter_mut().enumerate() {
            if rms[k] > DEGENERATE_FRACTION * largest {
                *o = Some((self.sum_sq_err[k] / self.sum_sq_ref[k]).sqrt());
            }
        }
        out
    }
}

/// An axis whose reference RMS is below this fraction of the largest axis's has no NRMSE.
pub const DEGENERATE_FRACTION: f64 = 0.02;

/// A percentage with one decimal, or `n/a` for an undefined NRMSE.
pub fn percent(x: Option<f64>) -> String {
    x.map_or_else(|| "n/a".to_string(), |v| format!("{:.1} %", 100.0 * v))
}

/// A reference force for evaluation: given a log, one force per sample.
pub type ReferenceFn<'a> = &'a (dyn Fn(&observer::log::Log) -> Result<Vec<[f64; 3]>, Error> + Sync);

/// Evaluates `model` on every sample of the listed logs after `warmup_s` (full rate, no
/// downsampling) against each reference in `references`; returns one pooled accumulator per
/// reference. Logs are read once each, in parallel; pooling follows `entries` order.
pub fn evaluate(
    model: &Trained,
    dir: &std::path::Path,
    entries: &[ManifestEntry],
    warmup_s: f64,
    references: &[ReferenceFn<'_>],
) -> Result<Vec<ErrorStats>, Error> {
    use rayon::prelude::*;
    let per_log: Vec<Result<Vec<ErrorStats>, Error>> = entries
        .par_iter()
        .map(|entry| {
            let path = log_path(dir, entry);
            let log = observer::log::Log::read(&path).map_err(|e| Error::new(e.to_string()))?;
            let pred = model
                .predict_log(&log)
                .map_err(|e| Error::new(format!("{}: {e}", path.display())))?;
            let t = log.require("t").map_err(|e| Error::new(e.to_string()))?;
            let from = Sampling {
                downsample: 1,
                warmup_s,
            }
            .indices(t)
            .first()
            .copied()
            .unwrap_or(t.len());
            references
                .iter()
                .map(|r| {
                    let y = r(&log)
                        .map_err(|e| Error::new(format!("{}: reference: {e}", path.display())))?;
                    if y.len() != pred.len() {
                        return Err(Error::new(format!(
                            "{}: reference has {} samples, the log {}",
                            path.display(),
                            y.len(),
                            pred.len()
                        )));
                    }
                    let mut s = ErrorStats::default();
                    s.add_all(&pred, &y, from);
                    Ok(s)
                })
                .collect()
        })
        .collect();
    let mut total = vec![ErrorStats::default(); references.len()];
    for stats in per_log {
        for (t, s) in total.iter_mut().zip(stats?) {
            t.merge(&s);
        }
    }
    Ok(total)
}

/// The inertia-compensated load-cell measurement of the aerodynamic force (the momentum
/// observer in load-cell mode, observer/doc/DESIGN.md §5): the training target of the CLI and the report.
pub fn load_cell_target(
    model: &model::Model,
    opts: observer::estimate::Options,
) -> impl Fn(&observer::log::Log) -> Result<Vec<[f64; 3]>, Error> + Sync + '_ {
    move |log| {
        Ok(
            observer::estimate::estimate_log(
                model,
                log,
                observer::estimate::Mode::LoadCell,
                &opts,
            )?
            .force,
        )
    }
}
