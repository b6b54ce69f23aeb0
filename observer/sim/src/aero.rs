//! Quasi-steady blade-element aerodynamics, the synthetic ground truth (observer/doc/DESIGN.md §6).
//!
//! # Model
//! Each surface of the model's `aero` section is a flat plate in its body's x–y plane (normal
//! n = e3 of the body), spanning `y_start..y_end` of the body frame, with its leading edge at
//! `x = x_le` and its chord running along −x. It is cut into `strips` equal spanwise strips.
//! Each strip's force acts at its quarter-chord point `(x_le − chord/4, y_mid, 0)`.
//!
//! For a strip with span axis s (body e2 in the world) and normal n (body e3 in the world):
//! - the relative air velocity is u = w − v_point, with the wind w = −U e1 (world: the air
//!   moves toward the robot's front) and v_point the strip's quarter-chord velocity;
//! - only the chordwise part u⊥ = u − (u·s) s acts (spanwise flow is ignored, as usual for blade
//!   elements);
//! - the angle of attack is measured from the plate plane, α = asin(|u⊥·n| / |u⊥|) ∈ [0°, 90°];
//!   which face the air hits is carried by the sign of u⊥·n, not by α;
//! - drag acts along û = u⊥/|u⊥| (with the air);
//! - lift acts perpendicular to û, in the plane of û and n (the plane normal to the span), on
//!   the side of n_s = sign(û·n) n, i.e. l = normalize(n_s − (n_s·û) û). Both lift and drag
//!   then push the plate the way the air moves through it;
//! - magnitudes: ½ ρ |u⊥|² A C_L(α) and ½ ρ |u⊥|² A C_D(α), A = chord × strip width, with
//!   Dickinson's fits C_L = 0.225 + 1.58 sin(2.13α − 7.20°), C_D = 1.92 − 1.55 cos(2.04α −
//!   9.82°), α in degrees (evaluated through a [`CoefficientTable`], equal to the formulas to
//!   ~1e-10).
//!
//! The simulator evaluates all strips of a plate together in the body frame ([`Aero::evaluate`]);
//! [`Aero::strip_force`] is the same force for one strip in world vectors (tests compare them).
//!
//! At α = 0 the fit's C_L(0) = 0.027 is applied along +n (a small discontinuity of the fit
//! itself, since the fit is only defined on 0–90°).
//!
//! # Outputs
//! The generalized force τ_aero = Σ J_xᵀ f (observer/doc/DESIGN.md §4), and the total aerodynamic wrench: the
//! force in the world frame and the torque about the body (root) origin in the body frame. Both
//! wrench parts are exactly the body rows of τ_aero (ṗ_B rows and ω_B rows), which is what the
//! observer's free-flight and load-cell modes estimate.

use model::Model;
use nalgebra::Vector3;
use rbd::kinematics::{Frames, Kinematics};

/// Dickinson's lift coefficient, α in degrees (0–90).
pub fn lift_coefficient(alpha_deg: f64) -> f64 {
    0.225 + 1.58 * (2.13 * alpha_deg - 7.20).to_radians().sin()
}

/// Dickinson's drag coefficient, α in degrees (0–90).
pub fn drag_coefficient(alpha_deg: f64) -> f64 {
    1.92 - 1.55 * (2.04 * alpha_deg - 9.82).to_radians().cos()
}

/// d C_L / dα (per degree).
fn lift_slope(alpha_deg: f64) -> f64 {
    1.58 * 2.13 * (2.13 * alpha_deg - 7.20).to_radians().cos() * std::f64::consts::PI / 180.0
}

/// d C_D / dα (per degree).
fn drag_slope(alpha_deg: f64) -> f64 {
    1.55 * 2.04 * (2.04 * alpha_deg - 9.82).to_radians().sin() * std::f64::consts::PI / 180.0
}

/// Nodes per half of the coefficient table.
const TABLE_NODES: usize = 257;

/// Dickinson's C_L and C_D tabulated against tan α on 0–45° and against cot α on 45–90° (both
/// variables in [0, 1], where α = atan x or 90° − atan x is smooth), with exact slopes,
/// evaluated by cubic Hermite interpolation. It agrees with [`lift_coefficient`] and
/// [`drag_coefficient`] to about 1e-10 (tested) and needs no trigonometric call per strip: the
/// strip geometry gives the air velocity's normal and chordwise components, whose ratio is
/// tan α, with one division and no square root on the way to the table.
///
/// Each interval's Hermite cubic is stored expanded in powers of the local coordinate t (one
/// 64-byte row per interval: C_L's four coefficients, then C_D's), so an evaluation is one row
/// read and two Horner chains.
#[derive(Clone, Debug, PartialEq)]
pub struct CoefficientTable {
    /// Per interval of the tan-α half then the cot-α half: C_L = c0 + c1 t + c2 t² + c3 t³
    /// (entries 0..4) and likewise C_D (entries 4..8), t ∈ [0, 1] across the interval.
    rows: Vec<[f64; 8]>,
}

/// Intervals per half of the table (so x = tan α or cot α is cut into steps of 1/INTERVALS).
const INTERVALS: usize = TABLE_NODES - 1;

/// The cubic through (0, y0), (1, y1) with slopes m0, m1 (per unit t), as c0 + c1 t + c2 t² + c3 t³.
fn hermite_coefficients(y0: f64, m0: f64, y1: f64, m1: f64) -> [f64; 4] {
    [
        y0,
        m0,
        -3.0 * y0 - 2.0 * m0 + 3.0 * y1 - m1,
        2.0 * y0 + m0 - 2.0 * y1 + m1,
    ]
}

impl Default for CoefficientTable {
    fn default() -> Self {
        let step = 1.0 / INTERVALS as f64;
        let deg = 180.0 / std::f64::consts::PI;
        let mut rows = Vec::with_capacity(2 * INTERVALS);
        for half in 0..2 {
            // Per node: (C_L, dC_L·step, C_D, dC_D·step).
            let node = |i: usize| {
                let x = i as f64 * step;
                // α(x) and dα/dx in degrees: x = tan α on the first half, cot α on the second.
                let (alpha, dadx) = if half == 0 {
                    (x.atan() * deg, deg / (1.0 + x * x))
                } else {
                    (90.0 - x.atan() * deg, -deg / (1.0 + x * x))
                };
                [
                    lift_coefficient(alpha),
                    lift_slope(alpha) * dadx * step,
                    drag_coefficient(alpha),
                    drag_slope(alpha) * dadx * step,
                ]
            };
            for i in 0..INTERVALS {
                let (a, b) = (node(i), node(i + 1));
                let l = hermite_coefficients(a[0], a[1], b[0], b[1]);
                let d = hermite_coefficients(a[2], a[3], b[2], b[3]);
                rows.push([l[0], l[1], l[2], l[3], d[0], d[1], d[2], d[3]]);
            }
        }
        CoefficientTable { rows }
    }
}

impl CoefficientTable {
    /// (C_L, C_D) at α (degrees, clamped to 0–90).
    pub fn eval(&self, alpha_deg: f64) -> (f64, f64) {
        let a = alpha_deg.clamp(0.0, 90.0).to_radians();
        self.eval_sin_cos(a.sin(), a.cos())
    }

    /// (C_L, C_D) from sin α and cos α (both in [0, 1], α in 0–90°); any common positive
    /// factor is allowed, so the components |u·n| and |u·c| of the air velocity do as well.
    #[inline]
    pub fn eval_sin_cos(&self, sin_a: f64, cos_a: f64) -> (f64, f64) {
        let (sin_a, cos_a) = (sin_a.max(0.0), cos_a.max(0.0));
        let (lo, hi, base) = if sin_a <= cos_a {
            (sin_a, cos_a, 0)
        } else {
            (cos_a, sin_a, INTERVALS)
        };
        // x = tan α (first half) or cot α (second half), in [0, 1].
        let x = if hi > 0.0 { lo / hi } else { 0.0 };
        let u = x * INTERVALS as f64;
        let i = (u as usize).min(INTERVALS - 1);
        let t = u - i as f64;
        let c = &self.rows[base + i];
        (
            ((c[3] * t + c[2]) * t + c[1]) * t + c[0],
            ((c[7] * t + c[6]) * t + c[5]) * t + c[4],
        )
    }
}

/// One blade-element strip.
#[derive(Clone, Debug, PartialEq)]
pub struct Strip {
    /// Body index in the model.
    pub body: usize,
    /// Quarter-chord point, body frame.
    pub point: Vector3<f64>,
    /// Plate area of the strip (m²).
    pub area: f64,
}

pub use model::plates::Surface;

/// The aerodynamic model of a robot: plates cut into strips.
#[derive(Clone, Debug, PartialEq)]
pub struct Aero {
    /// Air density (kg/m³).
    pub rho: f64,
    /// The surfaces, as in the model file.
    pub surfaces: Vec<Surface>,
    /// All strips of all surfaces.
    pub strips: Vec<Strip>,
    /// One entry per surface: the strips' shared geometry (what [`Aero::evaluate`] runs on).
    plates: Vec<Plate>,
    nbodies: usize,
    table: CoefficientTable,
}

/// The strips of one surface as [`Aero::evaluate`] uses them: every strip of a plate lies on the
/// line (x_q, y, 0) of its body's frame, so the air velocity at a strip is affine in its y and
/// all the plate's strips share one frame transformation.
#[derive(Clone, Debug, PartialEq)]
struct Plate {
    body: usize,
    /// Quarter-chord x (body frame).
    x_q: f64,
    /// ½ ρ × strip area.
    half_rho_area: f64,
    /// The plate's strips: `strips[first..first + count]`.
    first: usize,
    count: usize,
}

/// Total aerodynamic wrench.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    /// Force, world frame (N).
    pub force: Vector3<f64>,
    /// Torque about the body origin, body frame (N·m).
    pub torque: Vector3<f64>,
}

/// Per-call scratch of [`Aero::evaluate`] (per-body force and moment accumulators).
#[derive(Clone, Debug)]
pub struct AeroData {
    force: Vec<Vector3<f64>>,
    moment: Vec<Vector3<f64>>,
}

impl AeroData {
    /// The aerodynamic force (world) on body `b` from the last [`Aero::evaluate`]: what the
    /// tests compare a per-side estimate with.
    pub fn body_force(&self, b: usize) -> Vector3<f64> {
        self.force[b]
    }
}

impl Aero {
    /// The aerodynamics of the model's `aero` section (validated when the model was parsed,
    /// `model::plates`); an error names the model when it has none.
    pub fn from_model(model: &Model) -> Result<Self, crate::Error> {
        let geometry = model::plates::Plates::from_model(model)?;
        let (rho, n) = (geometry.rho, geometry.strips);
        let mut strips = Vec::new();
        let mut plates = Vec::new();
        for surf in &geometry.surfaces {
            let x_q = surf.x_quarter_chord();
            let dy = (surf.y_end - surf.y_start) / n as f64;
            plates.push(Plate {
                body: surf.body,
                x_q,
                half_rho_area: 0.5 * rho * surf.chord * dy.abs(),
                first: strips.len(),
                count: n,
            });
            for (y, area) in geometry.strips_of(surf) {
                strips.push(Strip {
                    body: surf.body,
                    point: Vector3::new(x_q, y, 0.0),
                    area,
                });
            }
        }
        let surfaces = geometry.surfaces;
        Ok(Aero {
            rho,
            surfaces,
            strips,
            plates,
            nbodies: model.bodies.len(),
            table: CoefficientTable::default(),
        })
    }

    /// Scratch for [`Aero::evaluate`].
    pub fn data(&self) -> AeroData {
        AeroData {
            force: vec![Vector3::zeros(); self.nbodies],
            moment: vec![Vector3::zeros(); self.nbodies],
        }
    }

    /// The force (world) on one strip for relative air velocity `u` (world), span axis `s` and
    /// plate normal `n` (unit, world).
    pub fn strip_force(
        &self,
        area: f64,
        u: &Vector3<f64>,
        s: &Vector3<f64>,
        n: &Vector3<f64>,
    ) -> Vector3<f64> {
        let u_perp = u - s * u.dot(s);
        let speed2 = u_perp.norm_squared();
        if speed2 < 1e-24 {
            return Vector3::zeros();
        }
        let speed = speed2.sqrt();
        let u_hat = u_perp / speed;
        let un = u_hat.dot(n);
        // sin α = |û·n|; cos α = |l| below.
        let sin_a = un.abs().min(1.0);
        let n_s = if un < 0.0 { -n } else { *n };
        let l = n_s - u_hat * sin_a;
        // |l| = cos α, since n_s and û are unit vectors and n_s·û = sin α.
        let l_norm = (1.0 - sin_a * sin_a).max(0.0).sqrt();
        let q = 0.5 * self.rho * speed2 * area;
        let (cl, cd) = self.table.eval_sin_cos(sin_a, l_norm);
        let mut f = u_hat * (q * cd);
        if l_norm > 1e-12 {
            f += l * (q * cl / l_norm);
        }
        f
    }

    /// Evaluates the aerodynamics after `kin.update(frames, …)`. Writes the generalized force
    /// into `tau` (length nv, overwritten) and returns the total wrench.
    pub fn evaluate(
        &self,
        kin: &Kinematics,
        frames: &Frames,
        wind_mps: f64,
        data: &mut AeroData,
        tau: &mut [f64],
    ) -> Wrench {
        tau.iter_mut().for_each(|x| *x = 0.0);
        data.force.iter_mut().for_each(|x| *x = Vector3::zeros());
        data.moment.iter_mut().for_each(|x| *x = Vector3::zeros());
        let wind = Vector3::new(-wind_mps, 0.0, 0.0);
        for p in &self.plates {
            let b = p.body;
            let r = &frames.rotation[b];
            // In the body frame (chord axis e1, span e2, normal e3), a strip at (x_q, y, 0) sees
            // the air velocity u = U − ω × (x_q, y, 0), with U the air velocity relative to the
            // body origin: u_x = U_x + ω_z y, u_z = U_z + ω_y x_q − ω_x y. The span part u_y is
            // dropped (blade elements), so each strip is a 2-D problem in the (e1, e3) plane:
            // û = (u_x, u_z)/|u⊥|, sin α = |u_z|/|u⊥|, cos α = |u_x|/|u⊥|, and the lift
            // direction l̂ = n_s − sin α û normalized is σ (−u_z, u_x)/|u⊥| with
            // σ = sign(u_z) sign(u_x) (sign(0) = +1 for u_z, as in [`Aero::strip_force`]).
            let air = r.tr_mul(&(wind - frames.velocity[b]));
            let w = r.tr_mul(&frames.omega[b]);
            let ux0 = air.x;
            let uz0 = air.z + w.y * p.x_q;
            // Σ f_x, Σ f_z, Σ y f_x, Σ y f_z over the strips (body frame).
            let (mut fx, mut fz, mut yfx, mut yfz) = (0.0, 0.0, 0.0, 0.0);
            for st in &self.strips[p.first..p.first + p.count] {
                let y = st.point.y;
                let ux = ux0 + w.z * y;
                let uz = uz0 - w.x * y;
                let speed2 = ux * ux + uz * uz;
                // sin α : cos α = |u_z| : |u_x|; the square root is off the table's path.
                let (cl, cd) = self.table.eval_sin_cos(uz.abs(), ux.abs());
                // Selects rather than branches (the cases change from strip to strip): no force
                // in still air (|u⊥|² < 1e-24, as in `strip_force`), and no lift direction at
                // α = 90° (cos α ≤ 1e-12).
                let k = if speed2 < 1e-24 {
                    0.0
                } else {
                    p.half_rho_area * speed2.sqrt()
                };
                let kl = if ux * ux > 1e-24 * speed2 {
                    k * cl
                } else {
                    0.0
                };
                let kl = if (uz < 0.0) != (ux < 0.0) { -kl } else { kl };
                let sx = k * cd * ux - kl * uz;
                let sz = k * cd * uz + kl * ux;
                fx += sx;
                fz += sz;
                yfx += y * sx;
                yfz += y * sz;
            }
            // Force (body) (f_x, 0, f_z); moment about the body origin Σ (x_q, y, 0) × f.
            let force = Vector3::new(fx, 0.0, fz);
            let moment = Vector3::new(yfz, -p.x_q * fz, -yfx);
            data.force[b] += r * force;
            data.moment[b] += r * moment;
        }
        for b in 0..self.nbodies {
            if data.force[b] != Vector3::zeros() || data.moment[b] != Vector3::zeros() {
                kin.add_wrench(frames, b, &data.force[b], &data.moment[b], tau);
            }
        }
        // Total wrench: force (world) and torque about the root's origin in the root's frame.
        // For a floating base these equal the ṗ_B and ω_B rows of `tau`.
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        let o0 = frames.origin[0];
        for b in 0..self.nbodies {
            force += data.force[b];
            moment += (frames.origin[b] - o0).cross(&data.force[b]) + data.moment[b];
        }
        Wrench {
            force,
            torque: frames.rotation[0].transpose() * moment,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_force_is_drag_only_head_on() {
        let a = Aero {
            rho: 1.225,
            surfaces: vec![],
            strips: vec![],
            plates: vec![],
            nbodies: 0,
            table: CoefficientTable::default(),
        };
        // Air straight down through a horizontal plate: α = 90°, force along the air.
        let f = a.strip_force(
            0.01,
            &Vector3::new(0.0, 0.0, -2.0),
            &Vector3::y(),
            &Vector3::z(),
        );
        let q = 0.5 * 1.225 * 4.0 * 0.01;
        assert!((f.z + q * drag_coefficient(90.0)).abs() < 1e-11);
        assert!(f.x.abs() < 1e-12 && f.y.abs() < 1e-12);
        // Spanwise flow produces nothing.
        let f = a.strip_force(
            0.01,
            &Vector3::new(0.0, 3.0, 0.0),
            &Vector3::y(),
            &Vector3::z(),
        );
        assert_eq!(f, Vector3::zeros());
    }
}
