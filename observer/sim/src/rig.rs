//! Synthetic experiments: one simulated condition → one log (observer/doc/DESIGN.md §6), and the whole grid →
//! a directory of logs plus `manifest.json`.

use super::scenario::Scenario;
use super::{Condition, Error, RigKind, SimOptions, Simulator, SineGait};
use crate::sensors::{JointEncoders, SensorConfig, rng};
use generated::{Dynamics, FloatingConfig};
use model::Model;
use observer::log::{Log, TRUTH_COLUMNS, required_columns};
use observer::progress::Progress;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The embedded Aerobat model (the file the compiled dynamics were generated from).
pub use observer::AEROBAT_JSON;

/// Parses the embedded Aerobat model ([`observer::aerobat_model`]).
pub fn aerobat_model() -> Result<Model, Error> {
    Ok(observer::aerobat_model()?)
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
        let mut seen: Vec<&str> = Vec::new();
        for part in spec.split(':').filter(|p| !p.trim().is_empty()) {
            let (key, vals) = part
                .split_once('=')
                .ok_or_else(|| format!("--grid: '{part}' is not KEY=v1,v2,…"))?;
            let canonical = match key.trim() {
                "f" | "freq" | "freq_hz" => "f",
                "wind" | "wind_mps" => "wind",
                "pitch" | "pitch_deg" => "pitch",
                _ => "",
            };
            if !canonical.is_empty() && seen.contains(&canonical) {
                return Err(format!(
                    "--grid: '{canonical}' is given twice; list all its values once, e.g. f=3,4"
                ));
            }
            seen.push(canonical);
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
            let mut sorted = list.clone();
            sorted.sort_by(f64::total_cmp);
            if sorted.windows(2).any(|w| w[0] == w[1]) {
                return Err(format!("--grid: '{key}' lists a value twice"));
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
        g.check().map_err(|e| format!("--grid: {e}"))?;
        Ok(g)
    }

    /// Checks the size of the grid: at least one and at most [`MAX_CONDITIONS`] conditions.
    pub fn check(&self) -> Result<(), String> {
        let n = self.freq_hz.len() * self.wind_mps.len() * self.pitch_deg.len();
        if n == 0 || n > MAX_CONDITIONS {
            return Err(format!(
                "{n} conditions; a grid has 1 to {MAX_CONDITIONS} (raise MAX_CONDITIONS in \
                 sim::rig to allow more)"
            ));
        }
        Ok(())
    }
}

/// Most conditions in one grid.
pub const MAX_CONDITIONS: usize = 10_000;
/// Highest sample rate (Hz) of the simulated rig (`rig.sample_rate_hz`); the paper's is 7 kHz.
pub const MAX_RATE_HZ: f64 = 100_000.0;
/// Most samples in one simulated condition (seconds × rate): 10⁷ samples is about 24 minutes
/// at 7 kHz and a 6 GB log; raise it here to simulate longer.
pub const MAX_SAMPLES_PER_CONDITION: f64 = 1e7;
/// Fewest samples in one simulated condition: every command of the project needs two.
pub const MIN_SAMPLES_PER_CONDITION: f64 = 2.0;

/// Checks a duration and rate pair against the bounds above.
pub fn check_duration(seconds: f64, rate_hz: f64) -> Result<(), String> {
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= MAX_RATE_HZ) {
        return Err(format!(
            "sample rate {rate_hz} Hz: must be in (0, {MAX_RATE_HZ}] Hz (MAX_RATE_HZ)"
        ));
    }
    let samples = seconds * rate_hz;
    if !(seconds.is_finite() && samples <= MAX_SAMPLES_PER_CONDITION) {
        return Err(format!(
            "{seconds} s at {rate_hz} Hz is {samples:e} samples per condition; at most \
             {MAX_SAMPLES_PER_CONDITION:e} (MAX_SAMPLES_PER_CONDITION), i.e. {:.0} s",
            MAX_SAMPLES_PER_CONDITION / rate_hz
        ));
    }
    let enough = samples + 1.0 >= MIN_SAMPLES_PER_CONDITION;
    if !enough {
        return Err(format!(
            "{seconds} s at {rate_hz} Hz gives fewer than {MIN_SAMPLES_PER_CONDITION} samples; \
             at least {:e} s",
            (MIN_SAMPLES_PER_CONDITION - 1.0) / rate_hz
        ));
    }
    Ok(())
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
        let cfg = RigConfig {
            sample_rate_hz: num(rig.get("sample_rate_hz"), "sample_rate_hz")?,
            seconds: num(rig.get("seconds"), "seconds")?,
            grid: Grid {
                freq_hz: list("freq_hz")?,
                wind_mps: list("wind_mps")?,
                pitch_deg: list("pitch_deg")?,
            },
            controller,
        };
        check_duration(cfg.seconds, cfg.sample_rate_hz)
            .map_err(|e| format!("rig: fields 'seconds', 'sample_rate_hz': {e}"))?;
        cfg.grid
            .check()
            .map_err(|e| format!("rig: field 'grid': {e}"))?;
        Ok(cfg)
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
    let gait = SineGait::from_model(model, cond.freq_hz).map_err(Error::Sim)?;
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
            scenario: Scenario::from_model(model)?,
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
    pub fn check(&self) -> Result<(), String> {
        if self.conditions.is_empty() {
            return Err("no conditions listed".into());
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
                return Err(format!(
                    "conditions[{i}]: field 'file': '{}' must be a plain file name in the \
                     manifest's directory",
                    c.file
                ));
            }
            if !ids.insert(c.id) {
                return Err(format!(
                    "conditions[{i}]: condition id {} appears twice",
                    c.id
                ));
            }
            if !files.insert(c.file.as_str()) {
                return Err(format!(
                    "conditions[{i}]: file '{}' is listed twice",
                    c.file
                ));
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
