//! Validates the Joints-mode centre of pressure on the nominal **training** conditions (never on
//! an off-grid scenario): per side of the robot, the force the centre-of-pressure fit gives
//! against that side's true aerodynamic force, which only the simulator knows.
//!
//! ```sh
//! cargo run --release -p learn --example cop_validation [-- --seed 1 --stride 7]
//! ```
//!
//! Two measurements per centre of pressure ([`CentreOfPressure`]):
//! 1. the fit applied to the *true* aerodynamic joint torques at the true state (the force
//!    model's own error, per side and axis);
//! 2. the joints-only observer over the simulated logs with the default offline settings
//!    (what `reproduce` does), total Fx and Fz against the truth.
//!
//! The conditions are the training split of `reproduce` (the default grid, 80/20 by condition
//! with `--seed`).

use generated::aerobat::Model as A;
use nalgebra::Vector3;
use observer::estimate::{CentreOfPressure, CopFit, FitState, Mode, Options, estimate_log};
use rayon::prelude::*;
use sim::rig::RigConfig;
use sim::sensors::SensorConfig;
use sim::{ControllerGains, SimOptions, Simulator, SineGait};

const CENTRES: [CentreOfPressure; 2] = [CentreOfPressure::Fixed, CentreOfPressure::Kinematic];
const NC: usize = CENTRES.len();
const WARMUP_S: f64 = 0.25;

/// Squared error and squared truth, per centre, side and axis.
#[derive(Clone)]
struct Sums {
    err: [[[f64; 3]; 2]; NC],
    truth: [[[f64; 3]; 2]; NC],
    total_err: [[f64; 3]; NC],
    total_truth: [f64; 3],
}

impl Default for Sums {
    fn default() -> Self {
        Sums {
            err: [[[0.0; 3]; 2]; NC],
            truth: [[[0.0; 3]; 2]; NC],
            total_err: [[0.0; 3]; NC],
            total_truth: [0.0; 3],
        }
    }
}

impl Sums {
    fn merge(mut self, o: Sums) -> Sums {
        for c in 0..NC {
            for s in 0..2 {
                for k in 0..3 {
                    self.err[c][s][k] += o.err[c][s][k];
                    self.truth[c][s][k] += o.truth[c][s][k];
                }
            }
            for k in 0..3 {
                self.total_err[c][k] += o.total_err[c][k];
            }
        }
        for k in 0..3 {
            self.total_truth[k] += o.total_truth[k];
        }
        self
    }
}

fn arg(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed = arg("--seed", 1);
    let stride = arg("--stride", 7).max(1) as usize;
    let model = sim::aerobat_model()?;
    let rig = RigConfig::from_model(&model)?;
    let conds = rig.grid.conditions();
    let ids: Vec<usize> = (0..conds.len()).collect();
    let (train, _) = learn::split_conditions(&ids, 0.2, seed);
    let sim_opts = SimOptions {
        rate_hz: rig.sample_rate_hz,
        seconds: rig.seconds,
        gains: ControllerGains::from_bandwidth(rig.controller.0, rig.controller.1),
        ..Default::default()
    };
    let layout = CopFit::new(&model)?.side_layout();
    let sensors = SensorConfig::from_model(&model)?;
    println!(
        "{} training conditions (seed {seed}), {} s each, every {stride}th sample after {WARMUP_S} s",
        train.len(),
        rig.seconds
    );

    // 1. The fit on the true joint torques, per side.
    let sums = train
        .par_iter()
        .map(|&id| -> Result<Sums, String> {
            let cond = conds[id];
            let mut simulator = Simulator::<A, 8, 14>::new(&model).map_err(|e| e.to_string())?;
            let gait = SineGait::from_model(&model, cond.freq_hz).map_err(|e| e.to_string())?;
            let mut fits = CENTRES
                .map(|c| CopFit::with_centre(&model, c).map_err(|e| e.to_string()))
                .into_iter()
                .collect::<Result<Vec<_>, _>>()?;
            let aero = simulator.aero().clone();
            let kin = sim::kinematics::Kinematics::new(&model);
            let mut frames = kin.frames();
            let mut data = aero.data();
            let mut tau = vec![0.0; 14];
            let mut sums = Sums::default();
            let mut per_side = Vec::new();
            let mut k = 0usize;
            simulator
                .run(&cond, &sim_opts, &gait, |s| {
                    k += 1;
                    if s.t < WARMUP_S || !k.is_multiple_of(stride) {
                        return;
                    }
                    let q = &s.state.q;
                    kin.update(
                        &mut frames,
                        &q.rotation,
                        &q.position,
                        q.joints.as_slice(),
                        s.state.v.as_slice(),
                    );
                    aero.evaluate(&kin, &frames, cond.wind_mps, &mut data, &mut tau);
                    let truth: Vec<Vector3<f64>> = layout
                        .iter()
                        .map(|(_, bodies)| bodies.iter().map(|&b| data.body_force(b)).sum())
                        .collect();
                    let total: Vector3<f64> = truth.iter().sum();
                    let state = FitState {
                        rotation: &q.rotation,
                        position: &q.position,
                        joints: q.joints.as_slice(),
                        v: s.state.v.as_slice(),
                        wind_mps: cond.wind_mps,
                    };
                    for (c, fit) in fits.iter_mut().enumerate() {
                        fit.fit_sides(&state, &s.tau_aero.as_slice()[6..], &mut per_side);
                        let mut sum = Vector3::zeros();
                        for (side, f) in per_side.iter().enumerate() {
                            sum += f;
                            for a in 0..3 {
                                sums.err[c][side][a] += (f[a] - truth[side][a]).powi(2);
                                sums.truth[c][side][a] += truth[side][a].powi(2);
                            }
                        }
                        for a in 0..3 {
                            sums.total_err[c][a] += (sum[a] - total[a]).powi(2);
                        }
                    }
                    for a in 0..3 {
                        sums.total_truth[a] += total[a].powi(2);
                    }
                })
                .map_err(|e| e.to_string())?;
            Ok(sums)
        })
        .try_reduce(Sums::default, |a, b| Ok(a.merge(b)))?;
    println!("\n1. fit of the true aerodynamic joint torques (force model only), NRMSE vs truth");
    println!("centre      side   Fx       Fy       Fz      | total Fx  Fz");
    for (c, centre) in CENTRES.iter().enumerate() {
        for side in 0..2 {
            let n = |a: usize| 100.0 * (sums.err[c][side][a] / sums.truth[c][side][a]).sqrt();
            let t = |a: usize| 100.0 * (sums.total_err[c][a] / sums.total_truth[a]).sqrt();
            println!(
                "{:<10}  {}    {:5.1} %  {:5.1} %  {:5.1} %  | {}",
                format!("{centre:?}"),
                ["left ", "right"][side],
                n(0),
                n(1),
                n(2),
                if side == 0 {
                    format!("{:5.1} % {:5.1} %", t(0), t(2))
                } else {
                    String::new()
                }
            );
        }
    }

    // 2. The joints-only observer over the simulated training logs.
    let observed = train
        .par_iter()
        .map(|&id| -> Result<[[f64; 3]; NC + 1], String> {
            let cond = conds[id];
            let log = sim::simulate_log::<A, 8, 14>(&model, &cond, &sim_opts, &sensors, id as u64)
                .map_err(|e| e.to_string())?;
            let truth = sim::truth_force(&log).map_err(|e| e.to_string())?;
            let t = log.require("t").map_err(|e| e.to_string())?;
            let mut out = [[0.0; 3]; NC + 1];
            for (c, centre) in CENTRES.iter().enumerate() {
                let opts = Options {
                    centre: *centre,
                    ..Options::offline()
                };
                let est =
                    estimate_log(&model, &log, Mode::Joints, &opts).map_err(|e| e.to_string())?;
                for (i, (f, y)) in est.force.iter().zip(&truth).enumerate() {
                    if t[i] < WARMUP_S {
                        continue;
                    }
                    for a in 0..3 {
                        out[c][a] += (f[a] - y[a]).powi(2);
                        if c == 0 {
                            out[NC][a] += y[a] * y[a];
                        }
                    }
                }
            }
            Ok(out)
        })
        .try_reduce(
            || [[0.0; 3]; NC + 1],
            |a, b| {
                let mut s = a;
                for (r, o) in s.iter_mut().zip(b) {
                    for (x, y) in r.iter_mut().zip(o) {
                        *x += y;
                    }
                }
                Ok(s)
            },
        )?;
    println!("\n2. joints-only observer over the training logs (offline), NRMSE vs truth");
    for (c, centre) in CENTRES.iter().enumerate() {
        let n = |a: usize| 100.0 * (observed[c][a] / observed[NC][a]).sqrt();
        println!(
            "{:<10}  Fx {:5.1} %  Fz {:5.1} %",
            format!("{centre:?}"),
            n(0),
            n(2)
        );
    }
    Ok(())
}
