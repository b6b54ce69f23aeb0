//! The off-grid scenarios (issue 14): their logs keep the nominal wind, the damaged wing breaks
//! the symmetry, the scenario is selectable by the model, and the wing's point mass is checked
//! against the reference engine. The hybrid estimator itself is tested in `learn`
//! (tests/hybrid.rs).

use generated::Dynamics;
use generated::aerobat::Model as A;
use nalgebra::{DVector, Matrix3, SVector, Vector3};
use observer::log::Log;
use rbd::reference::{Data, Reference, State};
use sim::scenario::Scenario;
use sim::{Condition, aerobat_model, simulate_aerobat_scenario, truth_force};

/// Seconds per simulated condition (short: the tests must take seconds).
const SECONDS: f64 = 0.8;

fn simulate(cond: Condition, stream: u64, scenario: &Scenario) -> Log {
    simulate_aerobat_scenario(&cond, SECONDS, stream, scenario).unwrap()
}

#[test]
fn scenario_logs_keep_the_nominal_wind_and_the_damage_breaks_the_symmetry() {
    let cond = Condition {
        freq_hz: 3.0,
        wind_mps: 1.25,
        pitch_deg: -5.0,
    };
    let gust = simulate(cond, 5, &Scenario::GUST);
    assert!(gust.require("wind_mps").unwrap().iter().all(|&w| w == 1.25));
    let nominal = simulate(cond, 5, &Scenario::Nominal);
    // The true force differs (the air is not what the anemometer says)…
    let (g, n) = (truth_force(&gust).unwrap(), truth_force(&nominal).unwrap());
    let gap = g
        .iter()
        .zip(&n)
        .map(|(a, b)| (a[0] - b[0]).abs())
        .fold(0.0, f64::max);
    assert!(gap > 1e-3, "gust changes Fx by {gap}");
    // …and the damaged wing makes Fy non-zero (RMS well above the symmetric rig's 1e-18 N).
    let d = truth_force(&simulate(cond, 5, &Scenario::DAMAGED_WING)).unwrap();
    let fy = (d.iter().map(|f| f[1] * f[1]).sum::<f64>() / d.len() as f64).sqrt();
    let fz = (d.iter().map(|f| f[2] * f[2]).sum::<f64>() / d.len() as f64).sqrt();
    assert!(fy > 0.03 * fz, "Fy RMS {fy} vs Fz RMS {fz}");
    assert_eq!(
        "damaged-wing".parse::<Scenario>(),
        Ok(Scenario::DAMAGED_WING)
    );
    assert!("hail".parse::<Scenario>().is_err());
    // Selectable by the model's rig section too; a bad value names the section and field.
    assert_eq!(
        Scenario::from_model(&aerobat_model().unwrap()),
        Scenario::Nominal
    );
    let with = |name: &str| {
        observer::AEROBAT_JSON.replacen(
            "\"rig\": {",
            &format!("\"rig\": {{\"scenario\": \"{name}\", "),
            1,
        )
    };
    let model = model::parse(&with("wing-mass"), "aerobat.json").unwrap();
    assert_eq!(Scenario::from_model(&model), Scenario::WING_MASS);
    let opts = sim::GenerateOptions::from_model(&model, "unused".into()).unwrap();
    assert_eq!(opts.scenario, Scenario::WING_MASS);
    let e = model::parse(&with("hail"), "aerobat.json").unwrap_err();
    assert_eq!(
        (e.location.as_str(), e.field.as_str()),
        ("rig", "scenario"),
        "{e}"
    );
    assert!(e.line.is_some(), "{e}");
}

/// The simulator's point mass (compiled dynamics + m JᵀJ, m Jᵀ(J̇v + g e3)) against the
/// reference engine on a model whose wing body carries the mass.
#[test]
fn the_wing_point_mass_matches_the_reference_engine_on_a_heavier_wing() {
    let model = aerobat_model().unwrap();
    let Scenario::WingMass { mass_kg, .. } = Scenario::WING_MASS else {
        unreachable!()
    };
    let mut physics = Scenario::WING_MASS.physics(&model).unwrap();
    let pm = physics.mass.as_mut().unwrap();
    let (body, point) = (pm.body, pm.point);
    // The heavier wing: combined mass, centre of mass and inertia (parallel axes).
    let mut heavy = model.clone();
    let b = &mut heavy.bodies[body];
    let (m0, c0) = (b.mass, Vector3::from(b.com));
    let m1 = m0 + mass_kg;
    let c1 = (c0 * m0 + point * mass_kg) / m1;
    let shift = |d: Vector3<f64>, m: f64| (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * m;
    let i0 = Matrix3::from_fn(|i, j| b.inertia[i][j]);
    let i1 = i0 + shift(c0 - c1, m0) + shift(point - c1, mass_kg);
    b.mass = m1;
    b.com = [c1.x, c1.y, c1.z];
    b.inertia = [0, 1, 2].map(|i| [0, 1, 2].map(|j| i1[(i, j)]));
    let r = Reference::new(&heavy);
    let mut data = Data::new(&r);
    for k in 0..5 {
        let x = k as f64;
        let rot = sim::kinematics::exp_so3(&Vector3::new(0.1 * x, -0.3, 0.2));
        let joints = SVector::<f64, 8>::from_fn(|i, _| 0.3 * ((i as f64 + 1.0) * (x + 0.7)).sin());
        let v = SVector::<f64, 14>::from_fn(|i, _| 2.0 * ((i as f64 * 1.3 + x) * 0.9).cos());
        let q = generated::FloatingConfig {
            rotation: rot,
            position: Vector3::new(0.01, -0.02, 0.03),
            joints,
        };
        let mut m = A::mass_matrix(&q);
        let mut bias = A::bias(&q, &v);
        pm.add_to(&q, &v, &mut m, &mut bias);
        let state = State {
            rotation: rot,
            position: q.position,
            joints: DVector::from_column_slice(joints.as_slice()),
        };
        let m_ref = r.mass_matrix(&mut data, &state);
        let b_ref = r.bias(&mut data, &state, &DVector::from_column_slice(v.as_slice()));
        let dm = (0..14)
            .flat_map(|i| (0..14).map(move |j| (i, j)))
            .map(|(i, j)| (m[(i, j)] - m_ref[(i, j)]).abs())
            .fold(0.0, f64::max);
        let db = (0..14)
            .map(|i| (bias[i] - b_ref[i]).abs())
            .fold(0.0, f64::max);
        let scale_m = m_ref.abs().max();
        let scale_b = b_ref.abs().max();
        assert!(
            dm < 1e-10 * scale_m,
            "state {k}: M differs by {dm} (scale {scale_m})"
        );
        // J̇v by central differences: ≈ 1e-9 relative.
        assert!(
            db < 1e-7 * scale_b,
            "state {k}: bias differs by {db} (scale {scale_b})"
        );
    }
}
