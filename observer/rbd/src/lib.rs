//! Rigid-body kinematics and the numeric reference dynamics of a parsed model.
//!
//! - [`kinematics`]: poses and velocities of every body frame, and the generalized force of a
//!   wrench: the one kinematics layer that the estimator, the simulator, the aerodynamics
//!   and the reference share;
//! - [`mod@reference`]: an independent spatial-algebra RNEA/CRBA/Coriolis implementation, the
//!   check on the generated code and the engine behind `aerobat dynamics --model-file`.
//!
//! Model/Data separation as in Pinocchio: the model is constant, each caller owns its scratch.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod kinematics;
pub mod reference;
