//! `penumbra._penumbra`: the native module under the Python package `penumbra`
//! (`py_src/penumbra/`, which documents the public API and re-exports what is here).
//!
//! Where is what: `core.rs` holds every call into the library, `errors.rs` turns the
//! library's errors into Python exceptions, `arrays.rs` checks what Python passes,
//! `run.rs` runs long work off the interpreter (thread pools, Ctrl-C, panics). The
//! Python classes and functions are in one file per thing they bind: `scene.rs`
//! (`Scene`), `query.rs` (`ff`, the batch), `cache.rs` (`bake`, `Baked`, `Cache`),
//! `enclosure.rs` (matrix and radiosity), `pv.rs` (bifacial PV), `heat.rs`
//! (temperatures and heat fluxes); this file the module itself and its settings.

mod arrays;
mod cache;
mod core;
mod enclosure;
mod errors;
mod heat;
mod pv;
mod query;
mod run;
mod scene;

use pyo3::prelude::*;

/// Bytes as lowercase hexadecimal (hashes).
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

// ---------------------------------------------------------------- threads

/// Threads that calls without ``threads=`` use (``0``: one per core, the default).
/// Answers are the same bits for any number of threads.
///
/// >>> import penumbra
/// >>> penumbra.set_threads(2); penumbra.get_threads()
/// 2
/// >>> penumbra.set_threads(0)
#[pyfunction]
fn set_threads(n: usize) {
    run::set_default_threads(n);
}

/// Threads that calls without ``threads=`` use.
///
/// >>> import penumbra
/// >>> penumbra.get_threads() >= 1
/// True
#[pyfunction]
fn get_threads() -> usize {
    run::default_threads()
}

/// A panic inside the native module, on purpose: the tests check that it becomes an
/// `InternalError` and leaves the interpreter running.
#[pyfunction]
fn _panic_for_tests(py: Python<'_>, pooled: bool) -> PyResult<()> {
    if pooled {
        run::run(py, Some(1), |_| -> () {
            panic!("a panic raised on purpose by a test")
        })
    } else {
        run::detached(py, || -> () {
            panic!("a panic raised on purpose by a test")
        })
    }
}

/// Spins until cancelled, checking like the library's long calls do: the tests send
/// SIGINT during it to check that Ctrl-C stops native work.
#[pyfunction]
fn _spin_for_tests(py: Python<'_>, seconds: f64) -> PyResult<bool> {
    run::run(py, Some(1), |cancel| {
        let start = std::time::Instant::now();
        while start.elapsed().as_secs_f64() < seconds {
            cancel.checkpoint(0, 0);
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        true
    })
}

#[pymodule]
fn _penumbra(m: &Bound<'_, PyModule>) -> PyResult<()> {
    scene::register(m)?;
    query::register(m)?;
    cache::register(m)?;
    enclosure::register(m)?;
    pv::register(m)?;
    heat::register(m)?;
    m.add_function(wrap_pyfunction!(set_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_threads, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(_spin_for_tests, m)?)?;
    m.add("MATRIX_MAX_ERROR", core::MATRIX_MAX_ERROR)?;
    m.add("HIERARCHICAL_MAX_ERROR", core::HIERARCHICAL_MAX_ERROR)?;
    m.add("SOLVE_TOL", core::SOLVE_TOL)?;
    Ok(())
}
