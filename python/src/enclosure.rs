//! Enclosures: the view-factor matrix behind `penumbra.matrix` and the radiosity
//! behind `penumbra.solve`.

use crate::core;
use crate::errors::{Error, Kind};
use crate::run;
use crate::scene::PyScene;
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};

pub(crate) fn matrix_spec(
    exact: bool,
    sampled: bool,
    max_error: Option<f64>,
    enforce: Option<&str>,
) -> Result<core::MatrixSpec, Error> {
    if exact && sampled {
        return Err(Error::value("give exact=True or sampled=True, not both"));
    }
    if exact && max_error.is_some() {
        return Err(Error::value(
            "max_error= is the sampled path's target: the exact sweep takes none",
        ));
    }
    let enforce = match enforce {
        None => 0,
        Some("reciprocity") => 1,
        Some("closure") => 2,
        Some(other) => {
            return Err(Error::value(format!(
                "enforce must be \"reciprocity\", \"closure\" or None, not {other:?}"
            )))
        }
    };
    Ok(core::MatrixSpec {
        exact,
        sampled,
        max_error,
        enforce,
    })
}

fn square<'py>(py: Python<'py>, v: Vec<f64>, k: usize) -> PyResult<Bound<'py, PyAny>> {
    let a = Array2::from_shape_vec((k, k), v).map_err(|e| Error::value(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// The matrix behind `penumbra.matrix` (which documents it): a dict.
#[pyfunction]
#[pyo3(signature = (scene, *, exact=false, sampled=false, max_error=None, enforce=None, threads=None))]
fn _matrix<'py>(
    py: Python<'py>,
    scene: PyRef<'py, PyScene>,
    exact: bool,
    sampled: bool,
    max_error: Option<f64>,
    enforce: Option<&str>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = matrix_spec(exact, sampled, max_error, enforce)?;
    let s = &scene.scene;
    let m = run::run(py, threads, |cancel| {
        core::matrix(s, &spec, &|d, t| cancel.checkpoint(d, t))
    })?
    .map_err(|e| e.at(&scene.source))?;
    matrix_dict(py, s, m)
}

/// A matrix as the dict `penumbra.ViewFactors` is made of (with the rows that
/// contradict `enclosure=1`, for the warning).
fn matrix_dict<'py>(
    py: Python<'py>,
    s: &core::Scene,
    m: core::Matrix,
) -> PyResult<Bound<'py, PyDict>> {
    let defects = core::enclosure_defects(s, &m);
    let k = m.names.len();
    let d = PyDict::new(py);
    d.set_item("names", m.names)?;
    d.set_item("areas", m.lengths.into_pyarray(py))?;
    d.set_item("F", square(py, m.f, k)?)?;
    d.set_item("error_estimate", square(py, m.error_estimate, k)?)?;
    d.set_item("exact", m.exact)?;
    d.set_item("directions", m.directions)?;
    d.set_item("time_s", m.time_s)?;
    d.set_item("defects", defects)?;
    Ok(d)
}

fn solution_dict<'py>(py: Python<'py>, sol: core::Solution) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("emitted", sol.emitted())?;
    d.set_item("absorbed", sol.absorbed())?;
    d.set_item("names", sol.names)?;
    d.set_item("areas", sol.lengths.into_pyarray(py))?;
    d.set_item("emission", sol.emission.into_pyarray(py))?;
    d.set_item("reflectance", sol.reflectance.into_pyarray(py))?;
    d.set_item("radiosity", sol.radiosity.into_pyarray(py))?;
    d.set_item("irradiance", sol.irradiance.into_pyarray(py))?;
    d.set_item("residual", sol.residual)?;
    d.set_item("error_bound", sol.error_bound)?;
    d.set_item("imbalance", sol.imbalance)?;
    d.set_item("iterations", sol.iterations)?;
    Ok(d)
}

/// The solve behind `penumbra.solve` (which documents it): a dict.
#[pyfunction]
#[pyo3(signature = (scene, *, hierarchical=false, exact=false, sampled=false, max_error=None, tol=None, memory_cap=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn _solve<'py>(
    py: Python<'py>,
    scene: PyRef<'py, PyScene>,
    hierarchical: bool,
    exact: bool,
    sampled: bool,
    max_error: Option<f64>,
    tol: Option<f64>,
    memory_cap: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let tol = tol.unwrap_or(core::SOLVE_TOL);
    let s = &scene.scene;
    let place = scene.source.clone();
    if hierarchical {
        if exact || sampled {
            return Err(Error::value(
                "exact= and sampled= choose the dense solve's matrix: the hierarchical solve takes neither",
            )
            .into());
        }
        let h = run::run(py, threads, |cancel| {
            core::solve_hierarchical(s, max_error, memory_cap, tol, &|d, t| {
                cancel.checkpoint(d, t)
            })
        })?
        .map_err(|e| e.at(&place))?;
        let d = solution_dict(py, h.solution)?;
        d.set_item("hierarchical", true)?;
        d.set_item("error_estimate", h.error_estimate)?;
        d.set_item("reference", h.reference)?;
        d.set_item("elements", h.elements)?;
        d.set_item("clusters", h.clusters)?;
        d.set_item("links", h.links)?;
        d.set_item("memory_bytes", h.memory_bytes)?;
        d.set_item("passes", h.passes)?;
        d.set_item("time_s", h.time_s)?;
        d.set_item("balance", h.balance.to_vec())?;
        d.set_item("balance_imbalance", h.imbalance)?;
        return Ok(d);
    }
    let spec = matrix_spec(exact, sampled, max_error, None)?;
    let k = s.surfaces.len();
    penumbra::enclosure::check_memory_cap(
        "dense solve",
        k,
        core::dense_memory_need(k, threads.unwrap_or_else(run::default_threads)),
        memory_cap,
        "; use hierarchical=True (or raise memory_cap)",
    )
    .map_err(|e| Error::new(Kind::Solve, format!("{place}: {e}")))?;
    let start = std::time::Instant::now();
    let (m, sol) = run::run(py, threads, |cancel| {
        core::solve_dense(s, &spec, tol, &|d, t| cancel.checkpoint(d, t))
    })?
    .map_err(|e| e.at(&place))?;
    let d = solution_dict(py, sol)?;
    d.set_item("hierarchical", false)?;
    d.set_item("matrix_exact", m.exact)?;
    d.set_item("matrix_error_estimate", m.max_error_estimate())?;
    d.set_item("time_s", start.elapsed().as_secs_f64())?;
    Ok(d)
}

// ---------------------------------------------------------------- partial matrices

/// The exact sweep's sums over one range of directions, for every pair of surfaces of
/// one scene (``matrix_partial``). Partials whose ranges partition [0, π) give the exact
/// matrix through ``matrix_from_partials`` (up to rounding). It pickles
/// as its bytes (checked again when unpickled), so it travels back from a Dask worker.
///
/// >>> import numpy as np, penumbra
/// >>> two = penumbra.Scene.from_arrays(np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=float), names=["a", "b"])
/// >>> p = penumbra.matrix_partial(two, 0.0, 1.0)
/// >>> p.theta_range, len(p)
/// ((0.0, 1.0), 2)
#[pyclass(module = "penumbra", name = "PartialMatrix", frozen)]
pub struct PyPartial {
    inner: core::PartialMatrix,
}

#[pymethods]
impl PyPartial {
    /// The range ``(lo, hi)`` of directions it sums, within [0, π).
    #[getter]
    fn theta_range(&self) -> (f64, f64) {
        self.inner.theta_range()
    }

    /// Swaps the sweep followed over the range.
    #[getter]
    fn swaps(&self) -> u64 {
        self.inner.swaps()
    }

    /// Wall-clock seconds of the range's sweep.
    #[getter]
    fn time_s(&self) -> f64 {
        self.inner.time_s()
    }

    /// Number of surfaces.
    fn __len__(&self) -> usize {
        self.inner.k()
    }

    fn __repr__(&self) -> String {
        let (lo, hi) = self.inner.theta_range();
        format!(
            "PartialMatrix({} surfaces, θ in [{lo}, {hi}))",
            self.inner.k()
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py
            .import("penumbra._penumbra")?
            .getattr("_partial_from_bytes")?;
        let args = (PyBytes::new(py, &self.inner.to_bytes()),);
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _partial_from_bytes(py: Python<'_>, bytes: &[u8]) -> PyResult<PyPartial> {
    let inner = run::detached(py, || core::partial_from_bytes(bytes))??;
    Ok(PyPartial { inner })
}

/// The exact sweep of line space over the directions θ in ``[theta_lo, theta_hi)``
/// (radians, ``0 <= theta_lo < theta_hi <= π``) for every pair of the scene's surfaces:
/// a ``PartialMatrix``. The sweep over [0, π) is additive, so partials of ranges that
/// partition [0, π) give the exact matrix (``matrix_from_partials``), which is how
/// ``penumbra.distributed.matrix`` spreads one matrix over many machines. Releases the
/// GIL; ``threads`` as elsewhere; Ctrl-C stops it.
///
/// Raises ``MatrixError`` for a range outside [0, π) or empty, or a scene the exact
/// sweep refuses.
///
/// >>> import math, numpy as np, penumbra
/// >>> two = penumbra.Scene.from_arrays(np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=float), names=["a", "b"])
/// >>> parts = [penumbra.matrix_partial(two, lo, hi) for lo, hi in ((0.0, 1.0), (1.0, math.pi))]
/// >>> m = penumbra.matrix_from_partials(two, parts)
/// >>> bool(abs(m.F - penumbra.matrix(two, exact=True).F).max() < 1e-12)
/// True
#[pyfunction]
#[pyo3(signature = (scene, theta_lo, theta_hi, *, threads=None))]
fn matrix_partial(
    py: Python<'_>,
    scene: PyRef<'_, PyScene>,
    theta_lo: f64,
    theta_hi: f64,
    threads: Option<usize>,
) -> PyResult<PyPartial> {
    let s = &scene.scene;
    let inner = run::run(py, threads, |cancel| {
        core::matrix_partial(s, theta_lo, theta_hi, &|d, t| cancel.checkpoint(d, t))
    })?
    .map_err(|e| e.at(&scene.source))?;
    Ok(PyPartial { inner })
}

/// The matrix behind `penumbra.matrix_from_partials` (which documents it): a dict.
#[pyfunction]
#[pyo3(signature = (scene, partials, *, enforce=None))]
fn _matrix_finish<'py>(
    py: Python<'py>,
    scene: PyRef<'py, PyScene>,
    partials: Vec<PyRef<'py, PyPartial>>,
    enforce: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = matrix_spec(true, false, None, enforce)?;
    let parts: Vec<core::PartialMatrix> = partials.iter().map(|p| p.inner.clone()).collect();
    let s = &scene.scene;
    let m =
        run::detached(py, || core::finish(s, &parts, &spec))?.map_err(|e| e.at(&scene.source))?;
    matrix_dict(py, s, m)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(_solve, m)?)?;
    m.add_class::<PyPartial>()?;
    m.add_function(wrap_pyfunction!(matrix_partial, m)?)?;
    m.add_function(wrap_pyfunction!(_matrix_finish, m)?)?;
    m.add_function(wrap_pyfunction!(_partial_from_bytes, m)?)?;
    m.add("THETA_SPAN", core::THETA_SPAN)?;
    Ok(())
}
