//! Synthetic experiments: one simulated condition → one log (observer/doc/DESIGN.md §6), and the whole grid →
//! a directory of logs plus `manifest.json`.

use super::scenario::Scenario;
use super::{Condition, Error, RigKind, SimOptions, Simulator, SineGait};
use crate::sensors::{JointEncoders, SensorConfig, rng};
use generated::{Dynamics, FloatingConfig};
use model::Model;
use observer::log::{Log, LogError, TRUTH_COLUMNS, required_columns};
use observer::progress::Progress;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The embedded Aerobat model (the file the compiled dynamics were generated from).
pub use observer::AEROBAT_JSON;

/// Parses the embedded Aerobat model ([`observer::aerobat_model`]).
pub fn aerobat_model() -> Result<Model, Error> {
    Ok(observer::aerobat_model()?)
}

/// The grid, its bounds and the duration check are the model's `rig` schema (`model::rig`).
pub use model::rig::{
    Grid, GridError, MAX_CONDITIONS, MAX_RATE_HZ, MAX_SAMPLES_PER_CONDITION,
    MIN_SAMPLES_PER_CONDITION, RangeError, check_duration,
};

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
    /// The model's `rig` section (validated when the model was parsed, `model::rig`); an error
    /// names the model when it has none.
    pub fn from_model(model: &Model) -> Result<Self, Error> {
        let rig = model
            .rig
            .as_ref()
            .ok_or_else(|| model::missing_section(model, "rig"))?;
        Ok(RigConfig {
            sample_rate_hz: rig.sample_rate_hz,
            seconds: rig.seconds,
            grid: rig.grid.clone(),
            controller: (rig.controller.natural_freq_hz, rig.controller.damping),
        })
    }
}

/// Columns of a synthetic log: the required columns of observer/doc/DESIGN.md §6 (with `lc_*` on the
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
) -> Result<Log, Error>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    simulate_scenario_log::<D, NJ, NV>(model, cond, opts, sensors, stream, &Scenario::Nominal)
}

/// [`simulate_scenario_log`] of the embedded Aerobat model for `seconds`, with the default
/// options and the model's sensors: the short logs the tests and examples simulate.
pub fn simulate_aerobat_scenario(
    cond: &Condition,
    seconds: f64,
    stream: u64,
    scenario: &Scenario,
) -> Result<Log, Error> {
    let model = aerobat_model()?;
    let opts = SimOptions {
        seconds,
        ..Default::default()
    };
    let sensors = SensorConfig::from_model(&model)?;
    simulate_scenario_log::<generated::aerobat::Model, 8, 14>(
        &model, cond, &opts, &sensors, stream, scenario,
    )
}

/// The true aerodynamic force of a synthetic log (its `aero_fx`, `aero_fy`, `aero_fz`
/// columns, world frame), one per sample: for evaluation only.
pub fn truth_force(log: &Log) -> Result<Vec<[f64; 3]>, LogError> {
    let fx = log.require(TRUTH_COLUMNS[0])?;
    let fy = log.require(TRUTH_COLUMNS[1])?;
    let fz = log.require(TRUTH_COLUMNS[2])?;
    Ok((0..log.len()).map(|i| [fx[i], fy[i], fz[i]]).collect())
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
) -> Result<Log, Error>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    let mut sim = Simulator::<D, NJ, NV>::new(&scenario.apply_to_model(model)?)?;
    sim.set_scenario(scenario.physics(model)?);
    let gait = SineGait::from_model(model, cond.freq_hz)?;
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
    /// Off-grid scenario (default: the model's `rig.scenario`, else nominal).
    pub scenario: Scenario,
    /// An explicit list of conditions to simulate instead of the grid's product.
    pub conditions: Option<Vec<Condition>>,
}

impl GenerateOptions {
    /// The defaults of a model: its `rig` grid, duration and rate, and its `sensors` seed.
    pub fn from_model(model: &Model, out_dir: PathBuf) -> Result<Self, Error> {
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
            scenario: Scenario::from_model(model),
            conditions: None,
        })
    }
}

/// One condition in `manifest.json`. Only `id` and `file` are required, so that a real rig's
/// directory can list its logs without the synthetic fields.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Condition index (0-based, frequency-major order), also its noise stream.
    pub id: usize,
    /// Log file name, relative to the manifest: a plain name inside its directory.
    pub file: String,
    /// Flapping frequency (Hz).
    #[serde(default)]
    pub freq_hz: f64,
    /// Wind speed (m/s).
    #[serde(default)]
    pub wind_mps: f64,
    /// Pitch (degrees).
    #[serde(default)]
    pub pitch_deg: f64,
    /// Base seed of the sensor noise.
    #[serde(default)]
    pub seed: u64,
    /// Number of samples (rows).
    #[serde(default)]
    pub samples: usize,
}

/// `manifest.json` of a generated directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Model name.
    #[serde(default)]
    pub model: String,
    /// `"tethered"` or `"free"`.
    #[serde(default)]
    pub rig: String,
    /// Sample rate (Hz).
    #[serde(default)]
    pub sample_rate_hz: f64,
    /// Seconds per condition.
    #[serde(default)]
    pub seconds: f64,
    /// Whether the sensors were ideal.
    #[serde(default)]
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
    /// Reads and checks a manifest file: at least one condition, unique ids, unique files, and
    /// every file a plain name inside the manifest's directory (no `..`, no absolute path, no
    /// separator), so that a manifest can neither read outside its directory nor list one log
    /// twice (which would leak it between a training and a test split).
    pub fn read(path: &Path) -> Result<Manifest, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| {
            format!(
                "{}: line {}, column {}: {e}",
                path.display(),
                e.line(),
                e.column()
            )
        })?;
        m.check().map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(m)
    }

    /// The checks of [`Manifest::read`].
    pub fn check(&self) -> Result<(), Error> {
        if self.conditions.is_empty() {
            return Err(Error::Invalid("no conditions listed".into()));
        }
        let mut ids = std::collections::HashSet::new();
        let mut files = std::collections::HashSet::new();
        for (i, c) in self.conditions.iter().enumerate() {
            let plain = !c.file.is_empty()
                && c.file != "."
                && c.file != ".."
                && !c.file.contains(['/', '\\'])
                && Path::new(&c.file)
                    .file_name()
                    .is_some_and(|n| n == c.file.as_str());
            if !plain {
                return Err(Error::Invalid(format!(
                    "conditions[{i}]: field 'file': '{}' must be a plain file name in the \
                     manifest's directory",
                    c.file
                )));
            }
            if !ids.insert(c.id) {
                return Err(Error::Invalid(format!(
                    "conditions[{i}]: condition id {} appears twice",
                    c.id
                )));
            }
            if !files.insert(c.file.as_str()) {
                return Err(Error::Invalid(format!(
                    "conditions[{i}]: file '{}' is listed twice",
                    c.file
                )));
            }
        }
        Ok(())
    }
}

/// Simulates every condition of the grid with the compiled model `D`, in parallel (rayon),
/// writes `cond_NNN.csv` per condition and `manifest.json` into `opts.out_dir` (each file
/// atomically), and returns the manifest.
pub fn generate_grid_with<D, const NJ: usize, const NV: usize>(
    model: &Model,
    opts: &GenerateOptions,
    progress: &dyn Progress,
) -> Result<Manifest, Error>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    let conds = match &opts.conditions {
        Some(list) => {
            if list.is_empty() || list.len() > MAX_CONDITIONS {
                return Err(format!(
                    "{} conditions listed; a run has 1 to {MAX_CONDITIONS}",
                    list.len()
                )
                .into());
            }
            list.clone()
        }
        None => {
            opts.grid.check()?;
            opts.grid.conditions()
        }
    };
    check_duration(opts.seconds, opts.rate_hz)?;
    let rig = RigConfig::from_model(model)?;
    let mut sensors = SensorConfig::from_model(model)?;
    if opts.noise_free {
        sensors = SensorConfig::noise_free();
    }
    sensors.seed = opts.seed;
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| format!("{}: cannot create directory: {e}", opts.out_dir.display()))?;
    remove_stale_logs(&opts.out_dir, conds.len())?;
    let sim_opts = SimOptions {
        rig: opts.rig,
        rate_hz: opts.rate_hz,
        seconds: opts.seconds,
        aero: true,
        gains: super::ControllerGains::from_bandwidth(rig.controller.0, rig.controller.1),
        external: None,
    };
    progress.start(conds.len() as u64);
    let entries: Vec<ManifestEntry> = conds
        .par_iter()
        .enumerate()
        .map(|(id, c)| -> Result<ManifestEntry, Error> {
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
            progress.advance(1);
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
    observer::log::write_atomic(&path, text.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok(manifest)
}

/// Removes the `cond_NNN.csv` files with NNN ≥ `keep` that an earlier, larger grid left in
/// `dir`, so that the directory holds exactly the logs of its new manifest. Only names of
/// that exact form are touched.
fn remove_stale_logs(dir: &Path, keep: usize) -> Result<(), Error> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: cannot list directory: {e}", dir.display()))?;
    for e in entries.flatten() {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        let id = name
            .strip_prefix("cond_")
            .and_then(|r| r.strip_suffix(".csv"))
            .filter(|d| d.len() >= 3 && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok());
        if let Some(id) = id
            && id >= keep
            && e.file_type().is_ok_and(|t| t.is_file())
        {
            std::fs::remove_file(e.path())
                .map_err(|err| format!("{}: cannot remove stale log: {err}", e.path().display()))?;
        }
    }
    Ok(())
}

/// [`generate_grid_with`] with the compiled dynamics of `model`
/// ([`observer::models::pipeline_model`]: the compiled module whose fingerprint is the
/// model's; its `gait`/`aero`/`rig`/`sensors` sections are the model's own). A description
/// whose dynamics no compiled model has is refused.
pub fn generate_grid(
    model: &Model,
    opts: &GenerateOptions,
    progress: &dyn Progress,
) -> Result<Manifest, Error> {
    let name = observer::models::pipeline_model(model)?;
    macro_rules! dispatch {
        ($(($m:ident, $nj:literal, $nv:literal))*) => {
            match name {
                $(stringify!($m) => {
                    generate_grid_with::<generated::$m::Model, $nj, $nv>(model, opts, progress)
                })*
                other => Err(format!("model '{other}' is not compiled for the pipeline").into()),
            }
        };
    }
    generated::for_each_pipeline_model!(dispatch)
}
