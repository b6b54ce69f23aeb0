//! Aerodynamic force estimation for morphing-wing flying robots.
//!
//! Consumes the compiled dynamics of `generated` and holds the momentum observer, the rig
//! simulator, the synthetic aerodynamics, sensor models, the MLP baseline and the report.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod aero;
pub mod bench;
pub mod cli;
pub mod estimate;
pub mod figures;
pub mod gait;
pub mod log;
pub mod momentum;
pub mod reference;
pub mod regression;
pub mod report;
pub mod sensors;
pub mod sim;
