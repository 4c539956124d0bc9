#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// `!(x > y)` is deliberate throughout: unlike `x <= y` it is true when either side is
// NaN, so a damaged or degenerate value takes the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bake;
pub mod cache;
pub mod enclosure;
mod error;
#[cfg(feature = "plots")]
pub mod figures;
pub mod fs;
pub mod geometry;
mod progress;
pub mod pv;
pub mod query;
mod rng;
pub mod scene;
pub mod visibility;

pub use bake::{BakeParams, Baked};
pub use cache::{Cache, CacheError};
pub use error::{Error, Result};
#[doc(no_inline)]
pub use geometry::DVec2;
pub use geometry::{Aabb, Segment};
pub use progress::Progress;
pub use query::{Answer, Criterion, QueryError, QueryOptions, Request, StopReason, Target};
pub use scene::{Scene, SceneSegment, Surface};
pub use visibility::form_factor;
