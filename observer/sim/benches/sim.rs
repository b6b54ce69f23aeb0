//! Simulator benchmarks: one second of a rig condition at 7 kHz, one whole 10 s tethered
//! condition (issue 4's target: ≤ 1 s on one core), and the two stages that dominate a step.
//!
//! Run: `cargo bench -p observer --bench sim`.

use criterion::{Criterion, criterion_group, criterion_main};
use generated::aerobat::Model as A;
use sim::kinematics::{Kinematics, rot_y};
use sim::{Condition, RigKind, SimOptions, Simulator, SineGait, aerobat_model};
use std::hint::black_box;

fn simulate(c: &mut Criterion) {
    let model = aerobat_model().expect("built-in model");
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 1.0,
        pitch_deg: -10.0,
    };
    let gait = SineGait::from_model(&model, cond.freq_hz).expect("gait");
    let mut g = c.benchmark_group("simulate_1s_7khz");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(8));
    for rig in [RigKind::Tethered, RigKind::Free] {
        let opts = SimOptions {
            seconds: 1.0,
            rig,
            ..Default::default()
        };
        let mut sim = Simulator::<A, 8, 14>::new(&model).expect("simulator");
        g.bench_function(format!("{rig:?}").to_lowercase(), |b| {
            b.iter(|| {
                let mut samples = 0usize;
                sim.run(&cond, &opts, &gait, |_| samples += 1)
                    .expect("the run succeeds");
                black_box(samples)
            })
        });
    }
    g.finish();
    // The target itself: one whole 10 s tethered condition (about 5 s per sample set here).
    let mut g = c.benchmark_group("simulate_10s_7khz");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(10));
    let opts = SimOptions {
        seconds: 10.0,
        rig: RigKind::Tethered,
        ..Default::default()
    };
    let mut sim = Simulator::<A, 8, 14>::new(&model).expect("simulator");
    g.bench_function("tethered", |b| {
        b.iter(|| {
            let mut samples = 0usize;
            sim.run(&cond, &opts, &gait, |_| samples += 1)
                .expect("the run succeeds");
            black_box(samples)
        })
    });
    g.finish();
}

fn step_stages(c: &mut Criterion) {
    let model = aerobat_model().expect("built-in model");
    let kin = Kinematics::new(&model);
    let mut frames = kin.frames();
    let aero = sim::aero::Aero::from_model(&model).expect("aero section");
    let mut data = aero.data();
    let mut tau = vec![0.0; 14];
    let rotation = rot_y(-0.2);
    let position = nalgebra::Vector3::new(0.0, 0.0, 0.1);
    let joints: Vec<f64> = (0..8).map(|i| 0.1 * i as f64 - 0.3).collect();
    let v: Vec<f64> = (0..14).map(|i| 0.5 - 0.07 * i as f64).collect();
    let mut g = c.benchmark_group("sim_step_stages");
    g.bench_function("kinematics", |b| {
        b.iter(|| {
            kin.update(
                &mut frames,
                black_box(&rotation),
                &position,
                black_box(&joints),
                black_box(&v),
            )
        })
    });
    g.bench_function("aero_evaluate", |b| {
        b.iter(|| black_box(aero.evaluate(&kin, &frames, black_box(1.0), &mut data, &mut tau)))
    });
    g.finish();
}

criterion_group!(benches, simulate, step_stages);
criterion_main!(benches);
