//! `aerobat reproduce`: the paper's study end to end (observer/doc/DESIGN.md §8).
//!
//! Stages: generate the grid's logs → read them back and run the observer in the load-cell
//! and joints-only modes → train the MLP on the training conditions with both feature sets →
//! score every estimator on the held-out conditions → table, `report.json`, figures.
//!
//! The logs go through the same reader as a real rig's logs. Every estimator is scored on the
//! same held-out samples, after a warm-up that skips the controller's and the observer's
//! start-up transients.

use super::{Bar, CliResult};
use crate::figures::{self, FigureData, SeriesLabels};
use crate::report::{Conditions, ErrorAccumulator, Paper, Report, Scores, Timings};
use learn::{self as regression, Dataset, FeatureSet, Features, Preset, TrainConfig};
use observer::estimate::{self, Mode};
use observer::log::Log;
use observer::progress::Progress;
use rayon::prelude::*;
use sim::gait::Gait;
use sim::rig::{GenerateOptions, Grid, ManifestEntry, generate_grid};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `aerobat reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory: logs/, report.json, fx.svg, fy.svg, fz.svg.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Reduced run for CI: 8 conditions of 1.5 s, short training (well under a minute).
    #[arg(long)]
    pub quick: bool,
    /// Seconds simulated per condition (default: the model's `rig.seconds`, 1.5 s with --quick).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Seed of the sensor noise, the split and the training.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Estimator settings of the observer rows (offline processing by default).
    #[command(flatten)]
    pub estimate: super::EstimateArgs,
    /// Training epochs per regression (default: the regression's default, 6 with --quick).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Samples skipped at the start of every log before scoring (s).
    #[arg(long, default_value_t = 0.25)]
    pub warmup: f64,
    /// The model of the study (`--model NAME`, `--model-file FILE`).
    #[command(flatten)]
    pub model: super::ModelArgs,
}

/// Bins per plunge angle of the paper-feature floor (≈ 0.03 rad wide over the stroke).
const FLOOR_BINS: usize = 64;

/// Everything the study keeps of one condition after reading its log.
pub(super) struct Condition {
    pub(super) entry: ManifestEntry,
    pub(super) t: Vec<f64>,
    pub(super) truth: Vec<[f64; 3]>,
    pub(super) measured: Vec<[f64; 3]>,
    /// The real-time load-cell observer (causal, logged velocities).
    pub(super) causal: Vec<[f64; 3]>,
    pub(super) joints: Vec<[f64; 3]>,
    pub(super) paper: Features,
    pub(super) phase: Features,
    /// The hybrid estimator's inputs.
    pub(super) hybrid: super::hybrid_study::HybridData,
}

/// Runs `aerobat reproduce`.
pub fn run(args: Args) -> CliResult {
    let start = Instant::now();
    let mut timings = Timings::default();
    let est_opts = args.estimate.options()?;
    if !(args.warmup.is_finite() && args.warmup >= 0.0) {
        return Err(format!("--warmup must be non-negative, got {}", args.warmup).into());
    }
    let model = args.model.resolve()?;
    let gait = Gait::from_model(&model)?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("{}: cannot create directory: {e}", args.out.display()))?;

    // 1. Generate.
    let mut gen_opts = GenerateOptions::from_model(&model, args.out.join("logs"))?;
    gen_opts.seed = args.seed;
    if args.quick {
        gen_opts.grid = Grid {
            freq_hz: vec![3.0, 4.0],
            wind_mps: vec![1.0, 2.0],
            pitch_deg: vec![0.0, -10.0],
        };
        gen_opts.seconds = 1.5;
    }
    if let Some(s) = args.seconds {
        if !(s.is_finite() && s > args.warmup) {
            return Err(format!("--seconds must exceed the warm-up ({} s)", args.warmup).into());
        }
        gen_opts.seconds = s;
    }
    eprintln!(
        "[1/5] generate: {} conditions × {} s at {} Hz into {}",
        gen_opts.grid.conditions().len(),
        gen_opts.seconds,
        gen_opts.rate_hz,
        gen_opts.out_dir.display()
    );
    let t0 = Instant::now();
    let manifest = generate_grid(&model, &gen_opts, &Bar::new("generate", "conditions"))?;
    timings.generate = t0.elapsed().as_secs_f64();

    // 2. Observe: read each log back and run the observer in both tethered modes.
    eprintln!(
        "[2/5] observe: load-cell and joints-only observers ({est_opts:?}); real-time load-cell \
         observer (K = {} rad/s)",
        estimate::DEFAULT_GAIN
    );
    let t0 = Instant::now();
    let ids: Vec<usize> = manifest.conditions.iter().map(|c| c.id).collect();
    let (train_ids, test_ids) = regression::split_conditions(&ids, 0.2, args.seed);
    let bar = Bar::new("observe", "conditions");
    bar.start(manifest.conditions.len() as u64);
    let conditions: Vec<Condition> = manifest
        .conditions
        .par_iter()
        .map(|entry| {
            let training = train_ids.contains(&entry.id);
            let c = observe_condition(&model, &gen_opts.out_dir, entry, &est_opts, training);
            bar.advance(1);
            c
        })
        .collect::<Result<_, _>>()?;
    drop(bar);
    timings.observe = t0.elapsed().as_secs_f64();

    // 3. Train on the training conditions, with the measured force as the target.
    let t0 = Instant::now();
    let mut trained = BTreeMap::new();
    for (name, set) in [
        ("regression_paper", FeatureSet::Paper),
        ("regression_phase", FeatureSet::Phase),
    ] {
        let mut cfg = TrainConfig::new(Preset::PaperResults, set);
        cfg.schedule.seed = args.seed;
        if args.quick {
            cfg.schedule.epochs = 6;
        }
        if let Some(e) = args.epochs {
            cfg.schedule.epochs = e;
        }
        let mut data = Dataset::new(set, regression::input_names(set, &model)?);
        for c in conditions
            .iter()
            .filter(|c| train_ids.contains(&c.entry.id))
        {
            let feats = match set {
                FeatureSet::Paper => &c.paper,
                FeatureSet::Phase => &c.phase,
            };
            data.add(c.entry.id, feats, &c.measured, &c.t, &cfg.schedule.sampling)?;
        }
        eprintln!(
            "[3/5] train {name}: {} features, hidden {:?}, {} epochs on {} samples of {} conditions",
            set.len(),
            cfg.hidden,
            cfg.schedule.epochs,
            data.len(),
            train_ids.len()
        );
        let bar = Bar::new("train", "epochs");
        let model = regression::train(&data, &cfg, Some(&bar))?;
        drop(bar);
        model
            .save(&args.out.join(format!("{name}.json")))
            .map_err(|e| format!("{name}: {e}"))?;
        trained.insert(name, model);
    }
    timings.train = t0.elapsed().as_secs_f64();
    eprintln!(
        "[3/5] train the hybrid, its real-time variant and the ablation ({} variants)",
        super::hybrid_study::VARIANTS.len()
    );
    let t0 = Instant::now();
    let hybrids = super::hybrid_study::train(
        &conditions,
        &train_ids,
        args.seed,
        args.epochs.or(args.quick.then_some(10)),
    )?;
    timings.train_hybrid = t0.elapsed().as_secs_f64();

    // 4. Evaluate every estimator on the same held-out samples.
    eprintln!("[4/5] evaluate on {} held-out conditions", test_ids.len());
    let t0 = Instant::now();
    let mut acc: BTreeMap<&str, (ErrorAccumulator, ErrorAccumulator)> = BTreeMap::new();
    let mut predictions: BTreeMap<(usize, &str), Vec<[f64; 3]>> = BTreeMap::new();
    let mut ablation = super::hybrid_study::Pool::default();
    for c in conditions.iter().filter(|c| test_ids.contains(&c.entry.id)) {
        let paper = trained["regression_paper"].predict_batch(&c.paper)?;
        let phase = trained["regression_phase"].predict_batch(&c.phase)?;
        let first = first_after(&c.t, args.warmup);
        for (name, p) in hybrids.predict(c)? {
            if name == "hybrid" || name == "hybrid_causal" {
                let (vs_truth, vs_measured) = acc.entry(name).or_default();
                let samples = p.iter().zip(&c.truth).zip(&c.measured).skip(first);
                for ((e, truth), measured) in samples {
                    vs_truth.add(e, truth);
                    vs_measured.add(e, measured);
                }
            }
            if name != "hybrid_causal" {
                ablation.add(name, &p, c, first);
            }
        }
        for (name, est) in [
            ("observer_loadcell", &c.measured),
            ("observer_joints", &c.joints),
            ("observer_loadcell_causal", &c.causal),
            ("regression_paper", &paper),
            ("regression_phase", &phase),
        ] {
            let (vs_truth, vs_measured) = acc.entry(name).or_default();
            let samples = est.iter().zip(&c.truth).zip(&c.measured).skip(first);
            for ((e, truth), measured) in samples {
                vs_truth.add(e, truth);
                vs_measured.add(e, measured);
            }
        }
        predictions.insert((c.entry.id, "regression_phase"), phase);
    }
    // Floor of the paper's features: within each held-out condition the plunge angles are the
    // only varying inputs; their binned conditional mean is the best any function of them does.
    let (mut floor_truth, mut floor_measured) =
        (ErrorAccumulator::default(), ErrorAccumulator::default());
    for c in conditions.iter().filter(|c| test_ids.contains(&c.entry.id)) {
        let first = first_after(&c.t, args.warmup);
        let width = c.paper.set.len();
        let keys: Vec<Vec<f64>> = c
            .paper
            .data
            .chunks_exact(width)
            .skip(first)
            .map(|r| r[..2].to_vec())
            .collect();
        for (reference, acc) in [
            (&c.truth, &mut floor_truth),
            (&c.measured, &mut floor_measured),
        ] {
            let refs = &reference[first..];
            for (p, r) in crate::report::binned_mean(&keys, refs, FLOOR_BINS)
                .iter()
                .zip(refs)
            {
                acc.add(p, r);
            }
        }
    }
    let mut floors = BTreeMap::new();
    floors.insert(
        "paper_features".to_string(),
        Scores::new(&floor_truth, &floor_measured),
    );
    let estimators: BTreeMap<String, Scores> = acc
        .iter()
        .map(|(k, (t, m))| (k.to_string(), Scores::new(t, m)))
        .collect();

    // Figures: two wingbeats of the held-out condition closest to 3 Hz.
    let fig_cond = conditions
        .iter()
        .filter(|c| test_ids.contains(&c.entry.id))
        .min_by(|a, b| {
            (a.entry.freq_hz - 3.0)
                .abs()
                .total_cmp(&(b.entry.freq_hz - 3.0).abs())
        })
        .ok_or("no held-out condition to plot")?;
    let figures = write_figures(
        &args.out,
        fig_cond,
        &predictions[&(fig_cond.entry.id, "regression_phase")],
        &gait,
        args.warmup,
    )?;
    timings.evaluate = t0.elapsed().as_secs_f64();

    // 5. Off-grid scenarios: every estimator on conditions no training set contains.
    eprintln!(
        "[5/5] scenarios: {:?}",
        sim::scenario::Scenario::OFF_GRID.map(|s| s.name())
    );
    let t0 = Instant::now();
    let scen = super::hybrid_study::scenarios(
        &model,
        &args.out,
        &gen_opts,
        args.quick,
        args.warmup,
        &est_opts,
        &trained,
        &hybrids,
        &gait,
    )?;
    let mut ablation_scores = scen.ablation;
    ablation_scores.insert("nominal".into(), ablation.scores());
    let mut figures = figures;
    figures.extend(scen.figures);
    timings.scenarios = t0.elapsed().as_secs_f64();
    timings.total = start.elapsed().as_secs_f64();

    let mut settings = BTreeMap::new();
    settings.insert("quick".into(), args.quick.into());
    settings.insert("seconds_per_condition".into(), gen_opts.seconds.into());
    settings.insert("seed".into(), args.seed.into());
    settings.insert("observer_gain_rad_s".into(), est_opts.gain.into());
    settings.insert(
        "observer_processing".into(),
        serde_json::json!({
            "velocity": format!("{:?}", est_opts.velocity),
            "smoothing": format!("{:?}", est_opts.smoothing),
            "observer_loadcell_causal": format!("{:?}", estimate::Options::causal(estimate::DEFAULT_GAIN)),
        }),
    );
    settings.insert("warmup_s".into(), args.warmup.into());
    settings.insert(
        "regression_preset".into(),
        Preset::PaperResults.name().into(),
    );
    settings.insert(
        "figure_condition".into(),
        serde_json::json!({
            "id": fig_cond.entry.id,
            "freq_hz": fig_cond.entry.freq_hz,
            "wind_mps": fig_cond.entry.wind_mps,
            "pitch_deg": fig_cond.entry.pitch_deg,
        }),
    );
    settings.insert(
        "figure_series".into(),
        serde_json::json!({
            "measured": "observer_loadcell (inertia-compensated load cell)",
            "observer": "observer_joints (no load cell)",
            "regression": "regression_phase",
        }),
    );
    let report = Report {
        model: model.name.clone(),
        conditions: Conditions {
            total: conditions.len(),
            train: train_ids.len(),
            test: test_ids.len(),
            test_ids,
        },
        sample_rate_hz: manifest.sample_rate_hz,
        estimators,
        floors,
        scenarios: scen.scores,
        ablation: ablation_scores,
        paper: Paper::default(),
        timings_s: timings,
        figures,
        settings,
    };
    let path = args.out.join("report.json");
    report
        .write_atomic(&path)
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    println!("{}", report.table());
    println!("{}", super::hybrid_study::scenario_table(&report.scenarios));
    println!("{}", super::hybrid_study::ablation_table(&report.ablation));
    println!(
        "timings (s): generate {:.1}, observe {:.1}, train {:.1}, train hybrid {:.1}, evaluate \
         {:.1}, scenarios {:.1}, total {:.1}",
        report.timings_s.generate,
        report.timings_s.observe,
        report.timings_s.train,
        report.timings_s.train_hybrid,
        report.timings_s.evaluate,
        report.timings_s.scenarios,
        report.timings_s.total
    );
    println!(
        "wrote {} and {}",
        path.display(),
        report
            .figures
            .iter()
            .map(|f| args.out.join(f).display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

pub(super) fn first_after(t: &[f64], warmup: f64) -> usize {
    let t0 = t.first().copied().unwrap_or(0.0);
    t.partition_point(|&ti| ti - t0 < warmup)
}

pub(super) fn observe_condition(
    model: &model::Model,
    dir: &Path,
    entry: &ManifestEntry,
    opts: &estimate::Options,
    training: bool,
) -> Result<Condition, Box<dyn std::error::Error + Send + Sync>> {
    let path = dir.join(&entry.file);
    let log = Log::read(&path)?;
    let named = |e: observer::Error| format!("{}: {e}", path.display());
    let measured = estimate::estimate_log(model, &log, Mode::LoadCell, opts).map_err(named)?;
    let joints = estimate::estimate_log(model, &log, Mode::Joints, opts).map_err(named)?;
    let realtime = estimate::Options::causal(estimate::DEFAULT_GAIN);
    let causal = estimate::estimate_log(model, &log, Mode::LoadCell, &realtime).map_err(named)?;
    let truth = regression::truth_target(&log).map_err(|e| format!("{}: {e}", path.display()))?;
    let paper = regression::features_from_log(&log, FeatureSet::Paper, model)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let phase = regression::features_from_log(&log, FeatureSet::Phase, model)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let hybrid = super::hybrid_study::observe(model, &log, &joints, opts, training)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(Condition {
        entry: entry.clone(),
        t: log.require("t")?.to_vec(),
        truth,
        measured: measured.force,
        causal: causal.force,
        joints: joints.force,
        paper,
        phase,
        hybrid,
    })
}

/// Writes fx.svg, fy.svg, fz.svg over two wingbeats starting at a downstroke.
fn write_figures(
    out: &Path,
    c: &Condition,
    regression: &[[f64; 3]],
    gait: &Gait,
    warmup: f64,
) -> Result<Vec<String>, Box<dyn std::error::Error + Send + Sync>> {
    let f = c.entry.freq_hz;
    let w = crate::report::wingbeat_window(&c.t, f, gait, warmup).ok_or_else(|| {
        format!(
            "condition {} is too short for two wingbeats after the {warmup} s warm-up",
            c.entry.id
        )
    })?;
    let (s, e, x, downstroke) = (w.start, w.end, w.x_percent, w.downstroke);
    let mut names = Vec::new();
    for (k, axis) in ["Fx", "Fy", "Fz"].iter().enumerate() {
        let pick = |v: &[[f64; 3]]| v[s..e].iter().map(|r| r[k]).collect::<Vec<f64>>();
        let data = FigureData {
            x_percent: x.clone(),
            measured: Some(pick(&c.measured)),
            observer: Some(pick(&c.joints)),
            regression: Some(pick(regression)),
            downstroke: downstroke.clone(),
            title: Some(format!(
                "{axis}: held-out condition {} ({} Hz, {} m/s, pitch {}°)",
                c.entry.id, f, c.entry.wind_mps, c.entry.pitch_deg
            )),
            labels: SeriesLabels {
                measured: "measured (load cell, inertia-compensated)".into(),
                observer: "momentum observer (joints only)".into(),
                regression: "regression (MLP, phase features)".into(),
            },
        };
        let name = format!("{}.svg", axis.to_lowercase());
        figures::force_figure(&out.join(&name), axis, &data)?;
        names.push(name);
    }
    Ok(names)
}
