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
    /// Input log (CSV, DESIGN §6).
    #[arg(long)]
    pub log: PathBuf,
    /// Estimation mode: free, loadcell or joints.
    #[arg(long)]
    pub mode: Mode,
    /// Estimator settings.
    #[command(flatten)]
    pub estimate: super::EstimateArgs,
    /// Output CSV.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `aerobat observe`.
pub fn run(args: Args) -> CliResult {
    let model = sim::aerobat_model()?;
    let coords: Vec<&str> = model.coordinates.iter().map(String::as_str).collect();
    let required = required_columns(&coords, true, args.mode == Mode::LoadCell);
    let log = Log::read_with(&args.log, &required)?;
    let opts = args.estimate.options()?;
    let est =
        estimate_log(&log, args.mode, &opts).map_err(|e| format!("{}: {e}", args.log.display()))?;
    let with_torque = args.mode != Mode::Joints;
    let mut cols: Vec<String> = ["t", "fx", "fy", "fz"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if with_torque {
        cols.extend(["tx", "ty", "tz"].iter().map(|s| s.to_string()));
    }
    let mut out = Log::new(cols);
    let mut row = Vec::with_capacity(7);
    for k in 0..est.t.len() {
        row.clear();
        row.push(est.t[k]);
        row.extend_from_slice(&est.force[k]);
        if with_torque {
            row.extend_from_slice(&est.torque[k]);
        }
        out.push_row(&row)
            .map_err(|e| format!("{}: sample {k}: {e}", args.log.display()))?;
    }
    out.write_atomic(&args.out)
        .map_err(|e| format!("{}: cannot write: {e}", args.out.display()))?;
    Ok(())
}
