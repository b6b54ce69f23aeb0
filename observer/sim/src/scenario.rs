//! Scenarios the training grid does not contain (issue 14): what a lab flying outdoors meets,
//! and what a force estimate must follow without having been trained on it.
//!
//! - [`Scenario::Gust`]: the true wind varies in time, `w(t) = w₀ − a cos(2π f_g t)` (by default
//!   0.5 → 2 m/s and back at 0.5 Hz around w₀ = 1.25 m/s). The log's `wind_mps` keeps the
//!   nominal w₀, as a slow anemometer away from the robot would read it.
//! - [`Scenario::DamagedWing`]: the chord of every plate of one side is scaled about its
//!   quarter-chord line (by default −20 % area), so the flight is asymmetric and the true Fy is
//!   no longer zero.
//! - [`Scenario::WingMass`]: a point mass (1 g by default) at the centre of one wing's plate,
//!   which the estimators' model does not have.
//!
//! The damage changes the simulated model's `aero` section ([`Scenario::apply_to_model`]); the
//! gust and the point mass are [`Physics`] that the [`super::Simulator`] applies at every stage.
//! The estimators always use the nominal model.

use super::kinematics::{Frames, Kinematics, exp_so3};
use crate::Error;
use generated::FloatingConfig;
use model::Model;
use model::rig::ScenarioName;
use nalgebra::{SMatrix, SVector, Vector3};
use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

/// Which side of the robot a scenario acts on (body e2 points left).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// The side of +e2.
    Left,
    /// The side of −e2.
    Right,
}

/// A time-varying true wind around the condition's nominal speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gust {
    /// Amplitude (m/s): `w(t) = w₀ − amplitude · cos(2π freq t)`.
    pub amplitude_mps: f64,
    /// Gust frequency (Hz).
    pub freq_hz: f64,
}

impl Gust {
    /// The true wind at time `t` for the nominal (logged) speed `nominal`.
    pub fn wind(&self, nominal: f64, t: f64) -> f64 {
        nominal - self.amplitude_mps * (TAU * self.freq_hz * t).cos()
    }
}

/// A scenario of the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scenario {
    /// The nominal rig (the training grid).
    Nominal,
    /// A gust: the true wind varies, the logged wind stays nominal.
    Gust(Gust),
    /// One side's plates keep `area_fraction` of their chord (and area).
    DamagedWing {
        /// The damaged side.
        side: Side,
        /// Remaining fraction of the area, in (0, 1].
        area_fraction: f64,
    },
    /// A point mass at the centre of one side's outermost plate.
    WingMass {
        /// The side carrying the mass.
        side: Side,
        /// Mass (kg).
        mass_kg: f64,
    },
}

/// Nominal wind (m/s) of the gust scenario's conditions: the mean of 0.5 → 2 m/s.
pub const GUST_NOMINAL_WIND_MPS: f64 = 1.25;

impl Scenario {
    /// The gust: ±0.75 m/s at 0.5 Hz (0.5 → 2 m/s and back around 1.25 m/s).
    pub const GUST: Scenario = Scenario::Gust(Gust {
        amplitude_mps: 0.75,
        freq_hz: 0.5,
    });
    /// The damaged wing: the left side's plates lose 20 % of their area.
    pub const DAMAGED_WING: Scenario = Scenario::DamagedWing {
        side: Side::Left,
        area_fraction: 0.8,
    };
    /// The model error: 1 g at the centre of the left wing.
    pub const WING_MASS: Scenario = Scenario::WingMass {
        side: Side::Left,
        mass_kg: 0.001,
    };
    /// The three off-grid scenarios, in report order.
    pub const OFF_GRID: [Scenario; 3] = [Self::GUST, Self::DAMAGED_WING, Self::WING_MASS];

    /// The name used on the command line, in manifests and in the report.
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::Nominal => "nominal",
            Scenario::Gust(_) => "gust",
            Scenario::DamagedWing { .. } => "damaged-wing",
            Scenario::WingMass { .. } => "wing-mass",
        }
    }

    /// Checks the parameters (finite, in range).
    pub fn validate(&self) -> Result<(), Error> {
        match *self {
            Scenario::Nominal => Ok(()),
            Scenario::Gust(g) => {
                if g.amplitude_mps.is_finite() && g.freq_hz.is_finite() && g.freq_hz >= 0.0 {
                    Ok(())
                } else {
                    Err(Error::Sim(format!(
                        "gust: amplitude and frequency must be finite, got {g:?}"
                    )))
                }
            }
            Scenario::DamagedWing { area_fraction, .. } => {
                if area_fraction > 0.0 && area_fraction <= 1.0 {
                    Ok(())
                } else {
                    Err(Error::Sim(format!(
                        "damaged wing: area fraction must be in (0, 1], got {area_fraction}"
                    )))
                }
            }
            Scenario::WingMass { mass_kg, .. } => {
                if mass_kg.is_finite() && (0.0..=1.0).contains(&mass_kg) {
                    Ok(())
                } else {
                    Err(Error::Sim(format!(
                        "wing mass: mass must be in [0, 1] kg, got {mass_kg}"
                    )))
                }
            }
        }
    }

    /// The scenario a model selects in its `rig` section (`"scenario"`, checked when the model
    /// was parsed), with the parameters; [`Scenario::Nominal`] when it selects none.
    pub fn from_model(model: &Model) -> Scenario {
        match model.rig.as_ref().and_then(|r| r.scenario) {
            None | Some(ScenarioName::Nominal) => Scenario::Nominal,
            Some(ScenarioName::Gust) => Scenario::GUST,
            Some(ScenarioName::DamagedWing) => Scenario::DAMAGED_WING,
            Some(ScenarioName::WingMass) => Scenario::WING_MASS,
        }
    }

    /// The model the simulator runs: the damaged wing scales the chords of that side's plates
    /// about their quarter-chord lines; every other scenario leaves the model as it is.
    pub fn apply_to_model(&self, model: &Model) -> Result<Model, Error> {
        let Scenario::DamagedWing {
            side,
            area_fraction,
        } = *self
        else {
            return Ok(model.clone());
        };
        self.validate()?;
        let mut out = model.clone();
        let plates = out
            .aero
            .as_mut()
            .ok_or_else(|| model::missing_section(model, "aero"))?;
        let mut damaged = 0;
        for s in &mut plates.surfaces {
            if side_of(model, s.body) != Some(side) {
                continue;
            }
            // Narrower about the quarter-chord line: only the area changes, not the line
            // where the strips' forces act.
            let new_chord = s.chord * area_fraction;
            s.x_le = s.x_le - 0.25 * s.chord + 0.25 * new_chord;
            s.chord = new_chord;
            damaged += 1;
        }
        if damaged == 0 {
            return Err(Error::Sim(format!(
                "damaged wing: no plate on the {side:?} side"
            )));
        }
        Ok(out)
    }

    /// The gust and point-mass terms of this scenario for `model`'s simulator.
    pub fn physics(&self, model: &Model) -> Result<Physics, Error> {
        self.validate()?;
        let mut p = Physics::default();
        match *self {
            Scenario::Gust(g) => p.gust = Some(g),
            Scenario::WingMass { side, mass_kg } => {
                let (body, point) = wing_centre(model, side)?;
                let kin = Kinematics::new(model);
                p.mass = Some(PointMass {
                    body,
                    point,
                    mass: mass_kg,
                    gravity: model.gravity,
                    frames: kin.frames(),
                    kin,
                });
            }
            _ => {}
        }
        Ok(p)
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Scenario {
    type Err = String;
    /// `nominal`, `gust`, `damaged-wing` or `wing-mass`, with the parameters.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "nominal" => Ok(Scenario::Nominal),
            "gust" => Ok(Scenario::GUST),
            "damaged-wing" | "damaged_wing" => Ok(Scenario::DAMAGED_WING),
            "wing-mass" | "wing_mass" => Ok(Scenario::WING_MASS),
            other => Err(format!(
                "unknown scenario '{other}' (expected nominal, gust, damaged-wing or wing-mass)"
            )),
        }
    }
}

/// The side of a body: the sign of the e2 offset of its ancestor attached to the root.
fn side_of(model: &Model, mut body: usize) -> Option<Side> {
    while let Some(p) = model.bodies[body].parent {
        if p == 0 {
            let y = model.bodies[body].origin[1];
            return (y != 0.0).then_some(if y > 0.0 { Side::Left } else { Side::Right });
        }
        body = p;
    }
    None
}

/// The centre of the outermost (deepest) plate of a side: its body and the plate's centre in
/// that body's frame (mid-chord, mid-span, in the plate plane).
fn wing_centre(model: &Model, side: Side) -> Result<(usize, Vector3<f64>), Error> {
    let aero = crate::aero::Aero::from_model(model)?;
    let depth = |mut b: usize| {
        let mut d = 0;
        while let Some(p) = model.bodies[b].parent {
            d += 1;
            b = p;
        }
        d
    };
    let s = aero
        .surfaces
        .iter()
        .filter(|s| side_of(model, s.body) == Some(side))
        .max_by_key(|s| depth(s.body))
        .ok_or_else(|| Error::Sim(format!("wing mass: no plate on the {side:?} side")))?;
    Ok((
        s.body,
        Vector3::new(s.x_le - 0.5 * s.chord, 0.5 * (s.y_start + s.y_end), 0.0),
    ))
}

/// A point mass fixed in a body, added to the compiled dynamics by the simulator.
#[derive(Clone, Debug)]
pub struct PointMass {
    /// Body carrying the mass.
    pub body: usize,
    /// Its position in the body's frame.
    pub point: Vector3<f64>,
    /// Mass (kg).
    pub mass: f64,
    /// Gravity (m/s², along −e3 of the world).
    pub gravity: f64,
    kin: Kinematics,
    frames: Frames,
}

/// Time step of the central difference that gives the point's velocity-product acceleration
/// J̇v (s): the truncation error is O(δ²) ≈ 1e-12 relative and the rounding ≈ 1e-16 |ẋ| / δ.
const JDOT_STEP_S: f64 = 1e-6;

impl PointMass {
    fn point_velocity(&mut self, q: &FloatingConfigRef<'_>, v: &[f64], dt: f64) -> Vector3<f64> {
        let (rot, pos, joints) = q.advanced(v, dt);
        self.kin
            .update(&mut self.frames, &rot, &pos, joints.as_slice(), v);
        self.kin
            .point_velocity(&self.frames, self.body, &self.point)
    }

    /// Adds the point mass to M and to the bias b = C v + G at (q, v):
    /// M += m Jᵀ J and b += m Jᵀ (J̇ v + g e3), with J the point's translational Jacobian.
    pub fn add_to<const NJ: usize, const NV: usize>(
        &mut self,
        q: &FloatingConfig<NJ>,
        v: &SVector<f64, NV>,
        m: &mut SMatrix<f64, NV, NV>,
        b: &mut SVector<f64, NV>,
    ) {
        let qr = FloatingConfigRef {
            rotation: &q.rotation,
            position: &q.position,
            joints: q.joints.as_slice(),
        };
        let vs = v.as_slice();
        let ahead = self.point_velocity(&qr, vs, JDOT_STEP_S);
        let behind = self.point_velocity(&qr, vs, -JDOT_STEP_S);
        let mut acc = (ahead - behind) / (2.0 * JDOT_STEP_S);
        acc.z += self.gravity;
        // Frames at q itself, for the Jacobian rows Jᵀ e_k.
        self.point_velocity(&qr, vs, 0.0);
        let x = self.frames.origin[self.body] + self.frames.rotation[self.body] * self.point;
        let lever = x - self.frames.origin[self.body];
        let mut rows = [[0.0; NV]; 3];
        for (k, row) in rows.iter_mut().enumerate() {
            let mut e = Vector3::zeros();
            e[k] = 1.0;
            self.kin
                .add_wrench(&self.frames, self.body, &e, &lever.cross(&e), row);
        }
        for i in 0..NV {
            for k in 0..3 {
                b[i] += self.mass * rows[k][i] * acc[k];
            }
            for j in 0..NV {
                m[(i, j)] += self.mass * (0..3).map(|k| rows[k][i] * rows[k][j]).sum::<f64>();
            }
        }
    }
}

/// A borrowed configuration (R_B, p_B, θ) of any size.
struct FloatingConfigRef<'a> {
    rotation: &'a nalgebra::Matrix3<f64>,
    position: &'a Vector3<f64>,
    joints: &'a [f64],
}

impl FloatingConfigRef<'_> {
    /// The configuration reached after `dt` at constant velocity v (R_B exp(S(ω_B dt))).
    fn advanced(&self, v: &[f64], dt: f64) -> (nalgebra::Matrix3<f64>, Vector3<f64>, Vec<f64>) {
        let w = Vector3::new(v[0], v[1], v[2]);
        let pd = Vector3::new(v[3], v[4], v[5]);
        let joints = self
            .joints
            .iter()
            .zip(&v[6..])
            .map(|(q, qd)| q + qd * dt)
            .collect();
        (
            self.rotation * exp_so3(&(w * dt)),
            self.position + pd * dt,
            joints,
        )
    }
}

/// What the simulator adds at every stage for a scenario: a time-varying wind, a point mass.
#[derive(Clone, Debug, Default)]
pub struct Physics {
    /// The gust, if any.
    pub gust: Option<Gust>,
    /// The point mass, if any.
    pub mass: Option<PointMass>,
}

impl Physics {
    /// The true wind at `t` for the condition's nominal wind.
    pub fn wind(&self, nominal: f64, t: f64) -> f64 {
        match &self.gust {
            Some(g) => g.wind(nominal, t),
            None => nominal,
        }
    }
}

/// The held-out conditions of each off-grid scenario: (frequency Hz, nominal wind m/s, pitch °).
/// None of them is used for training; the gust's nominal wind is [`GUST_NOMINAL_WIND_MPS`].
pub fn scenario_conditions(scenario: &Scenario, quick: bool) -> Vec<super::Condition> {
    let wind = |w: f64| match scenario {
        Scenario::Gust(_) => GUST_NOMINAL_WIND_MPS,
        _ => w,
    };
    let all = [
        (3.0, 1.0, -5.0),
        (3.5, 1.5, -10.0),
        (4.0, 2.0, -15.0),
        (2.5, 0.5, 0.0),
    ];
    let n = if quick { 2 } else { all.len() };
    all[..n]
        .iter()
        .map(|&(freq_hz, w, pitch_deg)| super::Condition {
            freq_hz,
            wind_mps: wind(w),
            pitch_deg,
        })
        .collect()
}
