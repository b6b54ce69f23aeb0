//! `aerobat train`.

use super::CliResult;

/// Arguments of `aerobat train`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat train`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat train` is not implemented yet".into())
}
