//! View2D (`.vs2`) input files as penumbra scenes.
//!
//! View2D (NIST's 2D view-factor program) reads a text file of records, one a line,
//! whose type is the first character of the first word: `T` title, `C` run control,
//! `G` geometry, `V` vertex, `S` radiating surface, `O` obstruction, `X` coordinate
//! transformation, `E` or `*` end of data, `!` or `/` comment. This module reads such a
//! file ([`parse_vs2`]), converts it to the text of a version 2 scene ([`to_scene_text`],
//! formats/scene.md §8–9) and loads either kind of file ([`Scene::load`](crate::scene::Scene::load)).
//!
//! The mapping, and where it has to decide something View2D leaves implicit:
//! - every `S` record becomes a surface (`name=`, `emissivity=`; View2D's front, the left
//!   of v1 → v2, is penumbra's), every `O` record an opaque occluder;
//! - `cmb` becomes `combine=` (same rules: an earlier surface, no chains);
//! - a subsurface (`bas`) stays a surface of its own, and its base is split around its
//!   subsurfaces: the base keeps its name on its first remaining piece, and the other
//!   pieces are surfaces named `BASE~2`, `BASE~3`, … combined into the base (or into what
//!   the base is combined into). So the base's view factors exclude the subsurfaces'
//!   parts, as in View2D, and no two segments of the scene overlap;
//! - `encl` becomes the `enclosure=1` directive;
//! - `obs` (an `O` surface that stands for a surface as an obstruction) is checked and
//!   otherwise not needed: in penumbra every surface occludes. An `O` record on exactly
//!   the segment of an `S` record (either direction) is dropped: an occluder lying on a
//!   surface changes nothing (formats/scene.md, S-ONSURFACE);
//! - two `S` records on one pair of vertices in opposite orders (View2D's two-sided
//!   obstruction) are two surfaces on one segment, a plate (S-PLATE);
//! - emissivities are clamped to [0.001, 0.999] as View2D does; names that repeat get
//!   `@N` (their View2D surface number) appended, since penumbra's names are unique.
//!
//! The scene text says all of this in comments, so that the converted file explains
//! itself. It names neither the input's path nor the time: the same `.vs2` bytes always
//! give the same scene bytes, hence the same scene hash.

mod bases;
mod convert;
mod error;
mod model;
mod parse;
mod record;

#[cfg(test)]
mod tests;

pub(crate) use convert::read_input;
pub use convert::{convert, convert_file};
pub use error::ImportError;
// The parsed file and its pieces, for the tests and the command line; a user converts.
#[doc(hidden)]
pub use convert::{looks_like_vs2, to_scene_text};
#[doc(hidden)]
pub use model::{Vs2, Vs2Surface};
#[doc(hidden)]
pub use parse::parse_vs2;
