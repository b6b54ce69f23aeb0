//! Build-time generator: a rigid-body model file in, checked and optimized Rust dynamics out.
//!
//! Pipeline (one module per stage): [`model`] parse and validate → kinematic tree →
//! symbolic trace → optimize → check → emit.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod model;
