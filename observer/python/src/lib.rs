//! `aerobat`, the Python package: the compiled dynamics, the momentum observer, the log reader
//! and the MLP regression on numpy arrays.
//!
//! Layers: [`kernels`] (typed compiled code over flat batches), [`check`] (validation with the
//! CLI's messages), [`bridge`] (every use of the `observer` crate) and this file, the only one
//! that touches Python. Every bad input raises `ValueError` (a missing file
//! `FileNotFoundError`); nothing here panics on user input.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bridge;
pub mod check;
pub mod kernels;

use check::{Input, Shape};
use kernels::{Batch, Function, Kernels};
use numpy::ndarray::{Array, IxDyn};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyFileNotFoundError, PyImportError, PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use std::path::PathBuf;

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

fn bridge_error(e: bridge::Error) -> PyErr {
    match e {
        bridge::Error::NotFound(m) => PyFileNotFoundError::new_err(m),
        bridge::Error::Invalid(m) => PyValueError::new_err(m),
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `obj` as a C-contiguous, aligned float64 numpy array, or says what it is instead.
fn float_array<'a, 'py>(
    obj: &'a Bound<'py, PyAny>,
    field: &str,
) -> PyResult<&'a Bound<'py, PyArrayDyn<f64>>> {
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        return Err(value_error(format!(
            "field '{field}': expected a numpy float64 array, got {}",
            type_name(obj)
        )));
    };
    let Ok(typed) = obj.cast::<PyArrayDyn<f64>>() else {
        let dtype = untyped
            .dtype()
            .str()
            .map(|s| s.to_string())
            .unwrap_or_else(|_| "?".into());
        return Err(value_error(format!(
            "field '{field}': expected dtype float64, got {dtype} (convert with .astype(numpy.float64))"
        )));
    };
    if !untyped.is_c_contiguous() {
        return Err(value_error(format!(
            "field '{field}': array is not C-contiguous (pass numpy.ascontiguousarray({field}))"
        )));
    }
    if !untyped.is_aligned() {
        return Err(value_error(format!(
            "field '{field}': array is not aligned (pass a copy: {field}.copy())"
        )));
    }
    Ok(typed)
}

/// Borrows a checked array for reading (numpy's borrow tracking: no copy).
fn borrow<'py>(
    a: &Bound<'py, PyArrayDyn<f64>>,
    field: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    a.try_readonly()
        .map_err(|e| value_error(format!("field '{field}': {e}")))
}

/// Borrows each checked array of a call for reading ([`borrow`]), named by its field.
fn borrow_all<'py>(
    arrays: &[&Bound<'py, PyArrayDyn<f64>>],
    names: &[&str],
) -> PyResult<Vec<PyReadonlyArrayDyn<'py, f64>>> {
    arrays
        .iter()
        .zip(names)
        .map(|(a, name)| borrow(a, name))
        .collect()
}

/// The borrowed arrays as the kernels' inputs: each one's shape and C-order values.
fn inputs<'a>(
    borrowed: &'a [PyReadonlyArrayDyn<'_, f64>],
    names: &[&str],
) -> PyResult<Vec<Input<'a>>> {
    borrowed
        .iter()
        .zip(names)
        .map(|(a, name)| {
            let data = a
                .as_slice()
                .map_err(|e| value_error(format!("field '{name}': {e}")))?;
            Ok(Input {
                shape: a.shape(),
                data,
            })
        })
        .collect()
}

fn to_numpy<'py>(
    py: Python<'py>,
    shape: Vec<usize>,
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = Array::from_shape_vec(IxDyn(&shape), data)
        .map_err(|e| value_error(format!("internal error: output shape: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// A compiled model: `Model("aerobat")`. See `models()` for the names.
///
/// A state is `(R, p, theta, v)` for a floating base (R: (3, 3) body-to-world rotation,
/// p: (3,) world position of the root's origin, theta: (nj,) joint angles in the order of
/// `coordinates`, v: (nv,) = [ω_B body frame, ṗ_B world frame, θ̇]) and `(theta, v)` for a
/// fixed base; functions of the configuration only (`mass_matrix`, `gravity`) take no v.
/// Arrays are float64 and C-contiguous; a leading axis N makes a batch (every array then has
/// it), evaluated with the GIL released. Results are new float64 arrays: (nv, nv) matrices
/// and (nv,) vectors, with a leading N for a batch. Wrong shapes, dtypes, layouts, non-finite
/// values and non-rotations raise ValueError with the message of `aerobat dynamics`.
#[pyclass(frozen, module = "aerobat", name = "Model")]
struct PyModel {
    shape: Shape,
    total_mass: f64,
    gravity: f64,
    coordinates: &'static [&'static str],
    kernels: &'static (dyn Kernels + Sync),
}

impl PyModel {
    fn call<'py>(
        &self,
        py: Python<'py>,
        f: Function,
        state: &Bound<'py, PyTuple>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        check::count(&self.shape, f, state.len()).map_err(value_error)?;
        let names = check::fields(&self.shape, f);
        let objects: Vec<Bound<'py, PyAny>> = state.iter().collect();
        let mut arrays = Vec::with_capacity(names.len());
        for (obj, name) in objects.iter().zip(names) {
            arrays.push(float_array(obj, name)?);
        }
        // A batch has one more axis than a state's first array (R: 2, theta: 1).
        let first_ndim = if names[0] == "R" { 2 } else { 1 };
        let batched = arrays[0].ndim() == first_ndim + 1;
        if let Some(out) = out {
            self.call_out(py, f, names, &arrays, batched, out)
        } else if batched {
            self.call_batch(py, f, names, &arrays)
        } else {
            self.call_single(py, f, &arrays)
        }
    }

    /// One state: the inputs are copied (a few dozen numbers, cheaper than numpy's borrow
    /// tracking) and the outputs are copied into new arrays, all with the GIL held.
    fn call_single<'py>(
        &self,
        py: Python<'py>,
        f: Function,
        arrays: &[&Bound<'py, PyArrayDyn<f64>>],
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut data = Vec::with_capacity(arrays.len());
        for a in arrays {
            data.push(a.to_vec().map_err(|e| value_error(e.to_string()))?);
        }
        let inputs: Vec<Input<'_>> = arrays
            .iter()
            .zip(&data)
            .map(|(a, d)| Input {
                shape: a.shape(),
                data: d,
            })
            .collect();
        let (batch, _) = check::validate(&self.shape, f, &inputs).map_err(value_error)?;
        let nv = self.shape.nv;
        let mut outs = vec![Vec::new(); f.outputs().len()];
        let ok = self.kernels.eval(f, &batch, &mut outs);
        if !ok {
            return Err(value_error(
                "internal error: the kernels refused the validated sizes",
            ));
        }
        let matrix = |a: &[f64]| -> PyResult<Bound<'py, PyAny>> {
            let view = numpy::ndarray::ArrayView2::from_shape((nv, nv), a)
                .map_err(|e| value_error(format!("internal error: output shape: {e}")))?;
            Ok(PyArray2::from_array(py, &view).into_any())
        };
        let vector = |a: &[f64]| PyArray1::from_slice(py, a).into_any();
        match (f.outputs(), outs.as_slice()) {
            ([true], [m]) => matrix(m),
            ([false], [g]) => Ok(vector(g)),
            (_, [m, c, g]) => Ok(PyTuple::new(py, [matrix(m)?, matrix(c)?, vector(g)])?.into_any()),
            _ => Err(value_error("internal error: output count")),
        }
    }

    /// Into the caller's arrays (`out=`): inputs borrowed, outputs borrowed for writing,
    /// without the GIL for a batch.
    fn call_out<'py>(
        &self,
        py: Python<'py>,
        f: Function,
        names: &[&str],
        arrays: &[&Bound<'py, PyArrayDyn<f64>>],
        batched: bool,
        out: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let count = f.outputs().len();
        let objects: Vec<Bound<'py, PyAny>> = if count == 1 {
            vec![out.clone()]
        } else {
            match out.cast::<PyTuple>() {
                Ok(t) if t.len() == count => t.iter().collect(),
                _ => {
                    return Err(value_error(format!(
                        "out: expected a tuple of {count} arrays, got {}",
                        type_name(out)
                    )));
                }
            }
        };
        let borrowed = borrow_all(arrays, names)?;
        let inputs = inputs(&borrowed, names)?;
        let nv = self.shape.nv;
        let lead: Option<usize> = if batched {
            arrays[0].shape().first().copied()
        } else {
            None
        };
        let mut writers = Vec::with_capacity(count);
        for (k, (obj, &matrix)) in objects.iter().zip(f.outputs()).enumerate() {
            let label = if count == 1 {
                "out".to_string()
            } else {
                format!("out[{k}]")
            };
            let a = float_array(obj, &label)?;
            let mut want: Vec<usize> = lead.into_iter().collect();
            want.extend(if matrix { vec![nv, nv] } else { vec![nv] });
            if a.shape() != want.as_slice() {
                return Err(value_error(format!(
                    "{label}: expected shape {}, got {}",
                    check::tuple(&want),
                    check::tuple(a.shape())
                )));
            }
            // Fails for a read-only array and for one that is also an input or another out.
            writers.push(
                a.try_readwrite()
                    .map_err(|e| value_error(format!("{label}: {e}")))?,
            );
        }
        let mut slices = Vec::with_capacity(count);
        for w in writers.iter_mut() {
            slices.push(
                w.as_slice_mut()
                    .map_err(|e| value_error(format!("out: {e}")))?,
            );
        }
        let (shape, kernels) = (self.shape, self.kernels);
        let mut work = move || -> Result<(), String> {
            let (batch, _) = check::validate(&shape, f, &inputs)?;
            if kernels.eval_into(f, &batch, &mut slices) {
                Ok(())
            } else {
                Err("internal error: the kernels refused the validated sizes".into())
            }
        };
        if batched { py.detach(work) } else { work() }.map_err(value_error)?;
        Ok(out.clone())
    }

    /// A batch: the inputs are borrowed in place, validation and evaluation run with the GIL
    /// released, and the output buffers become the numpy arrays without a copy.
    fn call_batch<'py>(
        &self,
        py: Python<'py>,
        f: Function,
        names: &[&str],
        arrays: &[&Bound<'py, PyArrayDyn<f64>>],
    ) -> PyResult<Bound<'py, PyAny>> {
        let borrowed = borrow_all(arrays, names)?;
        let inputs = inputs(&borrowed, names)?;
        let (shape, kernels) = (self.shape, self.kernels);
        let nv = shape.nv;
        let work = move || -> PyResult<(Option<usize>, Vec<Vec<f64>>)> {
            let (batch, n) = check::validate(&shape, f, &inputs).map_err(value_error)?;
            Ok((n, eval_owned(kernels, f, &batch, nv)?))
        };
        let (n, outs) = py.detach(work)?;
        outputs(py, f, n, nv, outs)
    }
}

/// Evaluates a batch into new buffers. Their size is bounded only by memory: a batch whose
/// outputs cannot be allocated raises MemoryError instead of aborting the process.
fn eval_owned(
    kernels: &(dyn Kernels + Sync),
    f: Function,
    batch: &Batch<'_>,
    nv: usize,
) -> PyResult<Vec<Vec<f64>>> {
    let mut outs = Vec::with_capacity(3);
    for &matrix in f.outputs() {
        let size = batch.n.checked_mul(if matrix { nv * nv } else { nv });
        let mut o = Vec::new();
        if size.is_none_or(|s| o.try_reserve_exact(s).is_err()) {
            return Err(PyMemoryError::new_err(format!(
                "{}: cannot allocate the output of a batch of {} states",
                f.name(),
                batch.n
            )));
        }
        outs.push(o);
    }
    if !kernels.eval(f, batch, &mut outs) {
        return Err(value_error(
            "internal error: the kernels refused the validated sizes",
        ));
    }
    Ok(outs)
}

/// The numpy results of `f` (buffers handed over without a copy): one array, or a tuple.
fn outputs<'py>(
    py: Python<'py>,
    f: Function,
    n: Option<usize>,
    nv: usize,
    outs: Vec<Vec<f64>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut results = Vec::with_capacity(outs.len());
    for (data, &matrix) in outs.into_iter().zip(f.outputs()) {
        let mut dims: Vec<usize> = n.into_iter().collect();
        dims.extend(if matrix { vec![nv, nv] } else { vec![nv] });
        results.push(to_numpy(py, dims, data)?);
    }
    if results.len() == 1 {
        Ok(results.remove(0))
    } else {
        Ok(PyTuple::new(py, results)?.into_any())
    }
}

/// The `#[pymethods]` of [`PyModel`]: the hand-written methods (in braces), then one method
/// per kernel, all alike (`(*state, out = None)`, dispatched by [`PyModel::call`]), written
/// once here. One block, because pyo3 takes one `#[pymethods]` impl per class.
macro_rules! model_methods {
    (
        { $($methods:tt)* }
        $( $(#[doc = $doc:literal])* fn $name:ident => $function:expr; )*
    ) => {
        #[pymethods]
        impl PyModel {
            $($methods)*
            $(
                $(#[doc = $doc])*
                #[pyo3(signature = (*state, out = None))]
                fn $name<'py>(
                    &self,
                    py: Python<'py>,
                    state: &Bound<'py, PyTuple>,
                    out: Option<&Bound<'py, PyAny>>,
                ) -> PyResult<Bound<'py, PyAny>> {
                    self.call(py, $function, state, out)
                }
            )*
        }
    };
}

model_methods! {
{
    /// Opens compiled model `name`; ValueError lists the available ones.
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        let entry = generated::model(name);
        let kernels = kernels::kernels(name);
        match (entry, kernels, kernels::mass_and_gravity(name)) {
            (Some(e), Some(k), Some((total_mass, gravity))) => Ok(PyModel {
                total_mass,
                gravity,
                shape: Shape {
                    name: e.name,
                    floating: e.floating,
                    nj: e.nj,
                    nv: e.nv,
                },
                coordinates: e.coordinates,
                kernels: k,
            }),
            _ => Err(value_error(format!(
                "unknown built-in model '{name}'; available: {}",
                model_names().join(", ")
            ))),
        }
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.shape.name
    }

    /// Number of generalized velocities (6 + nj for a floating base, nj for a fixed one).
    #[getter]
    fn nv(&self) -> usize {
        self.shape.nv
    }

    /// Number of joint coordinates.
    #[getter]
    fn nj(&self) -> usize {
        self.shape.nj
    }

    /// Total mass of the tree (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Gravity g (m/s²), along −e3 of the world.
    #[getter]
    fn g(&self) -> f64 {
        self.gravity
    }

    /// Joint coordinate names, in the order of theta (and of the joint rows of v).
    #[getter]
    fn coordinates(&self) -> Vec<&'static str> {
        self.coordinates.to_vec()
    }

    /// True for a floating base (state `(R, p, theta, v)`), False for a fixed one
    /// (`(theta, v)`).
    #[getter]
    fn floating(&self) -> bool {
        self.shape.floating
    }

    fn __repr__(&self) -> String {
        format!(
            "Model('{}')  # {} base, nj = {}, nv = {}",
            self.shape.name,
            if self.shape.floating {
                "floating"
            } else {
                "fixed"
            },
            self.shape.nj,
            self.shape.nv
        )
    }

    /// Benchmark support: times `reps` runs of the plain Rust loop over the same (batched)
    /// states, `states.iter().map(mass_coriolis_gravity).collect::<Vec<_>>()`, and returns
    /// each run's seconds. The states are validated as `mass_coriolis_gravity` validates them.
    #[pyo3(signature = (*state, reps = 5))]
    fn _time_rust_loop(
        &self,
        py: Python<'_>,
        state: &Bound<'_, PyTuple>,
        reps: usize,
    ) -> PyResult<Vec<f64>> {
        let f = Function::MassCoriolisGravity;
        check::count(&self.shape, f, state.len()).map_err(value_error)?;
        let names = check::fields(&self.shape, f);
        let objects: Vec<Bound<'_, PyAny>> = state.iter().collect();
        let mut arrays = Vec::with_capacity(names.len());
        for (obj, name) in objects.iter().zip(names) {
            arrays.push(float_array(obj, name)?);
        }
        let borrowed = borrow_all(&arrays, names)?;
        let slices = inputs(&borrowed, names)?;
        let (shape, kernels) = (self.shape, self.kernels);
        py.detach(move || {
            let (batch, _) = check::validate(&shape, f, &slices)?;
            kernels
                .time_rust_loop(&batch, reps)
                .ok_or_else(|| "internal error: malformed batch".to_string())
        })
        .map_err(value_error)
    }
}
    /// Mass matrix M(q): `mass_matrix(R, p, theta)` or `mass_matrix(theta)`; (nv, nv).
    ///
    /// Every method takes `out=`: an existing array (a tuple of three for
    /// `mass_coriolis_gravity`) of the result's shape, float64, C-contiguous and writeable,
    /// that receives the result and is returned (numpy's convention; it saves the allocation
    /// and the fresh memory of a new result).
    fn mass_matrix => Function::MassMatrix;
    /// Coriolis matrix C(q, v), with Ṁ = C + Cᵀ; (nv, nv).
    fn coriolis_matrix => Function::CoriolisMatrix;
    /// Generalized gravity G(q): `gravity(R, p, theta)` or `gravity(theta)`; (nv,).
    fn gravity => Function::Gravity;
    /// Bias forces C(q, v) v + G(q); (nv,).
    fn bias => Function::Bias;
    /// Generalized momentum M(q) v; (nv,).
    fn momentum => Function::Momentum;
    /// The momentum observer's drift term Cᵀ(q, v) v − G(q); (nv,).
    fn observer_vector => Function::ObserverVector;
    /// `(M, C, G)` in one fused pass, sharing the kinematics the three have in common.
    fn mass_coriolis_gravity => Function::MassCoriolisGravity;
}

fn model_names() -> Vec<&'static str> {
    generated::models().iter().map(|m| m.name).collect()
}

/// Names of the compiled models, in file-name order.
#[pyfunction]
fn models() -> Vec<&'static str> {
    model_names()
}

fn columns_to_dict<'py>(py: Python<'py>, cols: bridge::Columns) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, values) in cols {
        d.set_item(name, values.into_pyarray(py))?;
    }
    Ok(d)
}

/// A log argument: a path (str or os.PathLike) or a mapping of column name to 1-D values
/// (a dict of numpy arrays, a pandas DataFrame, …).
fn source(log: &Bound<'_, PyAny>) -> PyResult<bridge::Source> {
    if log.is_instance_of::<PyString>() || log.hasattr("__fspath__")? {
        let path: PathBuf = log.extract()?;
        return Ok(bridge::Source::Path(path));
    }
    if !log.hasattr("keys")? {
        return Err(value_error(format!(
            "log: expected a path (str or os.PathLike) or a mapping of column name to array, got {}",
            type_name(log)
        )));
    }
    let asarray = log.py().import("numpy")?.getattr("asarray")?;
    let mut cols = Vec::new();
    for key in log.call_method0("keys")?.try_iter()? {
        let key = key?;
        let Ok(name) = key.extract::<String>() else {
            return Err(value_error(format!(
                "log: column names must be strings, got {}",
                type_name(&key)
            )));
        };
        let values = asarray.call1((log.get_item(&key)?,))?;
        let bad = |what: String| value_error(format!("<memory>: column '{name}': {what}"));
        let Ok(array) = values.cast::<PyArrayDyn<f64>>() else {
            let dtype = values
                .getattr("dtype")
                .and_then(|d| d.str().map(|s| s.to_string()))
                .unwrap_or_else(|_| "?".into());
            return Err(bad(format!(
                "expected float64 values, got dtype {dtype} (convert with .astype(numpy.float64))"
            )));
        };
        let ro = array.try_readonly().map_err(|e| bad(e.to_string()))?;
        if ro.ndim() != 1 {
            return Err(bad(format!(
                "expected a 1-D array, got shape {}",
                check::tuple(ro.shape())
            )));
        }
        cols.push((name, ro.as_array().iter().copied().collect()));
    }
    Ok(bridge::Source::Columns(cols))
}

/// Reads a rig log (CSV, columns by name) with the CLI's strict reader: every column must
/// hold finite numbers and `t` must strictly increase. Returns `{name: float64 array}` in
/// file order. ValueError names the file, line and column of a problem; FileNotFoundError
/// for a missing file.
#[pyfunction]
fn read_log<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let cols = py
        .detach(|| bridge::read_log(&path))
        .map_err(bridge_error)?;
    columns_to_dict(py, cols)
}

/// `read_log(path)` as a pandas DataFrame (one column per log column, file order). Needs
/// pandas; ImportError says so when it is missing.
#[pyfunction]
fn read_log_frame<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let pandas = py.import("pandas").map_err(|e| {
        PyImportError::new_err(format!(
            "read_log_frame needs pandas ({e}); read_log returns the same columns as numpy arrays"
        ))
    })?;
    let d = read_log(py, path)?;
    pandas.getattr("DataFrame")?.call1((d,))
}

/// Runs the momentum observer over an Aerobat log, as `aerobat observe` does, and returns
/// the columns of its output file: `{"t", "fx", "fy", "fz"}` (aerodynamic force, world
/// frame, N) plus `{"tx", "ty", "tz"}` (torque about the body origin, body frame, N·m) except
/// in `joints` mode.
///
/// `log` is a path or a mapping of column name to 1-D float64 values (a dict of arrays, a
/// DataFrame). `mode`: `free`, `loadcell` or `joints`. `gain` K (rad/s); `velocity`:
/// `zero-phase` (re-estimated from the logged angles over ±`velocity_window` s) or `log`
/// (the qd_* columns); `smoothing`: `zero-phase` or `causal` (the real-time observer).
/// The defaults are the CLI's. Runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (log, mode = "loadcell", gain = 500.0, velocity = "zero-phase", velocity_window = 0.007, smoothing = "zero-phase"))]
fn observe<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    mode: &str,
    gain: f64,
    velocity: &str,
    velocity_window: f64,
    smoothing: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let src = source(log)?;
    let settings = bridge::Settings {
        mode: mode.into(),
        gain,
        velocity: velocity.into(),
        velocity_window,
        smoothing: smoothing.into(),
    };
    let cols = py
        .detach(|| bridge::observe(src, &settings))
        .map_err(bridge_error)?;
    columns_to_dict(py, cols)
}

/// A trained MLP regression, from the JSON file `aerobat train` writes:
/// `Regressor.load(path).predict(log)`.
#[pyclass(frozen, module = "aerobat", name = "Regressor")]
struct PyRegressor {
    inner: bridge::Regressor,
}

#[pymethods]
impl PyRegressor {
    /// Loads and validates a model file (ValueError on bad content, FileNotFoundError).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py
            .detach(|| bridge::Regressor::load(&path))
            .map_err(bridge_error)?;
        Ok(PyRegressor { inner })
    }

    /// The feature set: `paper` or `phase`.
    #[getter]
    fn features(&self) -> &str {
        self.inner.features()
    }

    /// The network's inputs, in order.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.inner.inputs().to_vec()
    }

    /// The log columns the features are computed from.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.inner.columns().to_vec()
    }

    /// Forces `{"t", "fx", "fy", "fz"}` (N, world frame) for every sample of `log` (a path or a
    /// mapping of columns), as `aerobat predict` writes them. Runs with the GIL released.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        log: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let src = source(log)?;
        let cols = py
            .detach(|| self.inner.predict(src))
            .map_err(bridge_error)?;
        columns_to_dict(py, cols)
    }

    fn __repr__(&self) -> String {
        format!("Regressor(features='{}')", self.inner.features())
    }
}

/// Compiled Aerobat dynamics, the momentum observer, the log reader and the MLP regression on
/// numpy arrays. See `Model`, `models`, `read_log`, `read_log_frame`, `observe`, `Regressor`.
#[pymodule]
fn aerobat(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(read_log_frame, m)?)?;
    m.add_function(wrap_pyfunction!(observe, m)?)?;
    m.add_class::<PyModel>()?;
    m.add_class::<PyRegressor>()?;
    m.add(
        "__all__",
        [
            "Model",
            "Regressor",
            "models",
            "observe",
            "read_log",
            "read_log_frame",
        ],
    )?;
    Ok(())
}
