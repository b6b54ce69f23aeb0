//! The `aerobat` command line: one module per subcommand, each with `Args` and `run`.

pub mod bench;
pub mod codegen;
pub mod dynamics;
pub mod generate;
mod hybrid_study;
pub mod observe;
pub mod predict;
pub mod reproduce;
pub mod train;

/// Result of a subcommand; the error is printed by `main` and the process exits non-zero.
pub type CliResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// The estimator's settings, shared by `observe`, `train` and `reproduce`
/// ([`crate::estimate::Options`]). The defaults are the offline processing of a recorded log.
#[derive(clap::Args, Debug, Clone)]
pub struct EstimateArgs {
    /// Observer gain K (rad/s), the same on every channel.
    #[arg(long, default_value_t = crate::estimate::DEFAULT_OFFLINE_GAIN)]
    pub gain: f64,
    /// Joint velocities: `zero-phase` (re-estimated from the logged angles) or `log` (the
    /// log's qd_* columns as recorded).
    #[arg(long, default_value = "zero-phase", value_parser = ["zero-phase", "log"])]
    pub velocity: String,
    /// Half-width (s) of the zero-phase velocity window.
    #[arg(long, default_value_t = crate::sensors::DEFAULT_ZERO_PHASE_HALF_WINDOW_S)]
    pub velocity_window: f64,
    /// Residual filtering: `zero-phase` (forward and backward) or `causal` (the real-time
    /// observer).
    #[arg(long, default_value = "zero-phase", value_parser = ["zero-phase", "causal"])]
    pub smoothing: String,
}

impl Default for EstimateArgs {
    /// The same defaults as the flags: offline processing at the offline gain.
    fn default() -> Self {
        EstimateArgs {
            gain: crate::estimate::DEFAULT_OFFLINE_GAIN,
            velocity: "zero-phase".into(),
            velocity_window: crate::sensors::DEFAULT_ZERO_PHASE_HALF_WINDOW_S,
            smoothing: "zero-phase".into(),
        }
    }
}

impl EstimateArgs {
    /// The options these flags select; the gain and window must be positive.
    pub fn options(&self) -> Result<crate::estimate::Options, String> {
        use crate::estimate::{Options, Smoothing, Velocity};
        if !(self.gain.is_finite() && self.gain > 0.0) {
            return Err(format!("--gain must be positive, got {}", self.gain));
        }
        let velocity = match self.velocity.as_str() {
            "log" => Velocity::Log,
            _ => {
                if !(self.velocity_window.is_finite() && self.velocity_window > 0.0) {
                    return Err(format!(
                        "--velocity-window must be positive, got {}",
                        self.velocity_window
                    ));
                }
                Velocity::ZeroPhase {
                    half_window_s: self.velocity_window,
                }
            }
        };
        let smoothing = match self.smoothing.as_str() {
            "causal" => Smoothing::Causal,
            _ => Smoothing::ZeroPhase,
        };
        Ok(Options {
            gain: self.gain,
            velocity,
            smoothing,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::EstimateArgs;
    use crate::estimate::{Options, Smoothing, Velocity};
    use clap::Parser;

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
