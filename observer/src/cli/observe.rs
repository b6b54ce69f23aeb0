//! `aerobat observe`.

use super::CliResult;

/// Arguments of `aerobat observe`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat observe`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat observe` is not implemented yet".into())
}
