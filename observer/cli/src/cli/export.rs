//! `aerobat export FILE.json --format urdf|mjcf --out F`: a model file as URDF (Pinocchio, ROS)
//! or MJCF (MuJoCo), to check our numbers in those tools (see `urdf_io::export`).

use super::CliResult;
use std::path::PathBuf;

/// `--format`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// URDF; a floating base has no world joint (use Pinocchio's JointModelFreeFlyer).
    Urdf,
    /// MuJoCo MJCF, with a freejoint for a floating base.
    Mjcf,
}

/// Arguments of `aerobat export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file (JSON).
    pub file: PathBuf,
    /// Output format.
    #[arg(long, value_enum)]
    pub format: Format,
    /// Output file; `-` for stdout.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `aerobat export`.
pub fn run(args: Args) -> CliResult {
    let m = model::load(&args.file)?;
    for w in &m.warnings {
        eprintln!("warning: {w}");
    }
    let text = match args.format {
        Format::Urdf => urdf_io::export::to_urdf(&m),
        Format::Mjcf => urdf_io::export::to_mjcf(&m),
    };
    observer::output::ensure_not_input(&args.out, &[&args.file])?;
    observer::output::write_atomic(&args.out, text.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    Ok(())
}
