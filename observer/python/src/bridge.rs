//! Every use of the `observer` crate's API, in one place (no Python here).
//!
//! The Python layer passes plain Rust values in (paths, named columns, settings) and gets
//! plain values and messages back, so that when `observer` is split into layered crates
//! (the log reader and the estimator staying in `observer`, the MLP moving to `learn`), only
//! the `use` lines below change. Each function does what the matching CLI command does, with
//! the same reader, the same validation and the same error messages.

use learn::Trained;
use observer::estimate::{Mode, Options, Smoothing, Velocity, estimate_log};
use observer::log::{Log, required_columns};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Named columns, in order.
pub type Columns = Vec<(String, Vec<f64>)>;

/// Why a call failed.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// A file that does not exist (Python: `FileNotFoundError`).
    NotFound(String),
    /// Anything else: bad content, bad settings, bad columns (Python: `ValueError`).
    Invalid(String),
}

impl Error {
    /// The message.
    pub fn message(&self) -> &str {
        match self {
            Error::NotFound(m) | Error::Invalid(m) => m,
        }
    }
}

fn invalid(e: impl std::fmt::Display) -> Error {
    Error::Invalid(e.to_string())
}

/// A log given by path (read with the CLI's reader) or as columns built in memory.
#[derive(Clone, Debug)]
pub enum Source {
    /// A CSV file.
    Path(PathBuf),
    /// Named columns (validated as the reader validates a file: finite values, equal lengths,
    /// unique names, `t` strictly increasing).
    Columns(Columns),
}

impl Source {
    fn describe(&self) -> String {
        match self {
            Source::Path(p) => p.display().to_string(),
            Source::Columns(_) => "<memory>".into(),
        }
    }
}

fn exists(path: &Path) -> Result<(), Error> {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            Err(Error::NotFound(format!("{}: no such file", path.display())))
        }
        _ => Ok(()),
    }
}

fn columns_of(log: &Log) -> Columns {
    log.columns()
        .iter()
        .map(|c| {
            (
                c.clone(),
                log.column(c).map(<[f64]>::to_vec).unwrap_or_default(),
            )
        })
        .collect()
}

/// Opens a log: a file with `required` columns validated strictly (the other columns kept
/// when numeric, as `Log::read_with` does), or in-memory columns.
fn open(source: Source, required: Option<&[String]>) -> Result<Log, Error> {
    match source {
        Source::Path(p) => {
            exists(&p)?;
            match required {
                Some(r) => Log::read_with(&p, r),
                None => Log::read(&p),
            }
            .map_err(invalid)
        }
        Source::Columns(c) => Log::from_columns(c).map_err(invalid),
    }
}

/// `aerobat`'s strict log reader (`Log::read`, as `predict` uses): every column, in file
/// order.
pub fn read_log(path: &Path) -> Result<Columns, Error> {
    Ok(columns_of(&open(Source::Path(path.to_path_buf()), None)?))
}

/// The estimator settings of `observe` (the CLI's flags `--gain`, `--velocity`,
/// `--velocity-window`, `--smoothing`).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Estimation mode: `free`, `loadcell` or `joints`.
    pub mode: String,
    /// Observer gain K (rad/s).
    pub gain: f64,
    /// `zero-phase` or `log`.
    pub velocity: String,
    /// Half-width (s) of the zero-phase velocity window.
    pub velocity_window: f64,
    /// `zero-phase` or `causal`.
    pub smoothing: String,
}

fn options(s: &Settings) -> Result<(Mode, Options), Error> {
    let mode: Mode = s.mode.parse().map_err(invalid)?;
    if !(s.gain.is_finite() && s.gain > 0.0) {
        return Err(invalid(format!("gain must be positive, got {}", s.gain)));
    }
    let velocity = match s.velocity.as_str() {
        "log" => Velocity::Log,
        "zero-phase" => {
            if !(s.velocity_window.is_finite() && s.velocity_window > 0.0) {
                return Err(invalid(format!(
                    "velocity_window must be positive, got {}",
                    s.velocity_window
                )));
            }
            Velocity::ZeroPhase {
                half_window_s: s.velocity_window,
            }
        }
        other => {
            return Err(invalid(format!(
                "unknown velocity '{other}' (expected zero-phase or log)"
            )));
        }
    };
    let smoothing = match s.smoothing.as_str() {
        "zero-phase" => Smoothing::ZeroPhase,
        "causal" => Smoothing::Causal,
        other => {
            return Err(invalid(format!(
                "unknown smoothing '{other}' (expected zero-phase or causal)"
            )));
        }
    };
    Ok((
        mode,
        Options {
            gain: s.gain,
            velocity,
            smoothing,
            centre: observer::estimate::CentreOfPressure::default(),
        },
    ))
}

/// `aerobat observe`: the momentum observer over a log of the Aerobat. Returns the columns
/// the CLI writes: `t, fx, fy, fz` and, except in `joints` mode, `tx, ty, tz`.
pub fn observe(source: Source, settings: &Settings) -> Result<Columns, Error> {
    let (mode, opts) = options(settings)?;
    let name = source.describe();
    let required = required_columns(
        &generated::aerobat::COORDINATES,
        true,
        mode == Mode::LoadCell,
    );
    let log = open(source, Some(&required))?;
    let aerobat = observer::aerobat_model().map_err(invalid)?;
    let est =
        estimate_log(&aerobat, &log, mode, &opts).map_err(|e| invalid(format!("{name}: {e}")))?;
    // The CLI's output table, which rejects non-finite values: so does this.
    let out = est
        .to_log(mode)
        .map_err(|e| invalid(format!("{name}: {e}")))?;
    Ok(columns_of(&out))
}

/// A trained MLP (`aerobat train`'s output file).
pub struct Regressor {
    /// Single-sample inference needs scratch space, hence the lock (calls from several Python
    /// threads take turns).
    model: Mutex<Trained>,
    features: String,
    inputs: Vec<String>,
    columns: Vec<String>,
}

impl Regressor {
    /// Loads a model file, validating it as `aerobat predict` does.
    pub fn load(path: &Path) -> Result<Self, Error> {
        exists(path)?;
        let model = Trained::load(path).map_err(invalid)?;
        let set = model.features;
        Ok(Regressor {
            features: set.to_string(),
            inputs: set.inputs().iter().map(|s| s.to_string()).collect(),
            columns: set
                .required_columns()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            model: Mutex::new(model),
        })
    }

    /// The feature set's name (`paper` or `phase`).
    pub fn features(&self) -> &str {
        &self.features
    }

    /// The network's inputs, in order.
    pub fn inputs(&self) -> &[String] {
        &self.inputs
    }

    /// The log columns the features are computed from.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// `aerobat predict`: `t, fx, fy, fz` for every sample, through the same single-sample
    /// path (so the numbers equal the CLI's file bit for bit).
    pub fn predict(&self, source: Source) -> Result<Columns, Error> {
        let name = source.describe();
        let log = open(source, None)?;
        let mut model = self
            .model
            .lock()
            .map_err(|_| invalid("the model's lock is poisoned (an earlier call panicked)"))?;
        let feats = model
            .features_of(&log)
            .map_err(|e| invalid(format!("{name}: {e}")))?;
        let t = log.require("t").map_err(invalid)?.to_vec();
        let n = feats.rows();
        let mut cols = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let mut f = [0.0; 3];
        for i in 0..n {
            model.predict(feats.row(i), &mut f);
            for (col, x) in cols.iter_mut().zip(f) {
                col[i] = x;
            }
        }
        let [fx, fy, fz] = cols;
        Ok(vec![
            ("t".into(), t),
            ("fx".into(), fx),
            ("fy".into(), fy),
            ("fz".into(), fz),
        ])
    }
}
