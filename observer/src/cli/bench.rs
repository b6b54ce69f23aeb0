//! `aerobat bench`: median ns per call of the compiled dynamics and of the numeric reference.

use super::CliResult;
use crate::bench::{self, Options};
use crate::reference::engine::builtin_names;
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
    if !(args.batch_ms.is_finite() && args.batch_ms > 0.0) || args.batches == 0 {
        return Err("--batches must be ≥ 1 and --batch-ms positive".into());
    }
    let path = args.model_file.clone().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../models")
            .join(format!("{}.json", args.model))
    });
    let model = codegen::model::load(&path)?;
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
