//! Synthetic experiments: one simulated condition → one log (DESIGN §6), and the whole grid →
//! a directory of logs plus `manifest.json`.

use super::scenario::Scenario;
use super::{Condition, RigKind, SimError, SimOptions, Simulator, SineGait};
use crate::log::{Log, TRUTH_COLUMNS, required_columns};
use crate::sensors::{JointEncoders, SensorConfig, rng};
use codegen::model::Model;
use generated::{Dynamics, FloatingConfig};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Boxed error of the grid functions.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// The embedded Aerobat model (the file the compiled dynamics were generated from).
pub const AEROBAT_JSON: &str = include_str!("../../../models/aerobat.json");

/// Parses the embedded Aerobat model.
pub fn aerobat_model() -> Result<Model, BoxError> {
    Ok(codegen::model::parse(AEROBAT_JSON, "models/aerobat.json")?)
}

/// The condition grid: every combination of the three lists.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Flapping frequencies (Hz).
    pub freq_hz: Vec<f64>,
    /// Wind speeds (m/s).
    pub wind_mps: Vec<f64>,
    /// Pitch angles (degrees).
    pub pitch_deg: Vec<f64>,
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

    /// Parses `f=2.5,3:wind=0.5,1:pitch=0,-10`; keys may be omitted (then taken from `base`),
    /// and `freq`/`freq_hz`, `wind`/`wind_mps`, `pitch`/`pitch_deg` are accepted.
    pub fn parse(spec: &str, base: &Grid) -> Result<Grid, String> {
        let mut g = base.clone();
        for part in spec.split(':').filter(|p| !p.trim().is_empty()) {
            let (key, vals) = part
                .split_once('=')
                .ok_or_else(|| format!("--grid: '{part}' is not KEY=v1,v2,…"))?;
            let list: Vec<f64> = vals
                .split(',')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| format!("--grid: '{key}': '{v}' is not a finite number"))
                })
                .collect::<Result<_, _>>()?;
            if list.is_empty() {
                return Err(format!("--grid: '{key}' has no values"));
            }
            match key.trim() {
                "f" | "freq" | "freq_hz" => {
                    if list.iter().any(|&f| f <= 0.0) {
                        return Err("--grid: frequencies must be positive".into());
                    }
                    g.freq_hz = list
                }
                "wind" | "wind_mps" => g.wind_mps = list,
                "pitch" | "pitch_deg" => g.pitch_deg = list,
                other => {
                    return Err(format!(
                        "--grid: unknown key '{other}' (expected f, wind or pitch)"
                    ));
                }
            }
        }
        Ok(g)
    }
}

/// The model's `rig` section.
#[derive(Clone, Debug, PartialEq)]
pub struct RigConfig {
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Default duration per condition (s).
    pub seconds: f64,
    /// Default grid.
    pub grid: Grid,
    /// Joint controller bandwidth (Hz) and damping.
    pub controller: (f64, f64),
}

impl RigConfig {
    /// Reads `rig` (fields sample_rate_hz, seconds, grid.{freq_hz,wind_mps,pitch_deg}, and
    /// optionally controller.{natural_freq_hz,damping}); errors name the field.
    pub fn from_model(model: &Model) -> Result<Self, String> {
        let rig = model
            .extra
            .get("rig")
            .ok_or_else(|| format!("model '{}': no 'rig' section", model.name))?;
        let num = |v: Option<&Value>, f: &str| -> Result<f64, String> {
            v.and_then(Value::as_f64)
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| format!("rig: field '{f}' must be a positive number"))
        };
        let list = |f: &str| -> Result<Vec<f64>, String> {
            let a = rig
                .get("grid")
                .and_then(|g| g.get(f))
                .and_then(Value::as_array)
                .ok_or_else(|| format!("rig: field 'grid.{f}' must be an array of numbers"))?;
            a.iter()
                .map(|x| {
                    x.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                        format!("rig: field 'grid.{f}': entries must be finite numbers")
                    })
                })
                .collect()
        };
        let controller = match rig.get("controller") {
            None => (60.0, 1.0),
            Some(c) => (
                num(c.get("natural_freq_hz"), "controller.natural_freq_hz")?,
                num(c.get("damping"), "controller.damping")?,
            ),
        };
        Ok(RigConfig {
            sample_rate_hz: num(rig.get("sample_rate_hz"), "sample_rate_hz")?,
            seconds: num(rig.get("seconds"), "seconds")?,
            grid: Grid {
                freq_hz: list("freq_hz")?,
                wind_mps: list("wind_mps")?,
                pitch_deg: list("pitch_deg")?,
            },
            controller,
        })
    }
}

/// Columns of a synthetic log: the required columns of DESIGN §6 (with `lc_*` on the
/// tethered rig) followed by the truth columns.
pub fn log_columns(model: &Model, rig: RigKind) -> Vec<String> {
    let coords: Vec<&str> = model.coordinates.iter().map(String::as_str).collect();
    let mut cols = required_columns(&coords, true, rig == RigKind::Tethered);
    cols.extend(TRUTH_COLUMNS.iter().map(|s| s.to_string()));
    cols
}

/// Simulates one condition and returns its log, with sensor models applied: load-cell noise
/// and bias, encoder quantization and the encoder velocity estimate. The base state (clamped
/// on the rig; from motion capture in free flight) and the motor commands are logged exactly.
/// `stream` selects the random stream (the condition index), so that runs are reproducible in
/// any order.
pub fn simulate_log<D, const NJ: usize, const NV: usize>(
    model: &Model,
    cond: &Condition,
    opts: &SimOptions,
    sensors: &SensorConfig,
    stream: u64,
) -> Result<Log, BoxError>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    simulate_scenario_log::<D, NJ, NV>(model, cond, opts, sensors, stream, &Scenario::Nominal)
}

/// [`simulate_log`] in an off-grid [`Scenario`]: the simulator runs the scenario's model and
/// physics; the log's columns (and its `wind_mps`, the nominal wind) are as on the nominal rig.
pub fn simulate_scenario_log<D, const NJ: usize, const NV: usize>(
    model: &Model,
    cond: &Condition,
    opts: &SimOptions,
    sensors: &SensorConfig,
    stream: u64,
    scenario: &Scenario,
) -> Result<Log, BoxError>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    let mut sim = Simulator::<D, NJ, NV>::new(&scenario.apply_to_model(model)?)?;
    sim.set_scenario(scenario.physics(model)?);
    let gait = SineGait::from_model(model, cond.freq_hz).map_err(SimError)?;
    let cols = log_columns(model, opts.rig);
    let mut log = Log::new(cols);
    let mut rng = rng(sensors.seed, stream);
    let mut enc = JointEncoders::new(&sensors.encoder, NJ, opts.rate_hz);
    let mut started = false;
    let mut row = Vec::with_capacity(log.columns().len());
    let (mut qm, mut qdm) = ([0.0; NJ], [0.0; NJ]);
    let mut push_err = None;
    sim.run(cond, opts, &gait, |s| {
        if push_err.is_some() {
            return;
        }
        let st = &s.state;
        let th = st.q.joints.as_slice();
        let thd = &st.v.as_slice()[6..];
        if !started {
            enc.init(th, thd);
            started = true;
        }
        enc.measure(th, thd, &mut qm, &mut qdm);
        row.clear();
        row.extend_from_slice(&[s.t, cond.freq_hz, cond.wind_mps, cond.pitch_deg]);
        // r00 … r22 row-major.
        for i in 0..3 {
            for j in 0..3 {
                row.push(st.q.rotation[(i, j)]);
            }
        }
        row.extend(st.q.position.iter());
        row.extend(st.v.iter().take(6));
        row.extend_from_slice(&qm);
        row.extend_from_slice(&qdm);
        row.extend(s.tau_motor.iter());
        if opts.rig == RigKind::Tethered {
            row.extend_from_slice(&sensors.load_cell.measure(&mut rng, s.load_cell));
        }
        row.extend(s.aero.force.iter());
        row.extend(s.aero.torque.iter());
        if let Err(e) = log.push_row(&row) {
            push_err = Some(e);
        }
    })?;
    if let Some(e) = push_err {
        return Err(e.into());
    }
    // A recorded log may have its velocities re-estimated offline (`encoder.velocity`).
    sensors
        .encoder
        .apply_offline_velocity(&mut log, &model.coordinates, opts.rate_hz)?;
    Ok(log)
}

/// Settings of [`generate_grid`].
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateOptions {
    /// Output directory (created if missing).
    pub out_dir: PathBuf,
    /// The conditions.
    pub grid: Grid,
    /// Seconds per condition.
    pub seconds: f64,
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Base seed of the sensor noise (condition i uses stream i).
    pub seed: u64,
    /// Ideal sensors.
    pub noise_free: bool,
    /// Tethered rig (the default) or free flight.
    pub rig: RigKind,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Off-grid scenario (default: the model's `rig.scenario`, else nominal).
    pub scenario: Scenario,
    /// An explicit list of conditions to simulate instead of the grid's product.
    pub conditions: Option<Vec<Condition>>,
}

impl GenerateOptions {
    /// The defaults of a model: its `rig` grid, duration and rate, and its `sensors` seed.
    pub fn from_model(model: &Model, out_dir: PathBuf) -> Result<Self, BoxError> {
        let rig = RigConfig::from_model(model)?;
        let sensors = SensorConfig::from_model(model)?;
        Ok(GenerateOptions {
            out_dir,
            grid: rig.grid,
            seconds: rig.seconds,
            rate_hz: rig.sample_rate_hz,
            seed: sensors.seed,
            noise_free: false,
            rig: RigKind::Tethered,
            progress: true,
            scenario: Scenario::from_model(model)?,
            conditions: None,
        })
    }
}

/// One condition in `manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Condition index (0-based, frequency-major order), also its noise stream.
    pub id: usize,
    /// Log file name, relative to the manifest.
    pub file: String,
    /// Flapping frequency (Hz).
    pub freq_hz: f64,
    /// Wind speed (m/s).
    pub wind_mps: f64,
    /// Pitch (degrees).
    pub pitch_deg: f64,
    /// Base seed of the sensor noise.
    pub seed: u64,
    /// Number of samples (rows).
    pub samples: usize,
}

/// `manifest.json` of a generated directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Model name.
    pub model: String,
    /// `"tethered"` or `"free"`.
    pub rig: String,
    /// Sample rate (Hz).
    pub sample_rate_hz: f64,
    /// Seconds per condition.
    pub seconds: f64,
    /// Whether the sensors were ideal.
    pub noise_free: bool,
    /// The scenario ([`Scenario::name`]); `nominal` when absent.
    #[serde(default = "nominal_name")]
    pub scenario: String,
    /// The conditions, in id order.
    pub conditions: Vec<ManifestEntry>,
}

fn nominal_name() -> String {
    Scenario::Nominal.name().into()
}

impl Manifest {
    /// Reads a manifest file.
    pub fn read(path: &Path) -> Result<Manifest, BoxError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| {
            format!(
                "{}: line {}, column {}: {e}",
                path.display(),
                e.line(),
                e.column()
            )
            .into()
        })
    }
}

/// Simulates every condition of the grid with the compiled model `D`, in parallel (rayon),
/// writes `cond_NNN.csv` per condition and `manifest.json` into `opts.out_dir` (each file
/// atomically), and returns the manifest.
pub fn generate_grid_with<D, const NJ: usize, const NV: usize>(
    model: &Model,
    opts: &GenerateOptions,
) -> Result<Manifest, BoxError>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    let conds = opts
        .conditions
        .clone()
        .unwrap_or_else(|| opts.grid.conditions());
    if conds.is_empty() {
        return Err("the grid has no conditions".into());
    }
    let rig = RigConfig::from_model(model)?;
    let mut sensors = SensorConfig::from_model(model)?;
    if opts.noise_free {
        sensors = SensorConfig::noise_free();
    }
    sensors.seed = opts.seed;
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| format!("{}: cannot create directory: {e}", opts.out_dir.display()))?;
    let sim_opts = SimOptions {
        rig: opts.rig,
        rate_hz: opts.rate_hz,
        seconds: opts.seconds,
        aero: true,
        gains: super::ControllerGains::from_bandwidth(rig.controller.0, rig.controller.1),
        external: None,
    };
    let bar = if opts.progress {
        let b = ProgressBar::new(conds.len() as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "generate {bar:40} {pos}/{len} conditions [{elapsed_precise} < {eta_precise}]",
        ) {
            b.set_style(style);
        }
        b
    } else {
        ProgressBar::hidden()
    };
    let entries: Vec<ManifestEntry> = conds
        .par_iter()
        .enumerate()
        .map(|(id, c)| -> Result<ManifestEntry, BoxError> {
            let log = simulate_scenario_log::<D, NJ, NV>(
                model,
                c,
                &sim_opts,
                &sensors,
                id as u64,
                &opts.scenario,
            )
            .map_err(|e| format!("condition {id} ({c:?}): {e}"))?;
            let file = format!("cond_{id:03}.csv");
            let path = opts.out_dir.join(&file);
            log.write_atomic(&path)
                .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
            bar.inc(1);
            Ok(ManifestEntry {
                id,
                file,
                freq_hz: c.freq_hz,
                wind_mps: c.wind_mps,
                pitch_deg: c.pitch_deg,
                seed: opts.seed,
                samples: log.len(),
            })
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    let manifest = Manifest {
        model: model.name.clone(),
        rig: match opts.rig {
            RigKind::Tethered => "tethered".into(),
            RigKind::Free => "free".into(),
        },
        sample_rate_hz: opts.rate_hz,
        seconds: opts.seconds,
        noise_free: opts.noise_free,
        scenario: opts.scenario.name().into(),
        conditions: entries,
    };
    let path = opts.out_dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest)?;
    crate::log::write_atomic(&path, text.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok(manifest)
}

/// [`generate_grid_with`] for the Aerobat's compiled dynamics (`generated::aerobat`); `model`
/// must be the Aerobat model (e.g. [`aerobat_model`], or a file with the same dynamics and
/// other `gait`/`aero`/`rig`/`sensors` sections).
pub fn generate_grid(model: &Model, opts: &GenerateOptions) -> Result<Manifest, BoxError> {
    generate_grid_with::<generated::aerobat::Model, 8, 14>(model, opts)
}
