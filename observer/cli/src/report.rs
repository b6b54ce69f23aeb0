//! The reproduce study's scoring and report: RMSE tables, `report.json` (observer/doc/DESIGN.md §8).
//!
//! The orchestration lives in `cli::reproduce`; this module holds what can be tested in
//! isolation: the error accumulators, the report schema, the printed table, and the
//! wingbeat windowing of the figures.

use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The paper's RMSE (N) of the regression, per axis Fx, Fy, Fz.
pub const PAPER_REGRESSION: [f64; 3] = [0.0401, 0.0696, 0.1155];
/// The paper's RMSE (N) of the momentum observer, per axis Fx, Fy, Fz.
pub const PAPER_OBSERVER: [f64; 3] = [0.0467, 0.1059, 0.1322];

/// Estimator names, in table order.
pub const ESTIMATORS: [&str; 4] = [
    "observer_loadcell",
    "observer_joints",
    "regression_paper",
    "regression_phase",
];

pub use learn::DEGENERATE_FRACTION;
/// The one error accumulator (pooled squared errors, RMSE and NRMSE), shared with `learn`.
pub use learn::ErrorStats as ErrorAccumulator;

/// Scores of one estimator against both targets.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Scores {
    /// RMSE (N) against the synthetic truth, Fx Fy Fz.
    pub rmse_vs_truth: [f64; 3],
    /// RMSE (N) against the inertia-compensated load-cell measurement.
    pub rmse_vs_measured: [f64; 3],
    /// NRMSE against the truth (`null` on an axis whose truth is essentially zero).
    pub nrmse_vs_truth: [Option<f64>; 3],
    /// NRMSE against the measurement (`null` likewise).
    pub nrmse_vs_measured: [Option<f64>; 3],
    /// RMS of the truth per axis (N), the NRMSE's denominator.
    pub rms_truth: [f64; 3],
    /// RMS of the measurement per axis (N).
    pub rms_measured: [f64; 3],
    /// Samples scored.
    pub samples: usize,
}

impl Scores {
    /// Scores from the two accumulators of one estimator.
    pub fn new(vs_truth: &ErrorAccumulator, vs_measured: &ErrorAccumulator) -> Self {
        Scores {
            rmse_vs_truth: vs_truth.rmse(),
            rmse_vs_measured: vs_measured.rmse(),
            nrmse_vs_truth: vs_truth.nrmse(),
            nrmse_vs_measured: vs_measured.nrmse(),
            rms_truth: vs_truth.reference_rms(),
            rms_measured: vs_measured.reference_rms(),
            samples: vs_truth.len(),
        }
    }
}

/// Condition bookkeeping of the study.
#[derive(Clone, Debug, Serialize)]
pub struct Conditions {
    /// Conditions simulated.
    pub total: usize,
    /// Conditions the regression was trained on.
    pub train: usize,
    /// Held-out conditions every estimator is scored on.
    pub test: usize,
    /// Ids of the held-out conditions (as in the manifest).
    pub test_ids: Vec<usize>,
}

/// The paper's reported RMSE, for reference.
#[derive(Clone, Debug, Serialize)]
pub struct Paper {
    /// Regression (MLP) RMSE Fx Fy Fz (N).
    pub regression: [f64; 3],
    /// Momentum observer RMSE Fx Fy Fz (N).
    pub observer: [f64; 3],
}

impl Default for Paper {
    fn default() -> Self {
        Paper {
            regression: PAPER_REGRESSION,
            observer: PAPER_OBSERVER,
        }
    }
}

/// Wall-clock seconds of each stage.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    /// Simulating the grid and writing logs.
    pub generate: f64,
    /// Reading the logs back and running the observer in every mode.
    pub observe: f64,
    /// Training both regressions.
    pub train: f64,
    /// Scoring and figures.
    pub evaluate: f64,
    /// Training the hybrid estimators (main, causal and the ablation's variants).
    pub train_hybrid: f64,
    /// Generating, observing and scoring the off-grid scenarios, and their figure.
    pub scenarios: f64,
    /// Whole run.
    pub total: f64,
}

/// `report.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Model name.
    pub model: String,
    /// Condition counts and held-out ids.
    pub conditions: Conditions,
    /// Log sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Scores per estimator name.
    pub estimators: BTreeMap<String, Scores>,
    /// Lower bounds on what some inputs allow, scored like the estimators: `paper_features`
    /// is the binned conditional mean of each target given the paper's features, fitted on
    /// the held-out samples themselves ([`binned_mean`]).
    pub floors: BTreeMap<String, Scores>,
    /// Scores of every estimator on each off-grid scenario (scenario → estimator → scores).
    pub scenarios: BTreeMap<String, BTreeMap<String, Scores>>,
    /// The hybrid's ablation: variant → data set (`nominal` or a scenario) → scores.
    pub ablation: BTreeMap<String, BTreeMap<String, Scores>>,
    /// The paper's numbers.
    pub paper: Paper,
    /// Stage timings (s).
    pub timings_s: Timings,
    /// Figure file names, relative to the report's directory.
    pub figures: Vec<String>,
    /// Settings that shaped the numbers (seconds per condition, gain, warm-up, seeds, …).
    pub settings: BTreeMap<String, serde_json::Value>,
}

impl Report {
    /// Writes the report as pretty JSON, atomically (temp file, then rename).
    pub fn write_atomic(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        write_atomic(path, text.as_bytes())
    }

    /// The table printed to stdout: RMSE (N) and NRMSE per axis, both targets, paper rows.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "Held-out conditions: {} of {} (train {}), {} Hz logs",
            self.conditions.test, self.conditions.total, self.conditions.train, self.sample_rate_hz
        );
        for (title, pick) in [
            ("vs_truth (synthetic aerodynamic force)", Target::Truth),
            (
                "vs_measured (inertia-compensated load cell, as a real rig provides)",
                Target::Measured,
            ),
        ] {
            let _ = writeln!(s, "\n{title}");
            let _ = writeln!(
                s,
                "{:<26} {:>9} {:>9} {:>9}   {:>7} {:>7} {:>7}",
                "estimator", "RMSE Fx", "RMSE Fy", "RMSE Fz", "NRMSE x", "NRMSE y", "NRMSE z"
            );
            let extra = self
                .estimators
                .keys()
                .map(String::as_str)
                .filter(|k| !ESTIMATORS.contains(k));
            for name in ESTIMATORS.into_iter().chain(extra) {
                if let Some(sc) = self.estimators.get(name) {
                    let (r, n) = match pick {
                        Target::Truth => (sc.rmse_vs_truth, sc.nrmse_vs_truth),
                        Target::Measured => (sc.rmse_vs_measured, sc.nrmse_vs_measured),
                    };
                    let pct = |x: Option<f64>| match x {
                        Some(v) => format!("{:.1}%", 100.0 * v),
                        None => "n/a".to_string(),
                    };
                    let _ = writeln!(
                        s,
                        "{:<26} {:>9.4} {:>9.4} {:>9.4}   {:>7} {:>7} {:>7}",
                        name,
                        r[0],
                        r[1],
                        r[2],
                        pct(n[0]),
                        pct(n[1]),
                        pct(n[2])
                    );
                }
            }
            for (name, r) in [
                ("paper regression", self.paper.regression),
                ("paper observer", self.paper.observer),
            ] {
                let _ = writeln!(
                    s,
                    "{:<20} {:>9.4} {:>9.4} {:>9.4}   {:>7} {:>7} {:>7}",
                    name, r[0], r[1], r[2], "-", "-", "-"
                );
            }
        }
        for (name, sc) in &self.floors {
            let pct =
                |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{:.1}%", 100.0 * v));
            let _ = writeln!(
                s,
                "\nfloor '{name}' (best function of these inputs, binned conditional mean on the \
                 held-out samples): NRMSE vs truth {} / {} / {}, vs measured {} / {} / {} (Fx / Fy / Fz)",
                pct(sc.nrmse_vs_truth[0]),
                pct(sc.nrmse_vs_truth[1]),
                pct(sc.nrmse_vs_truth[2]),
                pct(sc.nrmse_vs_measured[0]),
                pct(sc.nrmse_vs_measured[1]),
                pct(sc.nrmse_vs_measured[2]),
            );
        }
        let _ = writeln!(
            s,
            "\nn/a: the reference is essentially zero on that axis (RMS < {:.0}% of the largest \
             axis), e.g. the net lateral force of a symmetric wingbeat; see the RMSE instead.",
            100.0 * DEGENERATE_FRACTION
        );
        s
    }
}

/// The best prediction of `reference` from a vector `key` per sample, within one data set: the
/// mean of the reference over the samples whose key falls in the same cell of a grid of
/// `bins` equal-width bins per key component (spanning the keys' range).
///
/// Fitted on the very samples it predicts, this is an optimistic estimate of the smallest
/// error any function of the key can reach on them (up to the bin width): an estimator using
/// only these inputs that does worse is limited by its inputs, not by its training.
pub fn binned_mean(keys: &[Vec<f64>], reference: &[[f64; 3]], bins: usize) -> Vec<[f64; 3]> {
    let bins = bins.max(1);
    let dim = keys.first().map_or(0, Vec::len);
    let mut lo = vec![f64::INFINITY; dim];
    let mut hi = vec![f64::NEG_INFINITY; dim];
    for k in keys {
        for d in 0..dim {
            lo[d] = lo[d].min(k[d]);
            hi[d] = hi[d].max(k[d]);
        }
    }
    let cell = |k: &[f64]| -> Vec<usize> {
        (0..dim)
            .map(|d| {
                let span = hi[d] - lo[d];
                if span > 0.0 {
                    (((k[d] - lo[d]) / span * bins as f64) as usize).min(bins - 1)
                } else {
                    0
                }
            })
            .collect()
    };
    let mut sums: BTreeMap<Vec<usize>, ([f64; 3], usize)> = BTreeMap::new();
    for (k, r) in keys.iter().zip(reference) {
        let e = sums.entry(cell(k)).or_insert(([0.0; 3], 0));
        for (sum, x) in e.0.iter_mut().zip(r) {
            *sum += x;
        }
        e.1 += 1;
    }
    keys.iter()
        .map(|k| {
            let (s, n) = sums[&cell(k)];
            s.map(|x| x / n as f64)
        })
        .collect()
}

#[derive(Clone, Copy)]
enum Target {
    Truth,
    Measured,
}

pub use observer::output::write_atomic;

/// Sample range `[start, end)` covering two consecutive wingbeats that begin at a downstroke
/// start, at or after crank phase `min_phase`. `phase` is the crank phase of each sample
/// (rad, unwrapped),
/// `downstroke_start` the crank phase (rad, in [0, 2π)) at which a downstroke begins.
pub fn two_wingbeats(
    phase: &[f64],
    downstroke_start: f64,
    min_phase: f64,
) -> Option<(usize, usize)> {
    use std::f64::consts::TAU;
    let first = phase.iter().position(|&p| p >= min_phase)?;
    let p0 = phase[first];
    // Next phase ≥ p0 that is congruent to downstroke_start modulo 2π.
    let k = ((p0 - downstroke_start) / TAU).ceil();
    let begin = downstroke_start + k * TAU;
    let start = phase.iter().position(|&p| p >= begin)?;
    let end = phase.iter().position(|&p| p >= begin + 2.0 * TAU)?;
    (end > start + 1).then_some((start, end))
}

/// The samples of two wingbeats that a figure shows, from the first downstroke at or after
/// `start_s`: the range `[start, end)`, its abscissa in percent of a wingbeat (0–200 %) and
/// the downstroke intervals in those units.
pub struct WingbeatWindow {
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// Crank phase from the window's start, in percent of a wingbeat, per sample.
    pub x_percent: Vec<f64>,
    /// Downstroke intervals, in the same percent.
    pub downstroke: Vec<(f64, f64)>,
}

/// The [`WingbeatWindow`] of a log sampled at times `t`, flapping at `freq_hz`; `None` when
/// the log has no two whole wingbeats after `start_s`.
pub fn wingbeat_window(
    t: &[f64],
    freq_hz: f64,
    gait: &sim::gait::Gait,
    start_s: f64,
) -> Option<WingbeatWindow> {
    use std::f64::consts::TAU;
    // Unwrapped crank phase φ = 2π f t.
    let phase: Vec<f64> = t.iter().map(|&t| TAU * freq_hz * t).collect();
    let (start, end) = two_wingbeats(&phase, gait.downstroke_start(), TAU * freq_hz * start_s)?;
    let x_percent = phase[start..end]
        .iter()
        .map(|p| (p - phase[start]) / TAU * 100.0)
        .collect();
    let downstroke = gait.downstroke_intervals_percent(phase[start].rem_euclid(TAU), 2.0);
    Some(WingbeatWindow {
        start,
        end,
        x_percent,
        downstroke,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accumulator_rmse_and_nrmse() {
        let mut a = ErrorAccumulator::default();
        a.add(&[1.0, 0.0, 2.0], &[0.0, 0.0, 2.0]);
        a.add(&[-1.0, 1.0, 2.0], &[0.0, 2.0, 2.0]);
        assert_eq!(a.rmse(), [1.0, (0.5f64).sqrt(), 0.0]);
        let n = a.nrmse();
        assert_eq!(n[0], None, "zero reference has no NRMSE");
        assert!((n[1].expect("defined") - (1.0f64 / 4.0).sqrt()).abs() < 1e-15);
        assert_eq!(n[2], Some(0.0));
    }

    #[test]
    fn two_wingbeats_starts_at_downstroke() {
        use std::f64::consts::TAU;
        let phase: Vec<f64> = (0..10_000).map(|i| i as f64 * 0.005).collect();
        let (s, e) = two_wingbeats(&phase, 1.0, 3.0).expect("window");
        assert!((phase[s] - (1.0 + TAU)).abs() < 0.006);
        assert!((phase[e] - phase[s] - 2.0 * TAU).abs() < 0.006);
    }

    #[test]
    fn binned_mean_is_the_conditional_mean() {
        // Two branches with the same key (like the plunge angle on the down- and upstroke):
        // the best prediction is their mean, and it cannot separate them.
        let keys: Vec<Vec<f64>> = (0..100).map(|i| vec![(i % 50) as f64]).collect();
        let reference: Vec<[f64; 3]> = (0..100)
            .map(|i| {
                if i < 50 {
                    [1.0, 0.0, 3.0]
                } else {
                    [-1.0, 0.0, 5.0]
                }
            })
            .collect();
        for p in binned_mean(&keys, &reference, 50) {
            assert_eq!(p, [0.0, 0.0, 4.0]);
        }
        // A key that tells the branches apart predicts exactly.
        let keys2: Vec<Vec<f64>> = (0..100)
            .map(|i| vec![(i % 50) as f64, (i / 50) as f64])
            .collect();
        assert_eq!(binned_mean(&keys2, &reference, 50), reference);
        assert!(binned_mean(&[], &[], 10).is_empty());
    }

    #[test]
    fn table_lists_every_estimator_and_the_paper() {
        let acc = {
            let mut a = ErrorAccumulator::default();
            a.add(&[0.1, 0.2, 0.3], &[0.0, 0.1, 0.2]);
            a
        };
        let mut estimators = BTreeMap::new();
        for e in ESTIMATORS {
            estimators.insert(e.to_string(), Scores::new(&acc, &acc));
        }
        let r = Report {
            model: "aerobat".into(),
            conditions: Conditions {
                total: 80,
                train: 64,
                test: 16,
                test_ids: vec![1, 2],
            },
            sample_rate_hz: 7000.0,
            estimators,
            floors: BTreeMap::new(),
            scenarios: BTreeMap::new(),
            ablation: BTreeMap::new(),
            paper: Paper::default(),
            timings_s: Timings::default(),
            figures: vec![],
            settings: BTreeMap::new(),
        };
        let t = r.table();
        for e in ESTIMATORS {
            assert_eq!(t.matches(e).count(), 2, "{e} in both target tables");
        }
        assert!(t.contains("0.0401") && t.contains("0.1322"));
    }
}
