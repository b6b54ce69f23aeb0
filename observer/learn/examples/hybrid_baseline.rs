//! Chooses the hybrid's x–z baseline on the nominal **training** conditions only: they are
//! split again by condition (80/20), the hybrid is trained on the inner part with each
//! candidate baseline (the centre-of-pressure fit at the fixed stations or at the kinematic
//! centres) and scored on the inner validation conditions, NRMSE against the truth.
//!
//! ```sh
//! cargo run --release -p learn --example hybrid_baseline [-- --seed 1]
//! ```
//!
//! The logs are simulated as `reproduce` generates them (the model's rig and sensors); the
//! held-out conditions and the off-grid scenarios are never touched.

use generated::aerobat::Model as A;
use learn::hybrid::{self, Head, HybridConfig, HybridInputs, InputGroups, TrainingLog};
use learn::{ErrorStats, Sampling, percent, split_conditions};
use observer::estimate::{CentreOfPressure, Mode, Options, estimate_log};
use rayon::prelude::*;
use sim::rig::RigConfig;
use sim::sensors::SensorConfig;
use sim::{ControllerGains, SimOptions};

const BASELINES: [CentreOfPressure; 2] = [CentreOfPressure::Fixed, CentreOfPressure::Kinematic];

struct Prepared {
    id: usize,
    inputs: Vec<HybridInputs>,
    target: Vec<[f64; 3]>,
    truth: Vec<[f64; 3]>,
}

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args
        .iter()
        .position(|a| a == "--seed")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let model = sim::aerobat_model()?;
    let rig = RigConfig::from_model(&model)?;
    let conds = rig.grid.conditions();
    let ids: Vec<usize> = (0..conds.len()).collect();
    let (train, _) = split_conditions(&ids, 0.2, seed);
    let (inner, validation) = split_conditions(&train, 0.2, seed);
    println!(
        "{} training conditions (seed {seed}): {} inner training, {} inner validation {:?}",
        train.len(),
        inner.len(),
        validation.len(),
        validation
    );
    let sim_opts = SimOptions {
        rate_hz: rig.sample_rate_hz,
        seconds: rig.seconds,
        gains: ControllerGains::from_bandwidth(rig.controller.0, rig.controller.1),
        ..Default::default()
    };
    let sensors = SensorConfig::from_model(&model)?;
    let opts = Options::offline();
    let prepared: Vec<Prepared> = train
        .par_iter()
        .map(
            |&id| -> Result<Prepared, Box<dyn std::error::Error + Send + Sync>> {
                let log = sim::simulate_log::<A, 8, 14>(
                    &model, &conds[id], &sim_opts, &sensors, id as u64,
                )?;
                let joints = estimate_log(&model, &log, Mode::Joints, &opts)?;
                let target = estimate_log(&model, &log, Mode::LoadCell, &opts)?.force;
                let inputs = BASELINES
                    .iter()
                    .map(|&c| hybrid::inputs_from_estimate_with(&model, &log, &joints, &opts, c))
                    .collect::<Result<_, _>>()?;
                Ok(Prepared {
                    id,
                    inputs,
                    target,
                    truth: sim::truth_force(&log)?,
                })
            },
        )
        .collect::<Result<_, _>>()?;
    for (b, baseline) in BASELINES.iter().enumerate() {
        let mut cfg = HybridConfig::new(Head::CopCorrection, InputGroups::HYBRID);
        cfg.schedule.seed = seed;
        cfg.schedule.sampling = Sampling::default();
        let logs: Vec<TrainingLog<'_>> = prepared
            .iter()
            .filter(|p| inner.contains(&p.id))
            .map(|p| TrainingLog {
                condition: p.id,
                inputs: &p.inputs[b],
                target: &p.target,
            })
            .collect();
        let model = hybrid::train_hybrid(&logs, &cfg, None)?;
        let mut stats = ErrorStats::default();
        let mut fit = ErrorStats::default();
        for p in prepared.iter().filter(|p| validation.contains(&p.id)) {
            let inp = &p.inputs[b];
            let from = Sampling {
                downsample: 1,
                warmup_s: 0.25,
            }
            .indices(&inp.t)[0];
            stats.add_all(&model.predict(inp)?, &p.truth, from);
            // The baseline alone (x–z of the fit, summed over the sides).
            let base: Vec<[f64; 3]> = (0..inp.len())
                .map(|i| {
                    let mut f = [0.0; 3];
                    for s in 0..inp.sides {
                        for (k, fk) in f.iter_mut().enumerate() {
                            *fk += inp.cop[(i * inp.sides + s) * 3 + k];
                        }
                    }
                    f
                })
                .collect();
            fit.add_all(&base, &p.truth, from);
        }
        let (n, nf) = (stats.nrmse(), fit.nrmse());
        println!(
            "x–z baseline {:<10}: baseline alone Fx {} Fz {}; hybrid Fx {} Fz {} (final training loss {:.4e})",
            format!("{baseline:?}"),
            percent(nf[0]),
            percent(nf[2]),
            percent(n[0]),
            percent(n[2]),
            model.info.loss_history.last().copied().unwrap_or(f64::NAN)
        );
    }
    Ok(())
}
