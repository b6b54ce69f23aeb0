//! Blade-element aerodynamics: Dickinson's coefficients, strip geometry, and the generalized
//! force checked against the numeric reference's point Jacobians.
mod sim_support;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rbd::reference::{Data, Reference, State};
use sim::aero::{Aero, drag_coefficient, lift_coefficient};
use sim::kinematics::{Kinematics, axis_rotation};

#[test]
// C_D(0°) = 0.3927 is the design's pinned value; that it is close to π/8 is a coincidence.
#[allow(clippy::approx_constant)]
fn dickinson_coefficients_are_pinned() {
    let cl = [(0.0, 0.0270), (45.0, 1.8046), (90.0, 0.1010)];
    let cd = [(0.0, 0.3927), (45.0, 1.7037), (90.0, 3.4609)];
    for (a, v) in cl {
        assert!(
            (lift_coefficient(a) - v).abs() < 5e-5,
            "C_L({a}) = {}",
            lift_coefficient(a)
        );
    }
    for (a, v) in cd {
        assert!(
            (drag_coefficient(a) - v).abs() < 5e-5,
            "C_D({a}) = {}",
            drag_coefficient(a)
        );
    }
}

#[test]
fn coefficient_table_matches_the_formulas() {
    let t = sim::aero::CoefficientTable::default();
    let mut worst: f64 = 0.0;
    for i in 0..=90_000 {
        let a = i as f64 * 1e-3;
        let (cl, cd) = t.eval(a);
        worst = worst
            .max((cl - lift_coefficient(a)).abs())
            .max((cd - drag_coefficient(a)).abs());
    }
    println!("table vs formulas: {worst:e}");
    assert!(worst < 1e-8, "{worst:e}");
}

#[test]
fn strips_cover_the_plates_at_the_quarter_chord() {
    let model = sim_support::model();
    let aero = Aero::from_model(&model).unwrap();
    assert_eq!(aero.surfaces.len(), 4);
    assert_eq!(aero.strips.len(), 40);
    let plate: f64 = aero
        .surfaces
        .iter()
        .map(|s| s.chord * (s.y_end - s.y_start).abs())
        .sum();
    let strips: f64 = aero.strips.iter().map(|s| s.area).sum();
    assert!((plate - strips).abs() < 1e-15);
    for st in &aero.strips {
        let s = aero.surfaces.iter().find(|s| s.body == st.body).unwrap();
        assert!((st.point.x - (s.x_le - 0.25 * s.chord)).abs() < 1e-15);
        let (lo, hi) = (s.y_start.min(s.y_end), s.y_start.max(s.y_end));
        assert!(st.point.y > lo && st.point.y < hi && st.point.z == 0.0);
    }
    // Span of about 0.15 m per side, chords 0.10–0.12 m (the brief).
    let span_l: f64 = aero
        .surfaces
        .iter()
        .filter(|s| s.y_end > 0.0)
        .map(|s| s.y_end - s.y_start)
        .sum();
    assert!((span_l - 0.15).abs() < 1e-12);
}

#[test]
fn strip_force_directions() {
    let model = sim_support::model();
    let aero = Aero::from_model(&model).unwrap();
    let (s, n) = (Vector3::y(), Vector3::z());
    // 45° from above-front: air moving backward and down through a horizontal plate.
    let u = Vector3::new(-1.0, 0.0, -1.0);
    let f = aero.strip_force(0.01, &u, &s, &n);
    let q = 0.5 * aero.rho * 2.0 * 0.01;
    let u_hat = u.normalize();
    let drag = f.dot(&u_hat);
    let lift_dir = Vector3::new(1.0, 0.0, -1.0).normalize(); // ⟂ u, toward −n side
    assert!((drag - q * drag_coefficient(45.0)).abs() < 1e-10 * q);
    assert!((f.dot(&lift_dir) - q * lift_coefficient(45.0)).abs() < 1e-10 * q);
    assert!(
        f.z < 0.0,
        "the plate is pushed the way the air goes through it"
    );
    // Flipping the normal changes nothing (α and the sides are from the geometry).
    let f2 = aero.strip_force(0.01, &u, &s, &(-n));
    assert!((f - f2).norm() < 1e-15);
}

/// τ_aero = Σ J_xᵀ f, with J_x from the reference; the wrench equals the body rows.
#[test]
fn generalized_force_matches_reference_jacobians() {
    let model = sim_support::model();
    let aero = Aero::from_model(&model).unwrap();
    let kin = Kinematics::new(&model);
    let mut fr = kin.frames();
    let mut data = aero.data();
    let reference = Reference::new(&model);
    let mut d = Data::new(&reference);
    let rot: Matrix3<f64> = axis_rotation(&Vector3::new(0.3, -0.5, 0.8).normalize(), 0.7);
    let pos = Vector3::new(0.1, -0.2, 0.3);
    let th: Vec<f64> = (0..8).map(|i| 0.2 * i as f64 - 0.7).collect();
    let v: Vec<f64> = (0..14).map(|i| 1.5 - 0.21 * i as f64).collect();
    kin.update(&mut fr, &rot, &pos, &th, &v);
    let mut tau = vec![0.0; 14];
    let w = aero.evaluate(&kin, &fr, 1.5, &mut data, &mut tau);
    let st = State {
        rotation: rot,
        position: pos,
        joints: DVector::from_vec(th.clone()),
    };
    let vv = DVector::from_vec(v.clone());
    reference.forward_kinematics(&mut d, &st, &vv);
    let mut j = DMatrix::zeros(3, 14);
    let mut tau_ref = DVector::zeros(14);
    let mut force = Vector3::zeros();
    for s in &aero.strips {
        // Same point velocity from both kinematics.
        let v1 = kin.point_velocity(&fr, s.body, &s.point);
        let v2 = reference.point_velocity_world(&d, s.body, &s.point);
        assert!((v1 - v2).norm() < 1e-12 * (1.0 + v2.norm()));
        let rb = reference.body_rotation(&d, s.body);
        let f = aero.strip_force(
            s.area,
            &(Vector3::new(-1.5, 0.0, 0.0) - v2),
            &rb.column(1).into_owned(),
            &rb.column(2).into_owned(),
        );
        force += f;
        reference.point_jacobian(&d, s.body, &s.point, &mut j);
        tau_ref += j.transpose() * DVector::from_column_slice(f.as_slice());
    }
    let scale = tau_ref.norm();
    assert!(scale > 1e-4, "non-trivial test state");
    for k in 0..14 {
        assert!(
            (tau[k] - tau_ref[k]).abs() < 1e-12 * scale,
            "row {k}: {} vs {}",
            tau[k],
            tau_ref[k]
        );
    }
    assert!((w.force - force).norm() < 1e-12 * scale);
    for k in 0..3 {
        assert!((w.torque[k] - tau[k]).abs() < 1e-12 * scale);
        assert!((w.force[k] - tau[3 + k]).abs() < 1e-12 * scale);
    }
}

#[test]
fn still_air_and_no_motion_give_no_force() {
    let model = sim_support::model();
    let aero = Aero::from_model(&model).unwrap();
    let kin = Kinematics::new(&model);
    let mut fr = kin.frames();
    let mut data = aero.data();
    kin.update(
        &mut fr,
        &Matrix3::identity(),
        &Vector3::zeros(),
        &[0.3; 8],
        &[0.0; 14],
    );
    let mut tau = vec![1.0; 14];
    let w = aero.evaluate(&kin, &fr, 0.0, &mut data, &mut tau);
    assert!(tau.iter().all(|&x| x == 0.0));
    assert_eq!(w.force, Vector3::zeros());
}

/// Over a whole simulated condition, the simulator's aerodynamic wrench (per-plate evaluation in
/// the body frame, coefficients from the table) equals a direct blade-element sum written from
/// the model's definition: the reference kinematics, world-frame strip geometry, α from asin and
/// Dickinson's formulas themselves.
#[test]
fn simulated_aero_matches_direct_blade_elements_over_a_condition() {
    use generated::aerobat::Model as A;
    use sim::{Condition, RigKind, SimOptions, Simulator, SineGait};
    let model = sim_support::model();
    let aero = Aero::from_model(&model).unwrap();
    let reference = Reference::new(&model);
    let mut d = Data::new(&reference);
    let mut sim = Simulator::<A, 8, 14>::new(&model).unwrap();
    for (rig, cond) in [
        (
            RigKind::Tethered,
            Condition {
                freq_hz: 4.0,
                wind_mps: 2.0,
                pitch_deg: -20.0,
            },
        ),
        (
            RigKind::Free,
            Condition {
                freq_hz: 2.5,
                wind_mps: 0.5,
                pitch_deg: 0.0,
            },
        ),
    ] {
        let gait = SineGait::from_model(&model, cond.freq_hz).unwrap();
        let opts = SimOptions {
            rig,
            seconds: 0.5,
            ..Default::default()
        };
        let wind = Vector3::new(-cond.wind_mps, 0.0, 0.0);
        let (mut err2, mut ref2, mut terr2, mut tref2) = (0.0, 0.0, 0.0, 0.0);
        let mut samples = 0usize;
        sim.run(&cond, &opts, &gait, |s| {
            let st = State {
                rotation: s.state.q.rotation,
                position: s.state.q.position,
                joints: DVector::from_column_slice(s.state.q.joints.as_slice()),
            };
            let v = DVector::from_column_slice(s.state.v.as_slice());
            reference.forward_kinematics(&mut d, &st, &v);
            let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
            for strip in &aero.strips {
                let r = reference.body_rotation(&d, strip.body);
                let (span, n) = (r.column(1).into_owned(), r.column(2).into_owned());
                let u = wind - reference.point_velocity_world(&d, strip.body, &strip.point);
                let u_perp = u - span * u.dot(&span);
                let speed = u_perp.norm();
                let u_hat = u_perp / speed;
                let alpha = u_hat.dot(&n).abs().min(1.0).asin().to_degrees();
                let n_s = if u_hat.dot(&n) < 0.0 { -n } else { n };
                let lift_dir = (n_s - u_hat * n_s.dot(&u_hat)).normalize();
                let q = 0.5 * aero.rho * speed * speed * strip.area;
                let f = u_hat * (q * drag_coefficient(alpha))
                    + lift_dir * (q * lift_coefficient(alpha));
                let x = reference.point_position_world(&d, strip.body, &strip.point);
                force += f;
                moment += (x - s.state.q.position).cross(&f);
            }
            let torque = s.state.q.rotation.transpose() * moment;
            err2 += (s.aero.force - force).norm_squared();
            ref2 += force.norm_squared();
            terr2 += (s.aero.torque - torque).norm_squared();
            tref2 += torque.norm_squared();
            samples += 1;
        })
        .unwrap();
        let (rel_f, rel_t) = ((err2 / ref2).sqrt(), (terr2 / tref2).sqrt());
        println!(
            "{rig:?} {cond:?}: relative RMS difference force {rel_f:e}, torque {rel_t:e} \
             (RMS force {:.4} N)",
            (ref2 / samples as f64).sqrt()
        );
        assert!(ref2 > 0.0 && rel_f < 1e-9 && rel_t < 1e-9);
    }
}
