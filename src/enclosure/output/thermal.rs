//! A thermal solution (`crate::enclosure::thermal`) as CSV, NumPy `.npy`, JSON and SVG.

use super::csv::{field, number};
use super::svg::{picture, Shading};
use super::{Csv, Format, Npy, Svg};
use crate::enclosure::thermal::{Condition, ThermalSolution};
use crate::scene::Scene;

/// What the SVG picture colours the surfaces by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Colouring {
    /// Temperature, from the coldest surface to the hottest.
    #[default]
    Temperature,
    /// Net flux q, from the most negative to the most positive.
    Flux,
}

/// A thermal solution with its scene: the SVG draws the scene coloured as asked.
#[derive(Clone, Copy, Debug)]
pub struct ThermalReport<'a> {
    /// The scene whose surfaces were solved.
    pub scene: &'a Scene,
    /// The solution.
    pub solution: &'a ThermalSolution,
    /// What the picture colours the surfaces by.
    pub colouring: Colouring,
}

/// `T` or `q`: which of the two was given.
fn given(c: &Condition) -> &'static str {
    c.key()
}

impl Format<ThermalSolution> for Csv {
    /// Header `surface,length,emissivity,given,temperature,flux,radiosity,irradiation,
    /// temperature_error,flux_error` (`given` is `T` or `q`; kelvin and W/m²), then one
    /// row per (combined) surface.
    fn render(&self, sol: &ThermalSolution) -> Vec<u8> {
        let mut o = String::from(
            "surface,length,emissivity,given,temperature,flux,radiosity,irradiation,\
             temperature_error,flux_error\n",
        );
        for i in 0..sol.names.len() {
            let cells = [
                number(sol.lengths[i]),
                number(sol.emissivity[i]),
                given(&sol.conditions[i]).to_string(),
                number(sol.temperature[i]),
                number(sol.flux[i]),
                number(sol.radiosity[i]),
                number(sol.irradiation[i]),
                number(sol.temperature_error[i]),
                number(sol.flux_error[i]),
            ];
            o.push_str(&field(&sol.names[i]));
            for c in cells {
                o.push(',');
                o.push_str(&c);
            }
            o.push('\n');
        }
        o.into_bytes()
    }
}

/// The columns of the thermal `.npy`, in order.
const NPY_FIELDS: [&str; 10] = [
    "length",
    "emissivity",
    "temperature_given",
    "temperature",
    "flux",
    "radiosity",
    "irradiation",
    "temperature_error",
    "flux_error",
    "radiosity_error",
];

impl Format<ThermalSolution> for Npy {
    /// A NumPy structured array of shape (K,), one record per (combined) surface, every
    /// field `<f8`: `length`, `emissivity`, `temperature_given` (1 or 0), `temperature`
    /// (K), `flux`, `radiosity` (W/m²), `irradiation` (W/m²), `temperature_error`,
    /// `flux_error`, `radiosity_error` (`numpy.load(f)["temperature"]`). Names are in
    /// the CSV and the JSON.
    fn render(&self, sol: &ThermalSolution) -> Vec<u8> {
        let k = sol.names.len();
        let descr: Vec<String> = NPY_FIELDS
            .iter()
            .map(|f| format!("('{f}', '<f8')"))
            .collect();
        let mut header = format!(
            "{{'descr': [{}], 'fortran_order': False, 'shape': ({k},), }}",
            descr.join(", ")
        );
        let unpadded = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + 8 * NPY_FIELDS.len() * k);
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        for (i, given) in sol.temperature_given().into_iter().enumerate() {
            let row = [
                sol.lengths[i],
                sol.emissivity[i],
                f64::from(u8::from(given)),
                sol.temperature[i],
                sol.flux[i],
                sol.radiosity[i],
                sol.irradiation[i],
                sol.temperature_error[i],
                sol.flux_error[i],
                sol.radiosity_error[i],
            ];
            for x in row {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out
    }
}

#[cfg(feature = "json")]
impl Format<ThermalSolution> for super::Json {
    /// `names`, `lengths`, `emissivity`, `given` (`T` or `q` per surface),
    /// `temperature`, `flux`, `radiosity`, `irradiation` and their `_error`s,
    /// `surroundings` (kelvin, `null` for a closed enclosure), `reference_temperature`,
    /// `net` and `to_surroundings` (per unit depth), `imbalance`, `imbalance_allowed`,
    /// `view_factors_exact`, `view_factor_max_error`, `notes`, `sigma` and `units`.
    fn render(&self, sol: &ThermalSolution) -> Vec<u8> {
        let v = serde_json::json!({
            "names": sol.names,
            "lengths": sol.lengths,
            "emissivity": sol.emissivity,
            "given": sol.conditions.iter().map(given).collect::<Vec<_>>(),
            "temperature": sol.temperature,
            "flux": sol.flux,
            "radiosity": sol.radiosity,
            "irradiation": sol.irradiation,
            "temperature_error": sol.temperature_error,
            "flux_error": sol.flux_error,
            "radiosity_error": sol.radiosity_error,
            "irradiation_error": sol.irradiation_error,
            "surroundings": sol.surroundings,
            "reference_temperature": sol.reference_temperature,
            "net": sol.net,
            "to_surroundings": sol.to_surroundings,
            "imbalance": sol.imbalance,
            "imbalance_allowed": sol.imbalance_allowed,
            "view_factors_exact": sol.view_factors_exact,
            "view_factor_max_error": sol.view_factor_max_error,
            "notes": sol.notes,
            "sigma": crate::enclosure::thermal::STEFAN_BOLTZMANN,
            "units": {
                "temperature": "K",
                "flux": "W/m^2 (per unit area of surface)",
                "net": "W per unit depth, times the scene's length unit in metres",
            },
        });
        format!("{v}\n").into_bytes()
    }
}

/// Positions on the ramp from `lo` to `hi` (the middle when they are equal).
fn spread(values: &[f64]) -> (Vec<f64>, f64, f64) {
    let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let pos = values
        .iter()
        .map(|&v| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 })
        .collect();
    (pos, lo, hi)
}

impl Format<ThermalReport<'_>> for Svg {
    /// Occluders in grey, surfaces coloured from the coldest (or most negative flux) to
    /// the hottest (or most positive), with the scale's end values in K or W/m².
    fn render(&self, r: &ThermalReport) -> Vec<u8> {
        let sol = r.solution;
        let (values, what, unit) = match r.colouring {
            Colouring::Temperature => (&sol.temperature, "T", "K"),
            Colouring::Flux => (&sol.flux, "q", "W/m²"),
        };
        let (position, lo, hi) = spread(values);
        let shading = Shading {
            position,
            low: format!("{what} = {lo:.6e} {unit}"),
            high: format!("{what} = {hi:.6e} {unit}"),
        };
        picture(r.scene, &shading).into_bytes()
    }
}
