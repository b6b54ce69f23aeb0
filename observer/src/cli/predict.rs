//! `aerobat predict`.

use super::CliResult;

/// Arguments of `aerobat predict`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `aerobat predict`.
pub fn run(_args: Args) -> CliResult {
    Err("`aerobat predict` is not implemented yet".into())
}
