//! The rig simulator: SO(3) integration, vacuum load cell against the reference RNEA,
//! tracking, momentum balance, and bit-identical seeded logs.
mod sim_support;

use generated::Dynamics;
use generated::aerobat::Model as A;
use nalgebra::{Matrix3, SVector, Vector3};
use sim::sensors::SensorConfig;
use sim::*;
use sim_support::*;

fn run(rig: RigKind, aero: bool, seconds: f64, cond: Condition) -> Vec<Sample<8, 14>> {
    let model = model();
    let mut sim = Simulator::<A, 8, 14>::new(&model).unwrap();
    let gait = SineGait::from_model(&model, cond.freq_hz).unwrap();
    let opts = SimOptions {
        rig,
        aero,
        seconds,
        ..Default::default()
    };
    let mut out = Vec::new();
    sim.run(&cond, &opts, &gait, |s| out.push(*s)).unwrap();
    out
}

const COND: Condition = Condition {
    freq_hz: 3.5,
    wind_mps: 1.5,
    pitch_deg: -15.0,
};

#[test]
fn free_flight_rotation_stays_on_so3() {
    let samples = run(RigKind::Free, true, 2.0, COND);
    let mut worst: f64 = 0.0;
    let mut turned: f64 = 0.0;
    for s in &samples {
        let r = s.state.q.rotation;
        worst = worst.max((r.transpose() * r - Matrix3::identity()).abs().max());
        worst = worst.max((r.determinant() - 1.0).abs());
        turned = turned.max((r - samples[0].state.q.rotation).abs().max());
    }
    println!("max |RᵀR − I|, |det R − 1| over 2 s: {worst:e}; max rotation change {turned}");
    assert!(
        turned > 1e-3,
        "the body must actually rotate for the test to mean something"
    );
    assert!(worst < 1e-12, "drift off SO(3): {worst:e}");
}

/// Without air, the load cell reads exactly the inertial + gravity wrench of the model: the body
/// rows of inverse dynamics, here from the independent reference RNEA.
#[test]
fn vacuum_load_cell_equals_inverse_dynamics() {
    let samples = run(RigKind::Tethered, false, 0.5, COND);
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for s in samples.iter().step_by(7) {
        let tau = rnea(&s.state.q, &s.state.v, &s.accel);
        // Body rows of RNEA: the wrench the clamp applies; the robot pushes back with its negative.
        let rt = s.state.q.rotation.transpose();
        let f = rt * Vector3::new(tau[3], tau[4], tau[5]);
        let expect = [-f.x, -f.y, -f.z, -tau[0], -tau[1], -tau[2]];
        for (lc, e) in s.load_cell.iter().zip(&expect) {
            worst = worst.max((lc - e).abs());
            scale = scale.max(e.abs());
        }
        // And the acceleration is consistent with the joint rows (motor torques only).
        for j in 0..8 {
            assert!((tau[6 + j] - s.tau_motor[j]).abs() < 1e-9);
        }
    }
    println!("vacuum: max |lc − inverse dynamics| = {worst:e} (max wrench entry {scale:.3})");
    assert!(scale > 0.2, "the load cell carries at least the weight");
    assert!(worst < 1e-9, "{worst:e}");
    // At rest it would read the weight: check the mean vertical force is about −m g in the world.
    let model = model();
    let m = model.total_mass();
    let mean_fz: f64 = samples
        .iter()
        .map(|s| {
            (s.state.q.rotation * Vector3::new(s.load_cell[0], s.load_cell[1], s.load_cell[2])).z
        })
        .sum::<f64>()
        / samples.len() as f64;
    assert!(
        (mean_fz + m * 9.81).abs() < 0.05 * m * 9.81,
        "mean vertical load {mean_fz}"
    );
}

#[test]
fn controller_tracks_the_gait() {
    let samples = run(RigKind::Tethered, true, 1.0, COND);
    let model = model();
    let gait = SineGait::from_model(&model, COND.freq_hz).unwrap();
    let (mut q, mut qd, mut qdd) = (
        SVector::<f64, 8>::zeros(),
        SVector::zeros(),
        SVector::zeros(),
    );
    let mut worst: f64 = 0.0;
    for s in &samples {
        Trajectory::<8>::eval(&gait, s.t, &mut q, &mut qd, &mut qdd);
        worst = worst.max((s.state.q.joints - q).abs().max());
    }
    println!("max tracking error with aerodynamics: {worst:e} rad");
    assert!(worst < 1e-2);
}

/// In vacuum the total linear momentum changes only by gravity: P(t) = P(0) − m g t e3.
#[test]
fn free_flight_vacuum_linear_momentum_balance() {
    let samples = run(RigKind::Free, false, 1.0, COND);
    let model = model();
    let m = model.total_mass();
    let p0 = A::momentum(&samples[0].state.q, &samples[0].state.v);
    let mut worst: f64 = 0.0;
    for s in &samples {
        let p = A::momentum(&s.state.q, &s.state.v);
        for k in 0..3 {
            let expect = p0[3 + k] - if k == 2 { m * 9.81 * s.t } else { 0.0 };
            worst = worst.max((p[3 + k] - expect).abs());
        }
    }
    println!("linear momentum balance error over 1 s: {worst:e} N·s");
    assert!(worst < 1e-9);
}

#[test]
fn same_seed_gives_bit_identical_logs() {
    let model = model();
    let sensors = SensorConfig::from_model(&model).unwrap();
    let opts = SimOptions {
        seconds: 0.05,
        ..Default::default()
    };
    let a = simulate_log::<A, 8, 14>(&model, &COND, &opts, &sensors, 7).unwrap();
    let b = simulate_log::<A, 8, 14>(&model, &COND, &opts, &sensors, 7).unwrap();
    let c = simulate_log::<A, 8, 14>(&model, &COND, &opts, &sensors, 8).unwrap();
    let dir = std::env::temp_dir().join(format!("h3_seed_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (pa, pb, pc) = (dir.join("a.csv"), dir.join("b.csv"), dir.join("c.csv"));
    a.write_atomic(&pa).unwrap();
    b.write_atomic(&pb).unwrap();
    c.write_atomic(&pc).unwrap();
    let (ba, bb, bc) = (
        std::fs::read(&pa).unwrap(),
        std::fs::read(&pb).unwrap(),
        std::fs::read(&pc).unwrap(),
    );
    assert_eq!(ba, bb);
    assert_ne!(ba, bc, "another stream gives other noise");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn grid_generation_writes_logs_and_manifest() {
    let model = model();
    let dir = std::env::temp_dir().join(format!("h3_grid_{}", std::process::id()));
    let mut opts = GenerateOptions::from_model(&model, dir.clone()).unwrap();
    assert_eq!(
        opts.grid.conditions().len(),
        80,
        "the paper's full grid by default"
    );
    opts.grid = Grid::parse("f=3,4:wind=1:pitch=0,-10", &opts.grid).unwrap();
    opts.seconds = 0.02;
    let m = generate_grid(&model, &opts, &observer::progress::NoProgress).unwrap();
    assert_eq!(m.conditions.len(), 4);
    let read = Manifest::read(&dir.join("manifest.json")).unwrap();
    assert_eq!(read, m);
    for c in &m.conditions {
        let log = observer::log::Log::read(&dir.join(&c.file)).unwrap();
        assert_eq!(log.len(), c.samples);
        assert_eq!(log.column("freq_hz").unwrap()[0], c.freq_hz);
        assert_eq!(log.column("pitch_deg").unwrap()[0], c.pitch_deg);
    }
    assert!(Grid::parse("f=abc", &opts.grid).is_err());
    assert!(Grid::parse("speed=1", &opts.grid).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

/// The simulator is generic over the dynamics: with the numeric reference in place of the
/// compiled code it produces the same trajectory and load cell (to round-off growth).
#[test]
fn compiled_and_reference_dynamics_simulate_alike() {
    let model = model();
    let gait = SineGait::from_model(&model, COND.freq_hz).unwrap();
    for rig in [RigKind::Tethered, RigKind::Free] {
        let opts = SimOptions {
            rig,
            seconds: 0.05,
            ..Default::default()
        };
        let (mut a, mut b) = (Vec::new(), Vec::new());
        Simulator::<A, 8, 14>::new(&model)
            .unwrap()
            .run(&COND, &opts, &gait, |s| a.push(*s))
            .unwrap();
        Simulator::<RefAerobat, 8, 14>::new(&model)
            .unwrap()
            .run(&COND, &opts, &gait, |s| b.push(*s))
            .unwrap();
        let mut worst: f64 = 0.0;
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x.state.v - y.state.v).abs().max());
            worst = worst.max((x.state.q.joints - y.state.q.joints).abs().max());
            for k in 0..6 {
                worst = worst.max((x.load_cell[k] - y.load_cell[k]).abs());
            }
        }
        println!("{rig:?}: compiled vs reference, max difference {worst:e}");
        assert!(worst < 1e-9, "{rig:?}: {worst:e}");
    }
}
