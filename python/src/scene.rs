//! `Scene`: a scene from numpy arrays or a file, back to arrays and text, pickled as
//! its canonical text.

use crate::errors::{Error, Kind};
use crate::{arrays, core, hex, run};
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyTuple};
use std::path::PathBuf;

/// A scene: segments (occluders, and the named surfaces of an enclosure), each with a
/// transmittance in [0, 1] (0 is opaque). Build one with ``Scene.from_arrays`` or
/// ``Scene.load``.
#[pyclass(module = "penumbra", name = "Scene", frozen)]
pub struct PyScene {
    pub(crate) scene: core::Scene,
    /// The file it came from, or `<in-memory scene>`: errors about it name this.
    pub(crate) source: String,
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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScene>()?;
    m.add_function(wrap_pyfunction!(_scene_from_state, m)?)?;
    Ok(())
}
