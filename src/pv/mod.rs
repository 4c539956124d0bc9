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
//! The front door is the array, [`PvArray`] (read with [`PvArray::parse`] or built with
//! [`PvArray::uniform`] and its fields, the options and enums below), and its two verbs:
//! - [`PvArray::simulate`] runs a whole time series ([`Weather`], from a
//!   [`Series::parse`]d file or from the caller's columns) on both cores and gives the
//!   [`Results`] table the [`Report`] asks for, written with [`Results::csv`],
//!   [`Results::npy`] and [`Results::summary_json`];
//! - [`PvArray::step`] solves one time step ([`StepInput`]) and gives every surface, its
//!   view factors and its irradiance ([`StepSolution`], drawn by [`StepSolution::svg`]).
//!
//! Inside, a step's scene (`scene/`) turns the rows and casts the beam's shadows, cutting
//! every face and the ground where the light on it changes; `sweep.rs` computes the view
//! factors exactly, one kinetic sweep along each source line, the ground's as far as it
//! goes (an infinite ground is two half-lines, not a long segment); `sky.rs` holds the
//! sun in the cross-section, the Perez split of the diffuse light (Perez et al. 1990),
//! the extraterrestrial irradiance and the air mass.
//!
//! ```
//! use penumbra::pv::{Mounting, PvArray, Side, StepInput};
//!
//! // Three trackers, pitch 5 m, hub height 1.5 m, 2 m wide, turned 30° to the east.
//! let array = PvArray::uniform(3, 5.0, 1.5, 2.0, Mounting::Tracker);
//! let input = StepInput {
//!     zenith: 45.0,
//!     azimuth: 90.0,
//!     dni: 800.0,
//!     dhi: 100.0,
//!     dni_extra: f64::NAN,
//!     rotation: Some(array.rotation_from_tilt(30.0, 90.0)),
//!     albedo: None,
//! };
//! let s = array.step(&input).unwrap();
//! let back = s.face_mean(1, Side::Back, None, |h| h.incident);
//! assert!(back > 0.0 && back < 100.0);
//! ```

#[cfg(feature = "json")]
mod format;
mod model;
mod output;
mod run;
mod scene;
mod series;
mod sky;
mod step;
#[cfg(feature = "plots")]
mod svg;
mod sweep;

#[cfg(feature = "json")]
pub use format::ArrayFileError;
pub use model::{
    Albedo, Extent, Ground, Modules, Mounting, Profile, PvArray, Reflections, Row, Side, Sky,
    TorqueTube,
};
pub use run::{Column, Quantity, Report, Results, RunError, RunStats, Weather};
pub use scene::{GeometryError, Surface, SurfaceKind};
pub use series::{day_of_year, Series, SeriesError};
pub use sky::extra_radiation;
pub use step::{Irradiance, StepInput, StepSolution, ViewFactors};
#[cfg(feature = "plots")]
pub use svg::PictureOptions;

impl PvArray {
    /// Largest array file accepted, bytes (formats/pv.md).
    #[cfg(feature = "json")]
    pub const MAX_FILE_BYTES: u64 = format::MAX_ARRAY_FILE_BYTES;

    /// Read an array file's text (formats/pv.md); `file` names it in errors.
    ///
    /// # Errors
    /// The first rule of `formats/pv.md` the text breaks, at its line and column.
    #[cfg(feature = "json")]
    pub fn parse(text: &[u8], file: &str) -> Result<PvArray, ArrayFileError> {
        format::parse_array(text, file)
    }

    /// Solve one time step (see [`StepSolution`]).
    ///
    /// # Errors
    /// [`GeometryError`] when the rows or tubes overlap or reach the ground at this step.
    pub fn step(&self, input: &StepInput) -> Result<StepSolution, GeometryError> {
        let mut w = step::Worker::default();
        w.solve(self, input)?;
        Ok(w.solution())
    }

    /// Run the whole series: see [`Results`]. `progress(done, total)` is called now and
    /// then from worker threads.
    ///
    /// # Errors
    /// [`RunError`] for inputs of the wrong length, a missing input the array needs, an
    /// unusable value at a step where the sun is up (the first such step), or a geometry
    /// that cannot be modelled (the first such step).
    pub fn simulate(
        &self,
        weather: &Weather,
        report: &Report,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Results, RunError> {
        run::simulate(self, weather, report, progress)
    }

    /// The rotation (rad, [`StepInput::rotation`]) of a row tilted `tilt` degrees facing
    /// `surface_azimuth` (degrees clockwise from north, pvlib's convention), for this
    /// array's `axis_azimuth`: `−tilt` when it faces `+x`.
    pub fn rotation_from_tilt(&self, tilt: f64, surface_azimuth: f64) -> f64 {
        model::rotation_from_tilt(tilt, surface_azimuth, self.axis_azimuth)
    }

    /// How far (deg) `surface_azimuth` is from facing across the rows
    /// (`axis_azimuth ± 90°`): a 2D cross-section holds only surfaces that do.
    pub fn azimuth_misalignment(&self, surface_azimuth: f64) -> f64 {
        model::azimuth_misalignment(surface_azimuth, self.axis_azimuth)
    }
}

impl Series {
    /// Largest time-series file accepted, bytes (2^32).
    pub const MAX_FILE_BYTES: u64 = series::MAX_SERIES_BYTES;

    /// The columns a series file may have (formats/pv.md).
    pub const COLUMNS: &'static [&'static str] = &series::COLUMNS;

    /// Read a series file's bytes for `array` (which says whether the steps need a
    /// tracker rotation and the extraterrestrial irradiance); `file` names it in errors.
    ///
    /// # Errors
    /// The first rule of `formats/pv.md` the file breaks, at its line and column.
    pub fn parse(bytes: &[u8], file: &str, array: &PvArray) -> Result<Series, SeriesError> {
        let needs = series::Needs {
            tracker: array.mounting == Mounting::Tracker,
            dni_extra: matches!(array.sky, Sky::Perez { .. }),
            axis_azimuth: array.axis_azimuth,
        };
        series::parse_series(bytes, file, &needs)
    }
}

impl Results {
    /// The table as CSV: `timestamp,night,` then the columns; one line per step.
    /// `timestamps` are written as given (the step's index where there are none).
    pub fn csv(&self, timestamps: &[String]) -> Vec<u8> {
        output::csv(self, timestamps)
    }

    /// The table as NumPy `.npy` (format 1.0, `<f8`, C order, shape `(steps, columns)`:
    /// the CSV's columns after `timestamp` and `night`; NaN marks the nights).
    pub fn npy(&self) -> Vec<u8> {
        output::npy(self)
    }

    /// A JSON summary: the columns' names, sums, means and maxima over the daylight
    /// steps, the counts and the time, and the `inputs` given (name, value).
    #[cfg(feature = "json")]
    pub fn summary_json(&self, inputs: &[(&str, String)]) -> Vec<u8> {
        output::summary_json(self, inputs)
    }
}

#[cfg(feature = "plots")]
impl StepSolution {
    /// Draw the step as SVG: the rows, their tubes, the lit and shaded ground, the rays
    /// through the rows' ends and the irradiance on the observed row's back (see
    /// [`PictureOptions`]).
    ///
    /// # Errors
    /// The drawing library's message when it cannot draw.
    pub fn svg(&self, opts: &PictureOptions) -> Result<String, String> {
        svg::svg(self, opts)
    }
}
