//! Bifacial PV (`penumbra.pv`): the array (`penumbra.pv.Array`, from a file or a dict),
//! a whole time series in one call (the table moved out of Rust into numpy, each column
//! a view of it), and one step with every surface, view factor and irradiance.
//! `py_src/penumbra/pv.py` documents the public functions and turns numpy arrays and
//! DataFrames into the columns these take.

use crate::core::pv::{self as cpv, Inputs, ReportSpec, Side};
use crate::errors::{Error, Kind};
use crate::run;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::PathBuf;

/// A PV array (formats/pv.md §2): rows of two-sided modules, fixed or on single-axis
/// trackers, over a ground, under a sky. Build one with ``Array.load(path)`` (a JSON
/// file) or ``Array.from_dict(d)`` (the same content as a dict).
///
/// >>> import penumbra.pv
/// >>> a = penumbra.pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},
/// ...     "rows": {"count": 3, "width": 2.0, "height": 1.5, "pitch": 6.0}})
/// >>> len(a), a.tracker, a.axis_azimuth
/// (3, True, 0.0)
#[pyclass(module = "penumbra.pv", name = "Array", frozen)]
pub struct PyPvArray {
    pub(crate) inner: cpv::Array,
}

#[pymethods]
impl PyPvArray {
    /// Read an array file (JSON, formats/pv.md §2, at most 1 MiB).
    ///
    /// Raises ``PvError`` with ``path``, ``line`` and ``column`` for a file that breaks
    /// a rule of the format (the message names the field), ``FileNotFoundError`` and
    /// other ``OSError`` for a file that cannot be read.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = run::detached(py, || cpv::load_array(&path))??;
        Ok(PyPvArray { inner })
    }

    /// An array from a dict with the content of an array file (formats/pv.md §2),
    /// checked by the same rules; a refusal names the field (``rows.gcr: ...``).
    /// ``source`` names the array in errors.
    #[staticmethod]
    #[pyo3(signature = (d, source=None))]
    fn from_dict(d: &Bound<'_, PyAny>, source: Option<String>) -> PyResult<Self> {
        let py = d.py();
        if !d.is_instance_of::<PyDict>() {
            return Err(Error::new(
                Kind::Type,
                "Array.from_dict takes a dict (the content of an array file)",
            )
            .into());
        }
        let text: String = py
            .import("json")?
            .call_method1("dumps", (d,))
            .map_err(|e| Error::value(format!("the array dict is not JSON: {e}")))?
            .extract()?;
        let source = source.unwrap_or_else(|| cpv::IN_MEMORY.to_string());
        Ok(PyPvArray {
            inner: cpv::parse_array(text.as_bytes(), &source)?,
        })
    }

    /// The array as a dict (its file's content): ``Array.from_dict`` takes it back.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?
            .call_method1("loads", (self.inner.text.as_str(),))
    }

    /// Number of rows.
    fn __len__(&self) -> usize {
        self.inner.array.rows.len()
    }

    /// Whether the rows are single-axis trackers (the series gives their rotation).
    #[getter]
    fn tracker(&self) -> bool {
        self.inner.array.fixed_rotation().is_none()
    }

    /// Azimuth of the rows' axis, degrees clockwise from north.
    #[getter]
    fn axis_azimuth(&self) -> f64 {
        self.inner.array.axis_azimuth
    }

    /// The file the array was read from, or ``<in-memory array>``.
    #[getter]
    fn source(&self) -> &str {
        &self.inner.source
    }

    fn __repr__(&self) -> String {
        format!(
            "Array({} rows, {}, source={:?})",
            self.inner.array.rows.len(),
            if self.tracker() { "trackers" } else { "fixed" },
            self.inner.source
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py
            .import("penumbra._penumbra")?
            .getattr("_pv_array_from_state")?;
        let args = (self.inner.text.clone(), self.inner.source.clone());
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _pv_array_from_state(text: &str, source: &str) -> PyResult<PyPvArray> {
    Ok(PyPvArray {
        inner: cpv::parse_array(text.as_bytes(), source)?,
    })
}

/// A float64 column of the inputs (the Python side has made it a 1-D float64 array).
fn column(d: &Bound<'_, PyDict>, name: &str) -> PyResult<Option<Vec<f64>>> {
    let Some(v) = d.get_item(name)?.filter(|v| !v.is_none()) else {
        return Ok(None);
    };
    let a: PyReadonlyArray1<'_, f64> = v.extract().map_err(|_| {
        Error::new(
            Kind::Type,
            format!("{name} must be a one-dimensional float64 array"),
        )
    })?;
    Ok(Some(a.as_array().to_vec()))
}

fn required(d: &Bound<'_, PyDict>, name: &str) -> PyResult<Vec<f64>> {
    column(d, name)?.ok_or_else(|| {
        Error::value(format!(
            "the series has no {name} column: solar_zenith, solar_azimuth, dni and dhi are required"
        ))
        .into()
    })
}

/// The run's inputs from the Python side's columns (`None` for a column not given).
fn inputs(columns: &Bound<'_, PyDict>, timestamps: Option<Vec<String>>) -> PyResult<Inputs> {
    Ok(Inputs {
        zenith: required(columns, "solar_zenith")?,
        azimuth: required(columns, "solar_azimuth")?,
        dni: required(columns, "dni")?,
        dhi: required(columns, "dhi")?,
        dni_extra: column(columns, "dni_extra")?,
        tracker_theta: column(columns, "tracker_theta")?,
        surface_tilt: column(columns, "surface_tilt")?,
        surface_azimuth: column(columns, "surface_azimuth")?,
        albedo: column(columns, "albedo")?,
        day_of_year: column(columns, "day_of_year")?,
        timestamps: timestamps.unwrap_or_default(),
        ..Default::default()
    })
}

/// The table as a dict: ``table`` (steps, columns) moved out of Rust, ``names``,
/// ``night``, ``stats``.
fn table_dict<'py>(py: Python<'py>, t: cpv::Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let shape = (t.steps, t.names.len());
    let table = Array2::from_shape_vec(shape, t.values).map_err(|e| Error::value(e.to_string()))?;
    d.set_item("table", table.into_pyarray(py))?;
    d.set_item("names", t.names)?;
    d.set_item("night", t.night.into_pyarray(py))?;
    let stats = PyDict::new(py);
    stats.set_item("daylight", t.daylight)?;
    stats.set_item("surfaces", t.surfaces)?;
    stats.set_item("swaps", t.swaps)?;
    stats.set_item("time_s", t.seconds)?;
    d.set_item("stats", stats)?;
    Ok(d)
}

fn report(rows: Option<Vec<usize>>, cells: bool, parts: bool) -> ReportSpec {
    ReportSpec { rows, cells, parts }
}

/// The run behind `penumbra.pv.simulate` (which documents it) on columns of numpy
/// arrays: a dict.
#[pyfunction]
#[pyo3(signature = (array, columns, timestamps=None, *, rows=None, cells=false, parts=false, threads=None))]
#[allow(clippy::too_many_arguments)]
fn _pv_simulate<'py>(
    py: Python<'py>,
    array: PyRef<'py, PyPvArray>,
    columns: &Bound<'py, PyDict>,
    timestamps: Option<Vec<String>>,
    rows: Option<Vec<usize>>,
    cells: bool,
    parts: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let inputs = inputs(columns, timestamps)?;
    let spec = report(rows, cells, parts);
    let a = &array.inner;
    let t = run::run(py, threads, |cancel| {
        cpv::simulate(a, &inputs, &spec, &|| cancel.checkpoint(0, 0))
    })??;
    table_dict(py, t)
}

/// The run behind `penumbra.pv.simulate` on a series file (formats/pv.md §3), read as
/// `penumbra pv` reads it: a dict, with the timestamps and the ignored columns.
#[pyfunction]
#[pyo3(signature = (array, path, *, rows=None, cells=false, parts=false, threads=None))]
fn _pv_simulate_file<'py>(
    py: Python<'py>,
    array: PyRef<'py, PyPvArray>,
    path: PathBuf,
    rows: Option<Vec<usize>>,
    cells: bool,
    parts: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let a = &array.inner;
    let inputs = run::detached(py, || cpv::read_series(&path, &a.array))??;
    let spec = report(rows, cells, parts);
    let t = run::run(py, threads, |cancel| {
        cpv::simulate(a, &inputs, &spec, &|| cancel.checkpoint(0, 0))
    })??;
    let d = table_dict(py, t)?;
    d.set_item("timestamps", inputs.timestamps)?;
    d.set_item("ignored", inputs.ignored)?;
    Ok(d)
}

/// A series file read as `penumbra pv` reads it (behind `penumbra.pv.read_series`).
#[pyfunction]
fn _pv_read_series<'py>(
    py: Python<'py>,
    array: PyRef<'py, PyPvArray>,
    path: PathBuf,
) -> PyResult<Bound<'py, PyDict>> {
    let a = &array.inner.array;
    let s = run::detached(py, || cpv::read_series(&path, a))??;
    let d = PyDict::new(py);
    d.set_item("timestamp", s.timestamps)?;
    d.set_item("solar_zenith", s.zenith.into_pyarray(py))?;
    d.set_item("solar_azimuth", s.azimuth.into_pyarray(py))?;
    d.set_item("dni", s.dni.into_pyarray(py))?;
    d.set_item("dhi", s.dhi.into_pyarray(py))?;
    for (name, v) in [
        ("dni_extra", s.dni_extra),
        ("tracker_theta", s.tracker_theta),
        ("albedo", s.albedo),
    ] {
        if let Some(v) = v {
            d.set_item(name, v.into_pyarray(py))?;
        }
    }
    Ok(d)
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Front => "front",
        Side::Back => "back",
    }
}

/// The surfaces of a step as columns.
fn surfaces_dict<'py>(py: Python<'py>, sol: &cpv::StepSolution) -> PyResult<Bound<'py, PyDict>> {
    let n = sol.surfaces.len();
    let (mut row, mut cell, mut side) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::new());
    let (mut a, mut b, mut normal) = (Vec::new(), Vec::new(), Vec::new());
    let (mut length, mut beam, mut refl, mut trans, mut inf) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in &sol.surfaces {
        match cpv::surface_place(s.kind) {
            Some((r, sd, c)) => {
                row.push(r as i64);
                cell.push(c as i64);
                side.push(side_name(sd));
            }
            None => {
                row.push(-1);
                cell.push(-1);
                side.push("ground");
            }
        }
        a.extend([s.a.x, s.a.y]);
        b.extend([s.b.x, s.b.y]);
        normal.extend([s.normal.x, s.normal.y]);
        length.push(s.length);
        beam.push(s.beam);
        refl.push(s.reflectance);
        trans.push(s.transmittance);
        inf.push(s.infinite);
    }
    let pairs = |v: Vec<f64>| Array2::from_shape_vec((n, 2), v).map(|x| x.into_pyarray(py));
    let bad = |e: numpy::ndarray::ShapeError| Error::value(e.to_string());
    let d = PyDict::new(py);
    d.set_item("row", row.into_pyarray(py))?;
    d.set_item("side", side)?;
    d.set_item("cell", cell.into_pyarray(py))?;
    d.set_item("a", pairs(a).map_err(bad)?)?;
    d.set_item("b", pairs(b).map_err(bad)?)?;
    d.set_item("normal", pairs(normal).map_err(bad)?)?;
    d.set_item("infinite", inf.into_pyarray(py))?;
    d.set_item("length", length.into_pyarray(py))?;
    d.set_item("beam", beam.into_pyarray(py))?;
    d.set_item("reflectance", refl.into_pyarray(py))?;
    d.set_item("transmittance", trans.into_pyarray(py))?;
    Ok(d)
}

/// One solved step as a dict (behind `penumbra.pv.step`).
fn step_dict<'py>(py: Python<'py>, sol: cpv::StepSolution) -> PyResult<Bound<'py, PyDict>> {
    let n = sol.surfaces.len();
    let d = surfaces_dict(py, &sol)?;
    let vf = &sol.view_factors;
    let mut f = vec![0.0; n * n];
    for i in 0..n {
        for (j, v) in vf.row(i) {
            f[i * n + j] = v;
        }
    }
    let f = Array2::from_shape_vec((n, n), f).map_err(|e| Error::value(e.to_string()))?;
    d.set_item("F", f.into_pyarray(py))?;
    d.set_item("sky", vf.sky.clone().into_pyarray(py))?;
    d.set_item("tubes", vf.tubes.clone().into_pyarray(py))?;
    let irr = PyDict::new(py);
    type Part = fn(&penumbra::pv::Irradiance) -> f64;
    let parts: [(&str, Part); 7] = [
        ("incident", |h| h.incident),
        ("direct", |h| h.direct),
        ("circumsolar", |h| h.circumsolar),
        ("horizon", |h| h.horizon),
        ("isotropic", |h| h.isotropic),
        ("ground", |h| h.ground),
        ("rows", |h| h.rows),
    ];
    for (name, part) in parts {
        let v: Vec<f64> = sol.irradiance.iter().map(part).collect();
        irr.set_item(name, v.into_pyarray(py))?;
    }
    d.set_item("irradiance", irr)?;
    let ends: Vec<f64> = sol
        .rows
        .iter()
        .flat_map(|[p, q]| [p.x, p.y, q.x, q.y])
        .collect();
    let ends = numpy::ndarray::Array3::from_shape_vec((sol.rows.len(), 2, 2), ends)
        .map_err(|e| Error::value(e.to_string()))?;
    d.set_item("row_ends", ends.into_pyarray(py))?;
    d.set_item("sun", sol.sun.map(|s| (s.x, s.y)))?;
    Ok(d)
}

/// The step behind `penumbra.pv.step` (which documents it): a dict.
#[pyfunction]
#[pyo3(signature = (array, columns, timestamps=None))]
fn _pv_step<'py>(
    py: Python<'py>,
    array: PyRef<'py, PyPvArray>,
    columns: &Bound<'py, PyDict>,
    timestamps: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyDict>> {
    let inputs = inputs(columns, timestamps)?;
    let a = &array.inner;
    let sol = run::detached(py, || cpv::step(a, &inputs))??;
    step_dict(py, sol)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPvArray>()?;
    m.add_function(wrap_pyfunction!(_pv_array_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_pv_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(_pv_simulate_file, m)?)?;
    m.add_function(wrap_pyfunction!(_pv_read_series, m)?)?;
    m.add_function(wrap_pyfunction!(_pv_step, m)?)?;
    m.add("PV_SERIES_COLUMNS", cpv::series_columns().to_vec())?;
    Ok(())
}
