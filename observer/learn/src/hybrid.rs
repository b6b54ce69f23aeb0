//! The hybrid estimator (issue 14): the joints-only observer's residual, mapped to the
//! aerodynamic force by a learned, physically structured network.
//!
//! # Model
//! The joint rows of the momentum observer's residual are the aerodynamic joint torques τ,
//! estimated from encoders and motor commands only (no load cell; [`observer::estimate`], Joints
//! mode). The joints-only observer turns them into one force per side by a least-squares fit
//! at centres of pressure (`F_cop`), which is where its error comes from. The hybrid
//! ([`Head::CopCorrection`]) keeps that fit and learns a correction that is linear in τ:
//!
//! ```text
//! F_side = F_cop,side(τ) + s_F · C(x_side) · τ̃_side      (C: 2 × joints, world x and z)
//! F      = Σ_sides F_side
//! ```
//!
//! The physics part `F_cop` ([`HybridInputs::cop`]) takes its lateral component from the fit at
//! the kinematic centres ([`observer::estimate::CentreOfPressure::Kinematic`], the joints-only
//! observer's), which halves the per-side lateral error on the nominal training conditions
//! (13.4 → 7.5 %, `cargo run --release -p learn --example cop_validation`), and its x and z
//! components from the fit at the fixed stations, a function of the configuration only, which
//! the network corrects better: on an inner split of the training conditions the hybrid reaches
//! 3.7 / 1.5 % (Fx / Fz) on that baseline and 5.4 / 3.8 % on the kinematic one
//! (`cargo run --release -p learn --example hybrid_baseline`).
//!
//! with τ̃ the side's torques over their training RMS and C the output of an MLP of the
//! side's joint angles and velocities, the crank phase (sin φ, cos φ, sin 2φ, cos 2φ,
//! φ = 2π f t), the frequency and the pitch ([`InputGroups::HYBRID`]).
//!
//! Why this form:
//! - the estimate is linear in the measured torques, so it follows what the observer measures
//!   even where the training set never went: a side that loses 20 % of its torque loses 20 %
//!   of its force, and a gust shows up through τ while the logged wind stays nominal;
//! - one network serves both sides (the right side's coordinates are mirrored by its axes,
//!   so its inputs are those of a mirrored left side);
//! - on the symmetric training grid only the sum of the two sides is seen, so each side's
//!   lateral force cancels and is not determined by any loss. The correction therefore has no
//!   lateral part: each side's lateral force stays the physics' (the centre-of-pressure fit),
//!   and an asymmetric flight still gives a non-zero Fy.
//!
//! The other heads are the ablation's: [`Head::Linear`] (per-plate force components
//! λ = A(x) τ̃ along each plate's normal and chord, no fit: its lateral part is free),
//! [`Head::Affine`] (λ = A τ̃ + b(x)) and [`Head::Direct`] (λ = NN(x), without the residual or
//! with τ̃ as a plain input: a direct map).
//!
//! # Training
//! Target: the force the caller hands in (the inertia-compensated load-cell estimate of the
//! training conditions); at test time no load cell is used. Loss: the mean over samples of
//! the squared force error per axis over the target's RMS per axis (the nearly zero Fy floored
//! at a tenth of the largest axis). Adam with a cosine-decayed rate, seeded (ChaCha8) and
//! single-threaded, so the same inputs and configuration give the same weights. The split by
//! condition is the caller's ([`super::split_conditions`]): every row of a training set comes
//! from a training condition.

use std::time::Instant;

use observer::progress::Progress;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::Error;
use observer::estimate::{CentreOfPressure, CopFit};

use super::adam::Adam;
use super::mlp::{self, Mlp, Workspace};
use super::norm::Normalization;
use super::schedule::{Schedule, finish_epoch, validate_hidden};

/// How the network's output becomes the plate force components λ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Head {
    /// λ = A(x) τ̃: per-plate force components, linear in the measured torques.
    Linear,
    /// λ = A(x) τ̃ + b(x).
    Affine,
    /// λ = b(x): the network alone (with τ̃ among x when [`InputGroups::residual`] is set).
    Direct,
    /// The joints-only observer's per-side force (centre-of-pressure fit of τ) plus a
    /// correction C(x) τ̃ in the world x–z plane: the side's lateral force stays the physics'.
    CopCorrection,
}

/// Which inputs the network sees (besides the torques of a [`Head::Linear`] head).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputGroups {
    /// The side's residual torques as network inputs (only for the ablation's direct map).
    pub residual: bool,
    /// The side's joint angles and velocities.
    pub kinematics: bool,
    /// sin φ, cos φ, sin 2φ, cos 2φ of the crank phase φ = 2π f t.
    pub phase: bool,
    /// Frequency and pitch (known on board: the commanded gait and the attitude).
    pub conditions: bool,
    /// The logged wind (a slow anemometer away from the robot: wrong in a gust).
    pub wind: bool,
}

impl InputGroups {
    /// The hybrid's network inputs: the side's joint angles and velocities, the crank phase,
    /// the frequency and the pitch. The logged wind is left out: outdoors it comes from a slow
    /// anemometer away from the robot, while the residual measures the flow itself.
    pub const HYBRID: InputGroups = InputGroups {
        residual: false,
        kinematics: true,
        phase: true,
        conditions: true,
        wind: false,
    };
}

/// Everything that defines a training run of the hybrid.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridConfig {
    /// Output head.
    pub head: Head,
    /// Network inputs.
    pub inputs: InputGroups,
    /// Hidden layer widths (SiLU).
    pub hidden: Vec<usize>,
    /// Epochs, batch (samples per Adam step, each giving one network row per side), learning
    /// rate, seed and sampled rows.
    pub schedule: Schedule,
}

impl HybridConfig {
    /// A configuration of `head` on `inputs`: 2×64 SiLU and the default [`Schedule`] (40
    /// epochs, batch 256, Adam 2e-3 decayed to 2 %).
    pub fn new(head: Head, inputs: InputGroups) -> Self {
        HybridConfig {
            head,
            inputs,
            hidden: vec![64, 64],
            schedule: Schedule::default(),
        }
    }

    fn validate(&self) -> Result<(), Error> {
        let prefix = |e: Error| Error::new(format!("hybrid: {e}"));
        validate_hidden(&self.hidden).map_err(prefix)?;
        self.schedule.validate().map_err(prefix)?;
        if self.head == Head::Direct && self.inputs == InputGroups::default() {
            return Err(Error::new(
                "hybrid: a direct head needs at least one input group",
            ));
        }
        Ok(())
    }
}

impl Default for InputGroups {
    /// No inputs (for building sets field by field).
    fn default() -> Self {
        InputGroups {
            residual: false,
            kinematics: false,
            phase: false,
            conditions: false,
            wind: false,
        }
    }
}

/// The hybrid's inputs for every sample of one log.
///
/// Per sample and side: the side's residual joint torques, joint angles and velocities (in the
/// side's root-to-wing coordinate order) and the world directions of every plate's normal and
/// chord; per sample: time and conditions.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridInputs {
    /// Sides (2 on the Aerobat).
    pub sides: usize,
    /// Coordinates per side.
    pub joints: usize,
    /// Plates per side.
    pub plates: usize,
    /// Time (s).
    pub t: Vec<f64>,
    /// Logged flapping frequency (Hz).
    pub freq_hz: Vec<f64>,
    /// Logged pitch (°).
    pub pitch_deg: Vec<f64>,
    /// Logged wind (m/s).
    pub wind_mps: Vec<f64>,
    /// Residual joint torques (N·m), `[sample][side][joint]`.
    pub residual: Vec<f64>,
    /// Joint angles (rad), `[sample][side][joint]`.
    pub q: Vec<f64>,
    /// Joint velocities (rad/s), `[sample][side][joint]`.
    pub qd: Vec<f64>,
    /// Plate normal then chord direction (world), `[sample][side][plate][normal, chord][xyz]`.
    pub dirs: Vec<f64>,
    /// The physics part of each side's force (world, N), `[sample][side][xyz]`: x and z from
    /// the centre-of-pressure fit at the fixed stations ([`CentreOfPressure::Fixed`]), y from
    /// the fit at the estimate's centres (the joints-only observer's, by default
    /// [`CentreOfPressure::Kinematic`]). See [`inputs_from_estimate`].
    pub cop: Vec<f64>,
}

impl HybridInputs {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    fn check(&self) -> Result<(), Error> {
        let n = self.len();
        let sj = self.sides * self.joints;
        let ok = self.sides > 0
            && self.joints > 0
            && self.plates > 0
            && [&self.freq_hz, &self.pitch_deg, &self.wind_mps]
                .iter()
                .all(|v| v.len() == n)
            && self.residual.len() == n * sj
            && self.q.len() == n * sj
            && self.qd.len() == n * sj
            && self.dirs.len() == n * self.sides * self.plates * 6
            && self.cop.len() == n * self.sides * 3;
        if ok {
            Ok(())
        } else {
            Err(Error::new("hybrid: inputs of inconsistent sizes"))
        }
    }

    /// The samples `idx` (in that order), e.g. a log's training samples.
    pub fn select(&self, idx: &[usize]) -> HybridInputs {
        let sj = self.sides * self.joints;
        let pick = |v: &[f64], w: usize| -> Vec<f64> {
            idx.iter()
                .flat_map(|&i| v[i * w..(i + 1) * w].iter().copied())
                .collect()
        };
        HybridInputs {
            sides: self.sides,
            joints: self.joints,
            plates: self.plates,
            t: pick(&self.t, 1),
            freq_hz: pick(&self.freq_hz, 1),
            pitch_deg: pick(&self.pitch_deg, 1),
            wind_mps: pick(&self.wind_mps, 1),
            residual: pick(&self.residual, sj),
            q: pick(&self.q, sj),
            qd: pick(&self.qd, sj),
            dirs: pick(&self.dirs, self.sides * self.plates * 6),
            cop: pick(&self.cop, self.sides * 3),
        }
    }

    /// The same inputs with every residual torque set to zero, and with it the per-side
    /// centre-of-pressure force, which is a linear function of those torques (what the
    /// measurement adds is what changes).
    pub fn with_zero_residual(&self) -> HybridInputs {
        let mut z = self.clone();
        z.residual.fill(0.0);
        z.cop.fill(0.0);
        z
    }
}

/// The network's input width for `groups` and `joints` coordinates per side.
fn input_width(groups: InputGroups, joints: usize) -> usize {
    let mut n = 0;
    if groups.residual {
        n += joints;
    }
    if groups.kinematics {
        n += 2 * joints;
    }
    if groups.phase {
        n += 4;
    }
    if groups.conditions {
        n += 2;
    }
    if groups.wind {
        n += 1;
    }
    n
}

/// The network's output width.
fn output_width(head: Head, joints: usize, plates: usize) -> usize {
    let l = 2 * plates;
    match head {
        Head::Linear => l * joints,
        Head::Affine => l * joints + l,
        Head::Direct => l,
        Head::CopCorrection => 2 * joints,
    }
}

/// The raw (unnormalized) network input of side `s` of sample `i`, appended to `out`. A linear
/// head without input groups gets one constant input (A is then a learned constant matrix).
fn push_row(
    inp: &HybridInputs,
    groups: InputGroups,
    scale: &[f64],
    i: usize,
    s: usize,
    out: &mut Vec<f64>,
) {
    let j = inp.joints;
    let at = (i * inp.sides + s) * j;
    if groups.residual {
        for (r, sc) in inp.residual[at..at + j].iter().zip(scale) {
            out.push(r / sc);
        }
    }
    if groups.kinematics {
        out.extend_from_slice(&inp.q[at..at + j]);
        out.extend_from_slice(&inp.qd[at..at + j]);
    }
    if groups.phase {
        out.extend_from_slice(&crate::features::phase_harmonics(inp.freq_hz[i], inp.t[i]));
    }
    if groups.conditions {
        out.extend_from_slice(&[inp.freq_hz[i], inp.pitch_deg[i]]);
    }
    if groups.wind {
        out.push(inp.wind_mps[i]);
    }
    if input_width(groups, j) == 0 {
        out.push(1.0);
    }
}

/// The training record of a hybrid model.
#[derive(Clone, Debug, PartialEq)]
pub struct HybridInfo {
    /// Training samples.
    pub samples: usize,
    /// Conditions trained on.
    pub train_conditions: Vec<usize>,
    /// Mean training loss of each epoch.
    pub loss_history: Vec<f64>,
    /// Wall-clock training time (s).
    pub seconds: f64,
}

/// A trained hybrid estimator.
#[derive(Clone, Debug, PartialEq)]
pub struct Hybrid {
    /// How it was trained.
    pub config: HybridConfig,
    /// The network (normalized inputs; outputs in units of `force_scale` per unit τ̃).
    pub mlp: Mlp,
    /// Input normalization (training statistics).
    pub input_norm: Normalization,
    /// RMS of each side coordinate's residual torque over the training set (N·m).
    pub residual_scale: Vec<f64>,
    /// Force scale s_F (N): the target's RMS over the three axes.
    pub force_scale: f64,
    /// Coordinates and plates per side the model was trained for.
    pub layout: (usize, usize),
    /// Training record.
    pub info: HybridInfo,
}

/// Per-sample force from network outputs `o` (rows `sides`, width `nout`) of one sample.
fn combine(
    head: Head,
    inp: &HybridInputs,
    scale: &[f64],
    force_scale: f64,
    i: usize,
    o: &[f64],
) -> [f64; 3] {
    let (j, l) = (inp.joints, 2 * inp.plates);
    let nout = output_width(head, j, inp.plates);
    let mut f = [0.0; 3];
    for s in 0..inp.sides {
        let row = &o[s * nout..(s + 1) * nout];
        let at = (i * inp.sides + s) * j;
        if head == Head::CopCorrection {
            let cop = &inp.cop[(i * inp.sides + s) * 3..(i * inp.sides + s + 1) * 3];
            for (k, axis) in [0, 2].into_iter().enumerate() {
                let c: f64 = (0..j)
                    .map(|m| row[k * j + m] * inp.residual[at + m] / scale[m])
                    .sum();
                f[axis] += force_scale * c;
            }
            for (fk, c) in f.iter_mut().zip(cop) {
                *fk += c;
            }
            continue;
        }
        let dirs = &inp.dirs[(i * inp.sides + s) * l * 3..(i * inp.sides + s + 1) * l * 3];
        for p in 0..l {
            let mut lambda = match head {
                Head::Direct => row[p],
                Head::CopCorrection => 0.0,
                Head::Linear | Head::Affine => (0..j)
                    .map(|k| row[p * j + k] * inp.residual[at + k] / scale[k])
                    .sum(),
            };
            if head == Head::Affine {
                lambda += row[l * j + p];
            }
            for (fk, d) in f.iter_mut().zip(&dirs[3 * p..3 * p + 3]) {
                *fk += force_scale * lambda * d;
            }
        }
    }
    f
}

impl Hybrid {
    /// Forces (N) for every sample of `inp`, through the batched forward pass.
    pub fn predict(&self, inp: &HybridInputs) -> Result<Vec<[f64; 3]>, Error> {
        inp.check()?;
        if (inp.joints, inp.plates) != self.layout {
            return Err(Error::new(format!(
                "hybrid: trained for {:?} (coordinates, plates) per side, got ({}, {})",
                self.layout, inp.joints, inp.plates
            )));
        }
        const CHUNK: usize = 512;
        let cfg = &self.config;
        let nout = self.mlp.n_outputs();
        let mut ws = Workspace::new(&self.mlp, CHUNK * inp.sides);
        let mut x = Vec::with_capacity(CHUNK * inp.sides * self.mlp.n_inputs());
        let mut out = Vec::with_capacity(inp.len());
        let idx: Vec<usize> = (0..inp.len()).collect();
        for chunk in idx.chunks(CHUNK) {
            x.clear();
            for &i in chunk {
                for s in 0..inp.sides {
                    push_row(inp, cfg.inputs, &self.residual_scale, i, s, &mut x);
                }
            }
            self.input_norm.apply(&mut x);
            let o = mlp::forward(&self.mlp, &x, &mut ws);
            for (r, &i) in chunk.iter().enumerate() {
                let rows = &o[r * inp.sides * nout..(r + 1) * inp.sides * nout];
                out.push(combine(
                    cfg.head,
                    inp,
                    &self.residual_scale,
                    self.force_scale,
                    i,
                    rows,
                ));
            }
        }
        Ok(out)
    }
}

/// One log of a training set: its condition id, inputs and target force.
pub struct TrainingLog<'a> {
    /// Condition id (must be a training condition).
    pub condition: usize,
    /// Inputs of every sample.
    pub inputs: &'a HybridInputs,
    /// Target force (N, world) of every sample.
    pub target: &'a [[f64; 3]],
}

/// Trains a hybrid on `logs` (all from training conditions; statistics come from them).
pub fn train_hybrid(
    logs: &[TrainingLog<'_>],
    cfg: &HybridConfig,
    progress: Option<&dyn Progress>,
) -> Result<Hybrid, Error> {
    cfg.validate()?;
    let start = Instant::now();
    let first = logs
        .first()
        .ok_or_else(|| Error::new("hybrid: no training logs"))?;
    let (sides, joints, plates) = (first.inputs.sides, first.inputs.joints, first.inputs.plates);
    // Selected samples: (log, sample).
    let mut picks = Vec::new();
    for (li, log) in logs.iter().enumerate() {
        log.inputs.check()?;
        if (log.inputs.sides, log.inputs.joints, log.inputs.plates) != (sides, joints, plates) {
            return Err(Error::new("hybrid: training logs of different layouts"));
        }
        if log.target.len() != log.inputs.len() {
            return Err(Error::new(format!(
                "hybrid: condition {}: {} targets for {} samples",
                log.condition,
                log.target.len(),
                log.inputs.len()
            )));
        }
        picks.extend(
            cfg.schedule
                .sampling
                .indices(&log.inputs.t)
                .into_iter()
                .map(|i| (li, i)),
        );
    }
    if picks.is_empty() {
        return Err(Error::new("hybrid: no training samples"));
    }
    // Statistics of the training samples.
    let mut residual_scale = vec![0.0; joints];
    let mut sq = [0.0; 3];
    for &(li, i) in &picks {
        let inp = logs[li].inputs;
        for s in 0..sides {
            for (k, r) in residual_scale.iter_mut().enumerate() {
                *r += inp.residual[(i * sides + s) * joints + k].powi(2);
            }
        }
        for (k, v) in sq.iter_mut().enumerate() {
            *v += logs[li].target[i][k].powi(2);
        }
    }
    let n = picks.len() as f64;
    for r in &mut residual_scale {
        *r = (*r / (n * sides as f64)).sqrt().max(1e-12);
    }
    let rms = sq.map(|v| (v / n).sqrt());
    let force_scale = ((sq[0] + sq[1] + sq[2]) / (3.0 * n)).sqrt().max(1e-12);
    let floor = 0.1 * rms.iter().cloned().fold(0.0, f64::max);
    let weight = rms.map(|r| 1.0 / r.max(floor).max(1e-12).powi(2));

    let n_in = input_width(cfg.inputs, joints).max(1);
    let nout = output_width(cfg.head, joints, plates);
    let mut raw = Vec::with_capacity(picks.len() * sides * n_in);
    for &(li, i) in &picks {
        for s in 0..sides {
            push_row(logs[li].inputs, cfg.inputs, &residual_scale, i, s, &mut raw);
        }
    }
    let input_norm = Normalization::fit(&raw, n_in);
    input_norm.apply(&mut raw);

    let mut sizes = vec![n_in];
    sizes.extend_from_slice(&cfg.hidden);
    sizes.push(nout);
    let sch = &cfg.schedule;
    let mut rng = ChaCha8Rng::seed_from_u64(sch.seed);
    let mut net = Mlp::new(&sizes, &mut rng);
    // The torque map starts small, so that the first steps do not amplify noise.
    let last = net.n_layers() - 1;
    let wo: usize = sizes
        .windows(2)
        .take(last)
        .map(|w| w[0] * w[1] + w[1])
        .sum();
    let last_len = sizes[last] * nout;
    for p in &mut net.params_mut()[wo..wo + last_len] {
        *p *= 0.1;
    }
    let bs = sch.batch_size.min(picks.len());
    let mut ws = Workspace::new(&net, bs * sides);
    let mut grad = vec![0.0; net.params().len()];
    let mut opt = Adam::new(grad.len());
    let mut order: Vec<usize> = (0..picks.len()).collect();
    let total_steps = picks.len().div_ceil(bs) * sch.epochs;
    let mut step = 0usize;
    let mut history = Vec::with_capacity(sch.epochs);
    let (mut bx, mut fake) = (Vec::new(), Vec::new());
    if let Some(pb) = progress {
        pb.start(sch.epochs as u64);
    }
    let l = 2 * plates;
    for _ in 0..sch.epochs {
        order.shuffle(&mut rng);
        let mut epoch_loss = 0.0;
        for batch in order.chunks(bs) {
            bx.clear();
            for &b in batch {
                bx.extend_from_slice(&raw[b * sides * n_in..(b + 1) * sides * n_in]);
            }
            let out = mlp::forward(&net, &bx, &mut ws).to_vec();
            let rows = batch.len() * sides;
            // dL/d(output) per row, then the MSE target that gives exactly that gradient in
            // `mlp::backward` (which uses 2 (o − y) / (rows · nout)).
            let mut g = vec![0.0; rows * nout];
            let mut loss = 0.0;
            for (r, &b) in batch.iter().enumerate() {
                let (li, i) = picks[b];
                let inp = logs[li].inputs;
                let o = &out[r * sides * nout..(r + 1) * sides * nout];
                let f = combine(cfg.head, inp, &residual_scale, force_scale, i, o);
                let y = logs[li].target[i];
                let mut df = [0.0; 3];
                for k in 0..3 {
                    let e = f[k] - y[k];
                    loss += weight[k] * e * e / 3.0;
                    df[k] = 2.0 * weight[k] * e / (3.0 * batch.len() as f64);
                }
                for s in 0..sides {
                    let at = (i * sides + s) * joints;
                    if cfg.head == Head::CopCorrection {
                        let gr = &mut g[(r * sides + s) * nout..(r * sides + s + 1) * nout];
                        for (k, axis) in [0, 2].into_iter().enumerate() {
                            for m in 0..joints {
                                gr[k * joints + m] = force_scale * df[axis] * inp.residual[at + m]
                                    / residual_scale[m];
                            }
                        }
                        continue;
                    }
                    let dirs = &inp.dirs[(i * sides + s) * l * 3..(i * sides + s + 1) * l * 3];
                    let gr = &mut g[(r * sides + s) * nout..(r * sides + s + 1) * nout];
                    for p in 0..l {
                        let d = &dirs[3 * p..3 * p + 3];
                        let gl = force_scale * (d[0] * df[0] + d[1] * df[1] + d[2] * df[2]);
                        match cfg.head {
                            Head::Direct => gr[p] = gl,
                            Head::CopCorrection => {}
                            Head::Linear | Head::Affine => {
                                for k in 0..joints {
                                    gr[p * joints + k] =
                                        gl * inp.residual[at + k] / residual_scale[k];
                                }
                                if cfg.head == Head::Affine {
                                    gr[l * joints + p] = gl;
                                }
                            }
                        }
                    }
                }
            }
            let half_inv_scale = 0.5 * (rows * nout) as f64;
            fake.clear();
            fake.extend(out.iter().zip(&g).map(|(o, gi)| o - gi * half_inv_scale));
            mlp::backward(&net, &bx, &fake, &mut ws, &mut grad);
            opt.step(
                net.params_mut(),
                &grad,
                sch.learning_rate_at(step, total_steps),
            );
            step += 1;
            epoch_loss += loss;
        }
        finish_epoch(epoch_loss / picks.len() as f64, &mut history, progress)
            .map_err(|e| Error::new(format!("hybrid: {e}")))?;
    }
    let mut train_conditions: Vec<usize> = logs.iter().map(|l| l.condition).collect();
    train_conditions.sort_unstable();
    train_conditions.dedup();
    Ok(Hybrid {
        config: cfg.clone(),
        mlp: net,
        input_norm,
        residual_scale,
        force_scale,
        layout: (joints, plates),
        info: HybridInfo {
            samples: picks.len(),
            train_conditions,
            loss_history: history,
            seconds: start.elapsed().as_secs_f64(),
        },
    })
}

/// The hybrid's inputs of a log of `model`, from a Joints-mode estimate of that log
/// (`joints`, which carries the residual) run with `opts`: the velocities are the ones that
/// estimate used (re-estimated zero-phase or the log's), the plate directions come from the
/// nominal model's kinematics at the logged configuration.
pub fn inputs_from_estimate(
    model: &model::Model,
    log: &observer::log::Log,
    joints: &observer::estimate::Estimate,
    opts: &observer::estimate::Options,
) -> Result<HybridInputs, Error> {
    inputs_from_estimate_with(model, log, joints, opts, CentreOfPressure::Fixed)
}

/// [`inputs_from_estimate`] with the x–z baseline of the physics part ([`HybridInputs::cop`])
/// fitted at `xz_centre` instead of the fixed stations (the lateral part always uses the
/// estimate's centres, `opts.centre`): for comparing baselines
/// (`cargo run --release -p learn --example hybrid_baseline`).
pub fn inputs_from_estimate_with(
    model: &model::Model,
    log: &observer::log::Log,
    joints: &observer::estimate::Estimate,
    opts: &observer::estimate::Options,
    xz_centre: CentreOfPressure,
) -> Result<HybridInputs, Error> {
    use observer::log::q_column;
    // The lateral force is the physics' alone (no symmetric training set can correct it), so it
    // comes from the better-validated centres; the x–z baseline that the network corrects stays
    // the fixed-station fit, a function of the configuration only.
    let mut cop = CopFit::with_centre(model, opts.centre)?;
    let mut cop_xz = CopFit::with_centre(model, xz_centre)?;
    let layout = cop.side_layout();
    let joints_per_side = layout.first().map_or(0, |s| s.0.len());
    let plates = layout.first().map_or(0, |s| s.1.len());
    if layout
        .iter()
        .any(|(c, p)| c.len() != joints_per_side || p.len() != plates)
    {
        return Err(Error::new(
            "hybrid: every side needs the same number of coordinates and plates",
        ));
    }
    let (nj, nv) = (model.nj(), model.nv());
    let n = log.len();
    if joints.residual.len() != n * nv {
        return Err(Error::new("hybrid: the estimate does not match the log"));
    }
    let q: Vec<&[f64]> = model
        .coordinates
        .iter()
        .map(|c| log.require(&q_column(c)))
        .collect::<Result<_, _>>()?;
    let qd = observer::estimate::joint_velocities(model, log, opts.velocity)?;
    let base: Vec<&[f64]> = [
        "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22", "px", "py", "pz", "wx",
        "wy", "wz", "vx", "vy", "vz",
    ]
    .iter()
    .map(|c| log.require(c))
    .collect::<Result<_, _>>()?;
    let kin = sim::kinematics::Kinematics::new(model);
    let mut frames = kin.frames();
    let sides = layout.len();
    let mut out = HybridInputs {
        sides,
        joints: joints_per_side,
        plates,
        t: log.require("t")?.to_vec(),
        freq_hz: log.require("freq_hz")?.to_vec(),
        pitch_deg: log.require("pitch_deg")?.to_vec(),
        wind_mps: log.require("wind_mps")?.to_vec(),
        residual: Vec::with_capacity(n * sides * joints_per_side),
        q: Vec::with_capacity(n * sides * joints_per_side),
        qd: Vec::with_capacity(n * sides * joints_per_side),
        dirs: Vec::with_capacity(n * sides * plates * 6),
        cop: Vec::with_capacity(n * sides * 3),
    };
    let wind = log.require("wind_mps")?;
    let mut side_forces = Vec::with_capacity(sides);
    let mut xz_forces = Vec::with_capacity(sides);
    let mut theta = vec![0.0; nj];
    let mut v = vec![0.0; nv];
    for k in 0..n {
        let rot = nalgebra::Matrix3::from_fn(|i, j| base[3 * i + j][k]);
        let pos = nalgebra::Vector3::new(base[9][k], base[10][k], base[11][k]);
        for (c, th) in theta.iter_mut().enumerate() {
            *th = q[c][k];
        }
        for (i, vi) in v.iter_mut().enumerate() {
            *vi = if i < 6 { base[12 + i][k] } else { qd[i - 6][k] };
        }
        kin.update(&mut frames, &rot, &pos, &theta, &v);
        let r = &joints.residual[k * nv + 6..(k + 1) * nv];
        let state = observer::estimate::FitState {
            rotation: &rot,
            position: &pos,
            joints: &theta,
            v: &v,
            wind_mps: wind[k],
        };
        cop.fit_sides(&state, r, &mut side_forces);
        cop_xz.fit_sides(&state, r, &mut xz_forces);
        for (f, g) in side_forces.iter().zip(&xz_forces) {
            out.cop.extend([g.x, f.y, g.z]);
        }
        for (coords, bodies) in &layout {
            for &c in coords {
                out.residual.push(joints.residual[k * nv + 6 + c]);
                out.q.push(q[c][k]);
                out.qd.push(qd[c][k]);
            }
            for &b in bodies {
                let r = &frames.rotation[b];
                out.dirs.extend(r.column(2).iter());
                out.dirs.extend(r.column(0).iter());
            }
        }
    }
    Ok(out)
}

/// Runs the Joints-mode observer over `log` with `opts` and returns its estimate and the
/// hybrid's inputs.
pub fn inputs_from_log(
    model: &model::Model,
    log: &observer::log::Log,
    opts: &observer::estimate::Options,
) -> Result<(observer::estimate::Estimate, HybridInputs), Error> {
    let est = observer::estimate::estimate_log(model, log, observer::estimate::Mode::Joints, opts)?;
    let inputs = inputs_from_estimate(model, log, &est, opts)?;
    Ok((est, inputs))
}
