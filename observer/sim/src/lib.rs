//! Simulator of the tethered rig and of free flight (observer/doc/DESIGN.md §6).
//!
//! # Dynamics and integration
//! `M(q) v̇ + C(q, v) v + G(q) = τ_motor + τ_aero + τ_ext` with the compiled model `D`
//! (allocation-free, static nalgebra). Each sample interval h = 1/rate is one classical RK4
//! step; the rotation is integrated on SO(3) by Runge–Kutta–Munthe-Kaas: every stage writes
//! R = R_k exp(S(ξ)), and ξ obeys ξ̇ = dexp⁻¹_ξ(ω_B) ≈ ω − ½ ξ × ω + 1/12 ξ × (ξ × ω) (the
//! series is truncated past the first term that matters at fourth order). R therefore only
//! ever moves by exact rotations and stays on SO(3) to round-off (tested), with no
//! re-orthonormalization.
//!
//! - **Free flight**: the whole 14×14 system, v̇ = M⁻¹(τ − C v − G) by a static Cholesky solve
//!   (on the stack, unrolled for the static size).
//! - **Tethered rig**: the body is clamped at R_B = R_y(pitch), p_B = 0, v_B = 0, so only the
//!   joint block moves: θ̈ = M_jj⁻¹ (τ_j − (C v + G)_j) (8×8 Cholesky). The clamp's
//!   generalized force is what the body rows then need:
//!   τ_clamp = (M v̇ + C v + G − τ_aero)_body. Its ω_B rows are the torque about the body origin
//!   in the body frame and its ṗ_B rows the force in the world frame (observer/doc/DESIGN.md §4), so the load
//!   cell, which reads the wrench the robot exerts on the sensor in the body frame about the
//!   body origin, is `lc_f = −R_Bᵀ τ_clamp[3..6]`, `lc_t = −τ_clamp[0..3]`.
//!
//! # Control
//! A digital computed-torque + PD controller samples the true state at every sample and holds
//! its command over the interval (zero-order hold); that command is the logged `tau_NAME`.
//! With a_d = θ̈_d + K_d (θ̇_d − θ̇) + K_p (θ_d − θ):
//! - tethered: τ_m = M_jj a_d + (C v + G)_j;
//! - free flight: the base reacts, so the controller uses the reduced (Schur complement)
//!   inertia, τ_m = (M_jj − M_jb M_bb⁻¹ M_bj) a_d + b_j − M_jb M_bb⁻¹ b_b with b = C v + G.
//!
//! It does not know the aerodynamic forces, which the PD loop rejects.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod aero;
pub mod gait;
pub mod rig;
pub mod scenario;
pub mod sensors;

/// The kinematics layer, shared with the estimator (re-exported from `rbd`).
pub use rbd::kinematics;

pub use rig::{
    GenerateOptions, Grid, Manifest, ManifestEntry, RigConfig, aerobat_model, generate_grid,
    generate_grid_with, log_columns, simulate_aerobat_scenario, simulate_log,
    simulate_scenario_log, truth_force,
};

use crate::aero::{Aero, AeroData, Wrench};
use crate::gait::Gait;
use generated::{Dynamics, FloatingConfig};
use kinematics::{Frames, Kinematics, exp_so3, rot_y};
use model::Model;
use nalgebra::{SMatrix, SVector, Vector3};
use std::f64::consts::PI;

/// The rig configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigKind {
    /// Body clamped to the load cell at R_B = R_y(pitch).
    Tethered,
    /// Untethered body (starts at R_y(pitch), at rest).
    Free,
}

/// One condition of the grid (the `rig` schema's, `model::rig`).
pub use model::rig::Condition;

/// Joint controller gains (per joint, the same on every joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerGains {
    /// Proportional gain (1/s²).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
}

impl ControllerGains {
    /// Gains of a critically damped (or `damping`-damped) error response at `natural_freq_hz`.
    pub fn from_bandwidth(natural_freq_hz: f64, damping: f64) -> Self {
        let wn = 2.0 * PI * natural_freq_hz;
        ControllerGains {
            kp: wn * wn,
            kd: 2.0 * damping * wn,
        }
    }
}

impl Default for ControllerGains {
    /// 60 Hz, critically damped: 15× the fastest wingbeat, stiff enough that the aerodynamic
    /// torques on the light feathering joints leave only milliradians of tracking error, and
    /// ωn h ≈ 0.05 at 7 kHz (far from the sampled loop's stability limit).
    fn default() -> Self {
        Self::from_bandwidth(60.0, 1.0)
    }
}

/// A constant external generalized force on the body rows, switched on at a sample
/// (used by the observer's step-response test).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalStep {
    /// First sample index at which it acts (it then acts over every later interval).
    pub start_sample: usize,
    /// Body rows: torque about the body origin (body frame), then force (world frame).
    pub body: [f64; 6],
}

/// Simulation settings for one run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimOptions {
    /// Tethered or free.
    pub rig: RigKind,
    /// Sample (and integration) rate (Hz).
    pub rate_hz: f64,
    /// Duration (s); the run has `round(seconds · rate) + 1` samples from t = 0.
    pub seconds: f64,
    /// Aerodynamics on (false: vacuum).
    pub aero: bool,
    /// Joint controller.
    pub gains: ControllerGains,
    /// Optional external step wrench on the body.
    pub external: Option<ExternalStep>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            rig: RigKind::Tethered,
            rate_hz: 7000.0,
            seconds: 2.0,
            aero: true,
            gains: ControllerGains::default(),
            external: None,
        }
    }
}

/// The desired joint trajectory (the gait): angle, velocity and acceleration at time t.
pub trait Trajectory<const NJ: usize> {
    /// Fills θ_d, θ̇_d, θ̈_d at time `t` (s).
    fn eval(
        &self,
        t: f64,
        q: &mut SVector<f64, NJ>,
        qd: &mut SVector<f64, NJ>,
        qdd: &mut SVector<f64, NJ>,
    );
}

/// The model's gait ([`crate::gait::Gait`], observer/doc/DESIGN.md §6) at one flapping frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct SineGait {
    /// The gait of the model's `gait` section.
    pub gait: Gait,
    /// Flapping frequency (Hz).
    pub freq_hz: f64,
}

impl SineGait {
    /// The model's `gait` section at `freq_hz`; an error names the model when it has no gait.
    pub fn from_model(model: &Model, freq_hz: f64) -> Result<Self, Error> {
        Ok(SineGait {
            gait: Gait::from_model(model)?,
            freq_hz,
        })
    }
}

impl<const NJ: usize> Trajectory<NJ> for SineGait {
    fn eval(
        &self,
        t: f64,
        q: &mut SVector<f64, NJ>,
        qd: &mut SVector<f64, NJ>,
        qdd: &mut SVector<f64, NJ>,
    ) {
        self.gait.fill(
            t,
            self.freq_hz,
            q.as_mut_slice(),
            qd.as_mut_slice(),
            qdd.as_mut_slice(),
        );
    }
}

/// The full state: configuration and generalized velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const NJ: usize, const NV: usize> {
    /// (R_B, p_B, θ).
    pub q: FloatingConfig<NJ>,
    /// [ω_B (body), ṗ_B (world), θ̇].
    pub v: SVector<f64, NV>,
}

/// What the rig produces at one sample (before sensor models).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<const NJ: usize, const NV: usize> {
    /// Time (s).
    pub t: f64,
    /// True state.
    pub state: State<NJ, NV>,
    /// Motor command held over [t, t + h) (N·m).
    pub tau_motor: SVector<f64, NJ>,
    /// Generalized acceleration over the first RK4 stage (v̇ at this sample).
    pub accel: SVector<f64, NV>,
    /// Wrench the robot exerts on the load cell, body frame about the body origin
    /// `[fx, fy, fz, tx, ty, tz]`; zeros in free flight.
    pub load_cell: [f64; 6],
    /// True total aerodynamic wrench.
    pub aero: Wrench,
    /// True generalized aerodynamic force.
    pub tau_aero: SVector<f64, NV>,
}

/// The error of this crate: a rejected simulation setup, a run that diverged, or a problem
/// with the files it reads and writes. One type for the whole crate; `main` reports it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A setup that cannot be simulated, or a run that diverged.
    #[error("simulation: {0}")]
    Sim(String),
    /// The estimator's error (a log, the embedded model).
    #[error(transparent)]
    Observer(#[from] observer::Error),
    /// A log error.
    #[error(transparent)]
    Log(#[from] observer::log::LogError),
    /// The model file, or a section a command needs that the model does not have.
    #[error(transparent)]
    Model(#[from] model::ModelError),
    /// A duration, rate or grid size out of bounds.
    #[error(transparent)]
    Range(#[from] model::rig::RangeError),
    /// A rejected `--grid` override.
    #[error(transparent)]
    Grid(#[from] model::rig::GridError),
    /// JSON (the manifest).
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// Any other invalid input or failed file operation, described in words (naming the file).
    #[error("{0}")]
    Invalid(String),
}

observer::error_from_text!(Error);

/// The rig simulator for the compiled model `D` (NV = 6 + NJ, floating base).
pub struct Simulator<D, const NJ: usize, const NV: usize> {
    kin: Kinematics,
    aero: Aero,
    frames: Frames,
    aero_data: AeroData,
    tau_aero: Vec<f64>,
    /// Off-grid scenario terms (gust, point mass); none on the nominal rig.
    scenario: scenario::Physics,
    _model: std::marker::PhantomData<D>,
}

/// Per-stage evaluation result.
struct Eval<const NV: usize> {
    m: SMatrix<f64, NV, NV>,
    b: SVector<f64, NV>,
    tau_aero: SVector<f64, NV>,
    aero: Wrench,
}

/// Solves `A x = b` for the symmetric positive-definite N×N block of `m` at (`off`, `off`)
/// (reading its lower triangle only) and the matching rows of `rhs`, by a Cholesky
/// factorization A = L Lᵀ on the stack. `None` when the block is not positive definite (or not
/// finite). Written out for the static size, so the loops unroll; nalgebra's generic
/// factorization and triangular solves were a tenth of a simulation step.
fn cholesky_solve<const N: usize, const NV: usize>(
    m: &SMatrix<f64, NV, NV>,
    rhs: &SVector<f64, NV>,
    off: usize,
) -> Option<SVector<f64, N>> {
    let mut l = [[0.0f64; N]; N];
    let mut inv_diag = [0.0f64; N];
    for j in 0..N {
        let mut d = m[(off + j, off + j)];
        for x in &l[j][..j] {
            d -= x * x;
        }
        if d <= 0.0 || d.is_nan() {
            return None;
        }
        let inv = 1.0 / d.sqrt();
        inv_diag[j] = inv;
        for i in j + 1..N {
            let mut x = m[(off + i, off + j)];
            for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                x -= a * b;
            }
            l[i][j] = x * inv;
        }
    }
    // L y = b, then Lᵀ x = y.
    let mut x = [0.0f64; N];
    for i in 0..N {
        let mut y = rhs[off + i];
        for k in 0..i {
            y -= l[i][k] * x[k];
        }
        x[i] = y * inv_diag[i];
    }
    for i in (0..N).rev() {
        let mut y = x[i];
        for k in i + 1..N {
            y -= l[k][i] * x[k];
        }
        x[i] = y * inv_diag[i];
    }
    Some(SVector::from(x))
}

/// dexp⁻¹ of so(3), truncated after the ξ² term (fourth-order accurate in RKMK).
fn dexpinv(xi: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let xw = xi.cross(w);
    w - xw * 0.5 + xi.cross(&xw) / 12.0
}

impl<D, const NJ: usize, const NV: usize> Simulator<D, NJ, NV>
where
    D: Dynamics<NV, Config = FloatingConfig<NJ>>,
{
    /// A simulator for `model`, which must be the model `D` was compiled from (checked on
    /// coordinates and base) and carry an `aero` section.
    pub fn new(model: &Model) -> Result<Self, Error> {
        if NV != NJ + 6 || !D::FLOATING || model.nv() != NV {
            return Err(Error::Sim(format!(
                "model '{}' (nv = {}) does not match the compiled model '{}' (nv = {NV}, floating base needed)",
                model.name,
                model.nv(),
                D::NAME
            )));
        }
        if model
            .coordinates
            .iter()
            .map(String::as_str)
            .ne(D::COORDINATES.iter().copied())
        {
            return Err(Error::Sim(format!(
                "model '{}': coordinates {:?} differ from the compiled model's {:?}",
                model.name,
                model.coordinates,
                D::COORDINATES
            )));
        }
        let kin = Kinematics::new(model);
        let aero = Aero::from_model(model)?;
        Ok(Simulator {
            frames: kin.frames(),
            aero_data: aero.data(),
            tau_aero: vec![0.0; NV],
            scenario: scenario::Physics::default(),
            kin,
            aero,
            _model: std::marker::PhantomData,
        })
    }

    /// The aerodynamic model in use.
    pub fn aero(&self) -> &Aero {
        &self.aero
    }

    /// Applies a scenario's gust and point mass ([`scenario::Scenario::physics`]) to every
    /// later run.
    pub fn set_scenario(&mut self, physics: scenario::Physics) {
        self.scenario = physics;
    }

    fn eval(&mut self, s: &State<NJ, NV>, t: f64, nominal_wind: f64, aero_on: bool) -> Eval<NV> {
        let mut m = D::mass_matrix(&s.q);
        let mut b = D::bias(&s.q, &s.v);
        if let Some(pm) = self.scenario.mass.as_mut() {
            pm.add_to(&s.q, &s.v, &mut m, &mut b);
        }
        let wind = self.scenario.wind(nominal_wind, t);
        let mut tau_aero = SVector::zeros();
        let mut aero = Wrench::default();
        if aero_on {
            self.kin.update(
                &mut self.frames,
                &s.q.rotation,
                &s.q.position,
                s.q.joints.as_slice(),
                s.v.as_slice(),
            );
            aero = self.aero.evaluate(
                &self.kin,
                &self.frames,
                wind,
                &mut self.aero_data,
                &mut self.tau_aero,
            );
            tau_aero = SVector::from_column_slice(&self.tau_aero);
        }
        Eval {
            m,
            b,
            tau_aero,
            aero,
        }
    }

    /// Solves for v̇ given the applied generalized force `tau`.
    fn accel(rig: RigKind, e: &Eval<NV>, tau: &SVector<f64, NV>) -> Option<SVector<f64, NV>> {
        let rhs = tau - e.b;
        match rig {
            RigKind::Free => cholesky_solve::<NV, NV>(&e.m, &rhs, 0),
            RigKind::Tethered => {
                let th = cholesky_solve::<NJ, NV>(&e.m, &rhs, 6)?;
                let mut a = SVector::<f64, NV>::zeros();
                a.fixed_rows_mut::<NJ>(6).copy_from(&th);
                Some(a)
            }
        }
    }

    fn control(
        rig: RigKind,
        e: &Eval<NV>,
        gains: &ControllerGains,
        s: &State<NJ, NV>,
        des: (&SVector<f64, NJ>, &SVector<f64, NJ>, &SVector<f64, NJ>),
    ) -> Option<SVector<f64, NJ>> {
        let th = s.q.joints;
        let thd: SVector<f64, NJ> = s.v.fixed_rows::<NJ>(6).into_owned();
        let ad = des.2 + (des.1 - thd) * gains.kd + (des.0 - th) * gains.kp;
        let mjj: SMatrix<f64, NJ, NJ> = e.m.fixed_view::<NJ, NJ>(6, 6).into_owned();
        let bj: SVector<f64, NJ> = e.b.fixed_rows::<NJ>(6).into_owned();
        match rig {
            RigKind::Tethered => Some(mjj * ad + bj),
            RigKind::Free => {
                let mbb: SMatrix<f64, 6, 6> = e.m.fixed_view::<6, 6>(0, 0).into_owned();
                let mbj: SMatrix<f64, 6, NJ> = e.m.fixed_view::<6, NJ>(0, 6).into_owned();
                let bb: SVector<f64, 6> = e.b.fixed_rows::<6>(0).into_owned();
                let chol = mbb.cholesky()?;
                let x = chol.solve(&mbj); // M_bb⁻¹ M_bj
                let y = chol.solve(&bb); // M_bb⁻¹ b_b
                Some((mjj - mbj.transpose() * x) * ad + bj - mbj.transpose() * y)
            }
        }
    }

    /// Runs one condition from t = 0, calling `sink` for every sample in order.
    ///
    /// Starts on the trajectory (θ = θ_d(0), θ̇ = θ̇_d(0)) with the body at R_y(pitch), p = 0,
    /// at rest. Allocation-free per step.
    pub fn run<T: Trajectory<NJ>>(
        &mut self,
        cond: &Condition,
        opts: &SimOptions,
        gait: &T,
        mut sink: impl FnMut(&Sample<NJ, NV>),
    ) -> Result<(), Error> {
        if !(opts.rate_hz.is_finite() && opts.rate_hz > 0.0) {
            return Err(Error::Sim(format!(
                "rate must be positive, got {}",
                opts.rate_hz
            )));
        }
        if !(opts.seconds.is_finite() && opts.seconds >= 0.0) {
            return Err(Error::Sim(format!(
                "duration must be non-negative, got {}",
                opts.seconds
            )));
        }
        let h = 1.0 / opts.rate_hz;
        let n = (opts.seconds * opts.rate_hz).round() as usize;
        let wind = cond.wind_mps;
        let (mut des_q, mut des_qd, mut des_qdd) =
            (SVector::zeros(), SVector::zeros(), SVector::zeros());
        gait.eval(0.0, &mut des_q, &mut des_qd, &mut des_qdd);
        let mut v = SVector::<f64, NV>::zeros();
        v.fixed_rows_mut::<NJ>(6).copy_from(&des_qd);
        let mut s = State {
            q: FloatingConfig {
                rotation: rot_y(cond.pitch_deg.to_radians()),
                position: Vector3::zeros(),
                joints: des_q,
            },
            v,
        };
        let rig = opts.rig;
        let diverged =
            |k: usize| Error::Sim(format!("diverged or singular mass matrix at sample {k}"));
        for k in 0..=n {
            let t = k as f64 * h;
            let mut ext = SVector::<f64, NV>::zeros();
            if let Some(x) = &opts.external
                && k >= x.start_sample
            {
                for i in 0..6 {
                    ext[i] = x.body[i];
                }
            }
            gait.eval(t, &mut des_q, &mut des_qd, &mut des_qdd);
            let e1 = self.eval(&s, t, wind, opts.aero);
            let tau_m = Self::control(rig, &e1, &opts.gains, &s, (&des_q, &des_qd, &des_qdd))
                .ok_or_else(|| diverged(k))?;
            let mut applied = ext;
            let mut joint_rows = applied.fixed_rows_mut::<NJ>(6);
            joint_rows += tau_m;
            let a1 = Self::accel(rig, &e1, &(applied + e1.tau_aero)).ok_or_else(|| diverged(k))?;
            let mut load_cell = [0.0; 6];
            if rig == RigKind::Tethered {
                let clamp = e1.m * a1 + e1.b - e1.tau_aero - applied;
                let f = s.q.rotation.transpose() * Vector3::new(clamp[3], clamp[4], clamp[5]);
                load_cell = [-f.x, -f.y, -f.z, -clamp[0], -clamp[1], -clamp[2]];
            }
            sink(&Sample {
                t,
                state: s,
                tau_motor: tau_m,
                accel: a1,
                load_cell,
                aero: e1.aero,
                tau_aero: e1.tau_aero,
            });
            if k == n {
                break;
            }
            // RK4 (RKMK on SO(3)); stage derivatives of (ξ, p, θ, v).
            let deriv = |st: &State<NJ, NV>, xi: &Vector3<f64>, a: &SVector<f64, NV>| {
                let w = Vector3::new(st.v[0], st.v[1], st.v[2]);
                let pd = Vector3::new(st.v[3], st.v[4], st.v[5]);
                let thd: SVector<f64, NJ> = st.v.fixed_rows::<NJ>(6).into_owned();
                (dexpinv(xi, &w), pd, thd, *a)
            };
            let stage = |base: &State<NJ, NV>,
                         d: &(
                Vector3<f64>,
                Vector3<f64>,
                SVector<f64, NJ>,
                SVector<f64, NV>,
            ),
                         c: f64|
             -> (State<NJ, NV>, Vector3<f64>) {
                let xi = d.0 * (c * h);
                let st = State {
                    q: FloatingConfig {
                        rotation: base.q.rotation * exp_so3(&xi),
                        position: base.q.position + d.1 * (c * h),
                        joints: base.q.joints + d.2 * (c * h),
                    },
                    v: base.v + d.3 * (c * h),
                };
                (st, xi)
            };
            let d1 = deriv(&s, &Vector3::zeros(), &a1);
            let (s2, xi2) = stage(&s, &d1, 0.5);
            let e2 = self.eval(&s2, t + 0.5 * h, wind, opts.aero);
            let a2 = Self::accel(rig, &e2, &(applied + e2.tau_aero)).ok_or_else(|| diverged(k))?;
            let d2 = deriv(&s2, &xi2, &a2);
            let (s3, xi3) = stage(&s, &d2, 0.5);
            let e3 = self.eval(&s3, t + 0.5 * h, wind, opts.aero);
            let a3 = Self::accel(rig, &e3, &(applied + e3.tau_aero)).ok_or_else(|| diverged(k))?;
            let d3 = deriv(&s3, &xi3, &a3);
            let (s4, xi4) = stage(&s, &d3, 1.0);
            let e4 = self.eval(&s4, t + h, wind, opts.aero);
            let a4 = Self::accel(rig, &e4, &(applied + e4.tau_aero)).ok_or_else(|| diverged(k))?;
            let d4 = deriv(&s4, &xi4, &a4);
            let sixth = h / 6.0;
            let xi = (d1.0 + d2.0 * 2.0 + d3.0 * 2.0 + d4.0) * sixth;
            s.q.rotation *= exp_so3(&xi);
            s.q.position += (d1.1 + d2.1 * 2.0 + d3.1 * 2.0 + d4.1) * sixth;
            s.q.joints += (d1.2 + d2.2 * 2.0 + d3.2 * 2.0 + d4.2) * sixth;
            s.v += (d1.3 + d2.3 * 2.0 + d3.3 * 2.0 + d4.3) * sixth;
            if !(s.v.iter().all(|x| x.is_finite()) && s.q.joints.iter().all(|x| x.is_finite())) {
                return Err(diverged(k + 1));
            }
        }
        Ok(())
    }
}
