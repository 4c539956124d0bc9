#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// `!(x > y)` is deliberate throughout: unlike `x <= y` it is true when either side is
// NaN, so a damaged or degenerate value takes the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

// The documented surface is the front door at the root (the bake-and-query pipeline:
// scene, bake, cache, query, the exact form factor), `scene` (scene files, View2D
// import), `enclosure` (matrices and solves) and `pv`. The pipeline's own rooms stay
// reachable by path for the command line, the Python binding, the benchmarks and the
// tests, but are hidden from the documentation: what a user needs of them is re-exported
// here, and the rest is their plumbing.
#[doc(hidden)]
pub mod bake;
#[doc(hidden)]
pub mod cache;
pub mod enclosure;
mod error;
#[cfg(feature = "plots")]
#[doc(hidden)]
pub mod figures;
#[doc(hidden)]
pub mod fs;
#[doc(hidden)]
pub mod geometry;
mod progress;
pub mod pv;
#[doc(hidden)]
pub mod query;
mod rng;
pub mod scene;
#[doc(hidden)]
pub mod visibility;

pub use bake::{BakeError, BakeParams, BakePlan, Baked};
pub use cache::{AlignedBytes, Cache, CacheError};
pub use error::{Error, Result};
#[doc(no_inline)]
pub use geometry::DVec2;
pub use geometry::{Aabb, Segment};
pub use progress::Progress;
pub use query::{
    Answer, BatchMethod, BatchOptions, Criterion, CutCriterion, QueryError, QueryOptions, Request,
    StopReason, Target,
};
#[doc(no_inline)]
pub use scene::{Scene, SceneSegment, Surface};
pub use visibility::{form_factor, ExactError};
