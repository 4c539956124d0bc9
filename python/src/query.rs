//! Form factors: `ff` (one request, a `FormFactor`) and the batch behind `ff_batch`,
//! from a scene (exact) or a bake's tables.

use crate::cache::{PyBaked, PyCache};
use crate::core::{self, Mode, Source};
use crate::errors::{Error, Kind};
use crate::scene::PyScene;
use crate::{arrays, run};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// The answer to one request: the form factor F(S1 → S2) and how it was obtained.
///
/// ``form_factor``: the fraction, in [0, 1], of the light leaving the front of S1
/// that reaches the front of S2. ``error_estimate``: the estimate of
/// |form_factor − exact| from a stratified sample of the exact integrand (0 when
/// nothing was approximated). ``error_bound``: the worst-case bound of that error.
/// ``correction``: the sampled estimate of exact − form_factor. ``clusters_visited``,
/// ``clusters_approximated``: the cut through the cache's hierarchy (0 without a
/// cache). ``segments``: exact segments that entered the integral (the occluders in
/// the way). ``samples``: directions sampled for the estimate. ``exact``: computed
/// without the tables. ``stopped_by``: ``"exact"``, ``"eps"``, ``"target"`` or
/// ``"rounds"``. ``time_s``: wall-clock seconds. ``float(answer)`` is the form factor.
///
/// >>> import numpy as np, penumbra
/// >>> a = penumbra.ff(penumbra.Scene.from_arrays(np.array([[5.0, 5, 6, 5]])), (0, 0, 1, 0), (1, 1, 0, 1))
/// >>> round(float(a), 9), a.exact, a.stopped_by, a.error_estimate
/// (0.414213562, True, 'exact', 0.0)
#[pyclass(module = "penumbra", name = "FormFactor", frozen)]
pub struct PyFormFactor {
    a: core::Answer,
}

#[pymethods]
impl PyFormFactor {
    #[getter]
    fn form_factor(&self) -> f64 {
        self.a.form_factor
    }
    #[getter]
    fn error_estimate(&self) -> f64 {
        self.a.error_estimate
    }
    #[getter]
    fn error_bound(&self) -> f64 {
        self.a.error_bound
    }
    #[getter]
    fn correction(&self) -> f64 {
        self.a.correction
    }
    #[getter]
    fn clusters_visited(&self) -> u64 {
        self.a.clusters_visited
    }
    #[getter]
    fn clusters_approximated(&self) -> u64 {
        self.a.clusters_approximated
    }
    #[getter]
    fn segments(&self) -> u64 {
        self.a.segments
    }
    #[getter]
    fn samples(&self) -> u64 {
        self.a.samples
    }
    #[getter]
    fn exact(&self) -> bool {
        self.a.exact
    }
    #[getter]
    fn stopped_by(&self) -> &'static str {
        self.a.stopped_by
    }
    #[getter]
    fn time_s(&self) -> f64 {
        self.a.time_s
    }
    fn __float__(&self) -> f64 {
        self.a.form_factor
    }
    fn __repr__(&self) -> String {
        let a = &self.a;
        format!(
            "FormFactor(form_factor={:?}, error_estimate={:.3e}, error_bound={:.3e}, clusters_visited={}, clusters_approximated={}, stopped_by={:?}, time_s={:.3e})",
            a.form_factor,
            a.error_estimate,
            a.error_bound,
            a.clusters_visited,
            a.clusters_approximated,
            a.stopped_by,
            a.time_s
        )
    }
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py
            .import("penumbra._penumbra")?
            .getattr("_form_factor_from_state")?;
        let a = &self.a;
        let floats = (
            a.form_factor,
            a.error_estimate,
            a.error_bound,
            a.correction,
            a.time_s,
        );
        let counts = (
            a.clusters_visited,
            a.clusters_approximated,
            a.segments,
            a.samples,
        );
        let args = (floats, counts, a.exact, a.stopped_by);
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _form_factor_from_state(
    floats: (f64, f64, f64, f64, f64),
    counts: (u64, u64, u64, u64),
    exact: bool,
    stopped_by: &str,
) -> PyResult<PyFormFactor> {
    let stopped_by = STOP_NAMES
        .iter()
        .find(|s| **s == stopped_by)
        .ok_or_else(|| Error::value(format!("unknown stopped_by {stopped_by:?}")))?;
    Ok(PyFormFactor {
        a: core::Answer {
            form_factor: floats.0,
            error_estimate: floats.1,
            error_bound: floats.2,
            correction: floats.3,
            time_s: floats.4,
            clusters_visited: counts.0,
            clusters_approximated: counts.1,
            segments: counts.2,
            samples: counts.3,
            exact,
            stopped_by,
        },
    })
}

/// The codes of `stopped_by` in a batch's arrays are the positions in this list.
const STOP_NAMES: [&str; 4] = ["exact", "eps", "target", "rounds"];

/// The mode of a request from the keyword arguments: at most one of them.
pub(crate) fn mode(
    exact: Option<bool>,
    max_error: Option<f64>,
    max_rel_error: Option<f64>,
    eps: Option<f64>,
    criterion: &str,
) -> Result<Mode, Error> {
    let given = max_error.is_some() as u8 + max_rel_error.is_some() as u8 + eps.is_some() as u8;
    if given > 1 || (exact == Some(true) && given > 0) {
        return Err(Error::value(
            "give at most one of exact=True, max_error=, max_rel_error=, eps=",
        ));
    }
    let bound = match criterion {
        "paper" => false,
        "bound" => true,
        other => {
            return Err(Error::value(format!(
                "criterion must be \"paper\" or \"bound\", not {other:?}"
            )))
        }
    };
    if bound && eps.is_none() {
        return Err(Error::value(
            "criterion= chooses the refinement criterion of eps=: give eps= with it",
        ));
    }
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(Error::value(format!(
                "{name}={v:?} is not a finite number > 0"
            )))
        }
    };
    Ok(match (max_error, max_rel_error, eps) {
        (Some(e), _, _) => Mode::MaxError(positive("max_error", e)?),
        (_, Some(r), _) => Mode::MaxRelError(positive("max_rel_error", r)?),
        (_, _, Some(e)) => {
            if !(e.is_finite() && e >= 0.0) {
                return Err(Error::value(format!(
                    "eps={e:?} is not a finite number >= 0 (0 is exact)"
                )));
            }
            Mode::Eps { eps: e, bound }
        }
        _ if exact == Some(false) => {
            return Err(Error::value(
                "exact=False needs max_error=, max_rel_error= or eps= (what to approximate to)",
            ))
        }
        _ => Mode::Exact,
    })
}

/// What a request is answered from: a scene (exact only) or the tables of a bake.
pub(crate) enum Held<'py> {
    Scene(PyRef<'py, PyScene>),
    Baked(PyRef<'py, PyBaked>),
    Cache(PyRef<'py, PyCache>),
}

impl<'py> Held<'py> {
    pub(crate) fn of(obj: &Bound<'py, PyAny>) -> Result<Self, Error> {
        if let Ok(s) = obj.cast::<PyScene>() {
            return Ok(Held::Scene(s.borrow()));
        }
        if let Ok(b) = obj.cast::<PyBaked>() {
            return Ok(Held::Baked(b.borrow()));
        }
        if let Ok(c) = obj.cast::<PyCache>() {
            return Ok(Held::Cache(c.borrow()));
        }
        Err(Error::new(
            Kind::Type,
            format!(
                "expected a Scene, a Baked or a Cache, not {}",
                obj.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ),
        ))
    }

    pub(crate) fn source(&self, mode: Mode) -> Result<Source<'_>, Error> {
        Ok(match self {
            Held::Scene(s) => {
                match mode {
                    Mode::Exact | Mode::Eps { eps: 0.0, .. } => {}
                    _ => return Err(Error::value(
                        "an approximate answer needs the bake's tables: pass penumbra.bake(scene) \
                             or a Cache instead of the scene (a scene answers exactly only)",
                    )),
                }
                Source::Scene(&s.scene)
            }
            Held::Baked(b) => Source::Tables(&b.tables),
            Held::Cache(c) => Source::Tables(&c.tables),
        })
    }
}

/// The form factor F(S1 → S2) in flatland, with the scene standing in between.
///
/// F is the fraction of the light leaving the front of S1 that reaches the front of
/// S2 (a number in [0, 1], no unit): ``F = 1/(2|S1|) ∫∫ χ V dρ dθ`` over the lines
/// that meet both, V the product of the transmittances of the segments each line
/// crosses between them. Segments are ``(x0, y0, x1, y1)`` in scene units (any unit:
/// F does not change when everything is scaled); the front of a segment is the side
/// of its left normal, the left of the direction from (x0, y0) to (x1, y1). Scene
/// segments block from both sides; a scene segment equal to S1 or S2 is not an
/// occluder of the request. Reciprocity holds: ``|S1| F(S1 → S2) = |S2| F(S2 → S1)``.
///
/// ``source`` is a ``Scene`` (exact answers only, computed from the segments), or a
/// ``Baked`` / ``Cache`` (from ``bake``), whose tables answer:
///
/// - ``exact=True`` (the default): nothing approximated, exact up to rounding;
/// - ``max_error=E``: refined until the estimated absolute error is at most E;
/// - ``max_rel_error=R``: refined until the estimated error is at most R·F;
/// - ``eps=E``: the paper's threshold ε on its criterion (``criterion="paper"``, or
///   ``"bound"`` for the line-space bound); ε = 0 is exact.
///
/// Returns a ``FormFactor`` (``float(answer)`` is F) with the error estimate, the
/// worst-case bound, the clusters visited and the time. The call releases the GIL.
///
/// Raises ``ValueError`` for a bad segment (not four finite numbers, zero length) or
/// option, ``QueryError`` for a request f64 cannot compute, ``CacheError`` for a
/// damaged cache.
///
/// >>> import numpy as np, penumbra
/// >>> scene = penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]]))  # a small opaque blocker
/// >>> a = penumbra.ff(scene, (0, 0, 1, 0), (1, 1, 0, 1))   # facing unit segments one apart
/// >>> round(a.form_factor, 6), round(2 ** 0.5 - 1, 6)      # less than crossed strings' √2 − 1
/// (0.280625, 0.414214)
#[pyfunction]
#[pyo3(signature = (source, s1, s2, *, exact=None, max_error=None, max_rel_error=None, eps=None, criterion="paper"))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn ff(
    py: Python<'_>,
    source: &Bound<'_, PyAny>,
    s1: &Bound<'_, PyAny>,
    s2: &Bound<'_, PyAny>,
    exact: Option<bool>,
    max_error: Option<f64>,
    max_rel_error: Option<f64>,
    eps: Option<f64>,
    criterion: &str,
) -> PyResult<PyFormFactor> {
    let mode = mode(exact, max_error, max_rel_error, eps, criterion)?;
    let s1 = arrays::segment(s1, "s1")?;
    let s2 = arrays::segment(s2, "s2")?;
    let held = Held::of(source)?;
    let src = held.source(mode)?;
    let a = run::detached(py, || match &src {
        Source::Scene(scene) => core::ff_scene(scene, &s1, &s2),
        Source::Tables(t) => core::ff_cache(t, &s1, &s2, mode),
    })??;
    Ok(PyFormFactor { a })
}

/// The batch behind `penumbra.ff_batch` (which documents it): a dict of arrays.
#[pyfunction]
#[pyo3(signature = (source, pairs, *, exact=None, max_error=None, max_rel_error=None, eps=None, criterion="paper", threads=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn _ff_batch<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    pairs: &Bound<'py, PyAny>,
    exact: Option<bool>,
    max_error: Option<f64>,
    max_rel_error: Option<f64>,
    eps: Option<f64>,
    criterion: &str,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let mode = mode(exact, max_error, max_rel_error, eps, criterion)?;
    let columns = [
        "s1.x0", "s1.y0", "s1.x1", "s1.y1", "s2.x0", "s2.y0", "s2.x1", "s2.y1",
    ];
    let rows = arrays::rows(pairs, "pairs", &columns, true)?;
    let values = rows.values();
    arrays::check_pair_lengths(values, "pairs")?;
    let held = Held::of(source)?;
    let src = held.source(mode)?;
    let answers = run::run(py, threads, |cancel| {
        core::ff_batch(&src, values, mode, cancel.flag())
    })?;
    let answers = match answers {
        None => return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(())),
        Some(Ok(a)) => a,
        Some(Err((row, e))) => return Err(e.at(&format!("pairs[{row}]")).into()),
    };
    let m = answers.len();
    let mut f = Vec::with_capacity(m);
    let mut est = Vec::with_capacity(m);
    let mut bound = Vec::with_capacity(m);
    let mut corr = Vec::with_capacity(m);
    let mut visited = Vec::with_capacity(m);
    let mut approximated = Vec::with_capacity(m);
    let mut segments = Vec::with_capacity(m);
    let mut samples = Vec::with_capacity(m);
    let mut exact_ = Vec::with_capacity(m);
    let mut stop = Vec::with_capacity(m);
    let mut time = Vec::with_capacity(m);
    for a in &answers {
        f.push(a.form_factor);
        est.push(a.error_estimate);
        bound.push(a.error_bound);
        corr.push(a.correction);
        visited.push(a.clusters_visited as i64);
        approximated.push(a.clusters_approximated as i64);
        segments.push(a.segments as i64);
        samples.push(a.samples as i64);
        exact_.push(a.exact);
        stop.push(
            STOP_NAMES
                .iter()
                .position(|s| *s == a.stopped_by)
                .unwrap_or(0) as u8,
        );
        time.push(a.time_s);
    }
    drop(answers);
    let d = PyDict::new(py);
    d.set_item("form_factor", f.into_pyarray(py))?;
    d.set_item("error_estimate", est.into_pyarray(py))?;
    d.set_item("error_bound", bound.into_pyarray(py))?;
    d.set_item("correction", corr.into_pyarray(py))?;
    d.set_item("clusters_visited", visited.into_pyarray(py))?;
    d.set_item("clusters_approximated", approximated.into_pyarray(py))?;
    d.set_item("segments", segments.into_pyarray(py))?;
    d.set_item("samples", samples.into_pyarray(py))?;
    d.set_item("exact", exact_.into_pyarray(py))?;
    d.set_item("stopped_by_code", stop.into_pyarray(py))?;
    d.set_item("time_s", time.into_pyarray(py))?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFormFactor>()?;
    m.add_function(wrap_pyfunction!(ff, m)?)?;
    m.add_function(wrap_pyfunction!(_ff_batch, m)?)?;
    m.add_function(wrap_pyfunction!(_form_factor_from_state, m)?)?;
    m.add("STOP_NAMES", STOP_NAMES.to_vec())?;
    Ok(())
}
