//! Timings of the observer step and of the simulator (run with `--ignored --nocapture`;
//! ignored by default because wall-clock numbers on a shared machine are not pass/fail).
use generated::aerobat::{self, Model as A};
use generated::{Dynamics, FloatingConfig};
use nalgebra::{SVector, Vector3};
use observer::momentum::MomentumObserver;
use observer::sim::kinematics::{Kinematics, rot_y};
use observer::sim::*;
use std::hint::black_box;
use std::time::Instant;

/// On-CPU time of this thread (ns), from /proc/thread-self/schedstat: on a loaded machine
/// wall-clock times include waiting for a core, this does not.
fn cpu_ns() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .next()
                .and_then(|x| x.parse::<f64>().ok())
        })
        .unwrap_or(f64::NAN)
}

/// (wall µs, cpu µs) per call.
fn per_call(n: usize, mut f: impl FnMut(usize)) -> (f64, f64) {
    let (t0, c0) = (Instant::now(), cpu_ns());
    for i in 0..n {
        f(i);
    }
    (
        t0.elapsed().as_secs_f64() / n as f64 * 1e6,
        (cpu_ns() - c0) / n as f64 * 1e-3,
    )
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (t0, c0) = (Instant::now(), cpu_ns());
    let out = f();
    (out, t0.elapsed().as_secs_f64(), (cpu_ns() - c0) * 1e-9)
}

#[test]
#[ignore]
fn timings() {
    let model = aerobat_model().unwrap();
    let q = FloatingConfig::<8> {
        rotation: rot_y(-0.2),
        position: Vector3::new(0.0, 0.0, 0.1),
        joints: SVector::from_fn(|i, _| 0.1 * i as f64 - 0.3),
    };
    let v = SVector::<f64, 14>::from_fn(|i, _| 0.5 - 0.07 * i as f64);
    let tau = SVector::<f64, 14>::zeros();
    let mut obs = MomentumObserver::<A, 14>::uniform(500.0, 7000.0).unwrap();
    let n = 200_000;
    let us = per_call(n, |i| {
        let mut vv = v;
        vv[0] += i as f64 * 1e-9;
        black_box(obs.step(black_box(&q), &vv, &tau).unwrap());
    });
    println!(
        "observer step (momentum + observer_vector + update): wall {:.3} µs, cpu {:.3} µs",
        us.0, us.1
    );
    println!(
        "  momentum: {:.3?} µs (wall, cpu)",
        per_call(n, |_| {
            black_box(aerobat::momentum(black_box(&q), black_box(&v)));
        })
    );
    println!(
        "  observer_vector: {:.3?} µs (wall, cpu)",
        per_call(n, |_| {
            black_box(aerobat::observer_vector(black_box(&q), black_box(&v)));
        })
    );
    println!(
        "  mass_matrix: {:.3?} µs (wall, cpu)",
        per_call(n, |_| {
            black_box(A::mass_matrix(black_box(&q)));
        })
    );
    println!(
        "  bias: {:.3?} µs (wall, cpu)",
        per_call(n, |_| {
            black_box(A::bias(black_box(&q), black_box(&v)));
        })
    );
    let kin = Kinematics::new(&model);
    let mut fr = kin.frames();
    let aero = observer::aero::Aero::from_model(&model).unwrap();
    let mut ad = aero.data();
    let mut t = vec![0.0; 14];
    println!(
        "  kinematics: {:.3?} µs (wall, cpu)",
        per_call(n, |_| kin.update(
            &mut fr,
            &q.rotation,
            &q.position,
            q.joints.as_slice(),
            v.as_slice()
        ))
    );
    println!(
        "  aero evaluate: {:.3?} µs (wall, cpu)",
        per_call(n, |_| {
            black_box(aero.evaluate(&kin, &fr, 1.0, &mut ad, &mut t));
        })
    );
    let m = A::mass_matrix(&q);
    println!(
        "  cholesky 14: {:.3?} µs (wall, cpu)",
        per_call(n, |_| {
            black_box(black_box(m).cholesky());
        })
    );
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 1.0,
        pitch_deg: -10.0,
    };
    for rig in [RigKind::Tethered, RigKind::Free] {
        let opts = SimOptions {
            seconds: 10.0,
            rig,
            ..Default::default()
        };
        let mut sim = Simulator::<A, 8, 14>::new(&model).unwrap();
        let gait = SineGait::from_model(&model, 3.0).unwrap();
        let mut count = 0;
        let (_, wall, cpu) = timed(|| sim.run(&cond, &opts, &gait, |_| count += 1).unwrap());
        println!("simulate 10 s {rig:?} ({count} samples): wall {wall:.3} s, cpu {cpu:.3} s");
    }
    let sensors = observer::sensors::SensorConfig::from_model(&model).unwrap();
    let opts = SimOptions {
        seconds: 10.0,
        ..Default::default()
    };
    let (log, wall, cpu) =
        timed(|| simulate_log::<A, 8, 14>(&model, &cond, &opts, &sensors, 0).unwrap());
    println!("simulate_log 10 s tethered with sensors: wall {wall:.3} s, cpu {cpu:.3} s");
    let (_, wall, cpu) = timed(|| {
        observer::estimate::estimate_log(&log, observer::estimate::Mode::LoadCell, 500.0).unwrap()
    });
    println!("estimate_log 10 s: wall {wall:.3} s, cpu {cpu:.3} s");
    let path = std::env::temp_dir().join(format!("h3_perf_{}.csv", std::process::id()));
    let (_, wall, cpu) = timed(|| log.write_atomic(&path).unwrap());
    println!(
        "write 10 s log ({} bytes): wall {wall:.3} s, cpu {cpu:.3} s",
        std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0)
    );
    std::fs::remove_file(&path).ok();
}
