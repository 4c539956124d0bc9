//! The thermal conditions a scene file may give its surfaces (formats/scene.md §11):
//! a temperature `T=` or a net radiative flux `q=` per surface, and the temperature of
//! the surroundings (`surroundings=`). The net radiation method that uses them is
//! `crate::enclosure::thermal`.

/// Hottest temperature accepted, in kelvin (S-THERMAL): `σ T⁴` is then at most about
/// 5.7e272 W/m², so radiosities, irradiations and fluxes stay finite in binary64 with
/// room for the `1/ε` of a surface of given flux.
pub const MAX_TEMPERATURE: f64 = 1e70;

/// Largest net flux magnitude accepted, in W/m² (S-THERMAL): above `σ T⁴` at
/// [`MAX_TEMPERATURE`] (5.67e272), so that every flux between surfaces in the
/// temperature range can be given back; `(q/σ)^¼` is then below 1.2e70 K and `q/ε`
/// below 1.8e289 W/m² for any accepted emissivity.
pub const MAX_FLUX: f64 = 1e273;

/// One surface's thermal boundary condition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Condition {
    /// The surface's temperature in kelvin, in `[0, MAX_TEMPERATURE]`.
    Temperature(f64),
    /// The net radiative flux leaving the surface's front, `q = J − G` in W/m² (per
    /// unit area of surface; in a 2D scene, per metre of segment and metre of depth),
    /// with `|q| <= MAX_FLUX`. `q = 0` is a re-radiating (adiabatic) surface.
    Flux(f64),
}

impl Condition {
    /// The key the scene format writes it with: `T` or `q`.
    pub fn key(&self) -> &'static str {
        match self {
            Condition::Temperature(_) => "T",
            Condition::Flux(_) => "q",
        }
    }

    /// The value, kelvin or W/m².
    pub fn value(&self) -> f64 {
        match *self {
            Condition::Temperature(t) | Condition::Flux(t) => t,
        }
    }

    /// Why the condition is not one the format accepts, if it is not: a temperature
    /// outside `[0, MAX_TEMPERATURE]` or a flux outside `[−MAX_FLUX, MAX_FLUX]`, NaN
    /// included. The text names the range, for messages.
    pub fn out_of_range(&self) -> Option<&'static str> {
        match *self {
            Condition::Temperature(t) if !(0.0..=MAX_TEMPERATURE).contains(&t) => {
                Some("[0, 1e70] (a temperature in kelvin)")
            }
            Condition::Flux(q) if !(-MAX_FLUX..=MAX_FLUX).contains(&q) => {
                Some("[-1e273, 1e273] (a net flux in W/m²)")
            }
            _ => None,
        }
    }
}

/// The thermal part of a scene: what `T=`, `q=` and `surroundings=` said.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Thermal {
    /// Per surface, indexed like `Scene::surfaces`: its condition as the file gave it
    /// (`None` for a surface without `T=` or `q=`; a surface combined into another
    /// takes that one's condition). Empty when the file gives none; a list shorter
    /// than the surfaces means `None` for the rest.
    pub conditions: Vec<Option<Condition>>,
    /// The `surroundings=` directive, kelvin: the temperature of everything outside
    /// the surfaces (openings, occluders). `None` without the directive.
    pub surroundings: Option<f64>,
}

impl Thermal {
    /// The condition the file gave surface `i` itself (not through `combine=`).
    pub fn condition(&self, i: usize) -> Option<Condition> {
        self.conditions.get(i).copied().flatten()
    }

    /// Whether the file gives any surface a condition.
    pub fn has_conditions(&self) -> bool {
        self.conditions.iter().any(Option::is_some)
    }
}
