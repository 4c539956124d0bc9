//! Library errors as Python exceptions. The exception classes are Python classes
//! (`penumbra/exceptions.py`: `PenumbraError` and its subclasses, with `path`, `line`
//! and `column` attributes), so that they pickle and take attributes under the stable
//! ABI. Each carries the one line the command line prints after `error: `. With
//! `core.rs`, this is the only file that names library types.

use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// Which Python exception an error becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `PenumbraError` itself.
    General,
    Scene,
    Cache,
    Bake,
    Query,
    Matrix,
    Solve,
    /// Bifacial PV: an array or series file, or a value at a step.
    Pv,
    /// A thermal problem (temperatures and heat fluxes).
    Heat,
    /// A Rust panic: a bug in penumbra, not in the input.
    Internal,
    /// The builtin `ValueError` (bad arguments and arrays).
    Value,
    /// The builtin `TypeError`.
    Type,
}

/// An error on its way to Python: its kind, the command line's message, and where.
#[derive(Debug)]
pub struct Error {
    pub kind: Kind,
    pub message: String,
    pub path: Option<String>,
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// The time step (0-based) of a PV run the error is at.
    pub step: Option<usize>,
    /// Set when an operating-system error caused it: it is raised as the matching
    /// `OSError` subclass (`FileNotFoundError`, ...), with the same message.
    pub io: Option<std::io::ErrorKind>,
}

impl Error {
    pub fn new(kind: Kind, message: impl Into<String>) -> Self {
        Error {
            kind,
            message: message.into(),
            path: None,
            line: None,
            column: None,
            step: None,
            io: None,
        }
    }

    pub fn value(message: impl Into<String>) -> Self {
        Error::new(Kind::Value, message)
    }

    /// The same error, its message prefixed with `place: ` (as the command line names
    /// the scene file in front of a matrix's or a solve's error).
    pub fn at(mut self, place: &str) -> Self {
        self.message = format!("{place}: {}", self.message);
        self
    }

    fn of(kind: Kind, e: &(dyn std::error::Error + 'static)) -> Self {
        let mut err = Error::new(kind, e.to_string());
        let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(e);
        while let Some(c) = cause {
            if let Some(io) = c.downcast_ref::<std::io::Error>() {
                err.io = Some(io.kind());
                break;
            }
            cause = c.source();
        }
        err
    }
}

use penumbra::cache::CacheError;
use penumbra::enclosure::hierarchical::HierarchicalError;
use penumbra::enclosure::matrix::MatrixError;
use penumbra::enclosure::radiosity::SolveError;
use penumbra::enclosure::thermal::ThermalError;
use penumbra::query::QueryError;
use penumbra::scene::SceneError;
use penumbra::visibility::ExactError;

impl From<penumbra::Error> for Error {
    fn from(e: penumbra::Error) -> Self {
        match e {
            penumbra::Error::Scene(s) => (*s).into(),
            penumbra::Error::Load(l) => (*l).into(),
            penumbra::Error::Cache(c) => (*c).into(),
            penumbra::Error::Query(q) => (*q).into(),
            penumbra::Error::Exact(x) => (*x).into(),
            penumbra::Error::Thermal(t) => (*t).into(),
            penumbra::Error::Bake(ref b) => Error::of(Kind::Bake, b),
            penumbra::Error::Import(ref i) => Error::of(Kind::Scene, i),
            penumbra::Error::Io(ref f) if matches!(**f, penumbra::fs::Error::Io { .. }) => {
                let mut err = Error::of(Kind::Scene, &e);
                if let penumbra::fs::Error::Io { path, .. } = &**f {
                    err.path = Some(path.display().to_string());
                }
                err
            }
            ref other => Error::of(Kind::General, other),
        }
    }
}

impl From<SceneError> for Error {
    fn from(e: SceneError) -> Self {
        let mut err = Error::of(Kind::Scene, &e);
        let (file, line, column) = e.location();
        err.path = Some(file.to_string());
        if line > 0 {
            err.line = Some(line);
            err.column = Some(column);
        }
        err
    }
}

impl From<CacheError> for Error {
    fn from(e: CacheError) -> Self {
        let mut err = Error::of(Kind::Cache, &e);
        match &e {
            CacheError::Io { path, .. } | CacheError::InFile { path, .. } => {
                err.path = Some(path.display().to_string());
            }
            _ => {}
        }
        err
    }
}

impl From<penumbra::bake::BakeError> for Error {
    fn from(e: penumbra::bake::BakeError) -> Self {
        Error::of(Kind::Bake, &e)
    }
}

impl From<QueryError> for Error {
    fn from(e: QueryError) -> Self {
        // A damaged cache is the cache's fault, not the request's (as the command line
        // blames it).
        let kind = match e {
            QueryError::Cache(_) | QueryError::DamagedTree { .. } => Kind::Cache,
            _ => Kind::Query,
        };
        Error::of(kind, &e)
    }
}

impl From<ExactError> for Error {
    fn from(e: ExactError) -> Self {
        Error::of(Kind::Query, &e)
    }
}

impl From<MatrixError> for Error {
    fn from(e: MatrixError) -> Self {
        Error::of(Kind::Matrix, &e)
    }
}

impl From<SolveError> for Error {
    fn from(e: SolveError) -> Self {
        Error::of(Kind::Solve, &e)
    }
}

impl From<HierarchicalError> for Error {
    fn from(e: HierarchicalError) -> Self {
        let kind = match e {
            HierarchicalError::Bake(_) => Kind::Bake,
            _ => Kind::Solve,
        };
        Error::of(kind, &e)
    }
}

impl From<ThermalError> for Error {
    fn from(e: ThermalError) -> Self {
        match e {
            // The view factors' own errors are the matrix's, as everywhere else.
            ThermalError::Matrix(m) => m.into(),
            other => Error::of(Kind::Heat, &other),
        }
    }
}

fn class(py: Python<'_>, kind: Kind) -> PyResult<Bound<'_, PyType>> {
    static CLASSES: [PyOnceLock<Py<PyType>>; 10] = [const { PyOnceLock::new() }; 10];
    let (slot, name) = match kind {
        Kind::General => (0, "PenumbraError"),
        Kind::Scene => (1, "SceneError"),
        Kind::Cache => (2, "CacheError"),
        Kind::Bake => (3, "BakeError"),
        Kind::Query => (4, "QueryError"),
        Kind::Matrix => (5, "MatrixError"),
        Kind::Solve => (6, "SolveError"),
        Kind::Pv => (8, "PvError"),
        Kind::Heat => (9, "HeatError"),
        _ => (7, "InternalError"),
    };
    CLASSES[slot]
        .import(py, "penumbra.exceptions", name)
        .cloned()
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e.kind {
            Kind::Value => return pyo3::exceptions::PyValueError::new_err(e.message),
            Kind::Type => return pyo3::exceptions::PyTypeError::new_err(e.message),
            _ => {}
        }
        if let Some(io) = e.io {
            use std::io::ErrorKind as K;
            match io {
                K::NotFound => return PyFileNotFoundError::new_err(e.message),
                K::PermissionDenied => return PyPermissionError::new_err(e.message),
                K::IsADirectory => return PyIsADirectoryError::new_err(e.message),
                _ if e.kind == Kind::Scene => return PyOSError::new_err(e.message),
                _ => {}
            }
        }
        Python::attach(|py| match class(py, e.kind) {
            Ok(cls) => match cls.call1((e.message, e.path, e.line, e.column, e.step)) {
                Ok(exc) => PyErr::from_value(exc),
                Err(err) => err,
            },
            Err(err) => err,
        })
    }
}

impl From<penumbra::scene::LoadError> for Error {
    fn from(e: penumbra::scene::LoadError) -> Self {
        use penumbra::scene::LoadError;
        // The umbrella's own variants, so that a file error names its path as any other.
        match e {
            LoadError::Scene(s) => penumbra::Error::from(s).into(),
            LoadError::Import(i) => penumbra::Error::from(i).into(),
            LoadError::Io(f) => penumbra::Error::from(f).into(),
            other => Error::of(Kind::Scene, &other),
        }
    }
}

impl From<penumbra::fs::Error> for Error {
    fn from(e: penumbra::fs::Error) -> Self {
        penumbra::Error::from(e).into()
    }
}
