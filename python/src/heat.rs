//! Temperatures and radiative heat fluxes (`penumbra.heat`, documented in
//! `py_src/penumbra/__init__.py`): conditions by surface name, the surroundings, and the
//! per-surface answers moved out of Rust into numpy.

use crate::core::heat::{self as cheat, Condition, HeatSpec};
use crate::enclosure::matrix_spec;
use crate::errors::{Error, Kind};
use crate::run;
use crate::scene::PyScene;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `{name: value}` as conditions, in the dict's order.
fn named(
    d: Option<&Bound<'_, PyDict>>,
    what: &str,
    make: fn(f64) -> Condition,
) -> PyResult<Vec<(String, Condition)>> {
    let mut out = Vec::new();
    for (k, v) in d.into_iter().flat_map(|d| d.iter()) {
        let name: String = k
            .extract()
            .map_err(|_| Error::new(Kind::Type, format!("{what}: surface names must be str")))?;
        let value: f64 = v
            .extract()
            .map_err(|_| Error::new(Kind::Type, format!("{what}[{name:?}] must be a number")))?;
        out.push((name, make(value)));
    }
    Ok(out)
}

fn rest(temperature: Option<f64>, flux: Option<f64>) -> Result<Option<Condition>, Error> {
    match (temperature, flux) {
        (Some(_), Some(_)) => Err(Error::value(
            "give rest_temperature= or rest_flux=, not both: every other surface gets one condition",
        )),
        (Some(t), None) => Ok(Some(Condition::Temperature(t))),
        (None, Some(q)) => Ok(Some(Condition::Flux(q))),
        (None, None) => Ok(None),
    }
}

fn solution_dict<'py>(py: Python<'py>, s: cheat::ThermalSolution) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("temperature_given", s.temperature_given().into_pyarray(py))?;
    d.set_item("names", s.names)?;
    d.set_item("areas", s.lengths.into_pyarray(py))?;
    d.set_item("emissivity", s.emissivity.into_pyarray(py))?;
    d.set_item("temperature", s.temperature.into_pyarray(py))?;
    d.set_item("flux", s.flux.into_pyarray(py))?;
    d.set_item("radiosity", s.radiosity.into_pyarray(py))?;
    d.set_item("irradiation", s.irradiation.into_pyarray(py))?;
    d.set_item("temperature_error", s.temperature_error.into_pyarray(py))?;
    d.set_item("flux_error", s.flux_error.into_pyarray(py))?;
    d.set_item("radiosity_error", s.radiosity_error.into_pyarray(py))?;
    d.set_item("irradiation_error", s.irradiation_error.into_pyarray(py))?;
    d.set_item("surroundings", s.surroundings)?;
    d.set_item("reference_temperature", s.reference_temperature)?;
    d.set_item("net", s.net)?;
    d.set_item("to_surroundings", s.to_surroundings)?;
    d.set_item("imbalance", s.imbalance)?;
    d.set_item("imbalance_allowed", s.imbalance_allowed)?;
    d.set_item("view_factors_exact", s.view_factors_exact)?;
    d.set_item("view_factor_max_error", s.view_factor_max_error)?;
    d.set_item("notes", s.notes)?;
    Ok(d)
}

/// The thermal solve behind `penumbra.heat` (which documents it): a dict.
#[pyfunction]
#[pyo3(signature = (scene, *, temperature=None, flux=None, rest_temperature=None, rest_flux=None, surroundings=None, exact=false, sampled=false, max_error=None, memory_cap=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn _heat<'py>(
    py: Python<'py>,
    scene: PyRef<'py, PyScene>,
    temperature: Option<&Bound<'py, PyDict>>,
    flux: Option<&Bound<'py, PyDict>>,
    rest_temperature: Option<f64>,
    rest_flux: Option<f64>,
    surroundings: Option<f64>,
    exact: bool,
    sampled: bool,
    max_error: Option<f64>,
    memory_cap: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut conditions = named(temperature, "temperature", Condition::Temperature)?;
    conditions.extend(named(flux, "flux", Condition::Flux)?);
    let spec = HeatSpec {
        matrix: matrix_spec(exact, sampled, max_error, None)?,
        conditions,
        rest: rest(rest_temperature, rest_flux)?,
        surroundings,
        memory_cap,
        threads: threads.unwrap_or_else(run::default_threads),
    };
    let s = &scene.scene;
    let sol = run::run(py, threads, |cancel| {
        cheat::heat(s, &spec, &|d, t| cancel.checkpoint(d, t))
    })?
    .map_err(|e| e.at(&scene.source))?;
    solution_dict(py, sol)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_heat, m)?)?;
    m.add("STEFAN_BOLTZMANN", cheat::STEFAN_BOLTZMANN)?;
    Ok(())
}
