//! `aerobat bench`.

use super::CliResult;

/// Arguments of `aerobat bench`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat bench`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat bench` is not implemented yet".into())
}
