//! The library's error type. Each module that reads outside input has its own enum
//! (so its rules and variants sit next to the code that enforces them); this one
//! gathers them for callers that do not care which stage failed.

use std::path::PathBuf;

/// Non-exhaustive: the `plots` feature adds variants, and a dependency elsewhere in a
/// build may turn it on, so a `match` must not rely on the list being complete.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The scene file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),

    /// A View2D file cannot be converted; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Import(#[from] crate::scene::vs2::ImportError),

    /// A scene file could not be loaded (unreadable, malformed, or a View2D file that
    /// does not convert); the message names the file.
    #[error(transparent)]
    Load(#[from] crate::scene::LoadError),

    /// A cache file is unreadable, damaged or stale; the message says where and how to
    /// fix it (usually: bake the scene again).
    #[error(transparent)]
    Cache(#[from] crate::cache::CacheError),

    /// The bake refused its parameters or a scene segment; the message names the field
    /// or segment and the allowed values.
    #[error(transparent)]
    Bake(#[from] crate::bake::BakeError),

    /// A query could not be answered (bad request, or the cache is damaged where the
    /// query followed it).
    #[error(transparent)]
    Query(#[from] crate::query::QueryError),

    /// An ε sweep refused its parameters, a query of it failed, or an output file could
    /// not be written; the message names the parameter or the file.
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Sweep(#[from] crate::figures::experiment::ExperimentError),

    /// A scene generator refused its arguments; the message names the option and the
    /// range it takes.
    #[error(transparent)]
    Generate(#[from] crate::scene::generate::GenerateError),

    /// The exact form factor refused its request or one of its occluders (the message
    /// says which, why and what to change).
    #[error(transparent)]
    Exact(#[from] crate::visibility::ExactError),

    /// The matrix of an enclosure refused its options or its scene (the message names
    /// the option, the surface or the cap).
    #[error(transparent)]
    Matrix(#[from] crate::enclosure::matrix::MatrixError),

    /// The radiosity solve refused its inputs or did not converge.
    #[error(transparent)]
    Solve(#[from] crate::enclosure::radiosity::SolveError),

    /// The hierarchical radiosity solve refused its inputs, ran out of its memory cap
    /// or did not converge.
    #[error(transparent)]
    Hierarchical(#[from] crate::enclosure::hierarchical::HierarchicalError),

    /// A scene could not be drawn (the message names the option).
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Render(#[from] crate::figures::render::RenderError),

    /// A batch file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Batch(#[from] crate::query::BatchError),

    /// Reading or writing a file failed; the message names the file. Check that the
    /// path exists and is readable (or that its folder is writable).
    #[error(transparent)]
    Io(#[from] crate::fs::Error),
}

impl Error {
    /// An [`Error::Io`] naming `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io(crate::fs::Error::io(path, source))
    }
}

/// `Result` with the library's [`Error`] by default.
pub type Result<T, E = Error> = std::result::Result<T, E>;
