//! `aerobat codegen`.

use super::CliResult;

/// Arguments of `aerobat codegen`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat codegen`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat codegen` is not implemented yet".into())
}
