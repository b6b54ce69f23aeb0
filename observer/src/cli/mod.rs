//! The `aerobat` command line: one module per subcommand, each with `Args` and `run`.

pub mod bench;
pub mod codegen;
pub mod dynamics;
pub mod generate;
pub mod observe;
pub mod predict;
pub mod reproduce;
pub mod train;

/// Result of a subcommand; the error is printed by `main` and the process exits non-zero.
pub type CliResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;
