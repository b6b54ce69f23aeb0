//! Shared helpers of the property tests: the compiled model as nalgebra matrices, the numeric
//! reference, seeded proptest runners, random states and an RK4 integrator on SO(3) × R³ × Rⁿ.
#![allow(dead_code)] // each test file uses a different subset

use generated::ModelEntry;
use model::Model;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use rbd::reference::{Data, Reference, State};

/// Cases per property (the brief's ~64); `PROPTEST_CASES` is not consulted so runs are
/// reproducible and bounded.
pub const CASES: u32 = 64;

/// A proptest runner with a fixed seed and no failure persistence files.
pub fn runner(seed: u64, cases: u32) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes))
}

/// Every model file in `models/`, parsed.
pub fn model_files() -> Vec<Model> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("models/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| model::load(p).expect("shipped model parses"))
        .collect()
}

/// A compiled model paired with its reference.
pub struct Subject {
    /// The registry entry (possibly a test-only altered copy).
    pub entry: ModelEntry,
    /// The numeric reference of the same model file.
    pub reference: Reference,
}

/// Every model in `models/` with its compiled entry; panics if one is missing from the registry.
pub fn subjects() -> Vec<Subject> {
    model_files()
        .into_iter()
        .map(|m| {
            let entry = *generated::model(&m.name)
                .unwrap_or_else(|| panic!("model '{}' is in models/ but not compiled", m.name));
            assert_eq!(entry.nv, m.nv(), "{}: nv", m.name);
            Subject {
                entry,
                reference: Reference::new(&m),
            }
        })
        .collect()
}

/// A configuration and velocity in both layouts.
#[derive(Clone, Debug)]
pub struct Case {
    /// Reference layout.
    pub state: State,
    /// Generalized velocity.
    pub v: DVector<f64>,
}

impl Case {
    /// The registry's flat configuration slice.
    pub fn q(&self, floating: bool) -> Vec<f64> {
        flat_q(&self.state, floating)
    }
}

/// The registry's flat configuration: `[R row-major, p, θ]` or `θ`.
pub use aerobat_cli::bench::flat_q;

/// Velocity scales of "Aerobat flapping-scale" motion: body rates (rad/s), base linear velocity
/// (m/s), joint rates (rad/s). At 4 Hz the elbow's 1.33 rad amplitude moves at up to
/// 2π·4·1.33 ≈ 33 rad/s.
pub const BODY_RATE: f64 = 5.0;
/// See [`BODY_RATE`].
pub const LINEAR_RATE: f64 = 2.0;
/// See [`BODY_RATE`].
pub const JOINT_RATE: f64 = 33.0;

/// Random states: any rotation (rotation vector in a ball of radius π√3), |p| ≤ 1, θ ∈ [−π, π],
/// velocities up to the flapping scales.
pub fn case_strategy(m: &Model) -> impl Strategy<Value = Case> + use<> {
    let (nj, floating) = (m.nj(), m.base == model::Base::Floating);
    let unit = -1.0f64..1.0;
    (
        prop::array::uniform3(-std::f64::consts::PI..std::f64::consts::PI),
        prop::array::uniform3(unit.clone()),
        prop::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, nj),
        prop::collection::vec(unit, m.nv()),
    )
        .prop_map(move |(w, p, th, mut v)| {
            if floating {
                for (k, x) in v.iter_mut().enumerate() {
                    *x *= match k {
                        0..3 => BODY_RATE,
                        3..6 => LINEAR_RATE,
                        _ => JOINT_RATE,
                    };
                }
            } else {
                v.iter_mut().for_each(|x| *x *= JOINT_RATE);
            }
            Case {
                state: State {
                    rotation: if floating {
                        Rotation3::new(Vector3::from(w)).into_inner()
                    } else {
                        Matrix3::identity()
                    },
                    position: if floating {
                        Vector3::from(p)
                    } else {
                        Vector3::zeros()
                    },
                    joints: DVector::from_vec(th),
                },
                v: DVector::from_vec(v),
            }
        })
}

/// Compiled evaluation with nalgebra results.
impl Subject {
    /// Model name.
    pub fn name(&self) -> &'static str {
        self.entry.name
    }

    /// Compiled M(q).
    pub fn mass(&self, s: &State) -> DMatrix<f64> {
        let n = self.entry.nv;
        let mut out = vec![0.0; n * n];
        assert!((self.entry.mass_matrix)(
            &flat_q(s, self.entry.floating),
            &mut out
        ));
        DMatrix::from_row_slice(n, n, &out)
    }

    /// Compiled C(q, v).
    pub fn coriolis(&self, s: &State, v: &DVector<f64>) -> DMatrix<f64> {
        let n = self.entry.nv;
        let mut out = vec![0.0; n * n];
        assert!((self.entry.coriolis_matrix)(
            &flat_q(s, self.entry.floating),
            v.as_slice(),
            &mut out
        ));
        DMatrix::from_row_slice(n, n, &out)
    }

    /// Compiled G(q).
    pub fn gravity(&self, s: &State) -> DVector<f64> {
        let mut out = vec![0.0; self.entry.nv];
        assert!((self.entry.gravity)(
            &flat_q(s, self.entry.floating),
            &mut out
        ));
        DVector::from_vec(out)
    }

    fn vector(
        &self,
        f: fn(&[f64], &[f64], &mut [f64]) -> bool,
        s: &State,
        v: &DVector<f64>,
    ) -> DVector<f64> {
        let mut out = vec![0.0; self.entry.nv];
        assert!(f(&flat_q(s, self.entry.floating), v.as_slice(), &mut out));
        DVector::from_vec(out)
    }

    /// Compiled M v.
    pub fn momentum(&self, s: &State, v: &DVector<f64>) -> DVector<f64> {
        self.vector(self.entry.momentum, s, v)
    }

    /// Compiled Cᵀ v − G.
    pub fn observer_vector(&self, s: &State, v: &DVector<f64>) -> DVector<f64> {
        self.vector(self.entry.observer_vector, s, v)
    }

    /// Compiled C v + G.
    pub fn bias(&self, s: &State, v: &DVector<f64>) -> DVector<f64> {
        self.vector(self.entry.bias, s, v)
    }

    /// Fresh reference scratch.
    pub fn data(&self) -> Data {
        Data::new(&self.reference)
    }

    /// Compiled forward dynamics v̇ = M⁻¹(τ − C v − g_on·G).
    pub fn acceleration(
        &self,
        s: &State,
        v: &DVector<f64>,
        tau: &DVector<f64>,
        gravity_on: bool,
    ) -> DVector<f64> {
        let m = self.mass(s);
        let mut rhs = tau - self.bias(s, v);
        if !gravity_on {
            rhs += self.gravity(s);
        }
        m.cholesky().expect("M positive definite").solve(&rhs)
    }

    /// Kinetic energy ½ vᵀ M v from the compiled M.
    pub fn kinetic(&self, s: &State, v: &DVector<f64>) -> f64 {
        0.5 * v.dot(&(self.mass(s) * v))
    }

    /// Potential energy Σ m g z (reference kinematics; the compiled code has no U).
    pub fn potential(&self, d: &mut Data, s: &State) -> f64 {
        self.reference.potential_energy(d, s)
    }
}

/// Moves a state along velocity v for time h: R ← R exp(h ω̂), p ← p + h ṗ, θ ← θ + h θ̇.
pub fn advance(s: &State, v: &DVector<f64>, h: f64, floating: bool) -> State {
    let mut out = s.clone();
    let off = if floating {
        out.rotation = s.rotation * Rotation3::new(Vector3::new(v[0], v[1], v[2]) * h).into_inner();
        out.position += Vector3::new(v[3], v[4], v[5]) * h;
        6
    } else {
        0
    };
    for k in 0..s.joints.len() {
        out.joints[k] += h * v[off + k];
    }
    out
}

/// Ṁ along the motion by central difference on SO(3) × R³ × Rⁿ with step h.
pub fn mass_derivative(sub: &Subject, s: &State, v: &DVector<f64>, h: f64) -> DMatrix<f64> {
    let f = sub.entry.floating;
    (sub.mass(&advance(s, v, h, f)) - sub.mass(&advance(s, v, -h, f))) / (2.0 * h)
}

/// Time derivative of the configuration along v, in the embedding R⁹ × R³ × Rⁿ:
/// Ṙ = R S(ω_B), ṗ = ṗ_B, θ̇.
fn config_rate(s: &State, v: &DVector<f64>, floating: bool) -> State {
    let off = if floating { 6 } else { 0 };
    let (rotation, position) = if floating {
        let w = Vector3::new(v[0], v[1], v[2]);
        (
            s.rotation * w.cross_matrix(),
            Vector3::new(v[3], v[4], v[5]),
        )
    } else {
        (Matrix3::zeros(), Vector3::zeros())
    };
    State {
        rotation,
        position,
        joints: DVector::from_fn(s.joints.len(), |k, _| v[off + k]),
    }
}

/// s + h·ds in the embedding.
fn axpy(s: &State, ds: &State, h: f64) -> State {
    State {
        rotation: s.rotation + ds.rotation * h,
        position: s.position + ds.position * h,
        joints: &s.joints + &ds.joints * h,
    }
}

/// One classical RK4 step of (q, v) under constant τ, with R integrated as nine numbers in
/// R⁹ (Ṙ = R S(ω_B)). This is plain RK4 on a smooth ODE in Euclidean space, so its global error
/// is O(h⁴); the exact flow stays on SO(3), so R leaves SO(3) by O(h⁴) only, which is within
/// the same bound.
pub fn rk4_step(
    sub: &Subject,
    s: &State,
    v: &DVector<f64>,
    tau: &DVector<f64>,
    h: f64,
    gravity_on: bool,
) -> (State, DVector<f64>) {
    let f = sub.entry.floating;
    let k1q = config_rate(s, v, f);
    let k1v = sub.acceleration(s, v, tau, gravity_on);
    let s2 = axpy(s, &k1q, h / 2.0);
    let v2 = v + &k1v * (h / 2.0);
    let k2q = config_rate(&s2, &v2, f);
    let k2v = sub.acceleration(&s2, &v2, tau, gravity_on);
    let s3 = axpy(s, &k2q, h / 2.0);
    let v3 = v + &k2v * (h / 2.0);
    let k3q = config_rate(&s3, &v3, f);
    let k3v = sub.acceleration(&s3, &v3, tau, gravity_on);
    let s4 = axpy(s, &k3q, h);
    let v4 = v + &k3v * h;
    let k4q = config_rate(&s4, &v4, f);
    let k4v = sub.acceleration(&s4, &v4, tau, gravity_on);
    let mut next = axpy(s, &k1q, h / 6.0);
    next = axpy(&next, &k2q, h / 3.0);
    next = axpy(&next, &k3q, h / 3.0);
    next = axpy(&next, &k4q, h / 6.0);
    let v_next = v + (&k1v + &k2v * 2.0 + &k3v * 2.0 + &k4v) * (h / 6.0);
    (next, v_next)
}

/// ‖a − b‖∞ / scale.
pub fn rel_err_mat(a: &DMatrix<f64>, b: &DMatrix<f64>, scale: f64) -> f64 {
    (a - b).amax() / scale.max(f64::MIN_POSITIVE)
}

/// ‖a − b‖∞ / scale.
pub fn rel_err_vec(a: &DVector<f64>, b: &DVector<f64>, scale: f64) -> f64 {
    (a - b).amax() / scale.max(f64::MIN_POSITIVE)
}
