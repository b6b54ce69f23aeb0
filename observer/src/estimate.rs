//! Force estimation from logs (DESIGN §5): the three modes of the momentum observer.
//!
//! Each mode reads a log of DESIGN §6 (columns by name; any rig's log works), runs the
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
//!   torques. Per side, one force f_s (world) at a fixed centre of pressure x_s on the wing
//!   explains them: τ_joints ≈ Σ_s J_{x_s}ᵀ f_s, solved per side by least squares (4 joint rows,
//!   3 unknowns). Force = f_L + f_R; torque is NaN (not estimated).
//!
//! Centre of pressure (Joints mode): on each wing plate's quarter-chord line, at the spanwise
//! station whose distance from the shoulder (the side's first joint), in the zero pose, is
//! r_cp = ∫ r³ dA / ∫ r² dA over all of that side's plates — the station where a single force
//! gives the same moment about the shoulder as a pressure growing like r² (flapping velocity
//! ∝ r). For the Aerobat plates this is about 0.11 m from the shoulder.
//!
//! Log conventions used here: uniform sampling (checked to 1 %); `tau_NAME` at a row is the
//! motor command held from that sample to the next (zero-order hold, as a digital controller
//! issues it), so the observer integrates it exactly over the interval; `lc_*` are samples
//! (trapezoid rule).

use crate::log::{Log, LogError, q_column, qd_column, tau_column};
use crate::momentum::MomentumObserver;
use crate::sim::kinematics::{Frames, Kinematics};
use codegen::model::Model;
use generated::{Dynamics, FloatingConfig};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Boxed error of the estimation functions.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// Default observer gain (rad/s) on every channel: K = 800 rad/s (127 Hz cut-off).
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

/// Estimation mode (DESIGN §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Free flight: body rows, kinematics only.
    Free,
    /// Tethered rig, load cell as a known input.
    LoadCell,
    /// Tethered rig, joint rows and a centre-of-pressure fit per side; no load cell.
    Joints,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "free" => Ok(Mode::Free),
            "loadcell" | "load_cell" | "load-cell" => Ok(Mode::LoadCell),
            "joints" => Ok(Mode::Joints),
            other => Err(format!(
                "unknown mode '{other}' (expected free, loadcell or joints)"
            )),
        }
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
}

/// Runs the observer over a log of the Aerobat (the compiled `generated::aerobat` model).
pub fn estimate_log(log: &Log, mode: Mode, gain: f64) -> Result<Estimate, BoxError> {
    let model = crate::sim::aerobat_model()?;
    estimate_log_with::<generated::aerobat::Model, 8, 14>(&model, log, mode, gain)
}

/// One side for the Joints mode: its centre of pressure and the coordinates that move it.
#[derive(Clone, Debug)]
struct Side {
    body: usize,
    /// Centre of pressure in `body`'s frame.
    point: Vector3<f64>,
    /// Coordinates of the chain (root to wing).
    coords: Vec<usize>,
}

/// The sides for the Joints mode: every aero-carrying body with no aero-carrying descendant.
fn sides(model: &Model, kin: &Kinematics) -> Result<Vec<Side>, String> {
    let aero = crate::aero::Aero::from_model(model)?;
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
        let (mut m2, mut m3) = (0.0, 0.0);
        for st in aero.strips.iter().filter(|s| chain.contains(&s.body)) {
            let r = (f.origin[st.body] + f.rotation[st.body] * st.point - shoulder).norm();
            m2 += r * r * st.area;
            m3 += r * r * r * st.area;
        }
        if m2 <= 0.0 {
            return Err(format!(
                "side '{}': plates have no area",
                model.bodies[leaf].name
            ));
        }
        let r_cp = m3 / m2;
        // The leaf plate's quarter-chord line: bisection for |x(y) − shoulder| = r_cp.
        let surf = aero
            .surfaces
            .iter()
            .find(|s| s.body == leaf)
            .ok_or("aero leaf without surface")?;
        let xq = surf.x_le - 0.25 * surf.chord;
        let dist = |y: f64| {
            (f.origin[leaf] + f.rotation[leaf] * Vector3::new(xq, y, 0.0) - shoulder).norm()
        };
        let (mut lo, mut hi) = (surf.y_start, surf.y_end);
        let y = if dist(hi) <= r_cp {
            hi
        } else if dist(lo) >= r_cp {
            lo
        } else {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if dist(mid) < r_cp { lo = mid } else { hi = mid }
            }
            0.5 * (lo + hi)
        };
        let mut coords = Vec::new();
        for &b in &chain {
            for j in &model.bodies[b].joints {
                coords.push(j.coordinate);
            }
        }
        out.push(Side {
            body: leaf,
            point: Vector3::new(xq, y, 0.0),
            coords,
        });
    }
    Ok(out)
}

/// Least-squares force at a side's centre of pressure from the aerodynamic joint torques
/// (joint rows of r). Uses an SVD pseudo-inverse (rank-tolerant).
fn fit_side(kin: &Kinematics, f: &Frames, side: &Side, r_joints: &[f64]) -> Vector3<f64> {
    let x = f.origin[side.body] + f.rotation[side.body] * side.point;
    // Rows: τ_c = (axis_c × (x − pivot_c)) · f  for the side's coordinates (at most 8).
    let mut a = SMatrix::<f64, 8, 3>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for (row, &c) in side.coords.iter().enumerate().take(8) {
        let pivot = f.origin[kin.coordinate_body(c)];
        let jc = f.axis[c].cross(&(x - pivot));
        for k in 0..3 {
            a[(row, k)] = jc[k];
        }
        b[row] = r_joints[c];
    }
    let svd = a.svd(true, true);
    svd.solve(&b, 1e-9 * svd.singular_values.max())
        .unwrap_or_else(|_| SVector::zeros())
}

/// The Joints-mode map from aerodynamic joint torques to one force per side at each wing's
/// centre of pressure (see the module documentation), for any model with `aero` surfaces.
#[derive(Clone, Debug)]
pub struct CopFit {
    kin: Kinematics,
    frames: Frames,
    sides: Vec<Side>,
}

impl CopFit {
    /// Finds the sides and their centres of pressure.
    pub fn new(model: &Model) -> Result<Self, String> {
        let kin = Kinematics::new(model);
        let sides = sides(model, &kin)?;
        Ok(CopFit {
            frames: kin.frames(),
            kin,
            sides,
        })
    }

    /// Each side's wing body and centre of pressure in that body's frame.
    pub fn centres(&self) -> Vec<(usize, Vector3<f64>)> {
        self.sides.iter().map(|s| (s.body, s.point)).collect()
    }

    /// Total force (world) of the per-side least-squares fit to the joint torques `tau_joints`
    /// (one per coordinate) at configuration (R_B, p_B, θ) and velocity v.
    pub fn fit(
        &mut self,
        rotation: &Matrix3<f64>,
        position: &Vector3<f64>,
        joints: &[f64],
        v: &[f64],
        tau_joints: &[f64],
    ) -> Vector3<f64> {
        self.kin
            .update(&mut self.frames, rotation, position, joints, v);
        let mut total = Vector3::zeros();
        for s in &self.sides {
            total += fit_side(&self.kin, &self.frames, s, tau_joints);
        }
        total
    }
}

/// Uniform sample interval of a log's `t` column (checked to 1 %).
pub fn sample_interval(log: &Log) -> Result<f64, LogError> {
    let t = log.require("t")?;
    if t.len() < 2 {
        return Err(LogError {
            file: "<log>".into(),
            line: None,
            column: Some("t".into()),
            message: "at least two samples are needed".into(),
        });
    }
    let h = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    for (i, w) in t.windows(2).enumerate() {
        let dt = w[1] - w[0];
        if (dt - h).abs() > 0.01 * h {
            return Err(LogError {
                file: "<log>".into(),
                line: Some(i + 3),
                column: Some("t".into()),
                message: format!(
                    "sampling is not uniform: interval {dt:e} s differs from the mean {h:e} s by more than 1 %"
                ),
            });
        }
    }
    Ok(h)
}

/// [`estimate_log`] for any floating-base compiled model `D` of `model`.
pub fn estimate_log_with<D, const NJ: usize, const NV: usize>(
    model: &Model,
    log: &Log,
    mode: Mode,
    gain: f64,
) -> Result<Estimate, BoxError>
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
    let qd: Vec<&[f64]> = model
        .coordinates
        .iter()
        .map(|c| col(&qd_column(c)))
        .collect::<Result<_, _>>()?;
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
    let t = col("t")?;
    let h = sample_interval(log)?;
    let mut obs = MomentumObserver::<D, NV>::uniform(gain, 1.0 / h)?;
    let mut cop = if mode == Mode::Joints {
        Some(CopFit::new(model)?)
    } else {
        None
    };
    let n = log.len();
    let mut out = Estimate {
        t: t.to_vec(),
        force: Vec::with_capacity(n),
        torque: Vec::with_capacity(n),
    };
    let mut held = SVector::<f64, NV>::zeros();
    for k in 0..n {
        let rotation = Matrix3::from_fn(|i, j| base[3 * i + j][k]);
        let position = Vector3::new(base[9][k], base[10][k], base[11][k]);
        let joints = SVector::<f64, NJ>::from_fn(|i, _| q[i][k]);
        let mut v = SVector::<f64, NV>::zeros();
        for i in 0..6 {
            v[i] = base[12 + i][k];
        }
        for i in 0..NJ {
            v[6 + i] = qd[i][k];
        }
        let cfg = FloatingConfig {
            rotation,
            position,
            joints,
        };
        let mut known = SVector::<f64, NV>::zeros();
        if mode == Mode::LoadCell {
            let f_world = rotation * Vector3::new(lc[0][k], lc[1][k], lc[2][k]);
            for i in 0..3 {
                known[i] = -lc[3 + i][k];
                known[3 + i] = -f_world[i];
            }
        }
        let r = *obs
            .step_held(&cfg, &v, &known, &held)
            .map_err(|e| format!("log line {}: {e}", k + 2))?;
        // The command issued at this sample acts over the next interval.
        for i in 0..NJ {
            held[6 + i] = tau[i][k];
        }
        match mode {
            Mode::Free | Mode::LoadCell => {
                out.force.push([r[3], r[4], r[5]]);
                out.torque.push([r[0], r[1], r[2]]);
            }
            Mode::Joints => {
                let total = match cop.as_mut() {
                    Some(c) => c.fit(
                        &rotation,
                        &position,
                        joints.as_slice(),
                        v.as_slice(),
                        &r.as_slice()[6..],
                    ),
                    None => Vector3::zeros(),
                };
                out.force.push([total.x, total.y, total.z]);
                out.torque.push([f64::NAN; 3]);
            }
        }
    }
    Ok(out)
}
