//! Compiled dynamics of every model in `models/`, generated at build time by `codegen`.
//!
//! Each model is a module (`generated::aerobat`, …) with free functions and a unit type
//! implementing [`Dynamics`], so that downstream code can be generic over models.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub use nalgebra;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Configuration of a floating-base model: `(R_B, p_B, θ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloatingConfig<const NJ: usize> {
    /// R_B: maps body-frame vectors to the world frame.
    pub rotation: Matrix3<f64>,
    /// p_B: world position of the root body's frame origin.
    pub position: Vector3<f64>,
    /// θ: joint angles in the model's coordinate order.
    pub joints: SVector<f64, NJ>,
}

/// Configuration of a fixed-base model: the joint angles only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedConfig<const NJ: usize> {
    /// θ: joint angles in the model's coordinate order.
    pub joints: SVector<f64, NJ>,
}

/// The compiled equations of motion `M(q) v̇ + C(q, v) v + G(q) = τ` of one model.
///
/// `NV` is the number of generalized velocities. Every method is allocation-free.
pub trait Dynamics<const NV: usize> {
    /// `FloatingConfig<NJ>` or `FixedConfig<NJ>`.
    type Config;
    /// The model's name, as in its file.
    const NAME: &'static str;
    /// Joint coordinate names, in the order of θ.
    const COORDINATES: &'static [&'static str];
    /// True for a floating base (`v = [ω_B, ṗ_B, θ̇]`).
    const FLOATING: bool;
    /// Mass matrix M(q).
    fn mass_matrix(q: &Self::Config) -> SMatrix<f64, NV, NV>;
    /// Coriolis matrix C(q, v), with Ṁ = C + Cᵀ.
    fn coriolis_matrix(q: &Self::Config, v: &SVector<f64, NV>) -> SMatrix<f64, NV, NV>;
    /// Generalized gravity G(q).
    fn gravity(q: &Self::Config) -> SVector<f64, NV>;
    /// Generalized momentum M(q) v.
    fn momentum(q: &Self::Config, v: &SVector<f64, NV>) -> SVector<f64, NV>;
    /// The observer's drift term Cᵀ(q, v) v − G(q).
    fn observer_vector(q: &Self::Config, v: &SVector<f64, NV>) -> SVector<f64, NV>;
    /// Bias forces C(q, v) v + G(q).
    fn bias(q: &Self::Config, v: &SVector<f64, NV>) -> SVector<f64, NV>;
}
