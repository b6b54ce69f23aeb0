//! The estimator: aerodynamic force estimation for morphing-wing flying robots from rig logs.
//!
//! - [`momentum`]: the generalized-momentum observer over the compiled dynamics of `generated`;
//! - [`estimate`]: its three modes over a whole log (free flight, load cell, joints only);
//! - [`filters`]: the offline velocity filter the modes apply to logged angles;
//! - [`log`]: the CSV log format, its reader and writer;
//! - [`models`]: which compiled dynamics run a model description (by fingerprint);
//! - [`output`]: the one atomic file writer, and the refusal to overwrite an input;
//! - [`progress`]: the small trait through which libraries report progress.
//!
//! This crate depends only on the model description (`model`), the kinematics (`rbd`) and the
//! compiled dynamics (`generated`): not on the simulator, its synthetic truth, or any UI crate.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod estimate;
pub mod filters;
pub mod log;
pub mod models;
pub mod momentum;
pub mod output;
pub mod progress;

/// The error of this crate's operations: the position-tagged log error, the observer's, the
/// model file's, or an invalid input described in words. `main` of the CLI reports it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A log is malformed or holds a bad value (file, line, column).
    #[error(transparent)]
    Log(#[from] log::LogError),
    /// The observer rejected a parameter or a sample.
    #[error(transparent)]
    Observer(#[from] momentum::ObserverError),
    /// The model file is invalid.
    #[error(transparent)]
    Model(#[from] model::ModelError),
    /// Any other invalid input, described in words (names the line where it has one).
    #[error("{0}")]
    Invalid(String),
}

/// Implements `From<String>` and `From<&str>` for an error enum with an `Invalid(String)`
/// variant (the message in words), so that `?` lifts a described failure into it: one copy for
/// this crate's [`Error`] and the simulator's.
#[macro_export]
macro_rules! error_from_text {
    ($error:ty) => {
        impl From<String> for $error {
            fn from(s: String) -> Self {
                Self::Invalid(s)
            }
        }

        impl From<&str> for $error {
            fn from(s: &str) -> Self {
                Self::Invalid(s.to_string())
            }
        }
    };
}

error_from_text!(Error);

/// The Aerobat model file that `generated::aerobat` was compiled from, embedded by
/// `generated`'s build script (so that nothing looks for the models directory at run time, and
/// the description cannot drift from the compiled code).
pub const AEROBAT_JSON: &str = generated::aerobat::MODEL_JSON;

/// Parses the embedded Aerobat model.
pub fn aerobat_model() -> Result<model::Model, model::ModelError> {
    model::parse(AEROBAT_JSON, "models/aerobat.json")
}
