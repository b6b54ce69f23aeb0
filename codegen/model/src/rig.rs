//! The model's `rig` section: the synthetic rig's sample rate, duration, condition grid,
//! joint controller and scenario (observer/doc/DESIGN.md §6), and the bounds every run obeys.
//!
//! ```json
//! "rig": {
//!   "description": "free text",
//!   "sample_rate_hz": 7000, "seconds": 1.5,
//!   "grid": {"freq_hz": [2.5, 3], "wind_mps": [0.5, 1], "pitch_deg": [0, -10]},
//!   "controller": {"natural_freq_hz": 60, "damping": 1},
//!   "scenario": "nominal"
//! }
//! ```
//!
//! `sample_rate_hz` in (0, [`MAX_RATE_HZ`]]; `seconds` > 0 with at least
//! [`MIN_SAMPLES_PER_CONDITION`] and at most [`MAX_SAMPLES_PER_CONDITION`] samples; the grid's
//! lists are non-empty, finite, without repeated values, frequencies positive, and their
//! product has at most [`MAX_CONDITIONS`] conditions. `controller` is optional (default 60 Hz,
//! damping 1; both positive). `scenario` is optional (default `nominal`).

use crate::ModelError;
use crate::file::Obj;
use serde::{Deserialize, Serialize};

/// Most conditions in one grid.
pub const MAX_CONDITIONS: usize = 10_000;
/// Highest sample rate (Hz) of the simulated rig (`rig.sample_rate_hz`); the paper's is 7 kHz.
pub const MAX_RATE_HZ: f64 = 100_000.0;
/// Most samples in one simulated condition (seconds × rate): 10⁷ samples is about 24 minutes
/// at 7 kHz and a 6 GB log; raise it here to simulate longer.
pub const MAX_SAMPLES_PER_CONDITION: f64 = 1e7;
/// Fewest samples in one simulated condition: every command of the project needs two.
pub const MIN_SAMPLES_PER_CONDITION: f64 = 2.0;
/// Default natural frequency of the joint controller's error dynamics (Hz).
pub const DEFAULT_CONTROLLER_HZ: f64 = 60.0;
/// Default damping ratio of the joint controller's error dynamics.
pub const DEFAULT_CONTROLLER_DAMPING: f64 = 1.0;

/// A duration, rate or grid outside the bounds above.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RangeError {
    /// The sample rate is not in (0, [`MAX_RATE_HZ`]].
    #[error("sample rate {rate_hz} Hz: must be in (0, {MAX_RATE_HZ}] Hz (MAX_RATE_HZ)")]
    Rate {
        /// The rejected rate (Hz).
        rate_hz: f64,
    },
    /// More than [`MAX_SAMPLES_PER_CONDITION`] samples (or a non-finite duration).
    #[error(
        "{seconds} s at {rate_hz} Hz is {:e} samples per condition; at most \
         {MAX_SAMPLES_PER_CONDITION:e} (MAX_SAMPLES_PER_CONDITION), i.e. {:.0} s",
        seconds * rate_hz, MAX_SAMPLES_PER_CONDITION / rate_hz
    )]
    TooLong {
        /// Seconds per condition.
        seconds: f64,
        /// Sample rate (Hz).
        rate_hz: f64,
    },
    /// Fewer than [`MIN_SAMPLES_PER_CONDITION`] samples.
    #[error(
        "{seconds} s at {rate_hz} Hz gives fewer than {MIN_SAMPLES_PER_CONDITION} samples; \
         at least {:e} s",
        (MIN_SAMPLES_PER_CONDITION - 1.0) / rate_hz
    )]
    TooShort {
        /// Seconds per condition.
        seconds: f64,
        /// Sample rate (Hz).
        rate_hz: f64,
    },
    /// A grid with no condition or more than [`MAX_CONDITIONS`].
    #[error(
        "{conditions} conditions; a grid has 1 to {MAX_CONDITIONS} (raise MAX_CONDITIONS in \
         model::rig to allow more)"
    )]
    Conditions {
        /// The number of conditions.
        conditions: usize,
    },
}

/// Checks a duration and rate pair against the bounds above.
pub fn check_duration(seconds: f64, rate_hz: f64) -> Result<(), RangeError> {
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= MAX_RATE_HZ) {
        return Err(RangeError::Rate { rate_hz });
    }
    let samples = seconds * rate_hz;
    if !(seconds.is_finite() && samples <= MAX_SAMPLES_PER_CONDITION) {
        return Err(RangeError::TooLong { seconds, rate_hz });
    }
    if samples + 1.0 < MIN_SAMPLES_PER_CONDITION {
        return Err(RangeError::TooShort { seconds, rate_hz });
    }
    Ok(())
}

/// One condition of the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Condition {
    /// Flapping frequency (Hz).
    pub freq_hz: f64,
    /// Wind speed (m/s), air moving along −e1 of the world.
    pub wind_mps: f64,
    /// Pitch (degrees): R_B = R_y(pitch) on the rig.
    pub pitch_deg: f64,
}

/// The condition grid: every combination of the three lists (`rig.grid` in the file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Flapping frequencies (Hz).
    pub freq_hz: Vec<f64>,
    /// Wind speeds (m/s).
    pub wind_mps: Vec<f64>,
    /// Pitch angles (degrees).
    pub pitch_deg: Vec<f64>,
}

/// A rejected `--grid` override (`f=2.5,3:wind=0.5,1:pitch=0,-10`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    /// A part that is not `KEY=v1,v2,…`.
    #[error("--grid: '{0}' is not KEY=v1,v2,…")]
    Syntax(String),
    /// A key other than f, wind or pitch.
    #[error("--grid: unknown key '{0}' (expected f, wind or pitch)")]
    UnknownKey(String),
    /// A key given twice.
    #[error("--grid: '{0}' is given twice; list all its values once, e.g. f=3,4")]
    Repeated(String),
    /// A value that is not a finite number.
    #[error("--grid: '{key}': '{value}' is not a finite number")]
    Number {
        /// The key.
        key: String,
        /// The text that is not a number.
        value: String,
    },
    /// A list with a value twice.
    #[error("--grid: '{0}' lists a value twice")]
    Duplicate(String),
    /// A frequency ≤ 0.
    #[error("--grid: frequencies must be positive")]
    Frequency,
    /// Too many or no conditions.
    #[error("--grid: {0}")]
    Size(RangeError),
}

impl Grid {
    /// All conditions, frequency-major then wind then pitch.
    pub fn conditions(&self) -> Vec<Condition> {
        let mut out = Vec::new();
        for &freq_hz in &self.freq_hz {
            for &wind_mps in &self.wind_mps {
                for &pitch_deg in &self.pitch_deg {
                    out.push(Condition {
                        freq_hz,
                        wind_mps,
                        pitch_deg,
                    });
                }
            }
        }
        out
    }

    /// Number of conditions (saturating, so a huge grid cannot overflow).
    pub fn len(&self) -> usize {
        self.freq_hz
            .len()
            .saturating_mul(self.wind_mps.len())
            .saturating_mul(self.pitch_deg.len())
    }

    /// Whether the grid has no condition.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Parses `f=2.5,3:wind=0.5,1:pitch=0,-10`; keys may be omitted (then taken from `base`),
    /// and `freq`/`freq_hz`, `wind`/`wind_mps`, `pitch`/`pitch_deg` are accepted.
    pub fn parse(spec: &str, base: &Grid) -> Result<Grid, GridError> {
        let mut g = base.clone();
        let mut seen: Vec<&str> = Vec::new();
        for part in spec.split(':').filter(|p| !p.trim().is_empty()) {
            let (key, vals) = part
                .split_once('=')
                .ok_or_else(|| GridError::Syntax(part.to_string()))?;
            let canonical = match key.trim() {
                "f" | "freq" | "freq_hz" => "f",
                "wind" | "wind_mps" => "wind",
                "pitch" | "pitch_deg" => "pitch",
                other => return Err(GridError::UnknownKey(other.to_string())),
            };
            if seen.contains(&canonical) {
                return Err(GridError::Repeated(canonical.to_string()));
            }
            seen.push(canonical);
            let list: Vec<f64> = vals
                .split(',')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| GridError::Number {
                            key: key.to_string(),
                            value: v.to_string(),
                        })
                })
                .collect::<Result<_, _>>()?;
            if has_repeats(&list) {
                return Err(GridError::Duplicate(key.to_string()));
            }
            match canonical {
                "f" => {
                    if list.iter().any(|&f| f <= 0.0) {
                        return Err(GridError::Frequency);
                    }
                    g.freq_hz = list
                }
                "wind" => g.wind_mps = list,
                _ => g.pitch_deg = list,
            }
        }
        g.check().map_err(GridError::Size)?;
        Ok(g)
    }

    /// Checks the size of the grid: at least one and at most [`MAX_CONDITIONS`] conditions.
    pub fn check(&self) -> Result<(), RangeError> {
        let n = self.len();
        if n == 0 || n > MAX_CONDITIONS {
            return Err(RangeError::Conditions { conditions: n });
        }
        Ok(())
    }
}

fn has_repeats(list: &[f64]) -> bool {
    let mut sorted = list.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.windows(2).any(|w| w[0] == w[1])
}

/// The joint controller of the rig: computed torque + PD whose error dynamics have this natural
/// frequency and damping.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Natural frequency (Hz), positive.
    pub natural_freq_hz: f64,
    /// Damping ratio, positive.
    pub damping: f64,
}

impl Default for Controller {
    fn default() -> Self {
        Controller {
            natural_freq_hz: DEFAULT_CONTROLLER_HZ,
            damping: DEFAULT_CONTROLLER_DAMPING,
        }
    }
}

/// The scenario a model may select in `rig.scenario` (the simulator gives each its parameters).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScenarioName {
    /// The nominal rig.
    Nominal,
    /// A gust.
    Gust,
    /// One wing's plates lose area.
    #[serde(alias = "damaged_wing")]
    DamagedWing,
    /// A point mass on one wing.
    #[serde(alias = "wing_mass")]
    WingMass,
}

/// The validated `rig` section.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// The free-text description, if any.
    pub description: Option<String>,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Default duration per condition (s).
    pub seconds: f64,
    /// Default grid.
    pub grid: Grid,
    /// Joint controller (the default when the file has none).
    pub controller: Controller,
    /// Scenario, if the file selects one.
    pub scenario: Option<ScenarioName>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RigFile {
    #[serde(default)]
    description: Option<String>,
    sample_rate_hz: f64,
    seconds: f64,
    grid: Obj<Grid>,
    #[serde(default)]
    controller: Option<Obj<Controller>>,
    #[serde(default)]
    scenario: Option<ScenarioName>,
}

pub(crate) fn validate(r: RigFile, file: &str) -> Result<Rig, ModelError> {
    let grid = r.grid.0;
    let err = |field: &str, msg: String| ModelError::at(file, "rig", field, msg);
    for (field, x) in [("sample_rate_hz", r.sample_rate_hz), ("seconds", r.seconds)] {
        if !(x > 0.0 && x.is_finite()) {
            return Err(err(field, format!("must be a positive number, got {x}")));
        }
    }
    check_duration(r.seconds, r.sample_rate_hz)
        .map_err(|e| err("seconds", format!("with 'sample_rate_hz': {e}")))?;
    for (key, list) in [
        ("freq_hz", &grid.freq_hz),
        ("wind_mps", &grid.wind_mps),
        ("pitch_deg", &grid.pitch_deg),
    ] {
        let field = format!("grid.{key}");
        if list.is_empty() {
            return Err(err(&field, "must list at least one value".into()));
        }
        if let Some(x) = list.iter().find(|x| !x.is_finite()) {
            return Err(err(&field, format!("entries must be finite, got {x}")));
        }
        if has_repeats(list) {
            return Err(err(&field, "lists a value twice".into()));
        }
    }
    if let Some(f) = grid.freq_hz.iter().find(|&&f| f <= 0.0) {
        return Err(err(
            "grid.freq_hz",
            format!("frequencies must be positive, got {f}"),
        ));
    }
    grid.check().map_err(|e| err("grid", e.to_string()))?;
    let controller = r.controller.map(|c| c.0).unwrap_or_default();
    for (field, x) in [
        ("controller.natural_freq_hz", controller.natural_freq_hz),
        ("controller.damping", controller.damping),
    ] {
        if !(x > 0.0 && x.is_finite()) {
            return Err(err(field, format!("must be a positive number, got {x}")));
        }
    }
    Ok(Rig {
        description: r.description,
        sample_rate_hz: r.sample_rate_hz,
        seconds: r.seconds,
        grid,
        controller,
        scenario: r.scenario,
    })
}
