//! penumbra: multi-scale visibility for radiosity form factors in flatland.
//!
//! A scene of 2D segments, opaque or semi-transparent, is baked once into a cache of
//! per-cluster visibility tables; the form factor F(S1 → S2) between any two segments,
//! with the scene standing in between, is then answered from the cache at any error
//! threshold ε. ε = 0 approximates nothing and gives the exact value. The mathematics,
//! conventions and design choices are in `docs/design.md` (the method is C. Soler's,
//! iMAGIS); the file formats in `formats/scene.md` and `formats/cache.md`.
//!
//! # Using the library
//!
//! The front door is at the crate root:
//!
//! - a [`Scene`]: [`scene::load`] reads a scene file, [`Scene::from_segments`] takes
//!   segments built in memory;
//! - [`Scene::bake`] with [`BakeParams`] gives a [`Baked`], and [`Baked::write`] writes it
//!   to a file, atomically (a temporary file renamed over the target, so a reader never
//!   sees half a file) and deterministically (same scene and parameters, same bytes);
//! - [`Cache::open`] maps a cache file and checks its structure (in time independent of
//!   its size); [`Cache::query`] answers one request with [`QueryOptions`], and
//!   [`Cache::query_exact`] ignores the tables. [`query::query_batch`] answers many in
//!   parallel.
//!
//! Segments run from `a` to `b`; the *front* of a segment, the side that emits (S1) or
//! receives (S2), is the side of its left normal `perp(b − a)`, `perp(x, y) = (−y, x)`.
//! Scene segments block light from both sides.
//!
//! ```
//! use penumbra::{BakeParams, Cache, QueryOptions, Scene, SceneSegment, Segment};
//!
//! # fn main() -> penumbra::Result<()> {
//! // S1 faces up, S2 three units above it faces down: alone they give √10 − 3.
//! let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
//! let s2 = Segment::from_coords(1.0, 3.0, 0.0, 3.0);
//!
//! // A block of 64 small semi-transparent occluders between them.
//! let mut occluders = Vec::new();
//! for i in 0..8 {
//!     for j in 0..8 {
//!         let (x, y) = (0.1 + 0.1 * i as f64, 1.2 + 0.08 * j as f64);
//!         let seg = Segment::from_coords(x, y, x + 0.04, y + 0.02);
//!         occluders.push(SceneSegment { seg, t: 0.5 });
//!     }
//! }
//! let scene = Scene::from_segments(occluders);
//!
//! // Bake once, write the cache, open it (the scene is no longer needed).
//! let baked = scene.bake(&BakeParams::default())?;
//! let path = std::env::temp_dir().join(format!("penumbra-doc-{}.pbc", std::process::id()));
//! baked.write(&path)?;
//! let cache = Cache::open(&path)?;
//!
//! // ε = 0 (the default options): nothing approximated, the exact form factor.
//! let exact = cache.query(&s1, &s2, &QueryOptions::default())?;
//! let reference = penumbra::visibility::form_factor(&s1, &s2, &scene.segments)?;
//! assert!((exact.form_factor - reference).abs() < 1e-12);
//! assert_eq!(exact.clusters_approximated, 0);
//! assert!(exact.form_factor < 10f64.sqrt() - 3.0);
//!
//! // A larger ε lets clusters stand in for their segments: fewer clusters visited.
//! let fast = cache.query(&s1, &s2, &QueryOptions { eps: 0.05, ..Default::default() })?;
//! assert!(fast.clusters_visited <= exact.clusters_visited);
//! println!("F = {} (error estimate {})", fast.form_factor, fast.error_estimate);
//!
//! drop(cache);
//! std::fs::remove_file(&path).ok();
//! # Ok(())
//! # }
//! ```
//!
//! # What a memory-mapped cache assumes
//!
//! [`Cache::open`] maps the file instead of reading it. The map assumes that the file
//! does not change while the [`Cache`] lives. penumbra itself never changes a cache in
//! place ([`Baked::write`] renames a new file over the old one, and an open `Cache`
//! keeps the old content), but another program that truncates or overwrites the file
//! in place (`cp other.pbc c.pbc`) can make the next read of the map kill the process
//! with SIGBUS (the `penumbra` binary catches it to print an `error:` line first; a
//! library user's program just dies). Where that can happen, read the file into memory
//! instead:
//! `Cache::from_bytes(cache::AlignedBytes::read_file(path)?)`.
//!
//! # Features
//!
//! - `cli` (default): the `penumbra` binary and the crates only it needs (clap, and
//!   indicatif for its progress bars), plus `plots` and `json`. Depend on penumbra with
//!   `default-features = false` to leave them out; the library reports progress through
//!   callbacks ([`Progress`], in [`bake::BakePlan`] and the options of the long computations)
//!   and draws nothing itself.
//! - `plots` (part of `cli`): the module `figures` (the paper's ε experiment and
//!   `render`), whose SVG figures are drawn with plotters.
//! - `json` (part of `cli`): [`enclosure::output`]'s JSON format, written with
//!   serde_json.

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
pub mod query;
mod rng;
pub mod scene;
pub mod visibility;

pub use bake::{BakeParams, Baked};
pub use cache::{Cache, CacheError};
pub use error::{Error, Result};
pub use geometry::{Aabb, DVec2, Segment};
pub use progress::Progress;
pub use query::{Answer, Criterion, QueryError, QueryOptions, Request, StopReason, Target};
pub use scene::{Scene, SceneSegment, Surface};
pub use visibility::form_factor;
