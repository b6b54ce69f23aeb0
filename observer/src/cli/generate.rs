//! `aerobat generate`.

use super::CliResult;

/// Arguments of `aerobat generate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat generate`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat generate` is not implemented yet".into())
}
