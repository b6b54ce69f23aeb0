//! Input features of the regression, computed from a log's columns (observer/doc/DESIGN.md §7).

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::Error;
use model::Model;
use observer::log::Log;

/// Which inputs the network sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FeatureSet {
    /// The paper's five: left and right plunge angle, frequency, pitch, wind.
    Paper,
    /// Crank phase φ = 2π f t as sin φ, cos φ, sin 2φ, cos 2φ, plus frequency, pitch, wind.
    Phase,
}

const PAPER: [&str; 5] = ["q_p_L", "q_p_R", "freq_hz", "pitch_deg", "wind_mps"];
const PHASE: [&str; 7] = [
    "sin_phi",
    "cos_phi",
    "sin_2phi",
    "cos_2phi",
    "freq_hz",
    "pitch_deg",
    "wind_mps",
];

impl FeatureSet {
    /// Both sets, in report order.
    pub const ALL: [FeatureSet; 2] = [FeatureSet::Paper, FeatureSet::Phase];

    /// The name used on the command line and in model files.
    pub fn name(self) -> &'static str {
        match self {
            FeatureSet::Paper => "paper",
            FeatureSet::Phase => "phase",
        }
    }

    /// Names of the inputs, in network order, for a model whose stroke coordinates are
    /// Aerobat's `p_L` and `p_R` (the default model); [`input_names`] gives them for any model.
    /// `paper` names are log columns; the `phase` set's first four are derived from `t` and
    /// `freq_hz`.
    pub fn inputs(self) -> &'static [&'static str] {
        match self {
            FeatureSet::Paper => &PAPER,
            FeatureSet::Phase => &PHASE,
        }
    }

    /// [`FeatureSet::inputs`] as owned names (the default model's).
    pub fn default_inputs(self) -> Vec<String> {
        self.inputs().iter().map(|s| s.to_string()).collect()
    }

    /// Number of inputs.
    pub fn len(self) -> usize {
        self.inputs().len()
    }

    /// Always false: every set has inputs (here for clippy's `len_without_is_empty`).
    pub fn is_empty(self) -> bool {
        false
    }

    /// Log columns the set reads, for the default model (see [`FeatureSet::inputs`]).
    pub fn required_columns(self) -> &'static [&'static str] {
        match self {
            FeatureSet::Paper => &PAPER,
            FeatureSet::Phase => &["t", "freq_hz", "pitch_deg", "wind_mps"],
        }
    }
}

impl fmt::Display for FeatureSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for FeatureSet {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "paper" => Ok(FeatureSet::Paper),
            "phase" => Ok(FeatureSet::Phase),
            _ => Err(Error::new(format!(
                "unknown feature set '{s}' (expected 'paper' or 'phase')"
            ))),
        }
    }
}

/// Feature rows of one log: `rows × set.len()`, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Features {
    /// The set these rows follow.
    pub set: FeatureSet,
    /// Row-major values.
    pub data: Vec<f64>,
}

impl Features {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len() / self.set.len()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.set.len();
        &self.data[i * n..(i + 1) * n]
    }
}

/// `[sin φ, cos φ, sin 2φ, cos 2φ]` of the crank phase φ = 2π f t (observer/doc/DESIGN.md §6:
/// the log's time origin is the gait's phase origin).
pub fn phase_harmonics(freq_hz: f64, t: f64) -> [f64; 4] {
    let (s1, c1) = (TAU * freq_hz * t).sin_cos();
    // Double-angle identities: exact harmonics without a second sin_cos.
    [s1, c1, 2.0 * s1 * c1, c1 * c1 - s1 * s1]
}

/// Writes the features of one sample into `out` (`set.len()` values) from the raw values;
/// allocation-free, for streaming use. `q_p` = (left, right) plunge angle in rad, `t` in s.
pub fn feature_row(
    set: FeatureSet,
    q_p: (f64, f64),
    t: f64,
    freq_hz: f64,
    pitch_deg: f64,
    wind_mps: f64,
    out: &mut [f64],
) {
    match set {
        FeatureSet::Paper => {
            out[..5].copy_from_slice(&[q_p.0, q_p.1, freq_hz, pitch_deg, wind_mps]);
        }
        FeatureSet::Phase => {
            let [s1, c1, s2, c2] = phase_harmonics(freq_hz, t);
            out[..7].copy_from_slice(&[s1, c1, s2, c2, freq_hz, pitch_deg, wind_mps]);
        }
    }
}

/// The two stroke coordinates (left, right) of a model: the paper's plunge angles, read
/// from the model description. The left one is the gait's stroke coordinate
/// (`gait.stroke_coordinate`, which defines the downstroke); the right one is the coordinate
/// at the same place in the other wing's chain (the wings found as the observer's joints-only
/// fit finds them: every aero-carrying body with no aero-carrying descendant). For Aerobat
/// these are `p_L` and `p_R`.
pub fn stroke_coordinates(model: &Model) -> Result<[String; 2], Error> {
    let fail = |why: String| {
        Error::new(format!(
            "features 'paper' of model '{}': {why}; use --features phase",
            model.name
        ))
    };
    let gait = sim::gait::Gait::from_model(model).map_err(|e| fail(e.to_string()))?;
    let stroke = gait.stroke_coordinate();
    let layout = observer::estimate::CopFit::new(model)
        .map_err(|e| fail(e.to_string()))?
        .side_layout();
    if layout.len() != 2 {
        return Err(fail(format!(
            "the paper's features need two wings, the model has {}",
            layout.len()
        )));
    }
    let (side, place) = layout
        .iter()
        .enumerate()
        .find_map(|(s, (coords, _))| coords.iter().position(|&c| c == stroke).map(|p| (s, p)))
        .ok_or_else(|| {
            fail(format!(
                "the stroke coordinate '{}' moves no wing",
                model.coordinates[stroke]
            ))
        })?;
    let other =
        layout[1 - side].0.get(place).copied().ok_or_else(|| {
            fail("the two wings have different numbers of coordinates".to_string())
        })?;
    let (l, r) = if side == 0 {
        (stroke, other)
    } else {
        (other, stroke)
    };
    Ok([model.coordinates[l].clone(), model.coordinates[r].clone()])
}

/// Names of the inputs of `set` for `model`, in network order (see [`FeatureSet::inputs`]):
/// the `paper` set's first two are the `q_` columns of its [`stroke_coordinates`].
pub fn input_names(set: FeatureSet, model: &Model) -> Result<Vec<String>, Error> {
    let mut names: Vec<String> = set.inputs().iter().map(|s| s.to_string()).collect();
    if set == FeatureSet::Paper {
        let [l, r] = stroke_coordinates(model)?;
        names[0] = observer::log::q_column(&l);
        names[1] = observer::log::q_column(&r);
    }
    Ok(names)
}

/// Checks input names against their set: the `phase` set's are fixed; the `paper` set's are
/// two `q_` columns and the three conditions.
pub fn check_inputs(set: FeatureSet, inputs: &[String]) -> Result<(), Error> {
    let expected = set.inputs();
    let ok = inputs.len() == expected.len()
        && inputs.iter().zip(expected).enumerate().all(|(i, (a, b))| {
            if set == FeatureSet::Paper && i < 2 {
                a.strip_prefix("q_").is_some_and(|c| !c.is_empty())
            } else {
                a == b
            }
        });
    if ok {
        Ok(())
    } else {
        Err(Error::new(format!(
            "inputs {inputs:?} do not fit feature set '{set}' (expected {})",
            if set == FeatureSet::Paper {
                "[q_LEFT, q_RIGHT, freq_hz, pitch_deg, wind_mps]".to_string()
            } else {
                format!("{expected:?}")
            }
        )))
    }
}

/// The features of every sample of `log` for `model` ([`input_names`]). Fails naming the
/// missing column.
pub fn features_from_log(log: &Log, set: FeatureSet, model: &Model) -> Result<Features, Error> {
    features_from_columns(log, set, &input_names(set, model)?)
}

/// The features of every sample of `log`, with the input names `inputs` ([`check_inputs`]):
/// a trained network's own ([`crate::Trained::inputs`]). Fails naming the missing column.
pub fn features_from_columns(
    log: &Log,
    set: FeatureSet,
    inputs: &[String],
) -> Result<Features, Error> {
    check_inputs(set, inputs)?;
    let col = |name: &str| {
        log.require(name)
            .map_err(|e| Error::new(format!("features '{set}': {e}")))
    };
    let f = col("freq_hz")?;
    let pitch = col("pitch_deg")?;
    let wind = col("wind_mps")?;
    let n = log.len();
    let mut data = vec![0.0; n * set.len()];
    match set {
        FeatureSet::Paper => {
            let (l, r) = (col(&inputs[0])?, col(&inputs[1])?);
            for (i, out) in data.chunks_exact_mut(set.len()).enumerate() {
                feature_row(set, (l[i], r[i]), 0.0, f[i], pitch[i], wind[i], out);
            }
        }
        FeatureSet::Phase => {
            let t = col("t")?;
            for (i, out) in data.chunks_exact_mut(set.len()).enumerate() {
                feature_row(set, (0.0, 0.0), t[i], f[i], pitch[i], wind[i], out);
            }
        }
    }
    Ok(Features { set, data })
}
