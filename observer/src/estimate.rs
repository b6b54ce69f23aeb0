//! Force estimation from logs (observer/doc/DESIGN.md §5): the three modes of the momentum observer.
//!
//! Each mode reads a log of observer/doc/DESIGN.md §6 (columns by name; any rig's log works), runs the
//! [`MomentumObserver`] over every sample and maps its residual r to a wrench:
//!
//! - [`Mode::Free`] (free flight): τ_known holds the motor torques only; the body rows of r are
//!   the total aerodynamic wrench, force = r[ṗ_B rows] (world), torque = r[ω_B rows] (body frame,
//!   about the body origin). The body rows do not depend on the motor torques at all, so this
//!   needs only kinematics (mocap/IMU and encoders).
//! - [`Mode::LoadCell`] (tethered): the load-cell wrench acting on the robot, i.e. minus the
//!   logged `lc_*` (which is what the robot exerts on the sensor), mapped to generalized force
//!   (ω_B rows: −lc_t; ṗ_B rows: −R_B lc_f), is added to τ_known; the body rows of r are then the
//!   aerodynamic wrench with the wings' inertia and gravity removed.
//! - [`Mode::Joints`] (tethered, no load cell): the joint rows of r are the aerodynamic joint
//!   torques. Per side, the force on each plate of the wing is modelled as one force in the
//!   plate's chord–normal plane (a blade element's lift and drag have no spanwise component)
//!   acting at the plate's centre of pressure; the two components per plate are fitted to the
//!   side's joint torques by least squares ([`CopFit`]). Force = the sum over both sides;
//!   torque is NaN (not estimated).
//!
//! Centres of pressure of a plate (Joints mode, [`CentreOfPressure`]): on its quarter-chord
//! line. By default the normal component acts, per sample, at the centroid of the flat-plate
//! normal load |u⊥| u_n along the span (u⊥: the blade-element air velocity from the logged
//! kinematics and the log's wind), and the chordwise component at the fixed station
//! y_cp = ∫ y r² dA / ∫ r² dA, with r the distance from the side's shoulder in the zero pose
//! (the centroid of a load growing like r², flapping velocity ∝ r).
//! [`CentreOfPressure::Fixed`] puts both components at that fixed station.
//!
//! Offline processing ([`Options`]): a recorded log can be processed non-causally, which
//! removes the two largest errors of the real-time observer on the tethered rig (measured in
//! [`Options::offline`]'s documentation):
//!
//! - [`Velocity::ZeroPhase`]: the joint velocities are re-estimated from the logged (quantized)
//!   angles by a centred least-squares slope ([`crate::filters::zero_phase_velocity`]) instead
//!   of the log's `qd_*` columns (a causal tracker's output on the synthetic rig);
//! - [`Smoothing::ZeroPhase`]: the residual r of the causal observer is filtered again
//!   backwards in time with the same pole, so that each channel is the zero-phase low-pass
//!   K²/(K² + ω²) of τ_ext instead of the first-order K/(K + jω), whose phase lag ω/K is an
//!   error of 2–4 % at the wingbeat's first harmonics for K = 800.
//!
//! Log conventions used here: uniform sampling (checked to 1 %); `tau_NAME` at a row is the
//! motor command held from that sample to the next (zero-order hold, as a digital controller
//! issues it), so the observer integrates it exactly over the interval; `lc_*` are samples
//! (trapezoid rule).

use crate::log::{Log, LogError, q_column, qd_column, tau_column};
use crate::momentum::MomentumObserver;
use generated::{Dynamics, FloatingConfig};
use model::Model;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use rbd::kinematics::{Frames, Kinematics};

use crate::Error;

/// Default gain (rad/s) of the real-time observer ([`Options::causal`], logged velocities):
/// K = 800 rad/s (127 Hz cut-off) on every channel. Offline processing uses
/// [`DEFAULT_OFFLINE_GAIN`].
///
/// Bandwidth: the aerodynamic force of a 2.5–4 Hz wingbeat has most of its energy at f and 2f
/// (lift peaks once per half-stroke) with content to about 5f = 20 Hz. A first-order low-pass
/// with cut-off K tracks a harmonic ω with error |1 − H(jω)| = ω/√(ω² + K²): at K = 800 that
/// is 2 % at f = 4 Hz, 4 % at 2f and 8 % at 4f.
///
/// Noise: r contains ≈ K·δp for a momentum error δp at high frequency. With the default 14-bit
/// encoders the quantization noise left in the velocity estimate, times the wings' inertial
/// coupling (≈ 3·10⁻⁴ kg·m per joint), dominates the load-cell noise. Measured on the synthetic
/// rig with default sensors (1 s per condition, force-vector NRMSE, K = 300 / 500 / 800 / 1200):
///
/// | condition (f Hz, wind m/s, pitch °) | load-cell mode | free flight |
/// |---|---|---|
/// | 3, 1, −10 | 9.9 / 7.7 / 7.4 / 8.2 % | 6.4 / 4.0 / 2.8 / 2.2 % |
/// | 4, 2, −20 | 11.3 / 7.9 / 6.1 / 5.4 % | 8.7 / 5.8 / 4.2 / 3.4 % |
/// | 2.5, 0.5, 0 | 9.6 / 9.0 / 10.4 / 12.8 % | 5.8 / 3.6 / 2.5 / 2.1 % |
///
/// K = 800 is at or near the optimum of the load-cell mode (the reference the paper compares
/// against) on every condition and keeps the free-flight error well inside its targets; with
/// cleaner velocity data (finer encoders, faster tracker) a larger K is better.
pub const DEFAULT_GAIN: f64 = 800.0;

/// Estimation mode (observer/doc/DESIGN.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Free flight: body rows, kinematics only.
    Free,
    /// Tethered rig, load cell as a known input.
    LoadCell,
    /// Tethered rig, joint rows and a centre-of-pressure fit per side; no load cell.
    Joints,
}

impl Mode {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Free => "free",
            Mode::LoadCell => "loadcell",
            Mode::Joints => "joints",
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "free" => Ok(Mode::Free),
            "loadcell" | "load_cell" | "load-cell" => Ok(Mode::LoadCell),
            "joints" => Ok(Mode::Joints),
            other => Err(Error::Invalid(format!(
                "unknown mode '{other}' (expected free, loadcell or joints)"
            ))),
        }
    }
}

/// Where the estimator takes the joint velocities from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Velocity {
    /// The log's `qd_NAME` columns, as recorded.
    Log,
    /// Re-estimated from the `q_NAME` columns, zero-phase, over ±`half_window_s` seconds
    /// ([`crate::filters::zero_phase_velocity`]). Base velocities stay as logged.
    ZeroPhase {
        /// Half-width of the centred window (s).
        half_window_s: f64,
    },
}

/// How the observer's residual is filtered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Smoothing {
    /// The real-time observer: each channel a first-order low-pass of τ_ext.
    Causal,
    /// The causal residual filtered again backwards in time with the same pole: zero phase,
    /// magnitude K²/(K² + ω²). The last ~5/K seconds of a log carry the backward pass's
    /// start-up, which is started from the causal value there.
    ZeroPhase,
}

/// Settings of [`estimate_log`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Observer gain K (rad/s), the same on every channel.
    pub gain: f64,
    /// Joint velocity source.
    pub velocity: Velocity,
    /// Residual filtering.
    pub smoothing: Smoothing,
    /// Where [`Mode::Joints`] puts each plate's force.
    pub centre: CentreOfPressure,
}

/// Default observer gain (rad/s) of [`Options::offline`].
///
/// With zero-phase smoothing the lag error is (ω/K)² instead of ω/K, so a lower gain, which
/// passes less velocity noise, is best. Measured with [`Options::offline`] on six conditions
/// of the default rig (1.5 s each, 0.25 s warm-up), NRMSE Fx / Fz at K = 500 / 800 / 1200:
/// 1.7 / 0.9 %, 2.1 / 0.8 %, 2.6 / 0.9 %.
pub const DEFAULT_OFFLINE_GAIN: f64 = 500.0;

impl Options {
    /// The real-time estimator at gain `gain`: logged velocities, causal observer.
    pub fn causal(gain: f64) -> Self {
        Options {
            gain,
            velocity: Velocity::Log,
            smoothing: Smoothing::Causal,
            centre: CentreOfPressure::Kinematic,
        }
    }

    /// Offline processing of a recorded log at gain [`DEFAULT_OFFLINE_GAIN`]: zero-phase joint
    /// velocities over ±7 ms and zero-phase smoothing.
    ///
    /// Measured on six conditions of the default rig (14-bit encoders, 40 Hz tracker in the
    /// log, 3 mN load-cell noise; 1.5 s each, 0.25 s warm-up), load-cell mode, NRMSE Fx / Fz:
    ///
    /// | velocity | smoothing | K = 500 | K = 800 |
    /// |---|---|---|---|
    /// | log (tracker) | causal | 9.3 / 7.6 % | 9.4 / 6.1 % |
    /// | log (tracker) | zero-phase | 4.9 / 3.4 % | 5.6 / 3.4 % |
    /// | zero-phase ±7 ms | causal | 4.9 / 4.7 % | 4.0 / 2.9 % |
    /// | zero-phase ±7 ms | zero-phase | 1.7 / 0.9 % | 2.1 / 0.8 % |
    ///
    /// The lag of a causal first-order filter of the true force alone is 4.4 / 4.9 % at
    /// K = 500 and 2.7 / 3.0 % at K = 800.
    pub fn offline() -> Self {
        Options {
            gain: DEFAULT_OFFLINE_GAIN,
            velocity: Velocity::ZeroPhase {
                half_window_s: crate::filters::DEFAULT_ZERO_PHASE_HALF_WINDOW_S,
            },
            smoothing: Smoothing::ZeroPhase,
            centre: CentreOfPressure::Kinematic,
        }
    }
}

impl Default for Options {
    /// [`Options::offline`].
    fn default() -> Self {
        Options::offline()
    }
}

/// Estimated force per sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Time (s), as in the log.
    pub t: Vec<f64>,
    /// Aerodynamic force, world frame (N).
    pub force: Vec<[f64; 3]>,
    /// Aerodynamic torque about the body origin, body frame (N·m); NaN where a mode has no
    /// torque (Joints).
    pub torque: Vec<[f64; 3]>,
    /// The observer's residual r (after the smoothing) at every sample, row-major, `nv` values
    /// per sample: the estimated external generalized force (its joint rows feed
    /// the hybrid estimator, `learn::hybrid`).
    pub residual: Vec<f64>,
}

impl Estimate {
    /// The estimate as `observe` writes it: columns `t, fx, fy, fz`, plus `tx, ty, tz` in the
    /// modes that estimate a torque (all but Joints). A non-finite value is an error naming
    /// its sample (the table refuses it, as every log does).
    pub fn to_log(&self, mode: Mode) -> Result<Log, Error> {
        let with_torque = mode != Mode::Joints;
        let mut cols: Vec<String> = ["t", "fx", "fy", "fz"].map(String::from).to_vec();
        if with_torque {
            cols.extend(["tx", "ty", "tz"].map(String::from));
        }
        let mut out = Log::try_new(cols)?;
        let mut row = Vec::with_capacity(7);
        for k in 0..self.t.len() {
            row.clear();
            row.push(self.t[k]);
            row.extend_from_slice(&self.force[k]);
            if with_torque {
                row.extend_from_slice(&self.torque[k]);
            }
            out.push_row(&row)
                .map_err(|e| Error::Invalid(format!("sample {k}: {e}")))?;
        }
        Ok(out)
    }
}

/// Runs the observer over a log of `model`, with the compiled dynamics whose fingerprint is
/// `model`'s ([`crate::models::pipeline_model`]): a description with other dynamics than every
/// compiled model is refused, never run with another model's code.
pub fn estimate_log(
    model: &Model,
    log: &Log,
    mode: Mode,
    opts: &Options,
) -> Result<Estimate, Error> {
    let name = crate::models::pipeline_model(model)?;
    macro_rules! dispatch {
        ($(($m:ident, $nj:literal, $nv:literal))*) => {
            match name {
                $(stringify!($m) => {
                    estimate_log_with::<generated::$m::Model, $nj, $nv>(model, log, mode, opts)
                })*
                other => Err(format!("model '{other}' is not compiled for the pipeline").into()),
            }
        };
    }
    generated::for_each_pipeline_model!(dispatch)
}

/// The rule of the known-input modes (load cell, joints), checked on a log's column names:
/// the log's joint columns (`q_*`, `qd_*`, `tau_*`) must name exactly the model's
/// coordinates. A log of another robot, or with renamed joints, would otherwise feed its
/// torques to the wrong coordinates or leave some out. The error names the missing and the
/// extra columns. The free-flight mode reads only the model's columns and ignores the rest.
pub fn check_joint_columns(model: &Model, columns: &[String], mode: Mode) -> Result<(), Error> {
    if mode == Mode::Free {
        return Ok(());
    }
    let mut missing = Vec::new();
    let mut extra = Vec::new();
    for (prefix, column) in [
        ("q_", q_column as fn(&str) -> String),
        ("qd_", qd_column),
        ("tau_", tau_column),
    ] {
        for c in &model.coordinates {
            let name = column(c);
            if !columns.contains(&name) {
                missing.push(name);
            }
        }
        for c in columns {
            if let Some(coord) = c.strip_prefix(prefix)
                && !model.coordinates.iter().any(|m| m == coord)
            {
                extra.push(c.clone());
            }
        }
    }
    if missing.is_empty() && extra.is_empty() {
        return Ok(());
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    Err(Error::Invalid(format!(
        "--mode {}: the log's joint columns do not match the coordinates of model '{}' ({}): \
         missing {}; extra {}",
        mode.name(),
        model.name,
        model.coordinates.join(", "),
        list(&missing),
        list(&extra)
    )))
}

/// One side for the Joints mode: the coordinates of its chain and its plates.
#[derive(Clone, Debug)]
struct Side {
    /// Coordinates of the chain (root to wing), at most [`MAX_SIDE_COORDS`].
    coords: Vec<usize>,
    /// The side's plates, at most [`MAX_SIDE_PLATES`].
    plates: Vec<SidePlate>,
}

/// A plate of a side: where its force acts and which of the side's coordinates move it.
#[derive(Clone, Debug)]
struct SidePlate {
    body: usize,
    /// Fixed centre of pressure in `body`'s frame (the plate lies in the body's x–y plane).
    point: Vector3<f64>,
    /// The plate's strips (body y, area), as the model's `aero` section cuts it.
    strips: Vec<(f64, f64)>,
    /// The plate's span: its lowest and highest body y.
    span: (f64, f64),
    /// Per entry of [`Side::coords`]: whether that coordinate's joint is on the path to `body`.
    moved_by: Vec<bool>,
}

/// Largest number of coordinates per side in the Joints-mode fit.
const MAX_SIDE_COORDS: usize = 8;
/// Largest number of plates per side (two unknowns each) in the Joints-mode fit.
const MAX_SIDE_PLATES: usize = 4;

/// The sides for the Joints mode: every aero-carrying body with no aero-carrying descendant.
fn sides(model: &Model, kin: &Kinematics) -> Result<Vec<Side>, String> {
    // The plates come from the model description, not from the simulator's aerodynamics.
    let aero = model::plates::Plates::from_model(model).map_err(|e| e.to_string())?;
    let has_aero = |b: usize| aero.surfaces.iter().any(|s| s.body == b);
    let is_ancestor = |a: usize, mut b: usize| {
        while let Some(p) = model.bodies[b].parent {
            if p == a {
                return true;
            }
            b = p;
        }
        false
    };
    let n = model.bodies.len();
    // Zero pose (R_B = I, θ = 0) to measure distances from the shoulder.
    let mut f = kin.frames();
    let zeros = vec![0.0; kin.nv()];
    kin.update(
        &mut f,
        &Matrix3::identity(),
        &Vector3::zeros(),
        &zeros[..model.nj()],
        &zeros,
    );
    let mut out = Vec::new();
    for leaf in (0..n).filter(|&b| has_aero(b)) {
        if (0..n).any(|c| has_aero(c) && is_ancestor(leaf, c)) {
            continue;
        }
        // Chain from the root's child down to the leaf.
        let mut chain = vec![leaf];
        while let Some(p) = model.bodies[*chain.last().unwrap_or(&0)].parent {
            chain.push(p);
        }
        chain.reverse(); // root first
        let shoulder_body = *chain
            .get(1)
            .ok_or("an aero leaf body must not be the root")?;
        let shoulder = f.origin[shoulder_body];
        let mut coords = Vec::new();
        for &b in &chain {
            for j in &model.bodies[b].joints {
                coords.push(j.coordinate);
            }
        }
        if coords.len() > MAX_SIDE_COORDS {
            return Err(format!(
                "side '{}': {} coordinates, the fit takes at most {MAX_SIDE_COORDS}",
                model.bodies[leaf].name,
                coords.len()
            ));
        }
        let moves = |c: usize, b: usize| kin.moves(c, b);
        let mut plates = Vec::new();
        for surf in aero.surfaces.iter().filter(|s| chain.contains(&s.body)) {
            let (mut w, mut wy) = (0.0, 0.0);
            for (y, area) in aero.strips_of(surf) {
                let point = Vector3::new(surf.x_quarter_chord(), y, 0.0);
                let r = (f.origin[surf.body] + f.rotation[surf.body] * point - shoulder).norm();
                w += area * r * r;
                wy += area * r * r * y;
            }
            if w <= 0.0 {
                continue;
            }
            plates.push(SidePlate {
                body: surf.body,
                point: Vector3::new(surf.x_le - 0.25 * surf.chord, wy / w, 0.0),
                strips: aero.strips_of(surf).collect(),
                span: (surf.y_start.min(surf.y_end), surf.y_start.max(surf.y_end)),
                moved_by: coords.iter().map(|&c| moves(c, surf.body)).collect(),
            });
        }
        if plates.is_empty() || plates.len() > MAX_SIDE_PLATES {
            return Err(format!(
                "side '{}': {} plates with area, the fit takes 1 to {MAX_SIDE_PLATES}",
                model.bodies[leaf].name,
                plates.len()
            ));
        }
        out.push(Side { coords, plates });
    }
    Ok(out)
}

/// Relative singular-value cut-off of the Joints-mode fit: force components that the joint
/// torques constrain less than this fraction of the best-constrained one are left out (set to
/// zero) instead of amplified. Near some poses of the stroke the lever arms line up and a
/// component becomes almost unobservable; without the cut-off the fit spikes there.
pub const COP_RANK_TOLERANCE: f64 = 0.1;

/// Where the Joints-mode fit puts each plate's two force components (normal and chordwise):
/// on the plate's quarter-chord line, at spanwise stations that are fixed or follow the motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CentreOfPressure {
    /// Both components at y_cp = ∫ y r² dA / ∫ r² dA in the zero pose (r: distance from the
    /// shoulder): the centroid of a load growing like r², as a pure flapping rotation about the
    /// shoulder gives.
    Fixed,
    /// The default. The normal component acts, per sample, at the centroid of the flat-plate
    /// normal load, y_n = ∫ y |u⊥| u_n dA / ∫ |u⊥| u_n dA, clamped to the plate's span; the
    /// chordwise component stays at the fixed station. u⊥ is the air velocity relative to the
    /// quarter-chord line in the plate's chord–normal plane (the blade-element flow), computed
    /// from the logged configuration and velocities (flapping, folding, the base's motion) and
    /// the log's `wind_mps`; u_n is its normal part.
    ///
    /// Why: a flat plate's force is nearly normal to it, with a magnitude ½ρ|u⊥|² C_N(α) where
    /// C_N grows like sin α = |u_n|/|u⊥|, so the normal load per area goes like |u⊥| u_n, signed
    /// by the face the air hits. That takes no lift or drag coefficient, only the kinematics and
    /// the plate's geometry. Over a wingbeat the flow changes along the span (the wind dominates
    /// near the shoulder, the flapping at the tip), so the load's centroid moves; where the load
    /// changes sign along the span its centroid leaves the plate, and the nearest edge is the
    /// best single station. No physical law of this kind is known for the small chordwise
    /// force, so it keeps the fixed station. Checked on the nominal training conditions only
    /// (`cargo run --release -p learn --example cop_validation`; the README's hybrid section
    /// gives the numbers).
    #[default]
    Kinematic,
}

/// The normal component's station of [`CentreOfPressure::Kinematic`] on `plate`, in its
/// body's frame, after `kin.update` with the velocities; `wind` is the air's velocity (world).
fn normal_load_centre(f: &Frames, plate: &SidePlate, wind: &Vector3<f64>) -> Vector3<f64> {
    let b = plate.body;
    let r = &f.rotation[b];
    let x_q = plate.point.x;
    // Body frame (chord e1, span e2, normal e3): at (x_q, y, 0) the air moves at
    // u = U − ω × (x_q, y, 0), so u_x = U_x + ω_z y and u_z = U_z + ω_y x_q − ω_x y.
    let air = r.tr_mul(&(wind - f.velocity[b]));
    let w = r.tr_mul(&f.omega[b]);
    let (mut load, mut moment, mut scale) = (0.0, 0.0, 0.0);
    for &(y, area) in &plate.strips {
        let ux = air.x + w.z * y;
        let uz = air.z + w.y * x_q - w.x * y;
        let speed2 = ux * ux + uz * uz;
        let l = area * speed2.sqrt() * uz;
        load += l;
        moment += l * y;
        scale += area * speed2;
    }
    // A load that cancels over the span (relative to its parts) has no centroid to speak of.
    if load.abs() > 1e-9 * scale && load.is_finite() && moment.is_finite() {
        Vector3::new(x_q, (moment / load).clamp(plate.span.0, plate.span.1), 0.0)
    } else {
        plate.point
    }
}

/// The stations (body frame) of `plate`'s normal and chordwise components: the fixed ones, or
/// with the wind (world) of [`CentreOfPressure::Kinematic`] the normal one at the normal load's
/// centroid.
fn plate_stations(f: &Frames, plate: &SidePlate, wind: Option<&Vector3<f64>>) -> [Vector3<f64>; 2] {
    match wind {
        None => [plate.point; 2],
        Some(wind) => [normal_load_centre(f, plate, wind), plate.point],
    }
}

/// Least-squares plate forces of one side from its aerodynamic joint torques (joint rows of r):
/// per plate, a normal and a chordwise component at their centres of pressure x_n and x_t, so
/// τ_c = Σ_plates (axis_c × (x_n − pivot_c)) · λ_n n_p + (axis_c × (x_t − pivot_c)) · λ_t t_p
/// over the coordinates c that move the plate. Truncated-SVD pseudo-inverse ([`COP_RANK_TOLERANCE`]). `wind`: the air's
/// velocity (world) for [`CentreOfPressure::Kinematic`], `None` for the fixed stations.
/// Returns the side's total force (world).
fn fit_side(
    kin: &Kinematics,
    f: &Frames,
    side: &Side,
    wind: Option<&Vector3<f64>>,
    r_joints: &[f64],
) -> Vector3<f64> {
    let mut a = SMatrix::<f64, MAX_SIDE_COORDS, { 2 * MAX_SIDE_PLATES }>::zeros();
    let mut b = SVector::<f64, MAX_SIDE_COORDS>::zeros();
    let mut dirs = [Vector3::zeros(); 2 * MAX_SIDE_PLATES];
    for (p, plate) in side.plates.iter().enumerate() {
        let rot = &f.rotation[plate.body];
        let points = plate_stations(f, plate, wind);
        // Plate normal (body e3) and chord direction (body e1).
        for (k, dir) in [rot.column(2).into_owned(), rot.column(0).into_owned()]
            .into_iter()
            .enumerate()
        {
            let x = f.origin[plate.body] + rot * points[k];
            dirs[2 * p + k] = dir;
            for (row, &c) in side.coords.iter().enumerate() {
                if plate.moved_by[row] {
                    // The plate point's velocity per unit q̇_c (revolute or prismatic).
                    a[(row, 2 * p + k)] = kin.joint_column(f, c, &x).1.dot(&dir);
                }
            }
        }
    }
    for (row, &c) in side.coords.iter().enumerate() {
        b[row] = r_joints[c];
    }
    let svd = a.svd(true, true);
    let lambda = svd
        .solve(&b, COP_RANK_TOLERANCE * svd.singular_values.max())
        .unwrap_or_else(|_| SVector::zeros());
    dirs.iter().zip(lambda.iter()).map(|(d, l)| d * *l).sum()
}

/// What one Joints-mode fit needs besides the torques: the configuration (R_B, p_B, θ), the
/// generalized velocity v and the wind (the log's `wind_mps`, air moving along −e1 of the
/// world). The velocity and the wind matter only to [`CentreOfPressure::Kinematic`].
#[derive(Clone, Copy, Debug)]
pub struct FitState<'a> {
    /// R_B, body → world.
    pub rotation: &'a Matrix3<f64>,
    /// p_B (world).
    pub position: &'a Vector3<f64>,
    /// θ, one per coordinate.
    pub joints: &'a [f64],
    /// v = [ω_B, ṗ_B, θ̇].
    pub v: &'a [f64],
    /// Wind speed (m/s).
    pub wind_mps: f64,
}

/// The Joints-mode map from aerodynamic joint torques to one in-plane force per plate at each
/// plate's centre of pressure (see the module documentation), for any model with `aero`
/// surfaces.
#[derive(Clone, Debug)]
pub struct CopFit {
    kin: Kinematics,
    frames: Frames,
    sides: Vec<Side>,
    centre: CentreOfPressure,
    /// Scratch for [`CopFit::fit`] (kept so that a fit per sample does not allocate).
    per_side: Vec<Vector3<f64>>,
}

impl CopFit {
    /// Finds the sides; the plates' forces act at the default [`CentreOfPressure::Kinematic`].
    pub fn new(model: &Model) -> Result<Self, Error> {
        Self::with_centre(model, CentreOfPressure::default())
    }

    /// Finds the sides; the plates' forces act at `centre`.
    pub fn with_centre(model: &Model, centre: CentreOfPressure) -> Result<Self, Error> {
        let kin = Kinematics::new(model);
        let sides = sides(model, &kin)?;
        Ok(CopFit {
            frames: kin.frames(),
            kin,
            sides,
            centre,
            per_side: Vec::new(),
        })
    }

    /// Where the plates' forces act.
    pub fn centre(&self) -> CentreOfPressure {
        self.centre
    }

    /// Per side: its coordinates (root to wing) and the bodies of its plates, in fit order.
    pub fn side_layout(&self) -> Vec<(Vec<usize>, Vec<usize>)> {
        self.sides
            .iter()
            .map(|s| (s.coords.clone(), s.plates.iter().map(|p| p.body).collect()))
            .collect()
    }

    /// Every plate's body and fixed centre of pressure in that body's frame, side by side.
    pub fn centres(&self) -> Vec<(usize, Vector3<f64>)> {
        self.sides
            .iter()
            .flat_map(|s| s.plates.iter().map(|p| (p.body, p.point)))
            .collect()
    }

    /// Every plate's body and the stations (body frame) of its normal and chordwise components
    /// at `state`, side by side: what [`CopFit::fit_sides`] uses there.
    pub fn stations(&mut self, state: &FitState<'_>) -> Vec<(usize, [Vector3<f64>; 2])> {
        let wind = self.update(state);
        self.sides
            .iter()
            .flat_map(|s| s.plates.iter())
            .map(|p| (p.body, plate_stations(&self.frames, p, wind.as_ref())))
            .collect()
    }

    /// The frames at `state`; the wind (world) when the stations follow the motion.
    fn update(&mut self, state: &FitState<'_>) -> Option<Vector3<f64>> {
        self.kin.update(
            &mut self.frames,
            state.rotation,
            state.position,
            state.joints,
            state.v,
        );
        (self.centre == CentreOfPressure::Kinematic)
            .then(|| Vector3::new(-state.wind_mps, 0.0, 0.0))
    }

    /// [`CopFit::fit`] side by side: each side's force (world), in [`CopFit::side_layout`]
    /// order, written to `out`.
    pub fn fit_sides(
        &mut self,
        state: &FitState<'_>,
        tau_joints: &[f64],
        out: &mut Vec<Vector3<f64>>,
    ) {
        let wind = self.update(state);
        out.clear();
        for s in &self.sides {
            out.push(fit_side(
                &self.kin,
                &self.frames,
                s,
                wind.as_ref(),
                tau_joints,
            ));
        }
    }

    /// Total force (world) of the per-side least-squares fit to the joint torques `tau_joints`
    /// (one per coordinate) at `state`: the sum of [`CopFit::fit_sides`], in side order.
    pub fn fit(&mut self, state: &FitState<'_>, tau_joints: &[f64]) -> Vector3<f64> {
        let mut per_side = std::mem::take(&mut self.per_side);
        self.fit_sides(state, tau_joints, &mut per_side);
        let mut total = Vector3::zeros();
        for f in &per_side {
            total += f;
        }
        self.per_side = per_side;
        total
    }
}

/// Uniform sample interval of a log's `t` column: the median interval, with every interval
/// checked against it to 1 %. An error names the line of the row that ends the bad interval
/// (the header is line 1, sample k is line k + 2).
pub fn sample_interval(log: &Log) -> Result<f64, LogError> {
    let t = log.require("t")?;
    if t.len() < 2 {
        return Err(LogError {
            file: "<log>".into(),
            line: None,
            column: Some("t".into()),
            message: format!("at least two samples are needed, the log has {}", t.len()),
        });
    }
    // The median, not the mean: one gap must not shift the reference and be reported at
    // the first row instead of its own.
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = dts.len() / 2;
    let (_, &mut h, _) = dts.select_nth_unstable_by(mid, f64::total_cmp);
    for (i, w) in t.windows(2).enumerate() {
        let dt = w[1] - w[0];
        // Written so that a NaN interval also fails.
        let uniform = (dt - h).abs() <= 0.01 * h;
        if !uniform {
            return Err(LogError {
                file: "<log>".into(),
                line: Some(i + 3),
                column: Some("t".into()),
                message: format!(
                    "sampling is not uniform: interval {dt:e} s differs from the median {h:e} s by more than 1 %"
                ),
            });
        }
    }
    Ok(h)
}

/// Checks every row's `r00`..`r22` to the tolerance of `aerobat dynamics`
/// ([`rbd::kinematics::check_rotation`]): R = 0, 2I or a reflection would otherwise give
/// plausible-looking forces. A log without rotation columns passes.
pub fn check_rotations(log: &Log) -> Result<(), Error> {
    let names = [
        "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22",
    ];
    let cols: Vec<&[f64]> = names.iter().filter_map(|c| log.column(c)).collect();
    if cols.len() != 9 {
        return Ok(());
    }
    #[allow(clippy::needless_range_loop)] // k indexes nine columns at once
    for k in 0..log.len() {
        let r = Matrix3::from_fn(|i, j| cols[3 * i + j][k]);
        rbd::kinematics::check_rotation(&r).map_err(|e| {
            Error::Invalid(format!("log line {}: columns 'r00'..'r22': {e}", k + 2))
        })?;
    }
    Ok(())
}

/// Longest half window of the zero-phase velocity filter (s): the filter costs O(window) per
/// sample, and ±1 s already spans several wingbeats.
pub const MAX_ZERO_PHASE_HALF_WINDOW_S: f64 = 1.0;

/// Things in a log that do not stop the estimate but probably make it wrong, one sentence
/// each: the condition columns change in mid-log, or the log does not look like a `mode` log
/// (free flight on a clamped body, tethered modes on a moving base).
pub fn warnings(log: &Log, mode: Mode) -> Vec<String> {
    let mut out = Vec::new();
    for c in ["freq_hz", "wind_mps", "pitch_deg"] {
        if let Some(v) = log.column(c)
            && let Some(k) = v.iter().position(|&x| x != v[0])
        {
            out.push(format!(
                "column '{c}' changes at line {} ({} → {}): one log should hold one condition",
                k + 2,
                v[0],
                v[k]
            ));
        }
    }
    let moving = ["vx", "vy", "vz", "wx", "wy", "wz"]
        .iter()
        .filter_map(|c| log.column(c))
        .any(|v| v.iter().any(|&x| x != 0.0));
    match mode {
        Mode::Free if !moving => out.push(
            "--mode free on a log whose base never moves (a tethered rig?): the body rows then \
             hold the clamp's wrench, not the aerodynamic force; use --mode loadcell or joints"
                .into(),
        ),
        Mode::LoadCell | Mode::Joints if moving => out.push(format!(
            "--mode {} on a log whose base moves (free flight?): use --mode free",
            mode.name()
        )),
        _ => {}
    }
    out
}

/// The joint velocities that `velocity` selects, one column per coordinate of `model`: the
/// log's `qd_*` columns (borrowed), or re-estimated from its `q_*` columns by the centred
/// least-squares slope of [`Velocity::ZeroPhase`] (its half window checked against
/// [`MAX_ZERO_PHASE_HALF_WINDOW_S`]).
pub fn joint_velocities<'a>(
    model: &Model,
    log: &'a Log,
    velocity: Velocity,
) -> Result<Vec<std::borrow::Cow<'a, [f64]>>, Error> {
    use std::borrow::Cow;
    match velocity {
        Velocity::Log => Ok(model
            .coordinates
            .iter()
            .map(|c| log.require(&qd_column(c)).map(Cow::Borrowed))
            .collect::<Result<_, _>>()?),
        Velocity::ZeroPhase { half_window_s } => {
            if !(half_window_s.is_finite()
                && half_window_s > 0.0
                && half_window_s <= MAX_ZERO_PHASE_HALF_WINDOW_S)
            {
                return Err(format!(
                    "zero-phase velocity: the half window must be in (0, \
                     {MAX_ZERO_PHASE_HALF_WINDOW_S}] s, got {half_window_s} s"
                )
                .into());
            }
            let h = sample_interval(log)?;
            let m = ((half_window_s / h).round() as usize).max(1);
            model
                .coordinates
                .iter()
                .map(|c| {
                    let angles = log.require(&q_column(c))?;
                    Ok(Cow::Owned(crate::filters::zero_phase_velocity(
                        angles,
                        1.0 / h,
                        m,
                    )))
                })
                .collect()
        }
    }
}

/// [`estimate_log`] for any floating-base compiled model `D` of `model`.
pub fn estimate_log_with<D, const NJ: usize, const NV: usize>(
    model: &Model,
    log: &Log,
    mode: Mode,
    opts: &Options,
) -> Result<Estimate, Error>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    if NV != NJ + 6 || model.nv() != NV || !D::FLOATING {
        return Err(format!(
            "model '{}' does not match the compiled model '{}' (floating base, nv = {NV})",
            model.name,
            D::NAME
        )
        .into());
    }
    check_joint_columns(model, log.columns(), mode)?;
    let col = |name: &str| -> Result<&[f64], LogError> { log.require(name) };
    let base_names = [
        "r00", "r01", "r02", "r10", "r11", "r12", "r20", "r21", "r22", "px", "py", "pz", "wx",
        "wy", "wz", "vx", "vy", "vz",
    ];
    let base: Vec<&[f64]> = base_names
        .iter()
        .map(|c| col(c))
        .collect::<Result<_, _>>()?;
    let q: Vec<&[f64]> = model
        .coordinates
        .iter()
        .map(|c| col(&q_column(c)))
        .collect::<Result<_, _>>()?;
    let t = col("t")?;
    let h = sample_interval(log)?;
    let qd = joint_velocities(model, log, opts.velocity)?;
    let qd: Vec<&[f64]> = qd.iter().map(|c| c.as_ref()).collect();
    let tau: Vec<&[f64]> = model
        .coordinates
        .iter()
        .map(|c| col(&tau_column(c)))
        .collect::<Result<_, _>>()?;
    let lc: Vec<&[f64]> = if mode == Mode::LoadCell {
        crate::log::LOAD_CELL_COLUMNS
            .iter()
            .map(|c| col(c))
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    let mut obs = MomentumObserver::<D, NV>::uniform(opts.gain, 1.0 / h)?;
    let (mut cop, wind) = if mode == Mode::Joints {
        (
            Some(CopFit::with_centre(model, opts.centre)?),
            col("wind_mps")?,
        )
    } else {
        (None, t)
    };
    let n = log.len();
    let config = |k: usize| {
        let cfg = FloatingConfig {
            rotation: Matrix3::from_fn(|i, j| base[3 * i + j][k]),
            position: Vector3::new(base[9][k], base[10][k], base[11][k]),
            joints: SVector::<f64, NJ>::from_fn(|i, _| q[i][k]),
        };
        let v =
            SVector::<f64, NV>::from_fn(|i, _| if i < 6 { base[12 + i][k] } else { qd[i - 6][k] });
        (cfg, v)
    };
    check_rotations(log)?;
    let mut residuals = Vec::with_capacity(n);
    let mut held = SVector::<f64, NV>::zeros();
    for k in 0..n {
        let (cfg, v) = config(k);
        let mut known = SVector::<f64, NV>::zeros();
        if mode == Mode::LoadCell {
            let f_world = cfg.rotation * Vector3::new(lc[0][k], lc[1][k], lc[2][k]);
            for i in 0..3 {
                known[i] = -lc[3 + i][k];
                known[3 + i] = -f_world[i];
            }
        }
        let r = *obs
            .step_held(&cfg, &v, &known, &held)
            .map_err(|e| format!("log line {}: {e}", k + 2))?;
        residuals.push(r);
        // The command issued at this sample acts over the next interval.
        for i in 0..NJ {
            held[6 + i] = tau[i][k];
        }
    }
    if opts.smoothing == Smoothing::ZeroPhase {
        smooth_backward(&mut residuals, opts.gain * h);
    }
    let mut out = Estimate {
        t: t.to_vec(),
        force: Vec::with_capacity(n),
        torque: Vec::with_capacity(n),
        residual: residuals.iter().flat_map(|r| r.iter().copied()).collect(),
    };
    for (k, r) in residuals.iter().enumerate() {
        if let Some(i) = r.iter().position(|x| !x.is_finite()) {
            return Err(format!(
                "log line {}: the estimate is not finite (residual channel {i}): the inputs \
                 overflow f64",
                k + 2
            )
            .into());
        }
        match cop.as_mut() {
            None => {
                out.force.push([r[3], r[4], r[5]]);
                out.torque.push([r[0], r[1], r[2]]);
            }
            Some(c) => {
                let (cfg, v) = config(k);
                let state = FitState {
                    rotation: &cfg.rotation,
                    position: &cfg.position,
                    joints: cfg.joints.as_slice(),
                    v: v.as_slice(),
                    wind_mps: wind[k],
                };
                let total = c.fit(&state, &r.as_slice()[6..]);
                out.force.push([total.x, total.y, total.z]);
                out.torque.push([f64::NAN; 3]);
            }
        }
    }
    Ok(out)
}

/// The backward pass of [`Smoothing::ZeroPhase`], in place: y_k = a y_{k+1} + (1 − a)(x_k +
/// x_{k+1})/2 with a = e^{−K h}, started at y = x on the last sample. The forward observer
/// (exact for a held interval mean) lags by 1/K on average and this pass, with the trapezoid
/// average, leads by 1/K, so the pair has no delay and a unit DC gain.
fn smooth_backward<const NV: usize>(x: &mut [SVector<f64, NV>], kh: f64) {
    let a = (-kh).exp();
    let Some(last) = x.len().checked_sub(1) else {
        return;
    };
    let mut next_in = x[last];
    for k in (0..last).rev() {
        let input = x[k];
        x[k] = a * x[k + 1] + (1.0 - a) * 0.5 * (input + next_in);
        next_in = input;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Forward observer pole then `smooth_backward` on a sinusoid: zero phase and magnitude
    /// K²/(K² + ω²), unlike the causal K/(K + jω).
    #[test]
    fn backward_pass_cancels_the_lag() {
        let (k, rate, f): (f64, f64, f64) = (500.0, 7000.0, 16.0);
        let h = 1.0 / rate;
        let (a, w) = ((-k * h).exp(), TAU * f);
        let n = 14_000;
        // Forward: the observer's exact step on the interval mean of u = sin(ωt).
        let mut r = 0.0;
        let mut x = vec![SVector::<f64, 1>::zeros(); n];
        for (i, xi) in x.iter_mut().enumerate().skip(1) {
            let (t0, t1) = ((i - 1) as f64 * h, i as f64 * h);
            let mean = ((w * t0).cos() - (w * t1).cos()) / (w * h);
            r = a * r + (1.0 - a) * mean;
            xi[0] = r;
        }
        let causal: Vec<f64> = x.iter().map(|v| v[0]).collect();
        smooth_backward(&mut x, k * h);
        let gain = k * k / (k * k + w * w);
        let (mut worst, mut worst_causal) = (0.0f64, 0.0f64);
        for (i, (smoothed, c)) in x.iter().zip(&causal).enumerate().take(n - 2000).skip(2000) {
            let s = (w * i as f64 * h).sin();
            worst = worst.max((smoothed[0] - gain * s).abs());
            worst_causal = worst_causal.max((c - s).abs());
        }
        assert!(worst < 2e-4, "zero-phase error {worst}");
        // The causal filter's lag alone is ≈ ω/K = 20 % of the amplitude here.
        assert!(worst_causal > 0.15, "{worst_causal}");
    }

    #[test]
    fn joint_columns_must_be_the_models() {
        let m = crate::aerobat_model().expect("aerobat");
        let mut cols = crate::log::required_columns(
            &m.coordinates.iter().map(String::as_str).collect::<Vec<_>>(),
            true,
            true,
        );
        cols.push("extra_column".into());
        for mode in [Mode::Free, Mode::LoadCell, Mode::Joints] {
            assert!(check_joint_columns(&m, &cols, mode).is_ok());
        }
        cols.retain(|c| c != "tau_f_R");
        cols.push("tau_x".into());
        let e = check_joint_columns(&m, &cols, Mode::Joints)
            .unwrap_err()
            .to_string();
        assert!(e.ends_with("missing tau_f_R; extra tau_x"), "{e}");
        assert!(check_joint_columns(&m, &cols, Mode::Free).is_ok());
    }

    #[test]
    fn backward_pass_keeps_constants_and_short_inputs() {
        let mut x = vec![SVector::<f64, 2>::new(1.5, -2.0); 50];
        smooth_backward(&mut x, 0.1);
        assert!(
            x.iter()
                .all(|v| (v[0] - 1.5).abs() < 1e-15 && (v[1] + 2.0).abs() < 1e-15)
        );
        let mut empty: Vec<SVector<f64, 2>> = Vec::new();
        smooth_backward(&mut empty, 0.1);
        let mut one = vec![SVector::<f64, 1>::new(3.0)];
        smooth_backward(&mut one, 0.1);
        assert_eq!(one[0][0], 3.0);
    }
}
