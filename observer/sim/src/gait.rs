//! The flapping gait: joint angle trajectories of the crank phase (observer/doc/DESIGN.md §6).
//!
//! Read from the model file's `gait` section. The crank phase is φ = 2π f t and each joint
//! angle (rad) is one harmonic term
//!
//! ```text
//! θ = offset + amplitude · sin(φ + phase)     (form "sin", the default)
//! θ = offset + amplitude · cos(φ + phase)     (form "cos")
//! ```
//!
//! or `{"same_as": "OTHER"}`, which copies another coordinate's values. Aerobat's right side
//! copies the left: its mirrored joint axes (observer/doc/DESIGN.md §2) turn equal angles into
//! mirror-symmetric motion.
//!
//! **Downstroke.** The downstroke is the half of the wingbeat in which the stroke coordinate
//! (the plunge angle `p_L` by default) decreases. On Aerobat a positive plunge raises the wing
//! on both sides (left: Rx(p) turns the +y arm up; right: Rx(−p) turns the −y arm up), so a
//! decreasing plunge is the wing moving down. With one harmonic term the downstroke is exactly
//! half the cycle and begins where the stroke angle is at its maximum.
//!
//! ```json
//! "gait": {
//!   "stroke_coordinate": "p_L",
//!   "angles": {
//!     "p_L": {"offset": -0.4, "amplitude": 0.94, "phase": 2.4, "form": "sin"},
//!     "p_R": {"same_as": "p_L"}
//!   }
//! }
//! ```

use model::Model;
use nalgebra::DVector;
use std::f64::consts::{PI, TAU};

/// The schema's term types (`model::gait`): one harmonic of the crank phase per coordinate.
pub use model::gait::{Form, Term};

/// The gait of a model: one [`Term`] per coordinate, in model coordinate order.
#[derive(Clone, Debug, PartialEq)]
pub struct Gait {
    coordinates: Vec<String>,
    terms: Vec<Term>,
    stroke: usize,
}

impl Gait {
    /// The gait of the model's `gait` section (validated when the model was parsed: every
    /// coordinate covered, `same_as` resolved, the stroke coordinate moving). An error names
    /// the model when it has no such section.
    pub fn from_model(model: &Model) -> Result<Gait, crate::Error> {
        let section = model
            .gait
            .as_ref()
            .ok_or_else(|| model::missing_section(model, "gait"))?;
        Ok(Gait {
            coordinates: model.coordinates.clone(),
            terms: section.terms.clone(),
            stroke: section.stroke_coordinate,
        })
    }

    /// Number of coordinates.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Whether the gait has no coordinates.
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// The coordinate names, in model order.
    pub fn coordinates(&self) -> &[String] {
        &self.coordinates
    }

    /// The resolved term of each coordinate (`same_as` expanded), in model order.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// Index of the stroke coordinate (defines the downstroke).
    pub fn stroke_coordinate(&self) -> usize {
        self.stroke
    }

    /// Crank phase φ = 2π f t, wrapped to [0, 2π).
    pub fn phase(t: f64, freq_hz: f64) -> f64 {
        wrap(TAU * freq_hz * t)
    }

    /// Angles, velocities and accelerations at time `t` for flapping frequency `freq_hz`.
    pub fn angles(&self, t: f64, freq_hz: f64) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
        let n = self.len();
        let (mut q, mut qd, mut qdd) = (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n));
        self.fill(
            t,
            freq_hz,
            q.as_mut_slice(),
            qd.as_mut_slice(),
            qdd.as_mut_slice(),
        );
        (q, qd, qdd)
    }

    /// As [`Gait::angles`], into slices of length [`Gait::len`] (allocation-free).
    ///
    /// # Panics
    /// If a slice is shorter than [`Gait::len`] (a programming error, not user input).
    pub fn fill(&self, t: f64, freq_hz: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let w = TAU * freq_hz;
        // The unwrapped phase keeps derivatives exact; sin/cos wrap by themselves.
        let phi = w * t;
        for (i, term) in self.terms.iter().enumerate() {
            let (a, da, dda) = term.eval_phase(phi);
            q[i] = a;
            qd[i] = da * w;
            qdd[i] = dda * w * w;
        }
    }

    /// Whether crank phase `phase` (rad, any value) is in the downstroke: the stroke
    /// coordinate decreasing. The boundaries (extremes) count as the start of the downstroke
    /// and of the upstroke, so each half is [start, end).
    pub fn is_downstroke(&self, phase: f64) -> bool {
        let start = self.downstroke_start();
        wrap(phase - start) < PI
    }

    /// Crank phase in [0, 2π) at which the downstroke begins: the maximum of the stroke angle.
    /// The downstroke lasts half a cycle (a single harmonic term).
    pub fn downstroke_start(&self) -> f64 {
        let t = &self.terms[self.stroke];
        // Maximum of A·sin(φ + ψ): φ + ψ = π/2 for A > 0, 3π/2 for A < 0.
        let peak = if t.amplitude > 0.0 {
            0.5 * PI
        } else {
            1.5 * PI
        };
        wrap(peak - t.sin_phase())
    }

    /// Downstroke intervals in % of the wingbeat over `[0, 100·beats]`, when 0 % is at crank
    /// phase `phase_at_zero` (rad). Intervals are clipped to the range; for figures.
    pub fn downstroke_intervals_percent(&self, phase_at_zero: f64, beats: f64) -> Vec<(f64, f64)> {
        let end = 100.0 * beats.max(0.0);
        // Percent at which a downstroke starts, shifted to the first start at or before 0.
        let first = wrap(self.downstroke_start() - phase_at_zero) / TAU * 100.0;
        let mut start = if first > 0.0 { first - 100.0 } else { first };
        let mut out = Vec::new();
        while start < end {
            let (a, b) = (start.max(0.0), (start + 50.0).min(end));
            if b > a {
                out.push((a, b));
            }
            start += 100.0;
        }
        out
    }
}

/// x wrapped to [0, 2π).
fn wrap(x: f64) -> f64 {
    let r = x.rem_euclid(TAU);
    // rem_euclid may return TAU itself for tiny negative x after rounding.
    if r >= TAU { 0.0 } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn aerobat() -> Model {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/aerobat.json");
        model::load(&path).expect("aerobat model")
    }

    /// observer/doc/DESIGN.md §6 at φ = 0, written out independently of the model file.
    #[test]
    fn design_values_at_phase_zero() {
        let g = Gait::from_model(&aerobat()).expect("gait");
        let (q, _, _) = g.angles(0.0, 3.0);
        let p = -0.40 + 0.94 * 2.40f64.sin();
        let m = 0.10 * 2.40f64.sin();
        let e = -0.65 + 1.33 * 0.12f64.sin();
        let f = 0.15 * 2.40f64.cos();
        let want = [p, m, e, f, p, m, e, f];
        for (i, w) in want.iter().enumerate() {
            assert!((q[i] - w).abs() < 1e-15, "{i}: {} vs {w}", q[i]);
        }
        // Numerically: p = 0.2349..., m = 0.0675..., e = -0.4908..., f = -0.1106...
        assert!((q[0] - 0.234935).abs() < 1e-6);
        assert!((q[1] - 0.067546).abs() < 1e-6);
        assert!((q[2] + 0.490783).abs() < 1e-6);
        assert!((q[3] + 0.110609).abs() < 1e-6);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let g = Gait::from_model(&aerobat()).expect("gait");
        let f = 3.5;
        let h = 1e-6;
        for &t in &[0.0, 0.0123, 0.1, 0.37, 1.9] {
            let (q, qd, qdd) = g.angles(t, f);
            let (qp, qdp, _) = g.angles(t + h, f);
            let (qm, qdm, _) = g.angles(t - h, f);
            for i in 0..g.len() {
                let fd = (qp[i] - qm[i]) / (2.0 * h);
                let fdd = (qdp[i] - qdm[i]) / (2.0 * h);
                assert!(
                    (qd[i] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "qd {i} at {t}"
                );
                assert!(
                    (qdd[i] - fdd).abs() < 1e-5 * (1.0 + fdd.abs()),
                    "qdd {i} at {t}"
                );
                let fdd2 = (qp[i] - 2.0 * q[i] + qm[i]) / (h * h);
                assert!((qdd[i] - fdd2).abs() < 1e-2 * (1.0 + fdd.abs()), "qdd2 {i}");
            }
        }
    }

    #[test]
    fn downstroke_is_plunge_decreasing() {
        let g = Gait::from_model(&aerobat()).expect("gait");
        assert_eq!(g.stroke_coordinate(), 0);
        // p = -0.4 + 0.94 sin(φ + 2.4) peaks at φ = π/2 − 2.4 + 2π.
        let start = g.downstroke_start();
        assert!((start - (0.5 * PI - 2.4 + TAU)).abs() < 1e-12);
        let f = 3.0;
        let mut down = 0usize;
        let n = 10_000;
        for k in 0..n {
            let t = k as f64 / (n as f64 * f);
            let (_, qd, _) = g.angles(t, f);
            let phi = Gait::phase(t, f);
            if qd[0].abs() > 1e-6 {
                assert_eq!(g.is_downstroke(phi), qd[0] < 0.0, "phase {phi}");
            }
            down += g.is_downstroke(phi) as usize;
        }
        assert_eq!(down, n / 2);
        assert!(g.is_downstroke(start));
        assert!(!g.is_downstroke(start + PI));
        assert!(g.is_downstroke(start - TAU * 3.0 + 0.1));
    }

    #[test]
    fn downstroke_intervals_for_figures() {
        let g = Gait::from_model(&aerobat()).expect("gait");
        let s = g.downstroke_start();
        assert_eq!(
            g.downstroke_intervals_percent(s, 2.0),
            vec![(0.0, 50.0), (100.0, 150.0)]
        );
        let iv = g.downstroke_intervals_percent(s - 0.5 * PI, 2.0);
        let want = [(25.0, 75.0), (125.0, 175.0)];
        assert_eq!(iv.len(), 2);
        for (a, b) in iv.iter().zip(want) {
            assert!(
                (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
                "{iv:?}"
            );
        }
        let iv = g.downstroke_intervals_percent(s + 0.5 * PI, 2.0);
        let want = [(0.0, 25.0), (75.0, 125.0), (175.0, 200.0)];
        assert_eq!(iv.len(), 3, "{iv:?}");
        for (a, b) in iv.iter().zip(want) {
            assert!(
                (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
                "{iv:?}"
            );
        }
    }

    #[test]
    fn right_side_copies_left() {
        let g = Gait::from_model(&aerobat()).expect("gait");
        let (q, qd, qdd) = g.angles(0.123, 4.0);
        for i in 0..4 {
            assert_eq!(q[i], q[i + 4]);
            assert_eq!(qd[i], qd[i + 4]);
            assert_eq!(qdd[i], qdd[i + 4]);
        }
    }

    #[test]
    fn cosine_term_with_negative_amplitude_starts_the_downstroke_at_pi() {
        let text = r#"{"name": "m", "gravity": 9.81, "base": "fixed", "coordinates": ["a", "b"],
          "bodies": [
            {"name": "root", "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]},
            {"name": "l1", "parent": "root", "joints": [{"name": "a", "axis": [1, 0, 0]}],
             "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]},
            {"name": "l2", "parent": "l1", "joints": [{"name": "b", "axis": [1, 0, 0]}],
             "mass": 1, "com": [0, 0, 0], "inertia": [1, 1, 1]}],
          "gait": {"stroke_coordinate": "b",
                   "angles": {"a": {"amplitude": 0}, "b": {"amplitude": -1, "form": "cos"}}}}"#;
        let g = Gait::from_model(&model::parse(text, "m.json").expect("valid")).expect("gait");
        assert_eq!(g.stroke_coordinate(), 1);
        // -cos(φ) peaks at φ = π.
        assert!((g.downstroke_start() - PI).abs() < 1e-12);
        let without = text.replace(r#""gait""#, r#""description""#);
        assert!(
            model::parse(&without, "m.json").is_err(),
            "description is free text"
        );
        let mut v: serde_json::Value = serde_json::from_str(text).expect("json");
        v.as_object_mut().expect("object").remove("gait");
        let m = model::parse(&v.to_string(), "m.json").expect("no gait section is valid");
        match Gait::from_model(&m) {
            Err(crate::Error::Model(e)) => assert_eq!(e.field, "gait", "{e}"),
            other => panic!("expected a missing-section error, got {other:?}"),
        }
    }
}
