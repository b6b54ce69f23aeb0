//! `aerobat dynamics`.

use super::CliResult;

/// Arguments of `aerobat dynamics`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat dynamics`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat dynamics` is not implemented yet".into())
}
