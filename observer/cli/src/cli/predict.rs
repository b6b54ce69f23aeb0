//! `aerobat predict`: forces of a log from a trained MLP.

use std::path::PathBuf;

use super::CliResult;
use learn::{Trained, features_from_log};
use observer::log::Log;

/// Arguments of `aerobat predict`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Model file written by `aerobat train`.
    #[arg(long)]
    pub model: PathBuf,
    /// Log to predict (CSV with the columns the model's feature set needs).
    #[arg(long)]
    pub log: PathBuf,
    /// Output CSV: `t, fx, fy, fz` (N, world frame), written atomically.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `aerobat predict`.
pub fn run(args: Args) -> CliResult {
    observer::output::ensure_not_input(&args.out, &[&args.log, &args.model])?;
    let mut model = Trained::load(&args.model)?;
    let log = Log::read(&args.log)?;
    observer::estimate::check_rotations(&log)
        .map_err(|e| format!("{}: {e}", args.log.display()))?;
    let feats = features_from_log(&log, model.features)
        .map_err(|e| format!("{}: {e}", args.log.display()))?;
    let t = log.require("t")?.to_vec();
    let n = feats.rows();
    let mut cols = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    let mut f = [0.0; 3];
    // The allocation-free single-sample path, as an onboard estimator would run it.
    for i in 0..n {
        model.predict(feats.row(i), &mut f);
        for k in 0..3 {
            cols[k].push(f[k]);
        }
    }
    let [fx, fy, fz] = cols;
    let out = Log::from_columns(vec![
        ("t".into(), t),
        ("fx".into(), fx),
        ("fy".into(), fy),
        ("fz".into(), fz),
    ])?;
    out.write_atomic(&args.out)
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    eprintln!(
        "predict: {n} samples with '{}' features → {}",
        model.features,
        args.out.display()
    );
    Ok(())
}
