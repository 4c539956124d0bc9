//! The library's error type. Each module that reads outside input has its own enum
//! (so its rules and variants sit next to the code that enforces them); this one
//! gathers them for callers that do not care which stage failed.

use std::path::PathBuf;

/// Non-exhaustive: the `plots` feature adds variants, and a dependency elsewhere in a
/// build may turn it on, so a `match` must not rely on the list being complete.
///
/// Every variant holds its stage's error in a `Box`: the stages' errors carry paths,
/// locations and messages (up to 120 bytes), and `Result<_, Error>` is returned on
/// every path, so the umbrella is kept two words wide and the box is paid only when
/// something fails.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The scene file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Scene(Box<crate::scene::SceneError>),

    /// A View2D file cannot be converted; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Import(Box<crate::scene::vs2::ImportError>),

    /// A scene file could not be loaded (unreadable, malformed, or a View2D file that
    /// does not convert); the message names the file.
    #[error(transparent)]
    Load(Box<crate::scene::LoadError>),

    /// A cache file is unreadable, damaged or stale; the message says where and how to
    /// fix it (usually: bake the scene again).
    #[error(transparent)]
    Cache(Box<crate::cache::CacheError>),

    /// The bake refused its parameters or a scene segment; the message names the field
    /// or segment and the allowed values.
    #[error(transparent)]
    Bake(Box<crate::bake::BakeError>),

    /// A query could not be answered (bad request, or the cache is damaged where the
    /// query followed it).
    #[error(transparent)]
    Query(Box<crate::query::QueryError>),

    /// An ε sweep refused its parameters, a query of it failed, or an output file could
    /// not be written; the message names the parameter or the file.
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Sweep(Box<crate::figures::experiment::ExperimentError>),

    /// A scene generator refused its arguments; the message names the option and the
    /// range it takes.
    #[error(transparent)]
    Generate(Box<crate::scene::generate::GenerateError>),

    /// The exact form factor refused its request or one of its occluders (the message
    /// says which, why and what to change).
    #[error(transparent)]
    Exact(Box<crate::visibility::ExactError>),

    /// The matrix of an enclosure refused its options or its scene (the message names
    /// the option, the surface or the cap).
    #[error(transparent)]
    Matrix(Box<crate::enclosure::matrix::MatrixError>),

    /// The radiosity solve refused its inputs or did not converge.
    #[error(transparent)]
    Solve(Box<crate::enclosure::radiosity::SolveError>),

    /// The hierarchical radiosity solve refused its inputs, ran out of its memory cap
    /// or did not converge.
    #[error(transparent)]
    Hierarchical(Box<crate::enclosure::hierarchical::HierarchicalError>),

    /// A scene could not be drawn (the message names the option).
    #[cfg(feature = "plots")]
    #[error(transparent)]
    Render(Box<crate::figures::render::RenderError>),

    /// A batch file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Batch(Box<crate::query::BatchError>),

    /// The thermal solve refused its inputs (a temperature, an emissivity, a flux or
    /// the surroundings) or did not converge; the message names the surface and field.
    #[error(transparent)]
    Thermal(Box<crate::enclosure::thermal::ThermalError>),

    /// A PV simulation refused its weather or array at a step.
    #[error(transparent)]
    PvRun(Box<crate::pv::RunError>),

    /// The geometry of a PV array cannot be modelled (rows or tubes overlap or reach the
    /// ground).
    #[error(transparent)]
    PvGeometry(Box<crate::pv::GeometryError>),

    /// A PV time-series file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    PvSeries(Box<crate::pv::SeriesError>),

    /// A PV array file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    PvArrayFile(Box<crate::pv::ArrayFileError>),

    /// Reading or writing a file failed; the message names the file. Check that the
    /// path exists and is readable (or that its folder is writable).
    #[error(transparent)]
    Io(Box<crate::fs::Error>),
}

impl Error {
    /// An [`Error::Io`] naming `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::from(crate::fs::Error::io(path, source))
    }
}

/// `Result` with the library's [`Error`] by default.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// `From` each stage's error, boxing it (the variants hold boxes, see [`Error`]), so that
/// `?` converts as it would with `#[from]`.
macro_rules! from_boxed {
    ($($variant:ident($source:ty),)*) => {
        $(
            impl From<$source> for Error {
                fn from(e: $source) -> Self {
                    Error::$variant(Box::new(e))
                }
            }
        )*
    };
}

from_boxed! {
    Scene(crate::scene::SceneError),
    Import(crate::scene::vs2::ImportError),
    Load(crate::scene::LoadError),
    Cache(crate::cache::CacheError),
    Bake(crate::bake::BakeError),
    Query(crate::query::QueryError),
    Generate(crate::scene::generate::GenerateError),
    Exact(crate::visibility::ExactError),
    Matrix(crate::enclosure::matrix::MatrixError),
    Solve(crate::enclosure::radiosity::SolveError),
    Hierarchical(crate::enclosure::hierarchical::HierarchicalError),
    Batch(crate::query::BatchError),
    Io(crate::fs::Error),
    Thermal(crate::enclosure::thermal::ThermalError),
    PvRun(crate::pv::RunError),
    PvGeometry(crate::pv::GeometryError),
    PvSeries(crate::pv::SeriesError),
    PvArrayFile(crate::pv::ArrayFileError),
}

#[cfg(feature = "plots")]
from_boxed! {
    Sweep(crate::figures::experiment::ExperimentError),
    Render(crate::figures::render::RenderError),
}

#[cfg(test)]
mod tests {
    use super::Error;

    /// `Result<_, Error>` is on every path: the umbrella must stay two words (a box and
    /// the variant's tag) whatever a stage's error grows to.
    #[test]
    fn the_umbrella_error_is_two_words() {
        assert!(
            std::mem::size_of::<Error>() <= 2 * std::mem::size_of::<usize>(),
            "penumbra::Error is {} bytes",
            std::mem::size_of::<Error>()
        );
        assert!(std::mem::size_of::<crate::Result<()>>() <= 2 * std::mem::size_of::<usize>());
    }

    /// Each library error converts with `?` and keeps its message unchanged.
    #[test]
    fn every_stage_error_converts_and_keeps_its_message() {
        let thermal = crate::enclosure::thermal::ThermalError::Surroundings(f64::NAN);
        let text = thermal.to_string();
        assert_eq!(Error::from(thermal).to_string(), text);
        let run = crate::pv::RunError::Missing("the rows");
        assert_eq!(Error::from(run).to_string(), "the rows");
        let io = Error::io("a/b.pbc", std::io::Error::other("disk full"));
        assert!(io.to_string().contains("a/b.pbc"), "{io}");
        assert!(matches!(io, Error::Io(_)));
    }
}
