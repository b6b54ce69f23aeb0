//! `aerobat reproduce`.

use super::CliResult;

/// Arguments of `aerobat reproduce`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat reproduce`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat reproduce` is not implemented yet".into())
}
