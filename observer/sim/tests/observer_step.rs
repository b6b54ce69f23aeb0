//! The momentum observer: step response of every body channel in free flight, rejection of
//! non-finite samples, and parameter checks.
mod sim_support;

use generated::aerobat::Model as A;
use nalgebra::SVector;
use observer::momentum::{MomentumObserver, ObserverError};
use sim::*;

/// A constant external wrench from t = 0.1 s on a flapping robot in free flight (no air): each
/// body channel of r follows τ (1 − e^{−K (t − 0.1)}) within 1 % of the step, before and after
/// 5/K.
#[test]
fn step_response_follows_first_order_lag() {
    let model = sim_support::model();
    let rate = 7000.0;
    let gain = 200.0;
    let start = 700; // t = 0.1 s
    let step = [2e-4, -3e-4, 1.5e-4, 0.05, -0.03, 0.1];
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 0.0,
        pitch_deg: -10.0,
    };
    let opts = SimOptions {
        rig: RigKind::Free,
        rate_hz: rate,
        seconds: 0.1 + 8.0 / gain,
        aero: false,
        external: Some(ExternalStep {
            start_sample: start,
            body: step,
        }),
        ..Default::default()
    };
    let mut sim = Simulator::<A, 8, 14>::new(&model).unwrap();
    let gait = SineGait::from_model(&model, 3.0).unwrap();
    let mut obs = MomentumObserver::<A, 14>::uniform(gain, rate).unwrap();
    let mut held = SVector::<f64, 14>::zeros();
    let mut worst = [0.0f64; 6];
    let mut worst_settled = [0.0f64; 6];
    let zero = SVector::<f64, 14>::zeros();
    sim.run(&cond, &opts, &gait, |s| {
        let r = *obs.step_held(&s.state.q, &s.state.v, &zero, &held).unwrap();
        held.fixed_rows_mut::<8>(6).copy_from(&s.tau_motor);
        let k = (s.t * rate).round() as i64;
        let tt = (k - start as i64) as f64 / rate;
        for i in 0..6 {
            let expect = if tt > 0.0 {
                step[i] * (1.0 - (-gain * tt).exp())
            } else {
                0.0
            };
            let e = (r[i] - expect).abs() / step[i].abs();
            worst[i] = worst[i].max(e);
            if tt >= 5.0 / gain {
                worst_settled[i] = worst_settled[i].max((r[i] - step[i]).abs() / step[i].abs());
            }
        }
    })
    .unwrap();
    println!("max |r − τ(1 − e^(−Kt))| / |τ| per body channel: {worst:?}");
    println!("after 5/K, max |r − τ| / |τ|: {worst_settled:?}");
    for i in 0..6 {
        assert!(worst[i] < 0.01, "channel {i}: {}", worst[i]);
        assert!(
            worst_settled[i] < 0.01,
            "channel {i} settled: {}",
            worst_settled[i]
        );
    }
}

#[test]
fn non_finite_sample_is_rejected_and_state_kept() {
    let q = generated::FloatingConfig::<8> {
        rotation: nalgebra::Matrix3::identity(),
        position: nalgebra::Vector3::zeros(),
        joints: SVector::from_fn(|i, _| 0.1 * i as f64),
    };
    let v = SVector::<f64, 14>::from_fn(|i, _| 0.3 - 0.05 * i as f64);
    let tau = SVector::<f64, 14>::from_fn(|i, _| 1e-3 * i as f64);
    let mut a = MomentumObserver::<A, 14>::uniform(300.0, 7000.0).unwrap();
    let mut b = a.clone();
    for k in 0..5 {
        let mut vk = v;
        vk[3] += 0.01 * k as f64;
        a.step(&q, &vk, &tau).unwrap();
        b.step(&q, &vk, &tau).unwrap();
    }
    let before = *b.residual();
    let mut bad_v = v;
    bad_v[7] = f64::NAN;
    let e = b.step(&q, &bad_v, &tau).unwrap_err();
    assert!(
        matches!(
            e,
            ObserverError::NonFinite {
                what: "v",
                sample: 5
            }
        ),
        "{e}"
    );
    let mut bad_q = q;
    bad_q.rotation[(1, 2)] = f64::INFINITY;
    assert!(b.step(&bad_q, &v, &tau).is_err());
    let mut bad_t = tau;
    bad_t[0] = f64::NEG_INFINITY;
    assert!(b.step(&q, &v, &bad_t).is_err());
    assert_eq!(*b.residual(), before);
    assert_eq!(b.samples(), 5);
    // Continuing after the rejected samples gives exactly what an observer that never saw them gives.
    let ra = *a.step(&q, &v, &tau).unwrap();
    let rb = *b.step(&q, &v, &tau).unwrap();
    assert_eq!(ra, rb);
}

#[test]
fn bad_parameters_are_rejected() {
    assert!(MomentumObserver::<A, 14>::uniform(0.0, 7000.0).is_err());
    assert!(MomentumObserver::<A, 14>::uniform(-5.0, 7000.0).is_err());
    assert!(MomentumObserver::<A, 14>::uniform(f64::NAN, 7000.0).is_err());
    assert!(MomentumObserver::<A, 14>::uniform(100.0, 0.0).is_err());
    assert!(MomentumObserver::<A, 14>::uniform(100.0, f64::INFINITY).is_err());
}

/// The step checks finiteness on its outputs (p, drift, r) and relies on propagation for the
/// inputs: every single non-finite entry of every input must still be rejected, named, and
/// leave the state as it was.
#[test]
fn every_non_finite_input_entry_is_rejected() {
    let q = generated::FloatingConfig::<8> {
        rotation: nalgebra::Matrix3::identity(),
        position: nalgebra::Vector3::zeros(),
        joints: SVector::from_fn(|i, _| 0.1 * i as f64),
    };
    // Zero velocity is the hardest case for propagation (products with 0).
    let v = SVector::<f64, 14>::zeros();
    let tau = SVector::<f64, 14>::zeros();
    let mut obs = MomentumObserver::<A, 14>::uniform(300.0, 7000.0).unwrap();
    obs.step(&q, &v, &tau).unwrap();
    obs.step(&q, &v, &tau).unwrap();
    let before = obs.clone();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let expect = |r: Result<&SVector<f64, 14>, ObserverError>, what: &str| match r {
            Err(ObserverError::NonFinite { what: w, sample: 2 }) => assert_eq!(w, what),
            other => panic!("{what} = {bad}: {other:?}"),
        };
        for i in 0..14 {
            let mut x = v;
            x[i] = bad;
            expect(obs.step_held(&q, &x, &tau, &tau), "v");
            expect(obs.step_held(&q, &v, &x, &tau), "tau_known");
            expect(obs.step_held(&q, &v, &tau, &x), "tau_held");
        }
        for i in 0..9 {
            let mut c = q;
            c.rotation[(i / 3, i % 3)] = bad;
            expect(obs.step(&c, &v, &tau), "q");
        }
        for i in 0..3 {
            let mut c = q;
            c.position[i] = bad;
            expect(obs.step(&c, &v, &tau), "q");
        }
        for i in 0..8 {
            let mut c = q;
            c.joints[i] = bad;
            expect(obs.step(&c, &v, &tau), "q");
        }
    }
    assert_eq!(obs.residual(), before.residual());
    assert_eq!(obs.samples(), before.samples());
}
