//! The `aerobat` command line: one module per subcommand, each with `Args` and `run`.

pub mod bench;
pub mod codegen;
pub mod dynamics;
pub mod export;
pub mod generate;
mod hybrid_study;
pub mod import;
pub mod observe;
pub mod predict;
pub mod reproduce;
pub mod train;

/// A progress bar on stderr that draws a library's [`observer::progress::Progress`] calls;
/// cleared when dropped.
pub struct Bar(indicatif::ProgressBar);

impl Bar {
    /// A bar for `stage`, counting `unit`s (its length is set by the first `start`).
    pub fn new(stage: &str, unit: &str) -> Bar {
        let bar = indicatif::ProgressBar::new(0);
        if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
            "{stage} {{bar:40}} {{pos}}/{{len}} {unit} {{msg}} [{{elapsed_precise}} < {{eta_precise}}]"
        )) {
            bar.set_style(style);
        }
        Bar(bar)
    }
}

impl observer::progress::Progress for Bar {
    fn start(&self, total: u64) {
        self.0.set_length(total);
        self.0.set_position(0);
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn message(&self, text: &str) {
        self.0.set_message(text.to_string());
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// `--model NAME` and `--model-file FILE`: the model a pipeline command runs
/// ([`observer::models::resolve`]).
#[derive(clap::Args, Debug, Default, Clone)]
pub struct ModelArgs {
    /// Compiled model to run (default `aerobat`; every `models/*.json` with a floating base and
    /// `gait` and `aero` sections is compiled for the pipeline).
    #[arg(long, value_name = "NAME")]
    pub model: Option<String>,
    /// Model file with the dynamics of a compiled model and its own gait/aero/rig/sensors
    /// sections. A file whose dynamics (bodies, joints, masses, coordinates) match no compiled
    /// model is refused: copy it into models/ and rebuild to compile it.
    #[arg(long, value_name = "FILE")]
    pub model_file: Option<std::path::PathBuf>,
}

impl ModelArgs {
    /// The model description, checked to have compiled dynamics that run the rig pipeline
    /// ([`observer::models::pipeline_model`]).
    pub fn resolve(&self) -> Result<model::Model, observer::Error> {
        let m = observer::models::resolve(self.model.as_deref(), self.model_file.as_deref())?;
        observer::models::pipeline_model(&m)?;
        Ok(m)
    }
}

/// Result of a subcommand; the error is printed by `main` and the process exits non-zero.
pub type CliResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// `--mode`: which observer mode ([`observer::estimate::Mode`]).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeArg {
    /// Free flight: body rows, kinematics only.
    Free,
    /// Tethered rig, the load cell as a known input.
    #[value(alias = "load-cell", alias = "load_cell")]
    Loadcell,
    /// Tethered rig, joint rows and a centre-of-pressure fit per side; no load cell.
    Joints,
}

impl From<ModeArg> for observer::estimate::Mode {
    fn from(m: ModeArg) -> Self {
        use observer::estimate::Mode;
        match m {
            ModeArg::Free => Mode::Free,
            ModeArg::Loadcell => Mode::LoadCell,
            ModeArg::Joints => Mode::Joints,
        }
    }
}

/// `--velocity`: where the joint velocities come from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum VelocityArg {
    /// Re-estimated from the logged angles with a centred window.
    ZeroPhase,
    /// The log's `qd_*` columns as recorded.
    Log,
}

/// `--smoothing`: how the residual is filtered.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SmoothingArg {
    /// Forward and backward (no lag; offline only).
    ZeroPhase,
    /// Forward only: the real-time observer.
    Causal,
}

/// The estimator's settings, shared by `observe`, `train` and `reproduce`
/// ([`observer::estimate::Options`]). The defaults are the offline processing of a recorded log.
#[derive(clap::Args, Debug, Clone)]
pub struct EstimateArgs {
    /// Observer gain K (rad/s), the same on every channel; at most 1e6.
    #[arg(long, default_value_t = observer::estimate::DEFAULT_OFFLINE_GAIN)]
    pub gain: f64,
    /// Joint velocities.
    #[arg(long, value_enum, default_value_t = VelocityArg::ZeroPhase)]
    pub velocity: VelocityArg,
    /// Half-width (s) of the zero-phase velocity window, in (0, 1].
    #[arg(long, default_value_t = observer::filters::DEFAULT_ZERO_PHASE_HALF_WINDOW_S)]
    pub velocity_window: f64,
    /// Residual filtering.
    #[arg(long, value_enum, default_value_t = SmoothingArg::ZeroPhase)]
    pub smoothing: SmoothingArg,
}

/// Largest `--gain` (rad/s): far above any sample rate the observer is discretized for.
pub const MAX_GAIN: f64 = 1e6;

impl Default for EstimateArgs {
    /// The same defaults as the flags: offline processing at the offline gain.
    fn default() -> Self {
        EstimateArgs {
            gain: observer::estimate::DEFAULT_OFFLINE_GAIN,
            velocity: VelocityArg::ZeroPhase,
            velocity_window: observer::filters::DEFAULT_ZERO_PHASE_HALF_WINDOW_S,
            smoothing: SmoothingArg::ZeroPhase,
        }
    }
}

impl EstimateArgs {
    /// The options these flags select; the gain and window must be positive and bounded.
    pub fn options(&self) -> Result<observer::estimate::Options, String> {
        use observer::estimate::{MAX_ZERO_PHASE_HALF_WINDOW_S, Options, Smoothing, Velocity};
        if !(self.gain.is_finite() && self.gain > 0.0 && self.gain <= MAX_GAIN) {
            return Err(format!(
                "--gain must be in (0, {MAX_GAIN:e}] rad/s, got {}",
                self.gain
            ));
        }
        let velocity = match self.velocity {
            VelocityArg::Log => Velocity::Log,
            VelocityArg::ZeroPhase => {
                if !(self.velocity_window.is_finite()
                    && self.velocity_window > 0.0
                    && self.velocity_window <= MAX_ZERO_PHASE_HALF_WINDOW_S)
                {
                    return Err(format!(
                        "--velocity-window must be in (0, {MAX_ZERO_PHASE_HALF_WINDOW_S}] s, got {}",
                        self.velocity_window
                    ));
                }
                Velocity::ZeroPhase {
                    half_window_s: self.velocity_window,
                }
            }
        };
        let smoothing = match self.smoothing {
            SmoothingArg::Causal => Smoothing::Causal,
            SmoothingArg::ZeroPhase => Smoothing::ZeroPhase,
        };
        Ok(Options {
            gain: self.gain,
            velocity,
            smoothing,
            centre: observer::estimate::CentreOfPressure::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::EstimateArgs;
    use clap::Parser;
    use observer::estimate::{Options, Smoothing, Velocity};

    #[derive(Parser)]
    struct Probe {
        #[command(flatten)]
        estimate: EstimateArgs,
    }

    #[test]
    fn estimate_flags_default_to_offline_processing() {
        let parsed = Probe::parse_from(["probe"]).estimate;
        assert_eq!(parsed.options(), Ok(Options::offline()));
        assert_eq!(EstimateArgs::default().options(), Ok(Options::offline()));
        let causal = Probe::parse_from([
            "probe",
            "--velocity",
            "log",
            "--smoothing",
            "causal",
            "--gain",
            "800",
        ])
        .estimate;
        assert_eq!(causal.options(), Ok(Options::causal(800.0)));
        let bad = Probe::parse_from(["probe", "--gain=-1"]).estimate;
        assert!(bad.options().is_err_and(|e| e.contains("--gain")));
        assert!(Probe::try_parse_from(["probe", "--smoothing", "sideways"]).is_err());
        let w = Probe::parse_from(["probe", "--velocity-window", "0.01"]).estimate;
        let o = w.options().expect("valid");
        assert_eq!(
            o.velocity,
            Velocity::ZeroPhase {
                half_window_s: 0.01
            }
        );
        assert_eq!(o.smoothing, Smoothing::ZeroPhase);
    }
}
