//! The three estimation modes against simulated ground truth (observer/doc/DESIGN.md §5): NRMSE of the force
//! (RMSE over the RMS of the true force vector; per axis printed too). The first 50 ms
//! (the observer's start-up from r = 0) are excluded.
mod sim_support;

use generated::aerobat::Model as A;
use observer::estimate::{DEFAULT_GAIN, Mode, Options, estimate_log};
use observer::log::Log;
use sim::sensors::SensorConfig;
use sim::*;

const SKIP: usize = 350;

/// NRMSE of the real-time (causal) observer at gain `gain`.
fn nrmse(log: &Log, mode: Mode, gain: f64) -> ([f64; 3], f64) {
    nrmse_with(log, mode, &Options::causal(gain))
}

fn nrmse_with(log: &Log, mode: Mode, opts: &Options) -> ([f64; 3], f64) {
    let est = estimate_log(&sim::aerobat_model().unwrap(), log, mode, opts).unwrap();
    let mut axes = [0.0; 3];
    let (mut se, mut st) = (0.0, 0.0);
    for (i, c) in ["aero_fx", "aero_fy", "aero_fz"].iter().enumerate() {
        let truth = &log.column(c).unwrap()[SKIP..];
        let e: Vec<f64> = est.force[SKIP..].iter().map(|f| f[i]).collect();
        axes[i] = sim_support::nrmse(&e, truth);
        se += e
            .iter()
            .zip(truth)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>();
        st += truth.iter().map(|b| b * b).sum::<f64>();
    }
    (axes, (se / st).sqrt())
}

fn log(rig: RigKind, cond: Condition, sensors: &SensorConfig) -> Log {
    let model = sim_support::model();
    let opts = SimOptions {
        rig,
        seconds: 1.0,
        ..Default::default()
    };
    simulate_log::<A, 8, 14>(&model, &cond, &opts, sensors, 11).unwrap()
}

const COND: Condition = Condition {
    freq_hz: 3.0,
    wind_mps: 1.0,
    pitch_deg: -10.0,
};

fn noisy() -> SensorConfig {
    SensorConfig::from_model(&sim_support::model()).unwrap()
}

#[test]
fn free_flight_tracks_true_force() {
    let clean = log(RigKind::Free, COND, &SensorConfig::noise_free());
    let (axes, vec) = nrmse(&clean, Mode::Free, DEFAULT_GAIN);
    println!(
        "free flight, noise-free, K = {DEFAULT_GAIN}: NRMSE {vec:.4} (Fx {:.4}, Fy {:.4}, Fz {:.4})",
        axes[0], axes[1], axes[2]
    );
    assert!(vec <= 0.05 && axes[0] <= 0.05 && axes[2] <= 0.05);
    let dirty = log(RigKind::Free, COND, &noisy());
    let (axes, vec) = nrmse(&dirty, Mode::Free, DEFAULT_GAIN);
    println!(
        "free flight, default noise, K = {DEFAULT_GAIN}: NRMSE {vec:.4} (Fx {:.4}, Fy {:.4}, Fz {:.4})",
        axes[0], axes[1], axes[2]
    );
    assert!(vec <= 0.10 && axes[0] <= 0.10 && axes[2] <= 0.10);
    // The torque mapping (body frame, about the body origin): the pitch torque is the one the
    // symmetric gait produces. It has more high harmonics than the force, so check the mapping
    // at a gain where the lag is small.
    let est = estimate_log(
        &sim::aerobat_model().unwrap(),
        &clean,
        Mode::Free,
        &Options::causal(2000.0),
    )
    .unwrap();
    let truth = &clean.column("aero_ty").unwrap()[SKIP..];
    let ty: Vec<f64> = est.torque[SKIP..].iter().map(|t| t[1]).collect();
    let e = sim_support::nrmse(&ty, truth);
    println!("free flight, noise-free, K = 2000: pitch torque NRMSE {e:.4}");
    assert!(e <= 0.02);
}

#[test]
fn load_cell_mode_on_the_tethered_rig() {
    let clean = log(RigKind::Tethered, COND, &SensorConfig::noise_free());
    let (axes, vec) = nrmse(&clean, Mode::LoadCell, DEFAULT_GAIN);
    println!(
        "load cell, noise-free, K = {DEFAULT_GAIN}: NRMSE {vec:.4} (Fx {:.4}, Fz {:.4})",
        axes[0], axes[2]
    );
    assert!(vec <= 0.05);
    // Load-cell noise alone (exact encoders): within the 5 % target.
    let mut lc_only = noisy();
    lc_only.encoder = SensorConfig::noise_free().encoder;
    let (axes, vec) = nrmse(
        &log(RigKind::Tethered, COND, &lc_only),
        Mode::LoadCell,
        DEFAULT_GAIN,
    );
    println!(
        "load cell, default load-cell noise, exact encoders: NRMSE {vec:.4} (Fx {:.4}, Fz {:.4})",
        axes[0], axes[2]
    );
    assert!(vec <= 0.05);
    // Default noise (14-bit encoders, 40 Hz tracker velocities in the log). Real time (causal
    // observer on the logged velocities): the tracker's velocity noise and the observer's lag
    // dominate, and the 5 % target is NOT met; guard the measured level against regressions.
    let default_noise = log(RigKind::Tethered, COND, &noisy());
    let (axes, vec) = nrmse(&default_noise, Mode::LoadCell, DEFAULT_GAIN);
    println!(
        "load cell, default noise (14-bit encoders), real time: NRMSE {vec:.4} (Fx {:.4}, Fz {:.4})",
        axes[0], axes[2]
    );
    assert!(vec <= 0.15);
    // Offline processing of the same log (zero-phase velocities from the quantized angles,
    // zero-phase smoothing): the 5 % target is met on the force and on Fz. This low-wind
    // condition's Fx is small (RMS ≈ 8 mN), and its error is the load cell's own noise
    // through the zero-phase filter K²/(K² + ω²): σ √(K / (4 f_s)) = 0.40 mN for σ = 3 mN,
    // K = 500 rad/s, f_s = 7 kHz. (Pooled over the held-out conditions of `reproduce`, Fx is
    // within 5 % as well.)
    let offline = Options::offline();
    let (axes, vec) = nrmse_with(&default_noise, Mode::LoadCell, &offline);
    let est = estimate_log(
        &sim::aerobat_model().unwrap(),
        &default_noise,
        Mode::LoadCell,
        &offline,
    )
    .unwrap();
    let truth_fx = &default_noise.column("aero_fx").unwrap()[SKIP..];
    let fx_rmse = (est.force[SKIP..]
        .iter()
        .zip(truth_fx)
        .map(|(e, t)| (e[0] - t).powi(2))
        .sum::<f64>()
        / truth_fx.len() as f64)
        .sqrt();
    let floor = 3e-3 * (offline.gain / (4.0 * 7000.0)).sqrt();
    println!(
        "load cell, default noise (14-bit encoders), offline: NRMSE {vec:.4} (Fx {:.4}, Fz {:.4}); \
         Fx RMSE {fx_rmse:.2e} N, load-cell noise floor {floor:.2e} N",
        axes[0], axes[2]
    );
    assert!(vec <= 0.05 && axes[2] <= 0.05);
    assert!(fx_rmse <= 1.5 * floor);
    // Finer encoders: with 16 and 18 bits, a faster velocity tracker (80 Hz: less lag, the
    // quantization noise it would pass is smaller) and the gain raised to 1000 rad/s since the
    // data are cleaner (DEFAULT_GAIN's documentation), the target is met.
    for bits in [16, 18] {
        let mut fine = noisy();
        fine.encoder.counts_per_rev = 1 << bits;
        fine.encoder.velocity_bandwidth_hz = 80.0;
        let l = log(RigKind::Tethered, COND, &fine);
        for gain in [DEFAULT_GAIN, 1000.0] {
            let (axes, vec) = nrmse(&l, Mode::LoadCell, gain);
            println!(
                "load cell, default noise with {bits}-bit encoders, K = {gain}: NRMSE {vec:.4} (Fx {:.4}, Fz {:.4})",
                axes[0], axes[2]
            );
            if bits == 18 && gain == 1000.0 {
                assert!(vec <= 0.05);
            }
        }
    }
}

#[test]
fn joints_only_mode_is_reported() {
    let clean = log(RigKind::Tethered, COND, &SensorConfig::noise_free());
    let (axes, vec) = nrmse(&clean, Mode::Joints, DEFAULT_GAIN);
    println!(
        "joints only, noise-free: NRMSE {vec:.4} (Fx {:.4}, Fy {:.4}, Fz {:.4})",
        axes[0], axes[1], axes[2]
    );
    let (axes_n, vec_n) = nrmse(
        &log(RigKind::Tethered, COND, &noisy()),
        Mode::Joints,
        DEFAULT_GAIN,
    );
    println!(
        "joints only, default noise: NRMSE {vec_n:.4} (Fx {:.4}, Fy {:.4}, Fz {:.4})",
        axes_n[0], axes_n[1], axes_n[2]
    );
    // Worse than the load cell (one in-plane force per plate at a fixed point), but a real
    // estimate.
    // (Measured 5.9 % noise-free and 9.0 % with default noise at this condition; the plate
    // model's own error on the true joint torques is 6.0 %.)
    assert!(vec.is_finite() && vec < 0.08, "{vec}");
    assert!(vec_n.is_finite() && vec_n < 0.12, "{vec_n}");
    let est = estimate_log(
        &sim::aerobat_model().unwrap(),
        &clean,
        Mode::Joints,
        &Options::causal(DEFAULT_GAIN),
    )
    .unwrap();
    assert!(est.torque.iter().all(|t| t.iter().all(|x| x.is_nan())));
}

/// Where the Joints-mode gap comes from: the same plate fit applied to the *true* aerodynamic
/// joint torques (no observer, no noise) gives the model error of "one in-plane force per plate
/// at a fixed point"; the observer's own error on the joint rows is small next to it.
#[test]
fn joints_only_gap_is_the_centre_of_pressure_model() {
    let model = sim_support::model();
    let mut sim = Simulator::<A, 8, 14>::new(&model).unwrap();
    let gait = SineGait::from_model(&model, COND.freq_hz).unwrap();
    let opts = SimOptions {
        seconds: 1.0,
        ..Default::default()
    };
    let mut cop = observer::estimate::CopFit::new(&model).unwrap();
    for (body, x) in cop.centres() {
        println!(
            "centre of pressure: body '{}' at {:?} (body frame)",
            model.bodies[body].name,
            x.as_slice()
        );
    }
    let (mut se, mut st) = ([0.0; 3], [0.0; 3]);
    let mut k = 0;
    sim.run(&COND, &opts, &gait, |s| {
        k += 1;
        if k <= SKIP {
            return;
        }
        let q = &s.state.q;
        let state = observer::estimate::FitState {
            rotation: &q.rotation,
            position: &q.position,
            joints: q.joints.as_slice(),
            v: s.state.v.as_slice(),
            wind_mps: COND.wind_mps,
        };
        let f = cop.fit(&state, &s.tau_aero.as_slice()[6..]);
        for i in 0..3 {
            se[i] += (f[i] - s.aero.force[i]).powi(2);
            st[i] += s.aero.force[i].powi(2);
        }
    })
    .unwrap();
    let axes: Vec<f64> = (0..3).map(|i| (se[i] / st[i]).sqrt()).collect();
    let vec = (se.iter().sum::<f64>() / st.iter().sum::<f64>()).sqrt();
    println!(
        "centre-of-pressure fit on the true joint torques: NRMSE {vec:.4} (Fx {:.4}, Fz {:.4})",
        axes[0], axes[2]
    );
    let clean = log(RigKind::Tethered, COND, &SensorConfig::noise_free());
    let (_, observed) = nrmse(&clean, Mode::Joints, DEFAULT_GAIN);
    println!("joints only through the observer, noise-free: NRMSE {observed:.4}");
    // The fit's model error is most of the gap.
    assert!(vec > 0.5 * observed && vec < observed + 0.05);
}
