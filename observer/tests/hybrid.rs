//! The hybrid estimator (issue 14) and the off-grid scenarios: the hybrid uses the
//! measurement, beats the phase regression on a scenario it was not trained on, trains
//! deterministically per seed on a split by condition; the scenarios' physics is checked
//! against the reference engine.

use generated::Dynamics;
use generated::aerobat::Model as A;
use nalgebra::{DVector, Matrix3, SVector, Vector3};
use observer::estimate::{self, Mode, Options};
use observer::log::Log;
use observer::reference::{Data, Reference, State};
use observer::regression::hybrid::{
    self, Head, Hybrid, HybridConfig, HybridInputs, InputGroups, TrainingLog,
};
use observer::regression::{
    Dataset, FeatureSet, Preset, Sampling, TrainConfig, features_from_log, split_conditions,
    truth_target,
};
use observer::sensors::SensorConfig;
use observer::sim::scenario::Scenario;
use observer::sim::{Condition, SimOptions, aerobat_model, simulate_scenario_log};
use std::sync::OnceLock;

/// Seconds per simulated condition (short: the tests must take seconds).
const SECONDS: f64 = 0.8;

fn simulate(cond: Condition, stream: u64, scenario: &Scenario) -> Log {
    let model = aerobat_model().unwrap();
    let opts = SimOptions {
        seconds: SECONDS,
        ..Default::default()
    };
    let sensors = SensorConfig::from_model(&model).unwrap();
    simulate_scenario_log::<A, 8, 14>(&model, &cond, &opts, &sensors, stream, scenario).unwrap()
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
                let (_, inputs) = hybrid::inputs_from_log(log, &Options::offline()).unwrap();
                let target = estimate::estimate_log(log, Mode::LoadCell, &Options::offline())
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
    cfg.epochs = 15;
    cfg.seed = seed;
    cfg.sampling = Sampling {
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
        .map(|p| config(7).sampling.indices(&p.inputs.t).len())
        .sum();
    assert_eq!(a.info.samples, rows);
    // Held out: it generalizes to a condition it never saw.
    let p = prepared().iter().find(|p| p.id == test_ids[0]).unwrap();
    let truth = truth_target(&grid()[p.id].1).unwrap();
    let n = nrmse(&a.predict(&p.inputs).unwrap(), &truth);
    let joints = estimate::estimate_log(&grid()[p.id].1, Mode::Joints, &Options::offline())
        .unwrap()
        .force;
    let j = nrmse(&joints, &truth);
    eprintln!("held-out NRMSE hybrid {n:?}, joints-only {j:?}");
    // Five short training conditions are enough for the lift axis; the Fx correction needs
    // the full grid (on this split it is worse than the joints-only fit: see the README).
    assert!(
        n[2] < j[2],
        "held-out NRMSE hybrid {n:?} vs joints-only {j:?}"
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
    cfg.epochs = 30;
    cfg.seed = 7;
    cfg.sampling = config(7).sampling;
    let mut data = Dataset::new(FeatureSet::Phase);
    for p in prepared().iter().filter(|p| train_ids.contains(&p.id)) {
        let log = &grid()[p.id].1;
        let feats = features_from_log(log, FeatureSet::Phase).unwrap();
        data.add(p.id, &feats, &p.target, &p.inputs.t, &cfg.sampling)
            .unwrap();
    }
    let phase = observer::regression::train(&data, &cfg, None).unwrap();
    let cond = Condition {
        freq_hz: 3.5,
        wind_mps: 1.25,
        pitch_deg: -10.0,
    };
    for scenario in [Scenario::GUST, Scenario::DAMAGED_WING] {
        let log = simulate(cond, 99, &scenario);
        let truth = truth_target(&log).unwrap();
        let (_, inputs) = hybrid::inputs_from_log(&log, &Options::offline()).unwrap();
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

#[test]
fn scenario_logs_keep_the_nominal_wind_and_the_damage_breaks_the_symmetry() {
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 1.25,
        pitch_deg: -5.0,
    };
    let gust = simulate(cond, 5, &Scenario::GUST);
    assert!(gust.require("wind_mps").unwrap().iter().all(|&w| w == 1.25));
    let nominal = simulate(cond, 5, &Scenario::Nominal);
    // The true force differs (the air is not what the anemometer says)…
    let (g, n) = (
        truth_target(&gust).unwrap(),
        truth_target(&nominal).unwrap(),
    );
    let gap = g
        .iter()
        .zip(&n)
        .map(|(a, b)| (a[0] - b[0]).abs())
        .fold(0.0, f64::max);
    assert!(gap > 1e-3, "gust changes Fx by {gap}");
    // …and the damaged wing makes Fy non-zero (RMS well above the symmetric rig's 1e-18 N).
    let d = truth_target(&simulate(cond, 5, &Scenario::DAMAGED_WING)).unwrap();
    let fy = (d.iter().map(|f| f[1] * f[1]).sum::<f64>() / d.len() as f64).sqrt();
    let fz = (d.iter().map(|f| f[2] * f[2]).sum::<f64>() / d.len() as f64).sqrt();
    assert!(fy > 0.03 * fz, "Fy RMS {fy} vs Fz RMS {fz}");
    assert_eq!(
        "damaged-wing".parse::<Scenario>(),
        Ok(Scenario::DAMAGED_WING)
    );
    assert!("hail".parse::<Scenario>().is_err());
    // Selectable by the model's rig section too; a bad value names the field.
    let mut model = aerobat_model().unwrap();
    assert_eq!(Scenario::from_model(&model), Ok(Scenario::Nominal));
    model.extra["rig"]["scenario"] = "wing-mass".into();
    assert_eq!(Scenario::from_model(&model), Ok(Scenario::WING_MASS));
    let opts = observer::sim::GenerateOptions::from_model(&model, "unused".into()).unwrap();
    assert_eq!(opts.scenario, Scenario::WING_MASS);
    model.extra["rig"]["scenario"] = "hail".into();
    assert!(Scenario::from_model(&model).is_err_and(|e| e.contains("rig: field 'scenario'")));
}

/// The simulator's point mass (compiled dynamics + m JᵀJ, m Jᵀ(J̇v + g e3)) against the
/// reference engine on a model whose wing body carries the mass.
#[test]
fn the_wing_point_mass_matches_the_reference_engine_on_a_heavier_wing() {
    let model = aerobat_model().unwrap();
    let Scenario::WingMass { mass_kg, .. } = Scenario::WING_MASS else {
        unreachable!()
    };
    let mut physics = Scenario::WING_MASS.physics(&model).unwrap();
    let pm = physics.mass.as_mut().unwrap();
    let (body, point) = (pm.body, pm.point);
    // The heavier wing: combined mass, centre of mass and inertia (parallel axes).
    let mut heavy = model.clone();
    let b = &mut heavy.bodies[body];
    let (m0, c0) = (b.mass, Vector3::from(b.com));
    let m1 = m0 + mass_kg;
    let c1 = (c0 * m0 + point * mass_kg) / m1;
    let shift = |d: Vector3<f64>, m: f64| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * m;
    let i0 = Matrix3::from_fn(|i, j| b.inertia[i][j]);
    let i1 = i0 + shift(c0 - c1, m0) + shift(point - c1, mass_kg);
    b.mass = m1;
    b.com = [c1.x, c1.y, c1.z];
    b.inertia = [0, 1, 2].map(|i| [0, 1, 2].map(|j| i1[(i, j)]));
    let r = Reference::new(&heavy);
    let mut data = Data::new(&r);
    for k in 0..5 {
        let x = k as f64;
        let rot = observer::sim::kinematics::exp_so3(&Vector3::new(0.1 * x, -0.3, 0.2));
        let joints = SVector::<f64, 8>::from_fn(|i, _| 0.3 * ((i as f64 + 1.0) * (x + 0.7)).sin());
        let v = SVector::<f64, 14>::from_fn(|i, _| 2.0 * ((i as f64 * 1.3 + x) * 0.9).cos());
        let q = generated::FloatingConfig {
            rotation: rot,
            position: Vector3::new(0.01, -0.02, 0.03),
            joints,
        };
        let mut m = A::mass_matrix(&q);
        let mut bias = A::bias(&q, &v);
        pm.add_to(&q, &v, &mut m, &mut bias);
        let state = State {
            rotation: rot,
            position: q.position,
            joints: DVector::from_column_slice(joints.as_slice()),
        };
        let m_ref = r.mass_matrix(&mut data, &state);
        let b_ref = r.bias(&mut data, &state, &DVector::from_column_slice(v.as_slice()));
        let dm = (0..14)
            .flat_map(|i| (0..14).map(move |j| (i, j)))
            .map(|(i, j)| (m[(i, j)] - m_ref[(i, j)]).abs())
            .fold(0.0, f64::max);
        let db = (0..14)
            .map(|i| (bias[i] - b_ref[i]).abs())
            .fold(0.0, f64::max);
        let scale_m = m_ref.abs().max();
        let scale_b = b_ref.abs().max();
        assert!(
            dm < 1e-10 * scale_m,
            "state {k}: M differs by {dm} (scale {scale_m})"
        );
        // J̇v by central differences: ≈ 1e-9 relative.
        assert!(
            db < 1e-7 * scale_b,
            "state {k}: bias differs by {db} (scale {scale_b})"
        );
    }
}
