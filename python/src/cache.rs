//! `bake`, and the two holders of a bake's tables: `Baked` (in memory) and `Cache` (a
//! mapped file), with their queries.

use crate::core::{self, Tables};
use crate::errors::{Error, Kind};
use crate::query::{ff, PyFormFactor};
use crate::scene::PyScene;
use crate::{hex, run};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use std::path::PathBuf;

/// The result of ``bake``: the scene's cache held in memory. It answers ``query`` /
/// ``query_batch`` (or ``ff`` / ``ff_batch``) like a ``Cache``, and ``write`` saves it
/// as a cache file that ``Cache.open`` maps.
#[pyclass(module = "penumbra", name = "Baked", frozen)]
pub struct PyBaked {
    pub(crate) tables: Tables,
}

/// A cache file mapped into memory (``Cache.open``): opening costs the same whatever
/// the file's size, and a query reads only the pages it needs. Do not overwrite the
/// file in place while it is open (replace it with a rename, as ``Baked.write`` does).
#[pyclass(module = "penumbra", name = "Cache", frozen)]
pub struct PyCache {
    pub(crate) tables: Tables,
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

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBaked>()?;
    m.add_class::<PyCache>()?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(_baked_from_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(_cache_reopen, m)?)?;
    Ok(())
}
