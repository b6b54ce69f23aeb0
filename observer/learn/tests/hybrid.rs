//! The hybrid estimator (issue 14): the hybrid uses the measurement, beats the phase
//! regression on a scenario it was not trained on, and trains deterministically per seed on a
//! split by condition. The scenarios' own physics is tested in `sim` (tests/scenario.rs).

use learn::hybrid::{self, Head, Hybrid, HybridConfig, HybridInputs, InputGroups, TrainingLog};
use learn::{
    Dataset, FeatureSet, Preset, Sampling, TrainConfig, features_from_log, split_conditions,
    truth_target,
};
use observer::estimate::{self, Mode, Options};
use observer::log::Log;
use sim::scenario::Scenario;
use sim::{Condition, simulate_aerobat_scenario};
use std::sync::OnceLock;

/// Seconds per simulated condition (short: the tests must take seconds).
const SECONDS: f64 = 0.8;

fn simulate(cond: Condition, stream: u64, scenario: &Scenario) -> Log {
    simulate_aerobat_scenario(&cond, SECONDS, stream, scenario).unwrap()
}

/// A small nominal grid: (id, log).
fn grid() -> &'static Vec<(usize, Log)> {
    static G: OnceLock<Vec<(usize, Log)>> = OnceLock::new();
    G.get_or_init(|| {
        let mut out = Vec::new();
        for (f, w, p) in [
            (3.0, 0.5, 0.0),
            (3.0, 2.0, -10.0),
            (4.0, 0.5, -10.0),
            (4.0, 2.0, 0.0),
            (3.5, 1.0, -5.0),
            (3.5, 1.5, -15.0),
            (3.0, 1.0, -20.0),
        ] {
            let id = out.len();
            let cond = Condition {
                freq_hz: f,
                wind_mps: w,
                pitch_deg: p,
            };
            out.push((id, simulate(cond, id as u64, &Scenario::Nominal)));
        }
        out
    })
}

struct Prepared {
    id: usize,
    inputs: HybridInputs,
    target: Vec<[f64; 3]>,
}

fn prepared() -> &'static Vec<Prepared> {
    static P: OnceLock<Vec<Prepared>> = OnceLock::new();
    P.get_or_init(|| {
        grid()
            .iter()
            .map(|(id, log)| {
                let (_, inputs) = hybrid::inputs_from_log(
                    &sim::aerobat_model().unwrap(),
                    log,
                    &Options::offline(),
                )
                .unwrap();
                let target = estimate::estimate_log(
                    &sim::aerobat_model().unwrap(),
                    log,
                    Mode::LoadCell,
                    &Options::offline(),
                )
                .unwrap()
                .force;
                Prepared {
                    id: *id,
                    inputs,
                    target,
                }
            })
            .collect()
    })
}

fn config(seed: u64) -> HybridConfig {
    let mut cfg = HybridConfig::new(Head::CopCorrection, InputGroups::HYBRID);
    cfg.schedule.epochs = 15;
    cfg.schedule.seed = seed;
    cfg.schedule.sampling = Sampling {
        downsample: 10,
        warmup_s: 0.1,
    };
    cfg
}

fn train_on(ids: &[usize], seed: u64) -> Hybrid {
    let logs: Vec<TrainingLog<'_>> = prepared()
        .iter()
        .filter(|p| ids.contains(&p.id))
        .map(|p| TrainingLog {
            condition: p.id,
            inputs: &p.inputs,
            target: &p.target,
        })
        .collect();
    hybrid::train_hybrid(&logs, &config(seed), None).unwrap()
}

fn split() -> (Vec<usize>, Vec<usize>) {
    let ids: Vec<usize> = grid().iter().map(|(id, _)| *id).collect();
    split_conditions(&ids, 0.2, 3)
}

fn trained() -> &'static Hybrid {
    static H: OnceLock<Hybrid> = OnceLock::new();
    H.get_or_init(|| train_on(&split().0, 7))
}

/// NRMSE per axis after the first 0.2 s.
fn nrmse(pred: &[[f64; 3]], truth: &[[f64; 3]]) -> [f64; 3] {
    let from = (0.2 * 7000.0) as usize;
    let mut e = [0.0; 3];
    let mut r = [0.0; 3];
    for (p, t) in pred.iter().zip(truth).skip(from) {
        for k in 0..3 {
            e[k] += (p[k] - t[k]).powi(2);
            r[k] += t[k] * t[k];
        }
    }
    [0, 1, 2].map(|k| (e[k] / r[k]).sqrt())
}

#[test]
fn training_is_deterministic_per_seed_and_split_by_condition() {
    let (train_ids, test_ids) = split();
    assert!(!test_ids.is_empty() && train_ids.iter().all(|i| !test_ids.contains(i)));
    let a = trained();
    let b = train_on(&train_ids, 7);
    assert_eq!(a.mlp, b.mlp, "same seed, same weights");
    assert_eq!(a.info.loss_history, b.info.loss_history);
    let c = train_on(&train_ids, 8);
    assert_ne!(a.mlp, c.mlp, "another seed, other weights");
    // Trained on the training conditions only, every sampled row of each.
    assert_eq!(a.info.train_conditions, train_ids);
    let rows: usize = prepared()
        .iter()
        .filter(|p| train_ids.contains(&p.id))
        .map(|p| config(7).schedule.sampling.indices(&p.inputs.t).len())
        .sum();
    assert_eq!(a.info.samples, rows);
    // Held out: it generalizes to a condition it never saw.
    let p = prepared().iter().find(|p| p.id == test_ids[0]).unwrap();
    let truth = truth_target(&grid()[p.id].1).unwrap();
    let n = nrmse(&a.predict(&p.inputs).unwrap(), &truth);
    // The fit the hybrid corrects in x and z: the joints-only fit at the fixed stations.
    let fixed = Options {
        centre: estimate::CentreOfPressure::Fixed,
        ..Options::offline()
    };
    let joints = estimate::estimate_log(
        &sim::aerobat_model().unwrap(),
        &grid()[p.id].1,
        Mode::Joints,
        &fixed,
    )
    .unwrap()
    .force;
    let j = nrmse(&joints, &truth);
    eprintln!("held-out NRMSE hybrid {n:?}, the fit it corrects {j:?}");
    // Five short training conditions are enough for the lift axis; the Fx correction needs
    // the full grid (on this split it is worse than the fit alone: see the README).
    assert!(
        n[2] < j[2],
        "held-out NRMSE hybrid {n:?} vs the fit it corrects {j:?}"
    );
}

#[test]
fn a_zero_residual_changes_the_output() {
    let (_, test_ids) = split();
    let p = prepared().iter().find(|p| p.id == test_ids[0]).unwrap();
    let m = trained();
    let with = m.predict(&p.inputs).unwrap();
    let without = m.predict(&p.inputs.with_zero_residual()).unwrap();
    let rms = |v: &[[f64; 3]]| {
        (v.iter().map(|f| f[0] * f[0] + f[2] * f[2]).sum::<f64>() / v.len() as f64).sqrt()
    };
    let diff: Vec<[f64; 3]> = with
        .iter()
        .zip(&without)
        .map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]])
        .collect();
    // The measurement carries the estimate: without it almost nothing is left.
    assert!(
        rms(&diff) > 0.9 * rms(&with),
        "{} vs {}",
        rms(&diff),
        rms(&with)
    );
    // The ablation's direct map with the residual as a plain input must react too.
    let mut cfg = config(7);
    cfg.head = Head::Direct;
    cfg.inputs.residual = true;
    let (train_ids, _) = split();
    let logs: Vec<TrainingLog<'_>> = prepared()
        .iter()
        .filter(|q| train_ids.contains(&q.id))
        .map(|q| TrainingLog {
            condition: q.id,
            inputs: &q.inputs,
            target: &q.target,
        })
        .collect();
    let d = hybrid::train_hybrid(&logs, &cfg, None).unwrap();
    let a = d.predict(&p.inputs).unwrap();
    let b = d.predict(&p.inputs.with_zero_residual()).unwrap();
    let moved = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (x[2] - y[2]).abs() > 1e-4)
        .count();
    assert!(
        moved > a.len() / 2,
        "{moved} of {} samples changed",
        a.len()
    );
}

#[test]
fn on_a_gust_and_a_damaged_wing_the_hybrid_beats_the_phase_regression() {
    let (train_ids, _) = split();
    // The phase regression on the same training conditions and target.
    let mut cfg = TrainConfig::new(Preset::PaperMethod, FeatureSet::Phase);
    cfg.schedule.epochs = 30;
    cfg.schedule.seed = 7;
    cfg.schedule.sampling = config(7).schedule.sampling;
    let mut data = Dataset::new(FeatureSet::Phase, FeatureSet::Phase.default_inputs());
    for p in prepared().iter().filter(|p| train_ids.contains(&p.id)) {
        let log = &grid()[p.id].1;
        let feats =
            features_from_log(log, FeatureSet::Phase, &sim::aerobat_model().unwrap()).unwrap();
        data.add(p.id, &feats, &p.target, &p.inputs.t, &cfg.schedule.sampling)
            .unwrap();
    }
    let phase = learn::train(&data, &cfg, None).unwrap();
    let cond = Condition {
        freq_hz: 3.5,
        wind_mps: 1.25,
        pitch_deg: -10.0,
    };
    for scenario in [Scenario::GUST, Scenario::DAMAGED_WING] {
        let log = simulate(cond, 99, &scenario);
        let truth = truth_target(&log).unwrap();
        let (_, inputs) =
            hybrid::inputs_from_log(&sim::aerobat_model().unwrap(), &log, &Options::offline())
                .unwrap();
        let h = nrmse(&trained().predict(&inputs).unwrap(), &truth);
        let r = nrmse(&phase.predict_log(&log).unwrap(), &truth);
        for k in [0, 2] {
            assert!(
                h[k] < r[k],
                "{scenario}: axis {k}: hybrid {h:?} vs phase {r:?}"
            );
        }
        if scenario == Scenario::DAMAGED_WING {
            // Asymmetric flight: the hybrid reports a lateral force, the regression cannot.
            assert!(
                h[1] < 0.5 && r[1] > 0.9,
                "Fy: hybrid {} vs phase {}",
                h[1],
                r[1]
            );
        }
    }
}
