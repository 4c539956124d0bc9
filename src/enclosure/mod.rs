//! Enclosures: every view factor between a scene's surfaces ([`matrix`]), the radiosity
//! on them ([`radiosity`]), their temperatures and heat fluxes ([`thermal`]), and the
//! formats all are written in ([`output`]).

pub mod hierarchical;
pub mod matrix;
pub mod output;
pub mod radiosity;
pub mod thermal;

/// The default cap, in bytes, on what a dense computation over K surfaces holds (its
/// K x K matrices and the sweep's working memory): 16 GiB. The command line's
/// `--memory-cap` and the Python binding's `memory_cap` start from it; a computation
/// whose need (`matrix::memory_need`, `thermal::memory_need`) is over the cap is refused
/// before any work.
pub const DENSE_MEMORY_CAP: u64 = 16 << 30;
