//! `penumbra._penumbra`: the native module under the Python package `penumbra`
//! (`py_src/penumbra/`, which documents the public API and re-exports what is here).
//!
//! Where is what: `core.rs` holds every call into the library, `errors.rs` turns the
//! library's errors into Python exceptions, `arrays.rs` checks what Python passes,
//! `run.rs` runs long work off the interpreter (thread pools, Ctrl-C, panics), and this
//! file the Python classes and functions.

mod arrays;
mod core;
mod errors;
mod run;

use crate::core::{Mode, Source, Tables};
use crate::errors::{Error, Kind};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};
use std::path::PathBuf;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

// ---------------------------------------------------------------- Scene

/// A scene: segments (occluders, and the named surfaces of an enclosure), each with a
/// transmittance in [0, 1] (0 is opaque). Build one with ``Scene.from_arrays`` or
/// ``Scene.load``.
#[pyclass(module = "penumbra", name = "Scene", frozen)]
pub struct PyScene {
    scene: core::Scene,
    /// The file it came from, or `<in-memory scene>`: errors about it name this.
    source: String,
}

#[pymethods]
impl PyScene {
    /// A scene from numpy arrays.
    ///
    /// ``segments`` is a C-contiguous float64 array of shape (N, 4), one segment
    /// ``(x0, y0, x1, y1)`` a row (scene units; the front of a segment is the left of
    /// the direction from (x0, y0) to (x1, y1)). ``transmittance`` is a number or a
    /// float64 array of shape (N,), in [0, 1] (default 0, opaque).
    ///
    /// Surfaces (for ``matrix`` and ``solve``): ``names`` is a sequence of N entries,
    /// a name for each row that is a surface and ``None`` for each occluder;
    /// ``emission`` (flux per unit length, >= 0) and ``reflectance`` (in [0, 1))
    /// are numbers or arrays of shape (N,), and must be 0 on occluder rows;
    /// ``combine`` (N entries, ``None`` or the name of an earlier surface) reports
    /// surfaces as one. ``enclosure=True`` claims that the surfaces close (rows of
    /// the matrix then must sum to 1).
    ///
    /// Raises ``TypeError`` for a wrong type or dtype and ``ValueError`` for a wrong
    /// shape, a non-contiguous array or a bad value, naming the row and column.
    ///
    /// >>> import numpy as np, penumbra
    /// >>> scene = penumbra.Scene.from_arrays(np.array([[0.0, 0.5, 1.0, 0.5]]), 0.25)
    /// >>> len(scene), scene.to_arrays()["transmittance"].tolist()
    /// (1, [0.25])
    #[staticmethod]
    #[pyo3(signature = (segments, transmittance=None, *, names=None, emission=None, reflectance=None, combine=None, enclosure=false))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        segments: &Bound<'_, PyAny>,
        transmittance: Option<&Bound<'_, PyAny>>,
        names: Option<&Bound<'_, PyAny>>,
        emission: Option<&Bound<'_, PyAny>>,
        reflectance: Option<&Bound<'_, PyAny>>,
        combine: Option<&Bound<'_, PyAny>>,
        enclosure: bool,
    ) -> PyResult<Self> {
        let rows = arrays::rows(segments, "segments", &["x0", "y0", "x1", "y1"], true)?;
        let values = rows.values();
        let n = values.len() / 4;
        if n == 0 {
            return Err(
                Error::value("segments is empty: a scene needs at least one segment").into(),
            );
        }
        let t = arrays::column(transmittance, "transmittance", n, 0.0)?;
        let e = arrays::column(emission, "emission", n, 0.0)?;
        let r = arrays::column(reflectance, "reflectance", n, 0.0)?;
        let coords: Vec<[f64; 4]> = values
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        for (i, c) in coords.iter().enumerate() {
            core::check_row(*c, t[i])
                .map_err(|what| Error::value(format!("segments[{i}]: {what}")))?;
        }
        let names = optional_strings(names, "names", n)?;
        let combine = optional_strings(combine, "combine", n)?;
        let mut surfaces = Vec::new();
        for i in 0..n {
            match &names[i] {
                Some(name) => surfaces.push(core::SurfaceSpec {
                    row: i,
                    name: name.clone(),
                    emission: e[i],
                    reflectance: r[i],
                    combine: combine[i].clone(),
                }),
                None => {
                    let not_surface = |what: &str, v: String| {
                        Error::value(format!(
                            "{what} is {v} but row {i} is not a surface (names[{i}] is None)"
                        ))
                    };
                    if e[i] != 0.0 {
                        return Err(not_surface(&format!("emission[{i}]"), e[i].to_string()).into());
                    }
                    if r[i] != 0.0 {
                        return Err(
                            not_surface(&format!("reflectance[{i}]"), r[i].to_string()).into()
                        );
                    }
                    if let Some(c) = &combine[i] {
                        return Err(not_surface(&format!("combine[{i}]"), format!("{c:?}")).into());
                    }
                }
            }
        }
        let scene =
            core::scene_from_rows(&coords, &t, surfaces, enclosure).map_err(|(row, what)| {
                Error::value(match row {
                    Some(i) => format!("segments[{i}]: {what}"),
                    None => what,
                })
            })?;
        Ok(PyScene {
            scene,
            source: "<in-memory scene>".into(),
        })
    }

    /// Read a scene file: penumbra's scene format (versions 1 and 2, ``.scene``) or a
    /// NIST View2D input file (``.vs2``), by extension, else by content.
    ///
    /// Raises ``SceneError`` (with ``path``, ``line`` and ``column``) for a malformed
    /// file, ``FileNotFoundError`` and other ``OSError`` for a file that cannot be read.
    ///
    /// >>> import penumbra, tempfile, os
    /// >>> path = os.path.join(tempfile.mkdtemp(), "two.scene")
    /// >>> _ = open(path, "w").write("0 0 1 0\n0 1 1 1 0.5\n")
    /// >>> len(penumbra.Scene.load(path))
    /// 2
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let scene = run::detached(py, || core::load_scene(&path))??;
        Ok(PyScene {
            scene,
            source: path.display().to_string(),
        })
    }

    /// The scene as arrays: a dict with ``segments`` (N, 4), ``transmittance`` (N,),
    /// ``names`` (a list of N names or ``None``), ``emission`` and ``reflectance``
    /// (N,), ``combine`` (a list) and ``enclosure``, which ``Scene.from_arrays(**d)``
    /// takes back.
    ///
    /// >>> import numpy as np, penumbra
    /// >>> s = penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0], [1.0, 1, 0, 1]]), names=["floor", None])
    /// >>> d = s.to_arrays(); d["names"], d["segments"].shape
    /// (['floor', None], (2, 4))
    fn to_arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let scene = &self.scene;
        let n = scene.segments.len();
        let mut seg = Vec::with_capacity(4 * n);
        let mut t = Vec::with_capacity(n);
        for i in 0..n {
            let (c, ti) = core::scene_row(scene, i);
            seg.extend_from_slice(&c);
            t.push(ti);
        }
        let mut names: Vec<Option<&str>> = vec![None; n];
        let mut combine: Vec<Option<&str>> = vec![None; n];
        let mut e = vec![0.0; n];
        let mut r = vec![0.0; n];
        for (row, name, em, re, into) in core::scene_surfaces(scene) {
            names[row] = Some(name);
            combine[row] = into;
            e[row] = em;
            r[row] = re;
        }
        let d = PyDict::new(py);
        let seg = Array2::from_shape_vec((n, 4), seg).map_err(|e| Error::value(e.to_string()))?;
        d.set_item("segments", seg.into_pyarray(py))?;
        d.set_item("transmittance", t.into_pyarray(py))?;
        d.set_item("names", PyList::new(py, names)?)?;
        d.set_item("emission", e.into_pyarray(py))?;
        d.set_item("reflectance", r.into_pyarray(py))?;
        d.set_item("combine", PyList::new(py, combine)?)?;
        d.set_item("enclosure", scene.enclosure)?;
        Ok(d)
    }

    /// The scene in penumbra's scene format (what ``write`` saves; it reads back to
    /// the same scene, bit for bit).
    ///
    /// >>> import numpy as np, penumbra
    /// >>> print(penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]]), 0.5).to_text(), end="")
    /// 0.0 0.0 1.0 0.0 0.5
    fn to_text(&self) -> String {
        core::scene_text(&self.scene)
    }

    /// Save the scene as a scene file, atomically (a temporary file renamed over
    /// ``path``: no reader ever sees half a file).
    ///
    /// >>> import numpy as np, penumbra, tempfile, os
    /// >>> path = os.path.join(tempfile.mkdtemp(), "one.scene")
    /// >>> penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]])).write(path)
    /// >>> len(penumbra.Scene.load(path))
    /// 1
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let text = core::scene_text(&self.scene);
        run::detached(py, || core::write_text(&path, &text))??;
        Ok(())
    }

    /// The surfaces' names, in row order.
    #[getter]
    fn surfaces(&self) -> Vec<String> {
        core::scene_surfaces(&self.scene)
            .into_iter()
            .map(|s| s.1.to_string())
            .collect()
    }

    /// Whether the scene claims that its surfaces close an enclosure.
    #[getter]
    fn enclosure(&self) -> bool {
        self.scene.enclosure
    }

    /// The blake3 hash of the scene's file (or canonical text), hexadecimal: a cache
    /// records it to tell which scene it was baked from.
    #[getter]
    fn hash(&self) -> String {
        hex(&self.scene.hash)
    }

    /// The file the scene was read from, or ``<in-memory scene>``.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    fn __len__(&self) -> usize {
        self.scene.segments.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({} segments, {} surfaces{}, source={:?})",
            self.scene.segments.len(),
            self.scene.surfaces.len(),
            if self.scene.enclosure {
                ", enclosure"
            } else {
                ""
            },
            self.source
        )
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py
            .import("penumbra._penumbra")?
            .getattr("_scene_from_state")?;
        let args = (
            core::scene_text(&self.scene),
            PyBytes::new(py, &self.scene.hash),
            self.source.clone(),
        );
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }
}

fn optional_strings(
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    n: usize,
) -> Result<Vec<Option<String>>, Error> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(vec![None; n]);
    };
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(Error::new(
            Kind::Type,
            format!("{name} must be a sequence of {n} entries (str or None), not a str"),
        ));
    }
    let v: Vec<Option<String>> = obj.extract().map_err(|_| {
        Error::new(
            Kind::Type,
            format!("{name} must be a sequence of {n} entries, each a str or None"),
        )
    })?;
    if v.len() != n {
        return Err(Error::value(format!(
            "{name} has {} entries; it needs one per segment ({n})",
            v.len()
        )));
    }
    Ok(v)
}

#[pyfunction]
fn _scene_from_state(text: &str, hash: &[u8], source: String) -> PyResult<PyScene> {
    let hash: [u8; 32] = hash
        .try_into()
        .map_err(|_| Error::value("a scene's hash has 32 bytes"))?;
    Ok(PyScene {
        scene: core::scene_from_text(text, hash)?,
        source,
    })
}

// ---------------------------------------------------------------- answers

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
fn mode(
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
enum Held<'py> {
    Scene(PyRef<'py, PyScene>),
    Baked(PyRef<'py, PyBaked>),
    Cache(PyRef<'py, PyCache>),
}

impl<'py> Held<'py> {
    fn of(obj: &Bound<'py, PyAny>) -> Result<Self, Error> {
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

    fn source(&self, mode: Mode) -> Result<Source<'_>, Error> {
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
fn ff(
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
fn _ff_batch<'py>(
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

// ---------------------------------------------------------------- bake and caches

/// The result of ``bake``: the scene's cache held in memory. It answers ``query`` /
/// ``query_batch`` (or ``ff`` / ``ff_batch``) like a ``Cache``, and ``write`` saves it
/// as a cache file that ``Cache.open`` maps.
#[pyclass(module = "penumbra", name = "Baked", frozen)]
pub struct PyBaked {
    tables: Tables,
}

/// A cache file mapped into memory (``Cache.open``): opening costs the same whatever
/// the file's size, and a query reads only the pages it needs. Do not overwrite the
/// file in place while it is open (replace it with a rename, as ``Baked.write`` does).
#[pyclass(module = "penumbra", name = "Cache", frozen)]
pub struct PyCache {
    tables: Tables,
    path: PathBuf,
}

fn info_dict<'py>(py: Python<'py>, t: &Tables) -> PyResult<Bound<'py, PyDict>> {
    let i = t.info();
    let d = PyDict::new(py);
    d.set_item("bytes", i.bytes)?;
    d.set_item("version", i.version)?;
    d.set_item("nodes", i.nodes)?;
    d.set_item("segments", i.segments)?;
    d.set_item("content_hash", hex(&i.content_hash))?;
    d.set_item("scene_hash", hex(&i.scene_hash))?;
    let p = PyDict::new(py);
    for (name, v) in i.params {
        if name == "density_cap" {
            p.set_item(name, v)?;
        } else {
            p.set_item(name, v as u64)?;
        }
    }
    d.set_item("params", p)?;
    Ok(d)
}

/// The methods a `Baked` and a `Cache` share.
macro_rules! cache_methods {
    ($ty:ty; $($own:tt)*) => {
        #[pymethods]
        impl $ty {
            $($own)*

            /// ``penumbra.ff`` on this cache (see ``help(penumbra.ff)``).
            ///
            /// >>> import numpy as np, penumbra
            /// >>> baked = penumbra.bake(penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]])))
            /// >>> round(baked.query((0, 0, 1, 0), (1, 1, 0, 1)).form_factor, 6)
            /// 0.280625
            #[pyo3(signature = (s1, s2, *, exact=None, max_error=None, max_rel_error=None, eps=None, criterion="paper"))]
            #[allow(clippy::too_many_arguments)]
            fn query(
                slf: &Bound<'_, Self>,
                s1: &Bound<'_, PyAny>,
                s2: &Bound<'_, PyAny>,
                exact: Option<bool>,
                max_error: Option<f64>,
                max_rel_error: Option<f64>,
                eps: Option<f64>,
                criterion: &str,
            ) -> PyResult<PyFormFactor> {
                ff(slf.py(), slf.as_any(), s1, s2, exact, max_error, max_rel_error, eps, criterion)
            }

            /// ``penumbra.ff_batch`` on this cache: one request per row of ``pairs``
            /// (M, 8), answered in parallel (see ``help(penumbra.ff_batch)``).
            ///
            /// >>> import numpy as np, penumbra
            /// >>> baked = penumbra.bake(penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]])))
            /// >>> pairs = np.array([[0, 0, 1, 0, 1, 1, 0, 1]], dtype=float)
            /// >>> baked.query_batch(pairs, max_rel_error=0.05).form_factor.shape
            /// (1,)
            #[pyo3(signature = (pairs, *, exact=None, max_error=None, max_rel_error=None, eps=None, criterion="paper", threads=None))]
            #[allow(clippy::too_many_arguments)]
            fn query_batch<'py>(
                slf: &Bound<'py, Self>,
                pairs: &Bound<'py, PyAny>,
                exact: Option<bool>,
                max_error: Option<f64>,
                max_rel_error: Option<f64>,
                eps: Option<f64>,
                criterion: &str,
                threads: Option<usize>,
            ) -> PyResult<Bound<'py, PyAny>> {
                let py = slf.py();
                let kw = PyDict::new(py);
                kw.set_item("exact", exact)?;
                kw.set_item("max_error", max_error)?;
                kw.set_item("max_rel_error", max_rel_error)?;
                kw.set_item("eps", eps)?;
                kw.set_item("criterion", criterion)?;
                kw.set_item("threads", threads)?;
                py.import("penumbra")?
                    .getattr("ff_batch")?
                    .call((slf, pairs), Some(&kw))
            }

            /// The full check of the cache (``penumbra verify``): its content hash and
            /// every record's structure. Raises ``CacheError`` naming what is damaged.
            ///
            /// >>> import numpy as np, penumbra
            /// >>> penumbra.bake(penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]]))).verify()
            fn verify(&self, py: Python<'_>) -> PyResult<()> {
                let t = &self.tables;
                run::detached(py, || t.verify())??;
                Ok(())
            }

            /// Whether the cache was baked from ``scene`` (same scene hash).
            ///
            /// >>> import numpy as np, penumbra
            /// >>> scene = penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]]))
            /// >>> penumbra.bake(scene).matches(scene)
            /// True
            fn matches(&self, scene: PyRef<'_, PyScene>) -> bool {
                self.tables.check_scene(&scene.scene).is_ok()
            }

            /// What the cache holds: its size in bytes, format version, nodes,
            /// segments, content and scene hashes, and the bake's parameters.
            #[getter]
            fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                info_dict(py, &self.tables)
            }

            /// The number of scene segments in the cache.
            fn __len__(&self) -> usize {
                self.tables.info().segments as usize
            }
        }
    };
}

cache_methods! {
    PyBaked;
    /// Write the cache file, atomically: the bytes go to a temporary file in the same
    /// folder, renamed over ``path`` once complete, so no reader (or interruption)
    /// ever leaves half a file. The bytes are those ``penumbra bake`` writes.
    ///
    /// >>> import numpy as np, penumbra, tempfile, os
    /// >>> path = os.path.join(tempfile.mkdtemp(), "s.pbc")
    /// >>> penumbra.bake(penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]]))).write(path)
    /// >>> len(penumbra.Cache.open(path))
    /// 1
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let t = &self.tables;
        run::detached(py, || core::write_cache(t, &path))??;
        Ok(())
    }
    fn __repr__(&self) -> String {
        let i = self.tables.info();
        format!(
            "Baked({} segments, {} nodes, {} bytes)",
            i.segments, i.nodes, i.bytes
        )
    }
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py
            .import("penumbra._penumbra")?
            .getattr("_baked_from_bytes")?;
        let args = (PyBytes::new(py, self.tables.bytes()),);
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _baked_from_bytes(py: Python<'_>, bytes: &[u8]) -> PyResult<PyBaked> {
    let tables = run::detached(py, || core::cache_from_bytes(bytes))??;
    Ok(PyBaked { tables })
}

cache_methods! {
    PyCache;
    /// Map a cache file (from ``Baked.write`` or ``penumbra bake``) and check its
    /// structure, in time independent of its size. Raises ``CacheError`` for a file
    /// that is not a cache, is damaged or of another format version, and
    /// ``FileNotFoundError`` for a missing file.
    ///
    /// >>> import numpy as np, penumbra, tempfile, os
    /// >>> path = os.path.join(tempfile.mkdtemp(), "s.pbc")
    /// >>> penumbra.bake(penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]]))).write(path)
    /// >>> penumbra.Cache.open(path).info["segments"]
    /// 1
    #[staticmethod]
    fn open(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let tables = run::detached(py, || core::open_cache(&path))??;
        Ok(PyCache { tables, path })
    }
    /// The file the cache was opened from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
    fn __repr__(&self) -> String {
        let i = self.tables.info();
        format!(
            "Cache({:?}, {} segments, {} bytes)",
            self.path.display().to_string(),
            i.segments,
            i.bytes
        )
    }
    /// Pickled as its path and content hash: unpickling maps the file again (on a
    /// worker, the same file must be reachable) and refuses a file whose content
    /// changed.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let f = py.import("penumbra._penumbra")?.getattr("_cache_reopen")?;
        let hash = self.tables.info().content_hash;
        let args = (self.path.clone(), PyBytes::new(py, &hash));
        PyTuple::new(py, [f, args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _cache_reopen(py: Python<'_>, path: PathBuf, content_hash: &[u8]) -> PyResult<PyCache> {
    let c = PyCache::open(py, path)?;
    if c.tables.info().content_hash[..] != *content_hash {
        return Err(Error::new(
            Kind::Cache,
            format!(
                "{}: the cache file changed since it was pickled (content hash {} expected)",
                c.path.display(),
                hex(content_hash)
            ),
        )
        .into());
    }
    Ok(c)
}

/// Bake a scene: group its segments into a hierarchy of boxes and store, for every
/// box and direction, its mean transmittance and how uneven it is (the multi-scale
/// visibility tables). Returns a ``Baked``, the cache in memory: query it, or
/// ``write`` it to a file. Parameters as ``penumbra bake --help`` explains them
/// (``None`` keeps the default: ``n_theta=128``, ``n_r=64``, ``k=3``,
/// ``density_cap=1``, ``r1_scales=6``). The bytes do not depend on ``threads``.
///
/// Raises ``BakeError`` naming a parameter out of range; ``KeyboardInterrupt`` on
/// Ctrl-C.
///
/// >>> import numpy as np, penumbra
/// >>> baked = penumbra.bake(penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0], [0.0, 1, 1, 1]])), n_theta=64)
/// >>> baked.info["params"]["n_theta"], len(baked)
/// (64, 2)
#[pyfunction]
#[pyo3(signature = (scene, *, leaf_size=None, max_depth=None, n_theta=None, n_r=None, k=None, density_cap=None, r1_scales=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn bake(
    py: Python<'_>,
    scene: PyRef<'_, PyScene>,
    leaf_size: Option<u32>,
    max_depth: Option<u32>,
    n_theta: Option<u32>,
    n_r: Option<u32>,
    k: Option<u32>,
    density_cap: Option<f64>,
    r1_scales: Option<u32>,
    threads: Option<usize>,
) -> PyResult<PyBaked> {
    let spec = core::BakeSpec {
        leaf_size,
        max_depth,
        n_theta,
        n_r,
        k,
        density_cap,
        r1_scales,
    };
    let s = &scene.scene;
    let tables = run::run(py, threads, |cancel| {
        core::bake(s, &spec, &|d, t| cancel.checkpoint(d, t))
    })??;
    Ok(PyBaked { tables })
}

// ---------------------------------------------------------------- enclosures

fn matrix_spec(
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
    let cap = memory_cap.unwrap_or(16 << 30);
    let need = core::dense_memory_need(k, threads.unwrap_or_else(run::default_threads));
    if need > cap {
        return Err(Error::new(
            Kind::Solve,
            format!(
                "{place}: the dense solve of {k} surfaces needs at least {need} bytes, over the memory cap of {cap} bytes; use hierarchical=True (or raise memory_cap)"
            ),
        )
        .into());
    }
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
    m.add_class::<PyScene>()?;
    m.add_class::<PyFormFactor>()?;
    m.add_class::<PyBaked>()?;
    m.add_class::<PyCache>()?;
    m.add_function(wrap_pyfunction!(ff, m)?)?;
    m.add_function(wrap_pyfunction!(_ff_batch, m)?)?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(_solve, m)?)?;
    m.add_function(wrap_pyfunction!(set_threads, m)?)?;
    m.add_function(wrap_pyfunction!(get_threads, m)?)?;
    m.add_function(wrap_pyfunction!(_scene_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_form_factor_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_baked_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(_cache_reopen, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(_spin_for_tests, m)?)?;
    m.add("MATRIX_MAX_ERROR", core::MATRIX_MAX_ERROR)?;
    m.add("HIERARCHICAL_MAX_ERROR", core::HIERARCHICAL_MAX_ERROR)?;
    m.add("SOLVE_TOL", core::SOLVE_TOL)?;
    m.add("STOP_NAMES", STOP_NAMES.to_vec())?;
    Ok(())
}
