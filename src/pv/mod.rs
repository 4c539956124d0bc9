//! Bifacial photovoltaics over a year: rows of modules (fixed or on trackers) over flat,
//! sloped or polyline ground, exact beam shadows and exact view factors in the rows'
//! cross-section, an isotropic or Perez sky, and the reflections between rows and
//! ground; per time step and per row face (and cell), the irradiance and its parts.
//!
//! Rows long enough for their ends not to matter reduce to their cross-section, a
//! flatland scene (docs/design.md §1, §2): each row is a two-sided plate, the ground a
//! polyline without end (or cut at given `x`, as pvfactors cuts it at ±100 m), the sky
//! whatever an open scene sees beyond its surfaces. docs/design.md §13 gives the model,
//! its conventions (and where they follow pvfactors and pvlib), the peers' values it
//! meets and its speed.
//!
//! - [`model`]: the array ([`PvArray`]) in its frame.
//! - One step: [`solve_step`] gives every surface, its view factors and its irradiance
//!   ([`StepSolution`]); `scene.rs` turns the rows and casts the beam's shadows, cutting
//!   every face and the ground where the light on it changes; `sweep.rs` computes the
//!   view factors exactly, one kinetic sweep along each source line, the ground's as far
//!   as it goes (an infinite ground is two half-lines, not a long segment).
//! - The sky ([`sky`]): the sun in the cross-section, the Perez split of the diffuse
//!   light (Perez et al. 1990), the extraterrestrial irradiance and the air mass.

#[cfg(feature = "json")]
mod format;
pub mod model;
pub mod output;
mod run;
mod scene;
mod series;
pub mod sky;
mod step;
#[cfg(feature = "plots")]
mod svg;
mod sweep;

#[cfg(feature = "json")]
pub use format::{parse_array, ArrayFileError, MAX_ARRAY_FILE_BYTES};
pub use model::{
    Albedo, Extent, Ground, Modules, Mounting, Profile, PvArray, Reflections, Row, Side, Sky,
    TorqueTube,
};
pub use run::{columns, simulate, Column, Quantity, Report, Results, RunError, RunStats, Weather};
pub use scene::{GeometryError, Surface, SurfaceKind};
pub use series::{
    day_of_year, parse_series, series_columns, Needs, Series, SeriesError, MAX_SERIES_BYTES,
};
pub use step::{Irradiance, StepInput, StepSolution, ViewFactors};
#[cfg(feature = "plots")]
pub use svg::{svg, PictureOptions};

/// Solve one time step (see [`StepSolution`]).
///
/// # Errors
/// [`GeometryError`] when the rows or tubes overlap or reach the ground at this step.
pub fn solve_step(array: &PvArray, input: &StepInput) -> Result<StepSolution, GeometryError> {
    let mut w = step::Worker::default();
    w.solve(array, input)?;
    Ok(w.solution())
}
