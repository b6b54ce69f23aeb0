//! The compiled dynamics over flat, validated batches of states (no Python here).
//!
//! Each model's typed module (`generated::NAME`) is wrapped in [`Typed`], whose batch loop is
//! monomorphized per model: one dynamic call per batch, not per state. Inputs and outputs are
//! C-order (row-major) buffers, the layout numpy gives and expects.

use core::marker::PhantomData;
use generated::{Dynamics, FixedConfig, FloatingConfig};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// One of the compiled functions of a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Function {
    /// M(q): one `(nv, nv)` output.
    MassMatrix,
    /// C(q, v): one `(nv, nv)` output.
    CoriolisMatrix,
    /// G(q): one `(nv,)` output.
    Gravity,
    /// M(q) v: one `(nv,)` output.
    Momentum,
    /// Cᵀ(q, v) v − G(q): one `(nv,)` output.
    ObserverVector,
    /// C(q, v) v + G(q): one `(nv,)` output.
    Bias,
    /// `(M, C, G)` in one fused pass: three outputs.
    MassCoriolisGravity,
}

impl Function {
    /// The Python method name.
    pub fn name(self) -> &'static str {
        match self {
            Function::MassMatrix => "mass_matrix",
            Function::CoriolisMatrix => "coriolis_matrix",
            Function::Gravity => "gravity",
            Function::Momentum => "momentum",
            Function::ObserverVector => "observer_vector",
            Function::Bias => "bias",
            Function::MassCoriolisGravity => "mass_coriolis_gravity",
        }
    }

    /// Whether the function takes the velocity v.
    pub fn needs_velocity(self) -> bool {
        !matches!(self, Function::MassMatrix | Function::Gravity)
    }

    /// Per-state output shapes: `true` for an `(nv, nv)` matrix, `false` for an `(nv,)` vector.
    pub fn outputs(self) -> &'static [bool] {
        match self {
            Function::MassMatrix | Function::CoriolisMatrix => &[true],
            Function::MassCoriolisGravity => &[true, true, false],
            _ => &[false],
        }
    }
}

/// A batch of `n` states in C order: `rotation` holds `9 n` values (R_B row-major per state),
/// `position` `3 n`, `theta` `nj n`, `velocity` `nv n` (or nothing for a function without v).
/// A fixed-base model has empty `rotation` and `position`.
#[derive(Clone, Copy, Debug)]
pub struct Batch<'a> {
    /// Number of states.
    pub n: usize,
    /// R_B of each state, row-major (floating base only).
    pub rotation: &'a [f64],
    /// p_B of each state (floating base only).
    pub position: &'a [f64],
    /// θ of each state.
    pub theta: &'a [f64],
    /// v of each state (empty when the function takes none).
    pub velocity: &'a [f64],
}

/// A model's compiled functions over batches.
pub trait Kernels {
    /// Evaluates `f` on every state of `batch`, appending output k of every state to
    /// `outs[k]` (row-major, state after state; one buffer per entry of
    /// [`Function::outputs`]). Appending to reserved buffers, rather than writing into zeroed
    /// ones, saves a pass over fresh memory. Returns false, having appended nothing, when an
    /// input has the wrong length or `outs` the wrong count; it never panics.
    fn eval(&self, f: Function, batch: &Batch<'_>, outs: &mut [Vec<f64>]) -> bool;

    /// As [`Kernels::eval`], but writes into caller buffers of exactly `n` outputs each
    /// (numpy's `out=`). Returns false, having written nothing, on any wrong length.
    fn eval_into(&self, f: Function, batch: &Batch<'_>, outs: &mut [&mut [f64]]) -> bool;

    /// Benchmark support: the same states as `batch` built into typed configurations, then
    /// `reps` timed runs of the plain Rust loop `states.iter().map(mass_coriolis_gravity)
    /// .collect::<Vec<_>>()`; returns each run's seconds. None on a malformed batch.
    fn time_rust_loop(&self, batch: &Batch<'_>, reps: usize) -> Option<Vec<f64>>;
}

/// Builds a typed configuration from one state's slices.
pub trait FromState: Sized + Copy {
    /// The configuration of state `i` of `batch`; None when a slice is too short.
    fn from_state(batch: &Batch<'_>, i: usize) -> Option<Self>;
}

fn chunk<const N: usize>(all: &[f64], i: usize) -> Option<[f64; N]> {
    all.get(i * N..(i + 1) * N)?.try_into().ok()
}

impl<const NJ: usize> FromState for FloatingConfig<NJ> {
    fn from_state(batch: &Batch<'_>, i: usize) -> Option<Self> {
        let r: [f64; 9] = chunk(batch.rotation, i)?;
        let p: [f64; 3] = chunk(batch.position, i)?;
        let theta: [f64; NJ] = chunk(batch.theta, i)?;
        Some(FloatingConfig {
            rotation: Matrix3::from_row_slice(&r),
            position: Vector3::from(p),
            joints: SVector::from(theta),
        })
    }
}

impl<const NJ: usize> FromState for FixedConfig<NJ> {
    fn from_state(batch: &Batch<'_>, i: usize) -> Option<Self> {
        let theta: [f64; NJ] = chunk(batch.theta, i)?;
        Some(FixedConfig {
            joints: SVector::from(theta),
        })
    }
}

/// The typed kernels of one compiled model `D` with `NJ` joints and `NV` velocities.
pub struct Typed<D, const NJ: usize, const NV: usize>(pub PhantomData<D>);

/// Where the outputs of a batch go, state after state.
trait Sink {
    /// Appends `values`.
    fn put(&mut self, values: &[f64]);
    /// Appends `len` values written by `write` into the destination itself.
    fn fill(&mut self, len: usize, write: impl FnOnce(&mut [f64]));
}

impl Sink for Vec<f64> {
    #[inline(always)]
    fn put(&mut self, values: &[f64]) {
        self.extend_from_slice(values);
    }

    #[inline(always)]
    fn fill(&mut self, len: usize, write: impl FnOnce(&mut [f64])) {
        let start = self.len();
        self.resize(start + len, 0.0);
        if let Some(dst) = self.get_mut(start..) {
            write(dst);
        }
    }
}

/// A caller's buffer, filled from the front (its length is checked before the batch runs).
struct Cursor<'a, 'b> {
    buf: &'a mut &'b mut [f64],
    at: usize,
}

impl Sink for Cursor<'_, '_> {
    #[inline(always)]
    fn put(&mut self, values: &[f64]) {
        let end = self.at + values.len();
        if let Some(dst) = self.buf.get_mut(self.at..end) {
            dst.copy_from_slice(values);
        }
        self.at = end;
    }

    #[inline(always)]
    fn fill(&mut self, len: usize, write: impl FnOnce(&mut [f64])) {
        let end = self.at + len;
        if let Some(dst) = self.buf.get_mut(self.at..end) {
            write(dst);
        }
        self.at = end;
    }
}

/// Puts a matrix row-major (C order).
#[inline(always)]
fn put_matrix<const N: usize>(m: &SMatrix<f64, N, N>, out: &mut impl Sink) {
    // nalgebra is column-major: written transposed straight into the destination (through a
    // temporary transpose it cost a third of the evaluation on Aerobat).
    out.fill(N * N, |dst| {
        for (i, row) in dst.chunks_exact_mut(N.max(1)).enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = m[(i, j)];
            }
        }
    });
}

impl<D, const NJ: usize, const NV: usize> Typed<D, NJ, NV>
where
    D: Dynamics<NV>,
    D::Config: FromState,
{
    fn sizes_ok(f: Function, batch: &Batch<'_>, outs: usize) -> bool {
        let n = batch.n;
        let floating = D::FLOATING;
        batch.theta.len() == n * NJ
            && batch.rotation.len() == if floating { 9 * n } else { 0 }
            && batch.position.len() == if floating { 3 * n } else { 0 }
            && batch.velocity.len() == if f.needs_velocity() { NV * n } else { 0 }
            && outs == f.outputs().len()
    }

    /// The batch loop of `f`, monomorphized per model and per kind of sink.
    fn run<S: Sink>(f: Function, batch: &Batch<'_>, outs: &mut [S]) -> bool {
        match (f, outs) {
            (Function::MassMatrix, [a]) => {
                Self::each(batch, |q, _| put_matrix(&D::mass_matrix(q), a))
            }
            (Function::CoriolisMatrix, [a]) => {
                Self::each(batch, |q, v| put_matrix(&D::coriolis_matrix(q, v), a))
            }
            (Function::Gravity, [a]) => Self::each(batch, |q, _| a.put(D::gravity(q).as_slice())),
            (Function::Momentum, [a]) => {
                Self::each(batch, |q, v| a.put(D::momentum(q, v).as_slice()))
            }
            (Function::ObserverVector, [a]) => {
                Self::each(batch, |q, v| a.put(D::observer_vector(q, v).as_slice()))
            }
            (Function::Bias, [a]) => Self::each(batch, |q, v| a.put(D::bias(q, v).as_slice())),
            (Function::MassCoriolisGravity, [a, b, c]) => Self::each(batch, |q, v| {
                let (mm, cc, gg) = D::mass_coriolis_gravity(q, v);
                put_matrix(&mm, a);
                put_matrix(&cc, b);
                c.put(gg.as_slice());
            }),
            _ => false,
        }
    }

    /// Runs `body(config, v)` for every state, in order (v is zero when the function takes
    /// none).
    #[inline(always)]
    fn each(batch: &Batch<'_>, mut body: impl FnMut(&D::Config, &SVector<f64, NV>)) -> bool {
        let zero = SVector::<f64, NV>::zeros();
        for i in 0..batch.n {
            let Some(q) = D::Config::from_state(batch, i) else {
                return false;
            };
            let v = if batch.velocity.is_empty() {
                zero
            } else {
                match chunk::<NV>(batch.velocity, i) {
                    Some(v) => SVector::from(v),
                    None => return false,
                }
            };
            body(&q, &v);
        }
        true
    }
}

impl<D, const NJ: usize, const NV: usize> Kernels for Typed<D, NJ, NV>
where
    D: Dynamics<NV>,
    D::Config: FromState,
{
    fn eval(&self, f: Function, batch: &Batch<'_>, outs: &mut [Vec<f64>]) -> bool {
        if !Self::sizes_ok(f, batch, outs.len()) {
            return false;
        }
        for (o, &matrix) in outs.iter_mut().zip(f.outputs()) {
            o.reserve(batch.n * if matrix { NV * NV } else { NV });
        }
        let mark: Vec<usize> = outs.iter().map(Vec::len).collect();
        let ok = Self::run(f, batch, outs);
        if !ok {
            for (o, m) in outs.iter_mut().zip(mark) {
                o.truncate(m);
            }
        }
        ok
    }

    fn eval_into(&self, f: Function, batch: &Batch<'_>, outs: &mut [&mut [f64]]) -> bool {
        let lengths = outs
            .iter()
            .zip(f.outputs())
            .all(|(o, &matrix)| o.len() == batch.n * if matrix { NV * NV } else { NV });
        if !Self::sizes_ok(f, batch, outs.len()) || !lengths {
            return false;
        }
        let mut cursors: Vec<Cursor<'_, '_>> =
            outs.iter_mut().map(|buf| Cursor { buf, at: 0 }).collect();
        Self::run(f, batch, &mut cursors)
    }

    fn time_rust_loop(&self, batch: &Batch<'_>, reps: usize) -> Option<Vec<f64>> {
        let mut states = Vec::with_capacity(batch.n);
        let ok = Self::each(batch, |q, v| states.push((*q, *v)));
        if !ok || batch.velocity.len() != batch.n * NV {
            return None;
        }
        let mut times = Vec::with_capacity(reps);
        for _ in 0..reps {
            let start = std::time::Instant::now();
            let out: Vec<_> = states
                .iter()
                .map(|(q, v)| D::mass_coriolis_gravity(q, v))
                .collect();
            times.push(start.elapsed().as_secs_f64());
            // Keeps the results alive (and computed) past the timing.
            std::hint::black_box(&out);
        }
        Some(times)
    }
}

/// The per-model lookups, expanded over every compiled model (`generated::for_each_model!`).
macro_rules! model_tables {
    ($($n:ident)*) => {
        /// `(total mass (kg), gravity (m/s², along −e3 of the world))` of compiled model `name`.
        pub fn mass_and_gravity(name: &str) -> Option<(f64, f64)> {
            match name {
                $(stringify!($n) => Some((generated::$n::TOTAL_MASS, generated::$n::GRAVITY)),)*
                _ => None,
            }
        }

        /// The typed kernels of compiled model `name`, if there is one.
        pub fn kernels(name: &str) -> Option<&'static (dyn Kernels + Sync)> {
            match name {
                $(stringify!($n) => Some(
                    &Typed::<generated::$n::Model, { generated::$n::NJ }, { generated::$n::NV }>(
                        core::marker::PhantomData,
                    ),
                ),)*
                _ => None,
            }
        }
    };
}
generated::for_each_model!(model_tables);
