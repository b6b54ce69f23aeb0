//! The hybrid estimator's part of `reproduce` (issue 14): its inputs per condition, the
//! training of the hybrid, its real-time variant and the ablation's variants, the off-grid
//! scenarios (generated, observed and scored like the grid), their tables and the gust figure.

use super::reproduce::{Condition, observe_condition};
use crate::figures::{self, FigureData, SeriesLabels};
use crate::report::{ErrorAccumulator, Scores};
use learn::hybrid::{self, Head, Hybrid, HybridConfig, HybridInputs, InputGroups, TrainingLog};
use learn::{Sampling, Trained};
use observer::estimate::{self, Estimate, Options};
use observer::log::Log;
use observer::progress::NoProgress;
use plotters::style::RGBColor;
use rayon::prelude::*;
use sim::gait::Gait;
use sim::scenario::{Scenario, scenario_conditions};
use sim::{GenerateOptions, generate_grid};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

type BoxError = Box<dyn std::error::Error + Send + Sync>;
/// Named force predictions, one force per sample.
type Named<N> = Vec<(N, Vec<[f64; 3]>)>;

/// The hybrid's inputs of one condition: offline (the defaults of `observe`) and real time.
pub struct HybridData {
    /// From the offline Joints-mode observer (zero-phase velocities and smoothing).
    pub offline: HybridInputs,
    /// From the real-time Joints-mode observer ([`Options::causal`] at K = 800 rad/s).
    pub causal: HybridInputs,
    /// For a training condition: the samples kept (the others are dropped to save memory).
    pub train_idx: Option<Vec<usize>>,
}

/// The hybrid's inputs of a log whose offline Joints-mode estimate is `joints`; a training
/// condition keeps only its training samples ([`Sampling::default`]).
pub fn observe(
    model: &model::Model,
    log: &Log,
    joints: &Estimate,
    opts: &Options,
    training: bool,
) -> Result<HybridData, BoxError> {
    let offline = hybrid::inputs_from_estimate(model, log, joints, opts)?;
    let (_, causal) =
        hybrid::inputs_from_log(model, log, &Options::causal(estimate::DEFAULT_GAIN))?;
    if training {
        let idx = Sampling::default().indices(&offline.t);
        Ok(HybridData {
            offline: offline.select(&idx),
            causal: causal.select(&idx),
            train_idx: Some(idx),
        })
    } else {
        Ok(HybridData {
            offline,
            causal,
            train_idx: None,
        })
    }
}

/// The hybrid's network inputs ([`InputGroups::HYBRID`]: no logged wind).
pub const HYBRID_INPUTS: InputGroups = InputGroups::HYBRID;

/// One trained variant: report name, head, inputs, real-time inputs or not.
#[derive(Clone, Copy, Debug)]
pub struct Variant {
    /// Name in the report.
    pub name: &'static str,
    /// Output head.
    pub head: Head,
    /// Network inputs.
    pub inputs: InputGroups,
    /// Trained and run on the real-time observer's inputs.
    pub causal: bool,
}

/// The hybrid, its real-time variant, then the ablation's variants.
pub const VARIANTS: [Variant; 7] = [
    Variant {
        name: "hybrid",
        head: Head::CopCorrection,
        inputs: HYBRID_INPUTS,
        causal: false,
    },
    Variant {
        name: "hybrid_causal",
        head: Head::CopCorrection,
        inputs: HYBRID_INPUTS,
        causal: true,
    },
    Variant {
        name: "without_residual",
        head: Head::Direct,
        inputs: HYBRID_INPUTS,
        causal: false,
    },
    Variant {
        name: "without_phase",
        head: Head::CopCorrection,
        inputs: InputGroups {
            phase: false,
            ..HYBRID_INPUTS
        },
        causal: false,
    },
    Variant {
        name: "with_logged_wind",
        head: Head::CopCorrection,
        inputs: InputGroups {
            wind: true,
            ..HYBRID_INPUTS
        },
        causal: false,
    },
    Variant {
        name: "plate_forces",
        head: Head::Linear,
        inputs: HYBRID_INPUTS,
        causal: false,
    },
    Variant {
        name: "direct_map",
        head: Head::Direct,
        inputs: InputGroups {
            residual: true,
            ..HYBRID_INPUTS
        },
        causal: false,
    },
];

/// The trained variants, in [`VARIANTS`] order.
pub struct Models(pub Vec<(Variant, Hybrid)>);

impl Models {
    /// Predictions of every variant on a condition: name → force per sample.
    pub fn predict(&self, c: &Condition) -> Result<Named<&'static str>, BoxError> {
        self.0
            .par_iter()
            .map(|(v, m)| {
                let inp = if v.causal {
                    &c.hybrid.causal
                } else {
                    &c.hybrid.offline
                };
                Ok((v.name, m.predict(inp)?))
            })
            .collect()
    }
}

/// Trains every variant on the training conditions (two at a time), with the offline
/// load-cell estimate as the target.
pub fn train(
    conditions: &[Condition],
    train_ids: &[usize],
    seed: u64,
    epochs: Option<usize>,
) -> Result<Models, BoxError> {
    let train: Vec<&Condition> = conditions
        .iter()
        .filter(|c| train_ids.contains(&c.entry.id))
        .collect();
    let targets: Vec<Vec<[f64; 3]>> = train
        .iter()
        .map(|c| {
            let idx = c
                .hybrid
                .train_idx
                .as_ref()
                .ok_or("a training condition without its training samples")?;
            Ok(idx.iter().map(|&i| c.measured[i]).collect())
        })
        .collect::<Result<_, BoxError>>()?;
    let models = VARIANTS
        .par_iter()
        .map(|v| -> Result<(Variant, Hybrid), BoxError> {
            let mut cfg = HybridConfig::new(v.head, v.inputs);
            cfg.schedule.seed = seed;
            // The training samples were selected when the inputs were built.
            cfg.schedule.sampling = Sampling {
                downsample: 1,
                warmup_s: 0.0,
            };
            if let Some(e) = epochs {
                cfg.schedule.epochs = e;
            }
            let logs: Vec<TrainingLog<'_>> = train
                .iter()
                .zip(&targets)
                .map(|(c, y)| TrainingLog {
                    condition: c.entry.id,
                    inputs: if v.causal {
                        &c.hybrid.causal
                    } else {
                        &c.hybrid.offline
                    },
                    target: y,
                })
                .collect();
            let m = hybrid::train_hybrid(&logs, &cfg, None)
                .map_err(|e| format!("train {}: {e}", v.name))?;
            Ok((*v, m))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Models(models))
}

/// Scores of named predictions against a condition's truth and measurement, after `first`.
#[derive(Default)]
pub struct Pool(BTreeMap<String, (ErrorAccumulator, ErrorAccumulator)>);

impl Pool {
    /// Adds one estimator's predictions on condition `c` from sample `first` on.
    pub fn add(&mut self, name: &str, est: &[[f64; 3]], c: &Condition, first: usize) {
        let (t, m) = self.0.entry(name.to_string()).or_default();
        for ((e, truth), measured) in est.iter().zip(&c.truth).zip(&c.measured).skip(first) {
            t.add(e, truth);
            m.add(e, measured);
        }
    }

    /// The scores of every estimator.
    pub fn scores(&self) -> BTreeMap<String, Scores> {
        self.0
            .iter()
            .map(|(k, (t, m))| (k.clone(), Scores::new(t, m)))
            .collect()
    }
}

/// What the scenario stage returns.
pub struct ScenarioResults {
    /// Scenario → estimator → scores.
    pub scores: BTreeMap<String, BTreeMap<String, Scores>>,
    /// Scenario → ablation variant → scores.
    pub ablation: BTreeMap<String, BTreeMap<String, Scores>>,
    /// Figure files written.
    pub figures: Vec<String>,
}

/// Every estimator's predictions on one condition: the observers' from the condition, the
/// regressions', the hybrid's variants.
pub fn all_predictions(
    c: &Condition,
    regressions: &BTreeMap<&str, Trained>,
    models: &Models,
) -> Result<Named<String>, BoxError> {
    let mut out = vec![
        ("observer_loadcell".to_string(), c.measured.clone()),
        ("observer_joints".to_string(), c.joints.clone()),
        ("observer_loadcell_causal".to_string(), c.causal.clone()),
    ];
    for (name, m) in regressions {
        let feats = match m.features {
            learn::FeatureSet::Paper => &c.paper,
            learn::FeatureSet::Phase => &c.phase,
        };
        out.push((name.to_string(), m.predict_batch(feats)?));
    }
    for (name, p) in models.predict(c)? {
        out.push((name.to_string(), p));
    }
    Ok(out)
}

/// Generates each off-grid scenario's held-out conditions into `logs/<scenario>/`, observes
/// them like the grid and scores every estimator; draws the gust figure.
#[allow(clippy::too_many_arguments)]
pub fn scenarios(
    model: &model::Model,
    out: &Path,
    base: &GenerateOptions,
    quick: bool,
    warmup: f64,
    est_opts: &Options,
    regressions: &BTreeMap<&str, Trained>,
    models: &Models,
    gait: &Gait,
) -> Result<ScenarioResults, BoxError> {
    let mut res = ScenarioResults {
        scores: BTreeMap::new(),
        ablation: BTreeMap::new(),
        figures: Vec::new(),
    };
    for scenario in Scenario::OFF_GRID {
        let mut g = base.clone();
        g.out_dir = out.join("logs").join(scenario.name());
        g.scenario = scenario;
        g.conditions = Some(scenario_conditions(&scenario, quick));
        // A whole gust period after the warm-up (the grid's duration if that is longer).
        if !quick {
            g.seconds = g.seconds.max(warmup + 2.0);
        }
        let manifest = generate_grid(model, &g, &NoProgress)?;
        let conds: Vec<Condition> = manifest
            .conditions
            .par_iter()
            .map(|e| observe_condition(model, &g.out_dir, e, est_opts, false))
            .collect::<Result<_, _>>()?;
        let mut pool = Pool::default();
        let mut abl = Pool::default();
        for (k, c) in conds.iter().enumerate() {
            let first = super::reproduce::first_after(&c.t, warmup);
            let preds = all_predictions(c, regressions, models)?;
            for (name, p) in &preds {
                if VARIANTS[2..].iter().any(|v| v.name == name) {
                    abl.add(name, p, c, first);
                } else {
                    pool.add(name, p, c, first);
                }
            }
            if k == 0 && scenario == Scenario::GUST {
                res.figures
                    .extend(gust_figures(out, c, &preds, gait, warmup, scenario)?);
            }
        }
        let mut ab = abl.scores();
        let main = pool.scores();
        if let Some(h) = main.get("hybrid") {
            ab.insert("hybrid".into(), h.clone());
        }
        res.scores.insert(scenario.name().into(), main);
        res.ablation.insert(scenario.name().into(), ab);
    }
    Ok(res)
}

/// Colours of the gust figure's series, by estimator.
fn colour(name: &str) -> RGBColor {
    match name {
        "truth" => RGBColor(0, 0, 0),
        "observer_loadcell" => RGBColor(120, 120, 120),
        "observer_joints" => figures::OBSERVER_COLOR,
        "observer_loadcell_causal" => RGBColor(160, 110, 40),
        "regression_paper" => RGBColor(255, 150, 0),
        "regression_phase" => figures::REGRESSION_COLOR,
        "hybrid" => RGBColor(0, 90, 255),
        "hybrid_causal" => RGBColor(0, 160, 0),
        _ => RGBColor(128, 0, 128),
    }
}

/// `gust_fx.svg`, `gust_fy.svg`, `gust_fz.svg`: two wingbeats of a gust condition from the
/// first downstroke after t = 0.75 s (the wind near its 2 m/s peak), or after the warm-up on a
/// short log, with the truth and every estimator.
fn gust_figures(
    out: &Path,
    c: &Condition,
    preds: &[(String, Vec<[f64; 3]>)],
    gait: &Gait,
    warmup: f64,
    scenario: Scenario,
) -> Result<Vec<String>, BoxError> {
    let f = c.entry.freq_hz;
    let t_end = c.t.last().copied().unwrap_or(0.0);
    let start = if t_end > 0.75 + 2.5 / f { 0.75 } else { warmup };
    let w = crate::report::wingbeat_window(&c.t, f, gait, start).ok_or_else(|| {
        format!(
            "gust condition {} is too short for two wingbeats",
            c.entry.id
        )
    })?;
    let (s, e, x, downstroke) = (w.start, w.end, w.x_percent, w.downstroke);
    let wind = |t: f64| match scenario {
        Scenario::Gust(g) => g.wind(c.entry.wind_mps, t),
        _ => c.entry.wind_mps,
    };
    let shown: Vec<&(String, Vec<[f64; 3]>)> = preds
        .iter()
        .filter(|(n, _)| !VARIANTS[2..].iter().any(|v| v.name == n))
        .collect();
    let mut names = Vec::new();
    for (k, axis) in ["Fx", "Fy", "Fz"].iter().enumerate() {
        let pick = |v: &[[f64; 3]]| v[s..e].iter().map(|r| r[k]).collect::<Vec<f64>>();
        let mut series: Vec<(String, Vec<f64>, RGBColor)> =
            vec![("truth".into(), pick(&c.truth), colour("truth"))];
        for (n, p) in &shown {
            series.push((n.clone(), pick(p), colour(n)));
        }
        let refs: Vec<(&str, &Vec<f64>, RGBColor)> = series
            .iter()
            .map(|(n, v, col)| (n.as_str(), v, *col))
            .collect();
        let data = FigureData {
            x_percent: x.clone(),
            measured: None,
            observer: None,
            regression: None,
            downstroke: downstroke.clone(),
            title: Some(format!(
                "{axis}: gust ({} Hz, logged wind {} m/s, true {:.2}–{:.2} m/s here, pitch {}°)",
                f,
                c.entry.wind_mps,
                c.t[s..e]
                    .iter()
                    .map(|&t| wind(t))
                    .fold(f64::INFINITY, f64::min),
                c.t[s..e]
                    .iter()
                    .map(|&t| wind(t))
                    .fold(f64::NEG_INFINITY, f64::max),
                c.entry.pitch_deg
            )),
            labels: SeriesLabels::default(),
        };
        let name = format!("gust_{}.svg", axis.to_lowercase());
        figures::series_figure(&out.join(&name), axis, &data, &refs)?;
        names.push(name);
    }
    Ok(names)
}

fn pct(x: Option<f64>) -> String {
    x.map_or("n/a".into(), |v| format!("{:.1}%", 100.0 * v))
}

/// The scenario table: NRMSE against the truth per axis, one row per estimator, one column
/// group per scenario.
pub fn scenario_table(scores: &BTreeMap<String, BTreeMap<String, Scores>>) -> String {
    let mut s = String::from(
        "\nOff-grid scenarios (held out, not in training): NRMSE vs truth Fx / Fy / Fz\n",
    );
    let names: Vec<&String> = scores.keys().collect();
    let _ = write!(s, "{:<26}", "estimator");
    for n in &names {
        let _ = write!(s, " {:>24}", n);
    }
    s.push('\n');
    let mut rows: Vec<&String> = scores.values().flat_map(|m| m.keys()).collect();
    rows.sort();
    rows.dedup();
    for r in rows {
        let _ = write!(s, "{:<26}", r);
        for n in &names {
            let cell = scores[*n].get(r).map_or("-".to_string(), |sc| {
                let v = sc.nrmse_vs_truth;
                format!("{} / {} / {}", pct(v[0]), pct(v[1]), pct(v[2]))
            });
            let _ = write!(s, " {:>24}", cell);
        }
        s.push('\n');
    }
    s
}

/// The ablation table: variant rows, data-set columns (NRMSE vs truth Fx / Fy / Fz).
pub fn ablation_table(ablation: &BTreeMap<String, BTreeMap<String, Scores>>) -> String {
    let mut s = String::from("\nHybrid ablation: NRMSE vs truth Fx / Fy / Fz\n");
    let sets: Vec<&String> = ablation.keys().collect();
    let _ = write!(s, "{:<20}", "variant");
    for n in &sets {
        let _ = write!(s, " {:>24}", n);
    }
    s.push('\n');
    let order = VARIANTS
        .iter()
        .map(|v| v.name)
        .filter(|n| *n != "hybrid_causal");
    for r in order {
        let _ = write!(s, "{:<20}", r);
        for n in &sets {
            let cell = ablation[*n].get(r).map_or("-".to_string(), |sc| {
                let v = sc.nrmse_vs_truth;
                format!("{} / {} / {}", pct(v[0]), pct(v[1]), pct(v[2]))
            });
            let _ = write!(s, " {:>24}", cell);
        }
        s.push('\n');
    }
    s
}
