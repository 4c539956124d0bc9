//! Radiative heat transfer between the surfaces of a scene by the net radiation method
//! (docs/design.md §12): grey, diffuse, opaque surfaces, each with an emissivity and a
//! known temperature or a known net flux; the unknown fluxes and temperatures.
//!
//! Per surface i (length `A_i`, emissivity `ε_i = 1 − ρ_i`), with `E_b = σ T⁴`:
//!
//! - radiosity `J_i = ε_i E_b,i + (1 − ε_i) G_i` (emitted plus reflected),
//! - irradiation `G_i = Σ_j F_ij J_j + (1 − Σ_j F_ij) σ T_sur⁴`,
//! - net flux leaving `q_i = J_i − G_i = ε_i (E_b,i − G_i)`.
//!
//! What leaves a surface and reaches no surface (through an opening, or stopped by an
//! occluder) goes to the *surroundings*, a black body at `T_sur` (0 K unless the scene
//! or the options say otherwise), which sends `σ T_sur⁴` back along the same lines. A
//! semi-transparent occluder of transmittance t then absorbs and emits like a black
//! body of emissivity `1 − t` at `T_sur`, as Kirchhoff's law requires of a non-reflecting
//! layer. A scene marked `enclosure=1` whose occluders all let everything through
//! (`t = 1`) and whose rows close has no surroundings: the rows' rounding is kept out
//! of the fluxes (§12).
//!
//! Units: temperatures in kelvin, fluxes per unit area of surface in W/m² (in a 2D
//! scene a segment of length L stands for a strip L long and one unit deep, so `q · L`
//! is the net power per unit depth: W/m when the scene's lengths are metres), and
//! σ = [`STEFAN_BOLTZMANN`].
//!
//! The linear system is solved for the radiosities' deviations from a reference
//! emissive power, in units scaled by the hottest temperature, so that near-equal
//! temperatures, near-black and near-adiabatic surfaces, and temperatures from 1e-70 to
//! 1e70 K keep their precision; the error estimates of the view factors are propagated
//! to every temperature and flux (§12).
//!
//! [`heat`] is the one entry point a binding needs: a scene and [`ThermalOptions`] in,
//! a [`ThermalSolution`] of per-surface arrays out.
//!
//! ```
//! use penumbra::enclosure::thermal::{self, Condition, ThermalOptions};
//!
//! // Two facing plates, 1 apart and 1000 long: almost infinite parallel plates.
//! let text = "#penumbra-scene 2\n\
//!             0 0 1000 0 name=hot emissivity=0.8 T=1000\n\
//!             1000 1 0 1 name=cold emissivity=0.5 T=300\n";
//! let scene = penumbra::scene::parse(text.as_bytes(), "plates.scene").unwrap();
//! let sol = thermal::heat(&scene, &ThermalOptions::default()).unwrap();
//! let sigma = thermal::STEFAN_BOLTZMANN;
//! let infinite = sigma * (1000f64.powi(4) - 300f64.powi(4)) / (1.0 / 0.8 + 1.0 / 0.5 - 1.0);
//! // Within the 1/1000 that leaks out at the plates' ends.
//! assert!((sol.flux[0] - infinite).abs() < 2e-3 * infinite);
//! assert_eq!(sol.temperature[0], 1000.0);
//! ```

mod input;
mod lu;
mod system;
#[cfg(test)]
mod tests;

pub use crate::scene::Condition;
// The ranges of T and q, stated in the messages of [`ThermalError`] and in
// formats/scene.md; the names are for the checks and the tests.
#[doc(hidden)]
pub use crate::scene::{MAX_FLUX, MAX_TEMPERATURE};
pub use input::{heat, solve_scene, ThermalOptions};
// The check `heat` makes first, for the front ends that compute the matrix themselves
// (with a progress bar) and want a misspelt name refused before it.
#[doc(hidden)]
pub use input::check_options;
pub use system::{solve, Surroundings, ThermalInput};

use crate::enclosure::matrix::MatrixError;

/// The Stefan–Boltzmann constant σ in W m⁻² K⁻⁴ (CODATA 2018; exact in the SI since
/// 2019, from the exact values of h, c and k).
pub const STEFAN_BOLTZMANN: f64 = 5.670374419e-8;

/// Bytes a thermal solve of `k` surfaces holds at least on `threads` threads: the view
/// factor matrix's own need (`matrix::memory_need`), then two more K x K matrices of
/// f64 (the factorisation and the error estimates).
pub fn memory_need(k: usize, threads: usize) -> u64 {
    let kk = (k as u64).saturating_mul(k as u64);
    crate::enclosure::matrix::memory_need(k, threads).saturating_add(kk.saturating_mul(16))
}

/// The smallest scale temperature accepted, in kelvin: the hottest temperature of the
/// problem (given, of the surroundings, or the `(|q|/σ)^¼` of a given flux) must be 0 or
/// at least this, so that `σ T⁴` (at least 5.7e-288 W/m²) and every flux are normal
/// binary64 numbers, with their full precision.
pub(crate) const MIN_SCALE_TEMPERATURE: f64 = 1e-70;

/// The temperatures and fluxes on every (combined) surface, in the matrix's order.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalSolution {
    /// Surface names (of a union: its first member's).
    pub names: Vec<String>,
    /// Surface lengths `A_i`, in scene units (of a union: the sum).
    pub lengths: Vec<f64>,
    /// `ε_i = 1 − ρ_i` (of a union: from the length-weighted mean reflectance).
    pub emissivity: Vec<f64>,
    /// The condition each surface was given (its temperature or its net flux).
    pub conditions: Vec<Condition>,
    /// `T_i`, kelvin: as given, or computed for a surface of given flux.
    pub temperature: Vec<f64>,
    /// `q_i = J_i − G_i`, W/m²: the net radiative flux leaving the front (positive: the
    /// surface loses heat by radiation and must be supplied with it to stay at `T_i`).
    pub flux: Vec<f64>,
    /// `J_i`, W/m²: what leaves the front, emitted plus reflected.
    pub radiosity: Vec<f64>,
    /// `G_i`, W/m²: what arrives on the front, from the surfaces and the surroundings.
    pub irradiation: Vec<f64>,
    /// Estimated error of `T_i` (0 where given), kelvin: the view factors' error
    /// estimates propagated to first order with the worst signs, plus the solve's
    /// rounding.
    pub temperature_error: Vec<f64>,
    /// Estimated error of `q_i` (0 where given), W/m², as `temperature_error`.
    pub flux_error: Vec<f64>,
    /// Estimated error of `J_i`, W/m².
    pub radiosity_error: Vec<f64>,
    /// Estimated error of `G_i`, W/m².
    pub irradiation_error: Vec<f64>,
    /// The surroundings' temperature in kelvin, or `None` for a closed enclosure
    /// (nothing leaves it).
    pub surroundings: Option<f64>,
    /// The temperature whose emissive power the radiosities were solved as deviations
    /// from (the median of the given temperatures, or the surroundings'), kelvin.
    pub reference_temperature: f64,
    /// `Σ_i A_i q_i`: the net power the surfaces radiate, per unit depth (W/m for a
    /// scene in metres). 0 for a closed enclosure, up to rounding and the matrix's
    /// reciprocity.
    pub net: f64,
    /// `Σ_i A_i (1 − Σ_j F_ij) (J_i − σ T_sur⁴)`: the net power that goes to the
    /// surroundings, per unit depth (for a closed enclosure, what the rows' rounding
    /// leaves unaccounted for, measured from the reference).
    pub to_surroundings: f64,
    /// `(net − to_surroundings) / (Σ A |q| + |to_surroundings|)` (0 when both vanish):
    /// the energy balance. Its part beyond the matrix's reciprocity defects and the
    /// solve's residual is refused ([`ThermalError::Unbalanced`]).
    pub imbalance: f64,
    /// What the view factors' reciprocity defects `A_i F_ij − A_j F_ji` and the solve's
    /// residual allow `imbalance` to be, on the same scale.
    pub imbalance_allowed: f64,
    /// Whether the exact sweep computed the view factors.
    pub view_factors_exact: bool,
    /// The view factors' largest error estimate.
    pub view_factor_max_error: f64,
    /// What the caller should know about the model of this scene (surroundings that
    /// are not used, an enclosure that does not close, absorbing occluders), one
    /// sentence each.
    pub notes: Vec<String>,
}

impl ThermalSolution {
    /// Per surface, whether its temperature was given (else its flux).
    pub fn temperature_given(&self) -> Vec<bool> {
        self.conditions
            .iter()
            .map(|c| matches!(c, Condition::Temperature(_)))
            .collect()
    }
}

/// Why the thermal problem cannot be solved; each message names the surface or the
/// value and how to fix it. Surfaces are numbered from 1 in messages, as the scene
/// format's default names `surfaceN` are.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ThermalError {
    /// The view factors could not be computed (see [`MatrixError`]).
    #[error(transparent)]
    Matrix(#[from] MatrixError),

    /// The scene has no surfaces.
    #[error("the scene has no surfaces: nothing to solve (give segments key=value fields such as name= and T=)")]
    NoSurfaces,

    /// A reflectance outside [0, 1): the emissivity `1 − ρ` must be in (0, 1].
    #[error("surface {} ({name}): reflectance {value} must be in [0, 1) (emissivity in (0, 1])", index + 1)]
    Reflectance {
        /// 0-based index of the surface (its matrix row).
        index: usize,
        /// The surface's name.
        name: String,
        /// The reflectance given.
        value: f64,
    },

    /// A temperature or flux outside its range (or NaN).
    #[error("surface {} ({name}): {key}={value:?} is outside {range}", index + 1)]
    Condition {
        /// 0-based index of the surface.
        index: usize,
        /// The surface's name.
        name: String,
        /// `T` or `q`.
        key: &'static str,
        /// The value given.
        value: f64,
        /// The range, for the message.
        range: &'static str,
    },

    /// The surroundings' temperature outside [0, 1e70] K (or NaN).
    #[error("surroundings temperature {0:?} K is outside [0, 1e70]")]
    Surroundings(f64),

    /// A surface without a condition: give it a temperature or a net flux.
    #[error("surface {} ({name}) has no thermal condition: give it T= (kelvin) or q= (W/m², q=0 for a re-radiating wall) in the scene, or in the options", index + 1)]
    MissingCondition {
        /// 0-based index of the surface in `Scene::surfaces`.
        index: usize,
        /// The surface's name.
        name: String,
    },

    /// An option names a surface the scene does not have.
    #[error("no surface named '{0}' in the scene")]
    UnknownSurface(String),

    /// An option gives a condition to a surface combined into another: the union has one
    /// condition, given on the surface combined into.
    #[error("surface '{name}' is combined into '{into}': give the condition to '{into}'")]
    CombinedSurface {
        /// The member named.
        name: String,
        /// The surface it is combined into.
        into: String,
    },

    /// An option gives one surface two conditions.
    #[error("surface '{0}' is given a condition twice")]
    DuplicateCondition(String),

    /// No surface has a temperature and nothing else fixes one: in a closed enclosure
    /// (or one that loses nothing to its surroundings) given fluxes determine the
    /// temperatures only up to a constant.
    #[error("no surface has a temperature{}: the fluxes alone leave the temperatures undetermined; give at least one surface T=", if *closed { " in a closed enclosure" } else { " and the surfaces lose nothing to the surroundings" })]
    NoTemperature {
        /// Whether the scene is a closed enclosure.
        closed: bool,
    },

    /// Surfaces of given flux that exchange radiation only among themselves: their
    /// temperatures are undetermined.
    #[error("{count} surface(s) of given flux ({names}) exchange radiation only among themselves, not with a surface of given temperature or the surroundings: their temperatures are undetermined; give one of them T=")]
    Unanchored {
        /// How many.
        count: usize,
        /// The first few names, comma-separated.
        names: String,
    },

    /// A given flux that no temperature can produce: the surface would have to absorb
    /// more than the radiation that reaches it (`q < −ε G`).
    #[error("surface {} ({name}): no temperature gives q={flux:?} W/m²: it would need σT⁴ = G + q/ε = {emissive_power:e} W/m², below 0 (a surface cannot absorb more than the radiation that reaches it, q >= -ε G)", index + 1)]
    Unreachable {
        /// 0-based index of the surface (its matrix row).
        index: usize,
        /// The surface's name.
        name: String,
        /// The flux given.
        flux: f64,
        /// The emissive power the flux would need, `G + q/ε` of the (unphysical)
        /// solution, W/m²: negative.
        emissive_power: f64,
    },

    /// Every temperature (and flux) is so small that `σ T⁴` leaves binary64's normal
    /// range.
    #[error("the hottest temperature of the problem, {0:e} K, is below 1e-70 K: σ T⁴ would lose precision in binary64; scale the temperatures up")]
    TooCold(f64),

    /// A view factor or its error estimate is not a finite number (>= 0 for the estimate).
    #[error("view factor from surface {} to surface {} is {value} (or its error estimate is not a finite number >= 0)", row + 1, col + 1)]
    BadViewFactor {
        /// 0-based row.
        row: usize,
        /// 0-based column.
        col: usize,
        /// The value.
        value: f64,
    },

    /// A surface length is not a positive finite number.
    #[error("surface {} ({name}): length {value} is not a positive finite number", index + 1)]
    BadLength {
        /// 0-based index of the surface.
        index: usize,
        /// The surface's name.
        name: String,
        /// The length.
        value: f64,
    },

    /// The inputs do not fit the matrix.
    #[error("{what}: {got} values for {want} surfaces")]
    Shape {
        /// What has the wrong count.
        what: &'static str,
        /// Number of values given.
        got: usize,
        /// Number of surfaces of the matrix.
        want: usize,
    },

    /// The solve produced a non-finite value (a singular system the checks did not
    /// catch).
    #[error("the linear system is singular: surface {} ({name}) has no finite radiosity", index + 1)]
    Singular {
        /// 0-based index of the surface.
        index: usize,
        /// The surface's name.
        name: String,
    },

    /// The energy balance does not close within what the matrix's reciprocity and the
    /// solve's residual allow: a broken matrix (rows above 1, NaN-free but inconsistent)
    /// or a defect of the solve.
    #[error("energy balance does not close: {imbalance:e} of the exchanged power unaccounted for, more than the {allowed:e} that the view factors' reciprocity and the solve's residual explain")]
    Unbalanced {
        /// `ThermalSolution::imbalance`.
        imbalance: f64,
        /// `ThermalSolution::imbalance_allowed`.
        allowed: f64,
    },

    /// A total power `Σ A q` overflows binary64.
    #[error("the total power Σ A q overflows a 64-bit float: scale the scene's lengths down")]
    TotalOverflow,
}
