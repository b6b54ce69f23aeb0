//! `aerobat bench`: median ns per call of the compiled dynamics and of the numeric reference.

use super::CliResult;
use crate::bench::{self, Options};
use crate::engine::builtin_names;
use std::path::PathBuf;

/// Arguments of `aerobat bench`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Built-in model to time.
    #[arg(long, default_value = "aerobat")]
    pub model: String,
    /// Model file of the built-in model (for the reference); default `models/<NAME>.json`.
    #[arg(long)]
    pub model_file: Option<PathBuf>,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Timed batches per benchmark (the median is reported).
    #[arg(long, default_value_t = 501)]
    pub batches: usize,
    /// Target duration of one batch, in milliseconds.
    #[arg(long, default_value_t = 0.1)]
    pub batch_ms: f64,
    /// Cold states: cycle through 4,096 varying input states (about 1 MB of typed inputs, more
    /// than the L1 and L2 data caches) instead of 64, as a caller stepping through a log does.
    #[arg(long)]
    pub cold: bool,
}

/// Longest `--batch-ms`: one second per batch (501 batches × every benchmark is then hours).
pub const MAX_BATCH_MS: f64 = 1000.0;
/// Most `--batches`.
pub const MAX_BATCHES: usize = 100_001;
/// Input states of `--cold`.
pub const COLD_POOL: usize = 4096;

/// Runs `aerobat bench`.
pub fn run(args: Args) -> CliResult {
    let entry = generated::model(&args.model).ok_or_else(|| {
        format!(
            "unknown built-in model '{}'; available: {}",
            args.model,
            builtin_names().join(", ")
        )
    })?;
    if !(args.batch_ms.is_finite() && args.batch_ms > 0.0 && args.batch_ms <= MAX_BATCH_MS) {
        return Err(format!(
            "--batch-ms must be in (0, {MAX_BATCH_MS}] ms, got {}",
            args.batch_ms
        )
        .into());
    }
    if args.batches == 0 || args.batches > MAX_BATCHES {
        return Err(format!(
            "--batches must be in 1..={MAX_BATCHES}, got {}",
            args.batches
        )
        .into());
    }
    // The built-in models' files are embedded in the binary, so `bench` works after
    // `cargo install` with no source tree around.
    let model = match &args.model_file {
        // The reference must time the same dynamics as the compiled code.
        Some(path) => {
            let m = model::load(path)?;
            let matched = observer::models::compiled_match(&m, &path.display().to_string())?;
            if matched != entry.name {
                return Err(format!(
                    "{}: the file has the dynamics of compiled model '{matched}', not '{}'",
                    path.display(),
                    entry.name
                )
                .into());
            }
            m
        }
        None => {
            let text = crate::engine::builtin_model_file(&args.model).ok_or_else(|| {
                format!(
                    "built-in model '{}' has no embedded model file; pass --model-file",
                    args.model
                )
            })?;
            model::parse(text, &format!("models/{}.json", args.model))?
        }
    };
    let opts = Options {
        batches: args.batches,
        batch_seconds: args.batch_ms * 1e-3,
        pool: if args.cold {
            COLD_POOL
        } else {
            Options::default().pool
        },
        ..Options::default()
    };
    let report = bench::run(entry, &model, &opts)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", bench::table(&report));
    }
    Ok(())
}
