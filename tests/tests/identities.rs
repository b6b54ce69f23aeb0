//! Property tests of the dynamics identities (observer/doc/DESIGN.md §9) on the COMPILED code of every model in
//! `models/`, against the independent numeric reference (`rbd::reference`).
//!
//! Every property runs [`common::CASES`] seeded cases per model. Tolerances are relative to the
//! natural scale of each quantity (stated at each check); the finite-difference ones are derived
//! from the step: a central difference with displacement δ = h‖v‖∞ has truncation error
//! ≈ δ²/6·|M'''| and rounding error ≈ ε|M|/δ; δ = 1e-4 puts both near 1e-9 relative, and the
//! checks allow 1e-6.

mod common;

use common::{Case, Subject, case_strategy, mass_derivative, rel_err_mat, rel_err_vec, runner};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// Generated vs reference agreement (observer/doc/DESIGN.md §9).
const AGREE: f64 = 1e-10;
/// Finite-difference identities (see the module docs).
const FD: f64 = 1e-6;

/// Runs `check` on CASES random states of every model; panics naming the model on failure.
/// One property of a model, checked on one case.
type Check = fn(&Subject, &Case) -> Result<(), TestCaseError>;

fn for_all_models(seed: u64, check: fn(&Subject, &Case) -> Result<(), TestCaseError>) {
    for sub in common::subjects() {
        let model = sub.reference.model().clone();
        let mut r = runner(seed, common::CASES);
        if let Err(e) = r.run(&case_strategy(&model), |case| check(&sub, &case)) {
            panic!("model '{}': {e}", sub.name());
        }
    }
}

/// Σ_ij |a_i| |X_ij| |b_j|: the scale of aᵀ X b without cancellation.
fn abs_form(a: &DVector<f64>, x: &DMatrix<f64>, b: &DVector<f64>) -> f64 {
    let (aa, bb) = (a.abs(), b.abs());
    aa.dot(&(x.abs() * bb))
}

/// Absolute floor of C-like scales (Ṁ, C: |M| |v|), so that a model whose C vanishes
/// identically (a one-joint pendulum) is judged against rounding at the model's scale, not
/// against a zero.
fn c_floor(sub: &Subject, c: &Case) -> f64 {
    sub.mass(&c.state).amax() * c.v.amax()
}

/// Absolute floor of G-like scales: total mass × g × the sum of all offsets (a bound on any
/// lever arm), so that a G that vanishes identically (a joint about the vertical) is judged
/// against rounding at the model's scale.
fn g_floor(sub: &Subject) -> f64 {
    let m = sub.reference.model();
    let norm = |x: &[f64; 3]| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let lever: f64 = m
        .bodies
        .iter()
        .map(|b| norm(&b.origin) + norm(&b.com))
        .sum();
    m.total_mass() * m.gravity * lever
}

/// Step for the central difference: displacement δ = h‖v‖∞ = 1e-4.
fn fd_step(v: &DVector<f64>) -> f64 {
    1e-4 / v.amax().max(1e-3)
}

/// M = Mᵀ (to rounding) and M ≻ 0 (Cholesky succeeds and the smallest eigenvalue is positive).
pub fn check_mass_spd(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let m = sub.mass(&c.state);
    let asym = rel_err_mat(&m, &m.transpose(), m.amax());
    prop_assert!(asym <= 1e-15, "M − Mᵀ relative {asym:e}");
    prop_assert!(m.clone().cholesky().is_some(), "Cholesky of M failed");
    let lmin = m.symmetric_eigen().eigenvalues.min();
    prop_assert!(lmin > 0.0, "smallest eigenvalue of M is {lmin:e}");
    Ok(())
}

/// Ṁ = C + Cᵀ, Ṁ by central difference along the motion on SO(3) × R³ × Rⁿ.
/// Scale: max(‖Ṁ‖, ‖C‖) (for a lone rigid body Ṁ = 0 while C is skew), at least |M| |v|.
pub fn check_mdot(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let mdot = mass_derivative(sub, &c.state, &c.v, fd_step(&c.v));
    let cc = sub.coriolis(&c.state, &c.v);
    let scale = mdot.amax().max(cc.amax()).max(c_floor(sub, c));
    let e = rel_err_mat(&mdot, &(&cc + cc.transpose()), scale);
    prop_assert!(e <= FD, "Ṁ vs C + Cᵀ: relative {e:e}");
    Ok(())
}

/// vᵀ(Ṁ − 2C)v = 0. Scale: Σ |v_i| (|Ṁ| + 2|C|)_ij |v_j|, at least |M| |v|³.
pub fn check_skew(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let mdot = mass_derivative(sub, &c.state, &c.v, fd_step(&c.v));
    let cc = sub.coriolis(&c.state, &c.v);
    let x = &mdot - &cc * 2.0;
    let val = c.v.dot(&(&x * &c.v));
    let scale = abs_form(&c.v, &(mdot.abs() + cc.abs() * 2.0), &c.v)
        .max(c_floor(sub, c) * c.v.amax() * c.v.amax());
    prop_assert!(
        val.abs() <= FD * scale,
        "vᵀ(Ṁ − 2C)v = {val:e} (scale {scale:e})"
    );
    Ok(())
}

/// C(q, 0) = 0 exactly (C is linear in v).
pub fn check_c_zero_velocity(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let z = DVector::zeros(c.v.len());
    let c0 = sub.coriolis(&c.state, &z);
    prop_assert!(c0.amax() == 0.0, "C(q, 0) has an entry {:e}", c0.amax());
    Ok(())
}

/// Compiled C v + G = reference RNEA(q, v, 0) and compiled G = RNEA(q, 0, 0).
/// Scale: Σ_j |C_ij||v_j| + |G| (no cancellation).
pub fn check_rnea(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let mut d = sub.data();
    let zero = DVector::zeros(c.v.len());
    let cc = sub.coriolis(&c.state, &c.v);
    let g = sub.gravity(&c.state);
    let cv_g = &cc * &c.v + &g;
    let rnea_v = sub.reference.rnea(&mut d, &c.state, &c.v, &zero);
    let rnea_0 = sub.reference.rnea(&mut d, &c.state, &zero, &zero);
    let scale = (cc.abs() * c.v.abs() + g.abs())
        .amax()
        .max(c_floor(sub, c) * c.v.amax())
        .max(g_floor(sub));
    let e = rel_err_vec(&cv_g, &rnea_v, scale);
    prop_assert!(e <= AGREE, "C v + G vs RNEA(q, v, 0): relative {e:e}");
    let e = rel_err_vec(&g, &rnea_0, g.amax().max(g_floor(sub)));
    prop_assert!(e <= AGREE, "G vs RNEA(q, 0, 0): relative {e:e}");
    Ok(())
}

/// Generated vs reference M (CRBA), C v (RNEA difference), G, and the C matrix itself (both
/// follow observer/doc/DESIGN.md §4's formula).
pub fn check_agree(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let mut d = sub.data();
    let r = &sub.reference;
    let m = sub.mass(&c.state);
    let m_ref = r.mass_matrix(&mut d, &c.state);
    let e = rel_err_mat(&m, &m_ref, m_ref.amax());
    prop_assert!(e <= AGREE, "M vs CRBA: relative {e:e}");
    let cc = sub.coriolis(&c.state, &c.v);
    let g = sub.gravity(&c.state);
    let g_ref = r.gravity(&mut d, &c.state);
    let cv_ref = r.bias(&mut d, &c.state, &c.v) - &g_ref;
    let scale = (cc.abs() * c.v.abs())
        .amax()
        .max(c_floor(sub, c) * c.v.amax());
    let e = rel_err_vec(&(&cc * &c.v), &cv_ref, scale);
    prop_assert!(e <= AGREE, "C v vs RNEA: relative {e:e}");
    let e = rel_err_vec(&g, &g_ref, g_ref.amax().max(g_floor(sub)));
    prop_assert!(e <= AGREE, "G vs RNEA: relative {e:e}");
    let c_ref = r.coriolis_matrix(&mut d, &c.state, &c.v);
    let e = rel_err_mat(&cc, &c_ref, c_ref.amax().max(c_floor(sub, c)));
    prop_assert!(e <= AGREE, "C vs reference §4 C: relative {e:e}");
    Ok(())
}

/// The dedicated vectors equal their matrix forms: momentum = M v, observer_vector = Cᵀv − G,
/// bias = C v + G. Scale: the absolute products, as above.
pub fn check_vectors(sub: &Subject, c: &Case) -> Result<(), TestCaseError> {
    let (s, v) = (&c.state, &c.v);
    let m = sub.mass(s);
    let cc = sub.coriolis(s, v);
    let g = sub.gravity(s);
    let e = rel_err_vec(&sub.momentum(s, v), &(&m * v), (m.abs() * v.abs()).amax());
    prop_assert!(e <= 1e-12, "momentum vs M v: relative {e:e}");
    let ct = cc.transpose();
    let force_floor = (c_floor(sub, c) * v.amax()).max(g_floor(sub));
    let scale = (ct.abs() * v.abs() + g.abs()).amax().max(force_floor);
    let e = rel_err_vec(&sub.observer_vector(s, v), &(&ct * v - &g), scale);
    prop_assert!(e <= 1e-12, "observer_vector vs Cᵀv − G: relative {e:e}");
    let scale = (cc.abs() * v.abs() + g.abs()).amax().max(force_floor);
    let e = rel_err_vec(&sub.bias(s, v), &(&cc * v + &g), scale);
    prop_assert!(e <= 1e-12, "bias vs C v + G: relative {e:e}");
    Ok(())
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for_all_models(11, check_mass_spd);
}

#[test]
fn mass_matrix_derivative_is_c_plus_c_transpose() {
    for_all_models(12, check_mdot);
}

#[test]
fn mdot_minus_two_c_is_skew() {
    for_all_models(13, check_skew);
}

#[test]
fn coriolis_vanishes_at_zero_velocity() {
    for_all_models(14, check_c_zero_velocity);
}

#[test]
fn bias_and_gravity_equal_rnea() {
    for_all_models(15, check_rnea);
}

#[test]
fn generated_agrees_with_reference() {
    for_all_models(16, check_agree);
}

#[test]
fn dedicated_vectors_equal_matrix_forms() {
    for_all_models(17, check_vectors);
}

#[test]
fn every_model_file_is_compiled() {
    let files: Vec<String> = common::model_files().into_iter().map(|m| m.name).collect();
    let compiled: Vec<&str> = generated::models().iter().map(|m| m.name).collect();
    for f in &files {
        assert!(
            compiled.contains(&f.as_str()),
            "models/{f}.json has no compiled module"
        );
    }
    assert!(
        files.len() >= 4,
        "expected at least the four shipped models"
    );
}

/// Test-only broken output: the compiled Aerobat C with the sign of entry (6, 7) flipped.
fn broken_coriolis(q: &[f64], v: &[f64], out: &mut [f64]) -> bool {
    let Some(e) = generated::model("aerobat") else {
        return false;
    };
    let ok = (e.coriolis_matrix)(q, v, out);
    if ok {
        out[6 * e.nv + 7] = -out[6 * e.nv + 7];
    }
    ok
}

/// The properties have teeth: one flipped sign in one C entry makes them fail.
#[test]
fn a_flipped_coriolis_entry_is_caught() {
    let good = *generated::model("aerobat").expect("aerobat is compiled");
    let sub = Subject {
        entry: generated::ModelEntry {
            coriolis_matrix: broken_coriolis,
            ..good
        },
        reference: rbd::reference::Reference::new(
            &common::model_files()
                .into_iter()
                .find(|m| m.name == "aerobat")
                .expect("aerobat.json"),
        ),
    };
    let model = sub.reference.model().clone();
    let checks: [(&str, Check); 4] = [
        ("Ṁ = C + Cᵀ", check_mdot),
        ("C v + G = RNEA", check_rnea),
        ("agreement with the reference", check_agree),
        ("dedicated vectors", check_vectors),
    ];
    for (name, check) in checks {
        let mut r = runner(99, common::CASES);
        let result = r.run(&case_strategy(&model), |case| check(&sub, &case));
        match result {
            Err(e) => eprintln!("broken C caught by '{name}': {e}"),
            Ok(()) => panic!("property '{name}' did not catch a flipped C entry"),
        }
    }
}
