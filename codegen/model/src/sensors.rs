//! The model's `sensors` section: the settings of the synthetic load cell and encoders. Every
//! field is optional; the simulator supplies the defaults (`sim::sensors`).
//!
//! ```json
//! "sensors": {
//!   "description": "free text",
//!   "seed": 1,
//!   "noise_free": false,
//!   "load_cell": {"force_noise_n": 0.003, "torque_noise_nm": 1.5e-5,
//!                 "force_bias_n": [0, 0, 0], "torque_bias_nm": [0, 0, 0]},
//!   "encoder": {"counts_per_rev": 16384, "velocity_bandwidth_hz": 40,
//!               "velocity": "tracking", "zero_phase_half_window_s": 0.007}
//! }
//! ```
//!
//! `seed` and `counts_per_rev` are non-negative integers (0 counts: exact angles); noise
//! levels ≥ 0; `velocity_bandwidth_hz` and `zero_phase_half_window_s` > 0; the window is only
//! allowed with `"velocity": "zero_phase"`.

use crate::ModelError;
use crate::file::Obj;
use serde::Deserialize;

/// The validated `sensors` section (absent fields stay `None`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Sensors {
    /// The free-text description, if any.
    pub description: Option<String>,
    /// Base seed of every random stream.
    pub seed: Option<u64>,
    /// Ideal sensors (no noise, no bias, exact angles and velocities).
    pub noise_free: bool,
    /// The load cell.
    pub load_cell: LoadCellSection,
    /// The joint encoders.
    pub encoder: EncoderSection,
}

/// `sensors.load_cell`.
#[derive(Clone, Debug, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadCellSection {
    /// Force noise standard deviation per axis (N), ≥ 0.
    #[serde(default)]
    pub force_noise_n: Option<f64>,
    /// Torque noise standard deviation per axis (N·m), ≥ 0.
    #[serde(default)]
    pub torque_noise_nm: Option<f64>,
    /// Constant force bias (N).
    #[serde(default)]
    pub force_bias_n: Option<[f64; 3]>,
    /// Constant torque bias (N·m).
    #[serde(default)]
    pub torque_bias_nm: Option<[f64; 3]>,
}

/// `sensors.encoder`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct EncoderSection {
    /// Resolution (counts per revolution; 0: exact).
    pub counts_per_rev: Option<u64>,
    /// Bandwidth of the online velocity estimator (Hz), > 0.
    pub velocity_bandwidth_hz: Option<f64>,
    /// How logged velocities are estimated.
    pub velocity: Option<Velocity>,
}

/// `sensors.encoder.velocity`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Velocity {
    /// `"tracking"`: online, causal.
    Tracking,
    /// `"zero_phase"`: offline, centred window of ± `half_window_s` (the simulator's default
    /// when `None`).
    ZeroPhase {
        /// `zero_phase_half_window_s` (s), > 0.
        half_window_s: Option<f64>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SensorsFile {
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default)]
    noise_free: Option<bool>,
    #[serde(default)]
    load_cell: Option<Obj<LoadCellSection>>,
    #[serde(default)]
    encoder: Option<Obj<EncoderFile>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EncoderFile {
    #[serde(default)]
    counts_per_rev: Option<u64>,
    #[serde(default)]
    velocity_bandwidth_hz: Option<f64>,
    #[serde(default)]
    velocity: Option<VelocityFile>,
    #[serde(default)]
    zero_phase_half_window_s: Option<f64>,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum VelocityFile {
    Tracking,
    ZeroPhase,
}

pub(crate) fn validate(s: SensorsFile, file: &str) -> Result<Sensors, ModelError> {
    let err = |field: &str, msg: String| ModelError::at(file, "sensors", field, msg);
    let lc = s.load_cell.map(|l| l.0).unwrap_or_default();
    for (field, x) in [
        ("load_cell.force_noise_n", lc.force_noise_n),
        ("load_cell.torque_noise_nm", lc.torque_noise_nm),
    ] {
        if let Some(x) = x
            && !(x >= 0.0 && x.is_finite())
        {
            return Err(err(field, format!("must be ≥ 0, got {x}")));
        }
    }
    let enc = s.encoder.map(|e| e.0).unwrap_or(EncoderFile {
        counts_per_rev: None,
        velocity_bandwidth_hz: None,
        velocity: None,
        zero_phase_half_window_s: None,
    });
    let positive = |field: &str, x: Option<f64>| -> Result<Option<f64>, ModelError> {
        match x {
            Some(v) if !(v > 0.0 && v.is_finite()) => {
                Err(err(field, format!("must be > 0, got {v}")))
            }
            other => Ok(other),
        }
    };
    let bandwidth = positive("encoder.velocity_bandwidth_hz", enc.velocity_bandwidth_hz)?;
    let window = positive(
        "encoder.zero_phase_half_window_s",
        enc.zero_phase_half_window_s,
    )?;
    let velocity = match enc.velocity {
        Some(VelocityFile::ZeroPhase) => Some(Velocity::ZeroPhase {
            half_window_s: window,
        }),
        other => {
            if window.is_some() {
                return Err(err(
                    "encoder.zero_phase_half_window_s",
                    "only used with \"velocity\": \"zero_phase\"".into(),
                ));
            }
            other.map(|_| Velocity::Tracking)
        }
    };
    Ok(Sensors {
        description: s.description,
        seed: s.seed,
        noise_free: s.noise_free.unwrap_or(false),
        load_cell: lc,
        encoder: EncoderSection {
            counts_per_rev: enc.counts_per_rev,
            velocity_bandwidth_hz: bandwidth,
            velocity,
        },
    })
}
