//! Test support: the Aerobat dynamics through the numeric reference (`rbd::reference`),
//! as a `generated::Dynamics<14>` implementation, so that simulator and observer tests can be
//! cross-checked against an implementation independent of the generated code.
#![allow(dead_code)]

use generated::{Dynamics, FloatingConfig};
use nalgebra::{DVector, SMatrix, SVector};
use rbd::reference::{Data, Reference, State};
use std::cell::RefCell;
use std::sync::OnceLock;

/// The embedded Aerobat model.
pub fn model() -> model::Model {
    sim::aerobat_model().expect("embedded model parses")
}

fn reference() -> &'static Reference {
    static R: OnceLock<Reference> = OnceLock::new();
    R.get_or_init(|| Reference::new(&model()))
}

thread_local! {
    static DATA: RefCell<Data> = RefCell::new(Data::new(reference()));
}

fn state(q: &FloatingConfig<8>) -> State {
    State {
        rotation: q.rotation,
        position: q.position,
        joints: DVector::from_column_slice(q.joints.as_slice()),
    }
}

/// Aerobat through the reference (slow, allocating; tests only).
pub struct RefAerobat;

const COORDS: &[&str] = &["p_L", "m_L", "e_L", "f_L", "p_R", "m_R", "e_R", "f_R"];

impl Dynamics<14> for RefAerobat {
    type Config = FloatingConfig<8>;
    const NAME: &'static str = "aerobat";
    const COORDINATES: &'static [&'static str] = COORDS;
    const FLOATING: bool = true;
    fn mass_matrix(q: &Self::Config) -> SMatrix<f64, 14, 14> {
        DATA.with(|d| {
            let m = reference().mass_matrix(&mut d.borrow_mut(), &state(q));
            SMatrix::from_iterator(m.iter().copied())
        })
    }
    fn coriolis_matrix(q: &Self::Config, v: &SVector<f64, 14>) -> SMatrix<f64, 14, 14> {
        DATA.with(|d| {
            let vv = DVector::from_column_slice(v.as_slice());
            let m = reference().coriolis_matrix(&mut d.borrow_mut(), &state(q), &vv);
            SMatrix::from_iterator(m.iter().copied())
        })
    }
    fn gravity(q: &Self::Config) -> SVector<f64, 14> {
        DATA.with(|d| {
            let g = reference().gravity(&mut d.borrow_mut(), &state(q));
            SVector::from_column_slice(g.as_slice())
        })
    }
    fn momentum(q: &Self::Config, v: &SVector<f64, 14>) -> SVector<f64, 14> {
        Self::mass_matrix(q) * v
    }
    fn observer_vector(q: &Self::Config, v: &SVector<f64, 14>) -> SVector<f64, 14> {
        Self::coriolis_matrix(q, v).transpose() * v - Self::gravity(q)
    }
    fn bias(q: &Self::Config, v: &SVector<f64, 14>) -> SVector<f64, 14> {
        DATA.with(|d| {
            let vv = DVector::from_column_slice(v.as_slice());
            let b = reference().bias(&mut d.borrow_mut(), &state(q), &vv);
            SVector::from_column_slice(b.as_slice())
        })
    }
}

/// Reference inverse dynamics (RNEA) of a state and acceleration.
pub fn rnea(q: &FloatingConfig<8>, v: &SVector<f64, 14>, a: &SVector<f64, 14>) -> SVector<f64, 14> {
    DATA.with(|d| {
        let vv = DVector::from_column_slice(v.as_slice());
        let aa = DVector::from_column_slice(a.as_slice());
        let t = reference().rnea(&mut d.borrow_mut(), &state(q), &vv, &aa);
        SVector::from_column_slice(t.as_slice())
    })
}

/// RMSE / RMS of truth.
pub fn nrmse(est: &[f64], truth: &[f64]) -> f64 {
    let n = est.len().min(truth.len()) as f64;
    let e: f64 = est
        .iter()
        .zip(truth)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        / n;
    let r: f64 = truth.iter().map(|b| b * b).sum::<f64>() / n;
    (e / r).sqrt()
}
