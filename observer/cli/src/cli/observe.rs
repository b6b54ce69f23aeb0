//! `aerobat observe`: run the momentum observer over a log and write the estimated force.
//!
//! Output CSV (written atomically): `t, fx, fy, fz` (aerodynamic force, world frame, N) and,
//! for the modes that estimate it, `tx, ty, tz` (aerodynamic torque about the body origin,
//! body frame, N·m).

use super::CliResult;
use observer::estimate::{Mode, estimate_log};
use observer::log::{Log, required_columns};
use std::path::PathBuf;

/// Arguments of `aerobat observe`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input log (CSV, observer/doc/DESIGN.md §6).
    #[arg(long)]
    pub log: PathBuf,
    /// Estimation mode: free, loadcell or joints.
    #[arg(long, value_enum)]
    pub mode: super::ModeArg,
    /// Estimator settings.
    #[command(flatten)]
    pub estimate: super::EstimateArgs,
    /// Output CSV.
    #[arg(long)]
    pub out: PathBuf,
    /// The model of the log (`--model NAME`, `--model-file FILE`).
    #[command(flatten)]
    pub model: super::ModelArgs,
}

/// Runs `aerobat observe`.
pub fn run(args: Args) -> CliResult {
    let mut inputs = vec![args.log.as_path()];
    inputs.extend(args.model.model_file.as_deref());
    observer::output::ensure_not_input(&args.out, &inputs)?;
    let model = args.model.resolve()?;
    let coords: Vec<&str> = model.coordinates.iter().map(String::as_str).collect();
    let mode: Mode = args.mode.into();
    let mut required = required_columns(&coords, true, mode == Mode::LoadCell);
    // Read too when present, for the warnings; never stored otherwise.
    let optional = ["freq_hz", "wind_mps", "pitch_deg"];
    let opts = args.estimate.options()?;
    let header = Log::header(&args.log)?;
    // Only the required columns are read below, so the joint columns are matched on the
    // header (the estimator checks them again on what it reads).
    observer::estimate::check_joint_columns(&model, &header, mode)
        .map_err(|e| format!("{}: {e}", args.log.display()))?;
    required.extend(
        optional
            .iter()
            .filter(|c| header.iter().any(|h| h == *c))
            .map(|c| c.to_string()),
    );
    let log = Log::read_only(&args.log, &required)?;
    for w in observer::estimate::warnings(&log, mode) {
        eprintln!("warning: {}: {w}", args.log.display());
    }
    let est = estimate_log(&model, &log, mode, &opts)
        .map_err(|e| format!("{}: {e}", args.log.display()))?;
    drop(log);
    let out = est
        .to_log(mode)
        .map_err(|e| format!("{}: {e}", args.log.display()))?;
    out.write_atomic(&args.out)
        .map_err(|e| format!("{}: cannot write: {e}", args.out.display()))?;
    Ok(())
}
