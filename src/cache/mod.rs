//! The cache file (docs/design.md §7; `formats/cache.md` is the normative specification).
//!
//! A cache holds everything a query needs (hierarchy, boxes, leaf segments, θ-tables)
//! in fixed-size little-endian records that are used in place from a memory map:
//!
//! - [`Baked::write`](crate::Baked::write) / [`Baked::to_bytes`](crate::Baked::to_bytes)
//!   (and [`BakePlan::write`](crate::bake::BakePlan::write), which streams a large
//!   bake): deterministic bytes, atomic replace on disk;
//! - [`Cache::from_bytes`] / [`Cache::open`]: checks the structure in time independent
//!   of the file's size; a [`Cluster`] ([`Cache::cluster`]) checks every index it
//!   follows and every segment it yields, so a hostile file gives an error, never a
//!   panic;
//! - [`Cache::verify`]: the blake3 content hash and a full structural walk;
//! - [`Cache::check_scene`]: detects a scene that changed since the bake.

mod aligned;
mod cluster;
mod error;
pub(crate) mod format;
mod open;
mod reader;
#[cfg(test)]
pub(crate) mod synthetic;
#[cfg(test)]
mod tests;
mod verify;
mod writer;

pub use aligned::{AlignedBytes, BUFFER_ALIGN};
pub use cluster::Cluster;
pub use error::CacheError;
pub use reader::{Cache, SectionInfo};
