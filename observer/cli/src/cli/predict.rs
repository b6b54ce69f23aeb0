//! `aerobat predict`: forces of a log from a trained MLP.

use std::path::PathBuf;

use super::CliResult;
use learn::Trained;
use observer::log::Log;

/// Arguments of `aerobat predict`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Network file written by `aerobat train`.
    #[arg(long)]
    pub mlp: PathBuf,
    /// Log to predict (CSV with the columns the model's feature set needs).
    #[arg(long)]
    pub log: PathBuf,
    /// Output CSV: `t, fx, fy, fz` (N, world frame), written atomically.
    #[arg(long)]
    pub out: PathBuf,
    /// The model of the log (`--model NAME`, `--model-file FILE`); the network's joint inputs
    /// must be coordinates of it.
    #[command(flatten)]
    pub model: super::ModelArgs,
}

/// Runs `aerobat predict`.
pub fn run(args: Args) -> CliResult {
    let mut inputs = vec![args.log.as_path(), args.mlp.as_path()];
    inputs.extend(args.model.model_file.as_deref());
    observer::output::ensure_not_input(&args.out, &inputs)?;
    let dynamics = args.model.resolve()?;
    let mut model = Trained::load(&args.mlp)?;
    // A network trained on another robot's joints must not read this one's.
    if let Some(c) = model.inputs.iter().find(|c| {
        c.strip_prefix("q_")
            .is_some_and(|q| !dynamics.coordinates.iter().any(|m| m == q))
    }) {
        return Err(format!(
            "{}: the network reads column '{c}', which is not a coordinate of model '{}' ({}); \
             it was trained on another model's logs",
            args.mlp.display(),
            dynamics.name,
            dynamics.coordinates.join(", ")
        )
        .into());
    }
    let log = Log::read(&args.log)?;
    observer::estimate::check_rotations(&log)
        .map_err(|e| format!("{}: {e}", args.log.display()))?;
    let feats = model
        .features_of(&log)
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
