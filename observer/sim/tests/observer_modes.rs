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

/// The kinematic normal-load station against closed forms: a pure plunge rotation in still air
/// moves each strip along its normal at a speed ∝ its distance d from the plunge axis, so the
/// normal load goes like d|d| and its centroid is Σ A y d|d| / Σ A d|d|; a uniform wind on a
/// still plate loads every strip alike (centroid at mid-span). The chordwise station stays the
/// fixed one in both.
#[test]
fn kinematic_normal_station_matches_closed_forms() {
    use nalgebra::{Matrix3, Vector3};
    use observer::estimate::{CentreOfPressure, CopFit, FitState};
    let model = sim_support::model();
    let plates = model::plates::Plates::from_model(&model).unwrap();
    let mut cop = CopFit::with_centre(&model, CentreOfPressure::Kinematic).unwrap();
    let fixed: Vec<_> = cop.centres();
    let body = |name: &str| model.bodies.iter().position(|b| b.name == name).unwrap();
    let (arm, wing) = (body("arm_L"), body("wing_L"));
    // The wing's joint frame sits at the arm's y = wing_origin: its strips are that much further
    // from the plunge axis (the arm's x axis through the shoulder) in the zero pose.
    let wing_origin = model.bodies[wing].origin[1];
    let plunge = model.coordinates.iter().position(|c| c == "p_L").unwrap();
    let mut v = vec![0.0; 14];
    v[6 + plunge] = 3.0;
    let zero = vec![0.0; 8];
    let (r, p) = (Matrix3::identity(), Vector3::zeros());
    let state = FitState {
        rotation: &r,
        position: &p,
        joints: &zero,
        v: &v,
        wind_mps: 0.0,
    };
    let stations = cop.stations(&state);
    for (b, offset) in [(arm, 0.0), (wing, wing_origin)] {
        let surf = plates.surfaces.iter().find(|s| s.body == b).unwrap();
        let (mut num, mut den) = (0.0, 0.0);
        for (y, area) in plates.strips_of(surf) {
            let d = y + offset;
            num += area * y * d * d.abs();
            den += area * d * d.abs();
        }
        let (_, [normal, chord]) = stations.iter().find(|(pb, _)| *pb == b).unwrap();
        let (_, fixed_point) = fixed.iter().find(|(pb, _)| *pb == b).unwrap();
        assert!(
            (normal.y - num / den).abs() < 1e-12,
            "{}: {} vs {}",
            model.bodies[b].name,
            normal.y,
            num / den
        );
        assert_eq!(normal.x, fixed_point.x);
        assert_eq!(chord, fixed_point);
    }
    // Still plates, wind through them at a pitch: a uniform load.
    let pitched = rbd::kinematics::rot_y((-10.0f64).to_radians());
    let still = vec![0.0; 14];
    let stations = cop.stations(&FitState {
        rotation: &pitched,
        position: &p,
        joints: &zero,
        v: &still,
        wind_mps: 1.5,
    });
    for (b, [normal, _]) in &stations {
        let surf = plates.surfaces.iter().find(|s| s.body == *b).unwrap();
        let mid = 0.5 * (surf.y_start + surf.y_end);
        assert!((normal.y - mid).abs() < 1e-12, "{} vs {mid}", normal.y);
    }
}

/// Each side's force from the fit of the *true* aerodynamic joint torques against that side's
/// true force, on two nominal conditions: the kinematic normal-load station lowers the per-side
/// error on every axis, most on the lateral one (13 % → 7.5 % over the 64 training
/// conditions, `cargo run --release -p learn --example cop_validation`).
#[test]
fn kinematic_centre_lowers_the_per_side_error() {
    use nalgebra::Vector3;
    use observer::estimate::{CentreOfPressure, CopFit, FitState};
    let model = sim_support::model();
    let centres = [CentreOfPressure::Fixed, CentreOfPressure::Kinematic];
    let mut fits: Vec<CopFit> = centres
        .iter()
        .map(|&c| CopFit::with_centre(&model, c).unwrap())
        .collect();
    let layout = fits[0].side_layout();
    let kin = rbd::kinematics::Kinematics::new(&model);
    let mut frames = kin.frames();
    // [centre][side][axis]: squared error and squared truth.
    let (mut se, mut st) = ([[[0.0; 3]; 2]; 2], [[[0.0; 3]; 2]; 2]);
    let opts = SimOptions {
        seconds: 0.8,
        ..Default::default()
    };
    let second = Condition {
        freq_hz: 2.5,
        wind_mps: 2.0,
        pitch_deg: -20.0,
    };
    for cond in [COND, second] {
        let mut sim = Simulator::<A, 8, 14>::new(&model).unwrap();
        let aero = sim.aero().clone();
        let mut data = aero.data();
        let mut tau = vec![0.0; 14];
        let gait = SineGait::from_model(&model, cond.freq_hz).unwrap();
        let mut sides = Vec::new();
        let mut k = 0;
        sim.run(&cond, &opts, &gait, |s| {
            k += 1;
            if k <= SKIP || !k.is_multiple_of(5) {
                return;
            }
            let q = &s.state.q;
            let (th, v) = (q.joints.as_slice(), s.state.v.as_slice());
            kin.update(&mut frames, &q.rotation, &q.position, th, v);
            aero.evaluate(&kin, &frames, cond.wind_mps, &mut data, &mut tau);
            let state = FitState {
                rotation: &q.rotation,
                position: &q.position,
                joints: th,
                v,
                wind_mps: cond.wind_mps,
            };
            for (c, fit) in fits.iter_mut().enumerate() {
                fit.fit_sides(&state, &s.tau_aero.as_slice()[6..], &mut sides);
                for (side, (_, bodies)) in layout.iter().enumerate() {
                    let truth: Vector3<f64> = bodies.iter().map(|&b| data.body_force(b)).sum();
                    for a in 0..3 {
                        se[c][side][a] += (sides[side][a] - truth[a]).powi(2);
                        st[c][side][a] += truth[a].powi(2);
                    }
                }
            }
        })
        .unwrap();
    }
    let n = |c: usize, side: usize, a: usize| (se[c][side][a] / st[c][side][a]).sqrt();
    for side in 0..2 {
        println!(
            "side {side}: fixed {:.3} / {:.3} / {:.3}, kinematic {:.3} / {:.3} / {:.3}",
            n(0, side, 0),
            n(0, side, 1),
            n(0, side, 2),
            n(1, side, 0),
            n(1, side, 1),
            n(1, side, 2)
        );
        for a in 0..3 {
            assert!(n(1, side, a) < n(0, side, a), "side {side} axis {a}");
        }
        assert!(n(1, side, 1) < 0.75 * n(0, side, 1), "side {side}: lateral");
    }
}
