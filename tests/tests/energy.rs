//! Energy properties of the compiled dynamics of every model in `models/`:
//! conservation of T (no gravity) and T + U (gravity) in unforced motion, and the power balance
//! d(T + U)/dt = vᵀτ under random torques.
//!
//! # Drift bound of the conservation tests
//!
//! The motion is integrated for T_f = 1 s with classical RK4 at step h (R integrated in R⁹,
//! see `common::rk4_step`). RK4's local error is ≤ c₅ h⁵ ‖y⁽⁵⁾‖ with c₅ of order 1/120, and for
//! motion whose fastest rate is Ω (the largest body angular speed, world frame, seen along the
//! trajectory) the derivatives scale as ‖y⁽ᵏ⁾‖ ~ Ωᵏ‖y‖. Summing T_f/h local errors gives a
//! global relative energy error of order T_f Ω⁵ h⁴ / 120. The test allows
//!
//! ```text
//! |E(t) − E(0)| / E_scale ≤ T_f Ω⁵ h⁴ + N ε_round,   N = T_f / h steps, ε_round = 1e-14
//! ```
//!
//! i.e. a factor ~120 of headroom on the truncation term, plus rounding of ~50 ε per step.
//! E_scale is the largest kinetic energy on the trajectory (U has an arbitrary zero).
//! [`rk4_energy_error_is_fourth_order`] confirms the h⁴ scaling the bound assumes on a
//! deterministic, non-chaotic case (random unforced multibody motion is chaotic over 1 s, so the
//! drift of one random case is not a clean function of h).
//!
//! Each 1 s integration costs 2,000–32,000 RK4 steps, so these two properties run
//! 12 cases per model (not 64); the power balance runs 64.

mod common;

use common::{Case, Subject, case_strategy, rk4_step, runner};
use nalgebra::DVector;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Integration time (s).
const DURATION: f64 = 1.0;
/// RK4 step (s).
const STEP: f64 = 1.0 / 2000.0;
/// Largest Ω h accepted (RK4's asymptotic regime).
const MAX_OMEGA_H: f64 = 0.05;
/// Per-step rounding allowance (relative).
const ROUND: f64 = 1e-14;
/// Cases per model for the 1 s integrations (each is 2000–6000 RK4 steps).
const ENERGY_CASES: u32 = 12;

/// Outcome of one integration.
struct Drift {
    /// max_t |E(t) − E(0)| / E_scale.
    relative: f64,
    /// Fastest body angular speed seen (rad/s).
    omega: f64,
}

fn integrate(sub: &Subject, c: &Case, gravity_on: bool, h: f64) -> Drift {
    let mut d = sub.data();
    let zero = DVector::zeros(c.v.len());
    let energy = |d: &mut rbd::reference::Data, s: &rbd::reference::State, v: &DVector<f64>| {
        let t = sub.kinetic(s, v);
        let u = if gravity_on { sub.potential(d, s) } else { 0.0 };
        (t, t + u)
    };
    let (t0, e0) = energy(&mut d, &c.state, &c.v);
    let (mut s, mut v) = (c.state.clone(), c.v.clone());
    let (mut worst, mut t_max, mut omega) = (0.0f64, t0, 0.0f64);
    let steps = (DURATION / h).round() as usize;
    for _ in 0..steps {
        sub.reference.forward_kinematics(&mut d, &s, &v);
        for b in 0..sub.reference.num_bodies() {
            omega = omega.max(sub.reference.body_angular_velocity_world(&d, b).norm());
        }
        (s, v) = rk4_step(sub, &s, &v, &zero, h, gravity_on);
        let (t, e) = energy(&mut d, &s, &v);
        t_max = t_max.max(t);
        worst = worst.max((e - e0).abs());
    }
    Drift {
        relative: worst / t_max,
        omega,
    }
}

fn bound(omega: f64, h: f64) -> f64 {
    DURATION * omega.powi(5) * h.powi(4) + (DURATION / h) * ROUND
}

fn check_conservation(sub: &Subject, c: &Case, gravity_on: bool) -> Result<(), TestCaseError> {
    // Unforced motion moves energy into the light links (Aerobat's arm has I_yy = 3e-9 kg m²),
    // which can spin at >1000 rad/s; refine h until Ω h ≤ 0.05 so RK4 is in its asymptotic
    // regime, where the bound applies.
    let mut h = STEP;
    let mut run = integrate(sub, c, gravity_on, h);
    while run.omega * h > MAX_OMEGA_H && h > STEP / 64.0 {
        h /= 2.0;
        run = integrate(sub, c, gravity_on, h);
    }
    let b = bound(run.omega, h);
    // Shown with --nocapture: observed drift against the bound.
    eprintln!(
        "{} gravity={gravity_on}: h {h:.2e} s, drift {:.3e}, bound {b:.3e}, Ω {:.1} rad/s",
        sub.name(),
        run.relative,
        run.omega
    );
    prop_assert!(
        run.omega * h <= MAX_OMEGA_H,
        "Ω = {:.1} rad/s needs h below {h:e} s",
        run.omega
    );
    prop_assert!(
        run.relative <= b,
        "energy drift {:e} exceeds the RK4 bound {b:e} (Ω = {:.1} rad/s, h = {h:e})",
        run.relative,
        run.omega
    );
    Ok(())
}

fn for_all_models(
    seed: u64,
    cases: u32,
    check: impl Fn(&Subject, &Case) -> Result<(), TestCaseError>,
) {
    for sub in common::subjects() {
        let model = sub.reference.model().clone();
        let mut r = runner(seed, cases);
        if let Err(e) = r.run(&case_strategy(&model), |case| check(&sub, &case)) {
            panic!("model '{}': {e}", sub.name());
        }
    }
}

/// RK4's energy error shrinks like h⁴: the Aerobat at a gait-like state (moderate rates), 0.25 s,
/// h = 1/1000 s and 1/2000 s.
#[test]
fn rk4_energy_error_is_fourth_order() {
    let sub = common::subjects()
        .into_iter()
        .find(|s| s.name() == "aerobat")
        .expect("aerobat is compiled");
    let model = sub.reference.model().clone();
    let mut state = rbd::reference::State::zero(&model);
    state.joints = DVector::from_vec(vec![-0.4, 0.05, -0.65, 0.1, -0.4, 0.05, -0.65, 0.1]);
    let v = DVector::from_vec(vec![
        0.5, -0.3, 0.2, 0.1, 0.0, 0.2, 8.0, 1.0, 10.0, -1.0, 8.0, 1.0, 10.0, -1.0,
    ]);
    let c = Case { state, v };
    let drift = |h: f64| {
        let mut d = sub.data();
        let (mut s, mut v) = (c.state.clone(), c.v.clone());
        let e0 = sub.kinetic(&s, &v) + sub.potential(&mut d, &s);
        let mut worst = 0.0f64;
        let zero = DVector::zeros(v.len());
        for _ in 0..(0.25 / h).round() as usize {
            (s, v) = rk4_step(&sub, &s, &v, &zero, h, true);
            worst = worst.max((sub.kinetic(&s, &v) + sub.potential(&mut d, &s) - e0).abs());
        }
        worst
    };
    let (coarse, fine) = (drift(1e-3), drift(5e-4));
    let ratio = coarse / fine;
    eprintln!("RK4 energy drift: h = 1e-3 → {coarse:e} J, h = 5e-4 → {fine:e} J, ratio {ratio:.1}");
    assert!(
        coarse > 1e-13,
        "drift {coarse:e} is at rounding level; the check needs a harder case"
    );
    assert!(
        (12.0..=20.0).contains(&ratio),
        "drift ratio {ratio:.2}, expected ≈ 16 for RK4"
    );
}

#[test]
fn unforced_motion_without_gravity_conserves_kinetic_energy() {
    for_all_models(21, ENERGY_CASES, |s, c| check_conservation(s, c, false));
}

#[test]
fn unforced_motion_with_gravity_conserves_total_energy() {
    for_all_models(22, ENERGY_CASES, |s, c| check_conservation(s, c, true));
}

/// d(T + U)/dt = vᵀτ: the energy change over one RK4 step forward and one backward (constant τ),
/// by central difference, against vᵀτ. τ = M a_r with a_r random, so that the power is of the
/// size of the motion's. Central-difference error O(h²) and rounding ε E / h; with
/// δ = h‖v‖∞ = 1e-4 both are ≤ 1e-8 of the scale |v|ᵀ|τ| + Ω T, and the check allows 1e-6.
#[test]
fn power_balance_under_random_torques() {
    for sub in common::subjects() {
        let model = sub.reference.model().clone();
        let nv = model.nv();
        let strategy = (
            case_strategy(&model),
            prop::collection::vec(-100.0f64..100.0, nv),
        );
        let mut r = runner(23, common::CASES);
        let result = r.run(&strategy, |(c, ar)| {
            let mut d = sub.data();
            let tau = sub.mass(&c.state) * DVector::from_vec(ar);
            let h = 1e-4 / c.v.amax().max(1e-3);
            let e = |d: &mut rbd::reference::Data, s: &rbd::reference::State, v: &DVector<f64>| {
                sub.kinetic(s, v) + sub.potential(d, s)
            };
            let (sp, vp) = rk4_step(&sub, &c.state, &c.v, &tau, h, true);
            let (sm, vm) = rk4_step(&sub, &c.state, &c.v, &tau, -h, true);
            let rate = (e(&mut d, &sp, &vp) - e(&mut d, &sm, &vm)) / (2.0 * h);
            let power = c.v.dot(&tau);
            let t = sub.kinetic(&c.state, &c.v);
            let g = sub.gravity(&c.state);
            let scale = c.v.abs().dot(&tau.abs()) + c.v.abs().dot(&g.abs()) + c.v.amax() * t;
            prop_assert!(
                (rate - power).abs() <= 1e-6 * scale,
                "d(T+U)/dt = {rate:e} vs vᵀτ = {power:e} (scale {scale:e})"
            );
            Ok(())
        });
        if let Err(e) = result {
            panic!("model '{}': {e}", sub.name());
        }
    }
}
