//! `aerobat generate`: simulate the rig over the condition grid, one log per condition plus
//! `manifest.json` (observer/doc/DESIGN.md §6).

use super::CliResult;
use sim::{GenerateOptions, Grid, RigKind, generate_grid};
use std::path::PathBuf;

/// Arguments of `aerobat generate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Condition grid, e.g. `f=2.5,3:wind=0.5,1:pitch=0,-10`; omitted keys keep the model's
    /// `rig.grid` (default 4 × 4 × 5 = 80 conditions).
    #[arg(long)]
    pub grid: Option<String>,
    /// Seconds per condition (default: the model's `rig.seconds`).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Base seed of the sensor noise (default: the model's `sensors.seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Ideal sensors: no load-cell noise, exact encoders.
    #[arg(long)]
    pub noise_free: bool,
    /// Simulate free flight instead of the tethered rig (no load cell columns).
    #[arg(long)]
    pub free_flight: bool,
    /// Off-grid scenario: `gust` (true wind = the logged wind − 0.75 cos(2π · 0.5 Hz · t) m/s,
    /// i.e. 0.5 → 2 m/s and back for a logged 1.25 m/s), `damaged-wing` (left plates −20 %
    /// area), `wing-mass` (1 g point mass, unknown to the estimators, at the left wing's
    /// centre) or `nominal` (default: the model's `rig.scenario`, else nominal).
    #[arg(long)]
    pub scenario: Option<sim::scenario::Scenario>,
    /// The model (`--model NAME`, `--model-file FILE`).
    #[command(flatten)]
    pub model: super::ModelArgs,
}

/// Runs `aerobat generate`.
pub fn run(args: Args) -> CliResult {
    let model = args.model.resolve()?;
    let mut opts = GenerateOptions::from_model(&model, args.out.clone())?;
    if let Some(spec) = &args.grid {
        opts.grid = Grid::parse(spec, &opts.grid)?;
    }
    if let Some(s) = args.seconds {
        if !(s.is_finite() && s > 0.0) {
            return Err(format!("--seconds: must be positive, got {s}").into());
        }
        sim::rig::check_duration(s, opts.rate_hz).map_err(|e| format!("--seconds: {e}"))?;
        opts.seconds = s;
    }
    if let Some(seed) = args.seed {
        opts.seed = seed;
    }
    opts.noise_free = args.noise_free;
    if let Some(s) = args.scenario {
        opts.scenario = s;
    }
    if args.free_flight {
        opts.rig = RigKind::Free;
    }
    // Neither the manifest nor a log (new or stale) may be the model file itself.
    if let Some(mf) = &args.model.model_file {
        observer::output::ensure_not_input(&args.out.join("manifest.json"), &[mf])?;
        for e in std::fs::read_dir(&args.out).into_iter().flatten().flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with("cond_") && n.ends_with(".csv") {
                observer::output::ensure_not_input(&e.path(), &[mf])?;
            }
        }
    }
    let t0 = std::time::Instant::now();
    let manifest = generate_grid(&model, &opts, &super::Bar::new("generate", "conditions"))?;
    let samples: usize = manifest.conditions.iter().map(|c| c.samples).sum();
    eprintln!(
        "wrote {} logs of model '{}' ({} samples) and manifest.json to {} in {:.1} s",
        manifest.conditions.len(),
        model.name,
        samples,
        args.out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
