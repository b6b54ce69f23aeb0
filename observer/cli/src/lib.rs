//! The `aerobat` command line and the paper's study.
//!
//! - [`cli`]: one module per subcommand, each with `Args` and `run`;
//! - [`report`]: scoring and `report.json` of `reproduce`;
//! - [`figures`]: the paper's force plots as SVG;
//! - [`mod@bench`]: timing of the compiled dynamics against the numeric reference.
//!
//! The only crate that depends on clap, indicatif and plotters.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod engine;
pub mod figures;
pub mod report;
