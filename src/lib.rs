//! penumbra: multi-scale visibility for radiosity form factors in flatland.
//!
//! A scene of 2D segments is baked once into a cache of per-cluster visibility tables;
//! form factors between any two segments are then answered at any error threshold ε.
//! The mathematics and conventions are in DESIGN.md; the file formats in `formats/`.

pub mod bake;
pub mod cache;
pub mod error;
pub mod estimate;
pub mod exact;
pub mod generate;
pub mod geometry;
pub mod hierarchy;
pub mod import;
pub mod matrix;
pub mod perdir;
pub mod query;
pub mod radiosity;
pub mod render;
pub mod rng;
pub mod scene;
pub mod sweep;

pub use error::{Error, Result};
pub use geometry::{Aabb, DVec2, Segment};
