//! `aerobat train`: fits the MLP regression on a directory of logs, split by condition.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::ProgressBar;

use super::CliResult;
use learn::{
    self as regression, ErrorStats, FeatureSet, Preset, ReferenceFn, Sampling, TrainConfig,
    build_dataset, read_manifest, split_conditions, truth_target,
};

/// What the network is trained to reproduce.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// The inertia-compensated load-cell measurement (momentum observer, load-cell mode): what
    /// a real rig provides.
    LoadCell,
    /// The true aerodynamic force (`aero_*` columns); synthetic data only, an upper bound.
    Truth,
}

/// `--preset`: the paper's two architectures ([`Preset`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PresetArg {
    /// 2 hidden layers of 64 (the paper's method section).
    PaperMethod,
    /// 3 hidden layers of 128 (the paper's results section).
    PaperResults,
}

impl From<PresetArg> for Preset {
    fn from(p: PresetArg) -> Preset {
        match p {
            PresetArg::PaperMethod => Preset::PaperMethod,
            PresetArg::PaperResults => Preset::PaperResults,
        }
    }
}

/// `--features`: the network's input set ([`FeatureSet`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FeaturesArg {
    /// Left and right plunge angle, frequency, pitch, wind.
    Paper,
    /// Crank-phase harmonics, frequency, pitch, wind.
    Phase,
}

impl From<FeaturesArg> for FeatureSet {
    fn from(f: FeaturesArg) -> FeatureSet {
        match f {
            FeaturesArg::Paper => FeatureSet::Paper,
            FeaturesArg::Phase => FeatureSet::Phase,
        }
    }
}

/// Arguments of `aerobat train`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Directory with `manifest.json` and one log per condition (from `aerobat generate` or a rig).
    #[arg(long)]
    pub data: PathBuf,
    /// Model file to write (JSON, atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Architecture: paper-method (2×64 SiLU) or paper-results (3×128 SiLU).
    #[arg(long, value_enum, default_value_t = PresetArg::PaperResults)]
    pub preset: PresetArg,
    /// Hidden widths overriding the preset, e.g. `--hidden 256,256`.
    #[arg(long, value_delimiter = ',')]
    pub hidden: Option<Vec<usize>>,
    /// Input features: paper (plunge angles + conditions) or phase (crank phase harmonics +
    /// conditions).
    #[arg(long, value_enum, default_value_t = FeaturesArg::Paper)]
    pub features: FeaturesArg,
    /// Passes over the training rows.
    #[arg(long, default_value_t = regression::DEFAULT_EPOCHS)]
    pub epochs: usize,
    /// Seed of the split, the initialization and the shuffling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Rows per Adam step.
    #[arg(long, default_value_t = 256)]
    pub batch_size: usize,
    /// Initial learning rate (cosine-decayed to 2 % of it).
    #[arg(long, default_value_t = 2e-3)]
    pub learning_rate: f64,
    /// Keep every N-th sample of each log for training (7 kHz / 20 = 350 Hz).
    #[arg(long, default_value_t = Sampling::default().downsample)]
    pub downsample: usize,
    /// Seconds skipped at the start of each log (start-up transients), in training and testing.
    #[arg(long, default_value_t = Sampling::default().warmup_s)]
    pub warmup: f64,
    /// Fraction of the conditions held out for testing.
    #[arg(long, default_value_t = 0.2)]
    pub test_fraction: f64,
    /// Training target.
    #[arg(long, value_enum, default_value_t = Target::LoadCell)]
    pub target: Target,
    /// Estimator settings of the load-cell target.
    #[command(flatten)]
    pub estimate: super::EstimateArgs,
    /// The model of the logs (`--model NAME`, `--model-file FILE`).
    #[command(flatten)]
    pub model: super::ModelArgs,
}

fn print_stats(name: &str, s: &ErrorStats) {
    let (e, n) = (s.rmse(), s.nrmse());
    eprintln!(
        "  vs {name:<10} RMSE (N) {:.4} {:.4} {:.4}   NRMSE {} {} {}",
        e[0],
        e[1],
        e[2],
        regression::percent(n[0]),
        regression::percent(n[1]),
        regression::percent(n[2])
    );
}

/// Runs `aerobat train`.
pub fn run(args: Args) -> CliResult {
    let start = Instant::now();
    let mut cfg = TrainConfig::new(args.preset.into(), args.features.into());
    if let Some(h) = &args.hidden {
        cfg.hidden = h.clone();
    }
    cfg.schedule.epochs = args.epochs;
    cfg.schedule.seed = args.seed;
    cfg.schedule.batch_size = args.batch_size;
    cfg.schedule.learning_rate = args.learning_rate;
    cfg.schedule.sampling = Sampling {
        downsample: args.downsample,
        warmup_s: args.warmup,
    };
    cfg.test_fraction = args.test_fraction;
    cfg.validate()?;
    let estimate = args.estimate.options()?;

    let dynamics = args.model.resolve()?;
    let manifest = sim::Manifest::read(&args.data.join("manifest.json"))?;
    // A generated directory names its model; a rig's own manifest may leave it out.
    if !manifest.model.is_empty() && manifest.model != dynamics.name {
        return Err(format!(
            "{}: the logs are of model '{}', but the model is '{}' (pass --model {})",
            args.data.join("manifest.json").display(),
            manifest.model,
            dynamics.name,
            manifest.model
        )
        .into());
    }
    let input_names = regression::input_names(cfg.features, &dynamics)?;
    let entries = read_manifest(&args.data)?;
    // The output must not replace the manifest or any log it lists.
    let inputs: Vec<PathBuf> = std::iter::once(args.data.join("manifest.json"))
        .chain(entries.iter().map(|e| regression::log_path(&args.data, e)))
        .chain(args.model.model_file.iter().cloned())
        .collect();
    let inputs: Vec<&std::path::Path> = inputs.iter().map(PathBuf::as_path).collect();
    observer::output::ensure_not_input(&args.out, &inputs)?;
    let ids: Vec<usize> = entries.iter().map(|e| e.id).collect();
    let (train_ids, test_ids) = split_conditions(&ids, cfg.test_fraction, cfg.schedule.seed);
    let pick = |set: &[usize]| -> Vec<_> {
        entries
            .iter()
            .filter(|e| set.contains(&e.id))
            .cloned()
            .collect()
    };
    let (train_entries, test_entries) = (pick(&train_ids), pick(&test_ids));
    eprintln!(
        "train: {} conditions ({} train, {} test, seed {}), features '{}', hidden {:?}, target {:?}",
        entries.len(),
        train_ids.len(),
        test_ids.len(),
        cfg.schedule.seed,
        cfg.features,
        cfg.hidden,
        args.target
    );

    let load_cell = regression::load_cell_target(&dynamics, estimate);
    let target: ReferenceFn<'_> = match args.target {
        Target::LoadCell => &load_cell,
        Target::Truth => &truth_target,
    };
    let spinner = ProgressBar::new_spinner();
    spinner.set_message(format!(
        "reading {} training logs and computing targets",
        train_entries.len()
    ));
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let data = build_dataset(
        &args.data,
        &train_entries,
        cfg.features,
        &input_names,
        &cfg.schedule.sampling,
        target,
    )?;
    spinner.finish_and_clear();
    eprintln!(
        "train: {} rows (every {}-th sample after {} s)",
        data.len(),
        cfg.schedule.sampling.downsample,
        cfg.schedule.sampling.warmup_s
    );

    let bar = super::Bar::new("train", "epochs");
    let mut model = regression::train(&data, &cfg, Some(&bar))?;
    drop(bar);
    model.info.test_conditions = test_ids.clone();
    eprintln!(
        "train: {} epochs in {:.1} s, final loss (normalized MSE) {:.4e}",
        cfg.schedule.epochs,
        model.info.seconds,
        model.info.loss_history.last().copied().unwrap_or(f64::NAN)
    );

    // Held-out evaluation, every sample after the warm-up.
    let mut refs: Vec<(&str, ReferenceFn<'_>)> = vec![("target", target)];
    let has_truth = match test_entries.first() {
        Some(e) => {
            let path = regression::log_path(&args.data, e);
            let log = observer::log::Log::read(&path)?;
            log.has("aero_fx") && log.has("aero_fy") && log.has("aero_fz")
        }
        None => false,
    };
    if has_truth && args.target != Target::Truth {
        refs.push(("truth", &truth_target));
    }
    if !test_entries.is_empty() {
        let fns: Vec<ReferenceFn<'_>> = refs.iter().map(|r| r.1).collect();
        let stats = regression::evaluate(
            &model,
            &args.data,
            &test_entries,
            cfg.schedule.sampling.warmup_s,
            &fns,
        )?;
        eprintln!(
            "test: {} held-out conditions, {} samples",
            test_ids.len(),
            stats[0].count()
        );
        for ((name, _), s) in refs.iter().zip(&stats) {
            print_stats(name, s);
        }
    }
    model.save(&args.out)?;
    eprintln!(
        "train: wrote {} ({:.1} s total)",
        args.out.display(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
