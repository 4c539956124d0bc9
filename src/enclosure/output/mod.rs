//! Every file and text the enclosure's results are written as, one module per format
//! behind one trait, [`Format`]: CSV, NumPy `.npy`, Matrix Market `.mtx`, JSON (with the
//! `json` feature) and SVG, for the matrix, the radiosity and the thermal solution
//! (`thermal.rs`). A format renders only what it can hold, so a request such as "the
//! radiosity solution as `.npy`" does not compile. Every format is deterministic: the same value gives
//! the same bytes.
//!
//! ```
//! use penumbra::enclosure::matrix::{self, MatrixOptions};
//! use penumbra::enclosure::output::{Csv, Format, Npy};
//! use penumbra::Segment;
//!
//! let plates = [
//!     ("bottom".to_string(), Segment::from_coords(0.0, 0.0, 1.0, 0.0)),
//!     ("top".to_string(), Segment::from_coords(1.0, 1.0, 0.0, 1.0)),
//! ];
//! let m = matrix::compute(&plates, &[], &MatrixOptions::default()).unwrap();
//! let csv = Csv.render(&m);
//! assert!(csv.starts_with(b"surface,length,row_sum,bottom,top\n"));
//! assert_eq!(&Npy.render(&m)[..6], b"\x93NUMPY");
//! ```

mod csv;
#[cfg(feature = "json")]
mod json;
mod mtx;
mod npy;
mod svg;
mod thermal;

pub use csv::Csv;
#[cfg(feature = "json")]
pub use json::Json;
pub use mtx::Mtx;
pub use npy::Npy;
pub use svg::Svg;
pub use thermal::{Colouring, ThermalReport};

use crate::enclosure::matrix::{Matrix, MatrixOptions};
use crate::enclosure::radiosity::Solution;
use crate::scene::Scene;

/// A way of writing a `T` as bytes.
pub trait Format<T: ?Sized> {
    /// The bytes of `value` in this format, ready to be written to a file or printed.
    fn render(&self, value: &T) -> Vec<u8>;
}

/// A matrix with the options it was computed with, which its JSON reports.
#[derive(Clone, Copy, Debug)]
pub struct MatrixReport<'a> {
    /// The matrix.
    pub matrix: &'a Matrix,
    /// The options given to the computation.
    pub options: &'a MatrixOptions<'a>,
}

/// A hierarchical radiosity solution with its scene: the SVG draws the scene, the JSON
/// adds the solve's elements, links, memory, time, error estimate and energy balance.
#[derive(Clone, Copy, Debug)]
pub struct HierarchicalReport<'a> {
    /// The scene whose surfaces were solved.
    pub scene: &'a Scene,
    /// The solution and its costs.
    pub result: &'a crate::enclosure::hierarchical::HierarchicalSolution,
}

/// A radiosity solution with the scene and the matrix it was solved on: the SVG draws
/// the scene, the JSON reports the matrix's largest error estimate.
#[derive(Clone, Copy, Debug)]
pub struct SolutionReport<'a> {
    /// The scene whose surfaces were solved.
    pub scene: &'a Scene,
    /// The view factors of the solve.
    pub matrix: &'a Matrix,
    /// The solution.
    pub solution: &'a Solution,
}
