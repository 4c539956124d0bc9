//! The scene: its model ([`Scene`], [`SceneSegment`], [`Surface`]), the scene file
//! (normative spec: `formats/scene.md`) read by [`parse`] and [`Scene::load`] and
//! written by [`to_text`] / [`Scene::to_text`], View2D files as scenes ([`vs2`]), and
//! the deterministic generators of the bundled and benchmark scenes ([`generate`]).
//! [`Scene::load`] reads either kind of scene file.
//!
//! The parser checks the number grammar itself instead of trusting `f64::from_str`,
//! which also accepts `inf`, `NaN` and `infinity`; only text that passed the grammar is
//! handed to `f64::from_str`, for its correct rounding.
//!
//! Version 2 of the format adds surfaces (`key=value` fields after a segment's numbers)
//! and the `enclosure=1` directive; it is marked by the line `#penumbra-scene 2` on
//! line 1, a comment to a version 1 reader, which then fails loudly on the first
//! `key=value` field instead of misreading it.
//!
//! Every line format shares one line-reading layer (byte order mark, UTF-8, the CR
//! rule, the line cap, and their errors, [`LineError`]).

// Scenes for tests, benchmarks and calibration studies (`penumbra scene`), not a user's
// door: hidden from the documentation.
#[doc(hidden)]
pub mod generate;
pub mod vs2;

mod error;
mod keys;
mod lines;
mod load;
mod model;
mod number;
mod parse;
mod thermal;
mod write;

pub(crate) use error::quote;
pub use error::SceneError;
pub use lines::{LineError, Location};
// The limits are stated in formats/scene.md; the names are for the tests that pin them.
pub(crate) use lines::{Lines, TextLine};
#[doc(hidden)]
pub use lines::{MAX_FILE_BYTES, MAX_LINE_BYTES};
pub use load::LoadError;
pub(crate) use model::{check_segment, MAX_NAME_BYTES};
pub use model::{
    Scene, SceneSegment, SegmentFault, Surface, SurfaceFault, MAX_ABS_COORDINATE, MAX_SEGMENTS,
};
pub(crate) use number::parse_number;
pub use parse::parse;
#[doc(hidden)]
pub use parse::{parse_with_limits, Limits};
pub use thermal::{Condition, Thermal};
#[doc(hidden)]
pub use thermal::{MAX_FLUX, MAX_TEMPERATURE};
pub use write::to_text;
