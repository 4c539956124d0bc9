//! The sun in the cross-section and the sky's diffuse light.
//!
//! The cross-section keeps what matters of the sun for rows infinitely long along the
//! axis: the projection `s2 = (sin z · cos(γ − axis − 90°), cos z)` of the unit vector
//! towards it (`z` its zenith angle, `γ` its azimuth). A surface of the cross-section
//! with unit normal `n` (which lies in the plane) receives `DNI · s2·n` of the beam
//! (the cosine of the angle of incidence in 3D), and shadows fall along `s2 / |s2|`.
//!
//! The Perez model is R. Perez, P. Ineichen, R. Seals, J. Michalsky and R. Stewart,
//! "Modeling daylight availability and irradiance components from direct and global
//! irradiance", Solar Energy 44(5), 271–289 (1990): the diffuse sky is an isotropic part
//! `(1 − F1)·DHI`, a circumsolar part `F1·DHI` that arrives as from the sun, and a
//! horizon band `F2·DHI`; `F1 = max(0, f11 + f12 Δ + f13 Z)`, `F2 = f21 + f22 Δ + f23 Z`
//! with `Z` the zenith angle in radians, the sky's brightness `Δ = DHI·AM / I0` and its
//! clearness `ε = ((DHI + DNI)/DHI + κ Z³)/(1 + κ Z³)`, `κ = 1.041`, binned into eight
//! classes whose coefficients are the paper's all-sites composite (its Table 6). `AM`
//! is the relative air mass of F. Kasten and A. T. Young, Applied Optics 28(22),
//! 4735–4738 (1989); `I0` the extraterrestrial normal irradiance, from the day of the
//! year by J. W. Spencer's Fourier series (Search 2(5), 172, 1971) with a solar
//! constant of 1366.1 W/m² (the conventions pvlib uses, so that its numbers can be met).

use super::model::Sky;
use crate::geometry::DVec2;

/// The sun's unit vector projected on the cross-section of rows along `axis_azimuth`
/// (degrees): see the module doc.
pub(crate) fn sun_in_section(zenith: f64, azimuth: f64, axis_azimuth: f64) -> DVec2 {
    let z = zenith.to_radians();
    let d = (azimuth - axis_azimuth - 90.0).to_radians();
    DVec2::new(z.sin() * d.cos(), z.cos())
}

/// Extraterrestrial normal irradiance (W/m²) on day `day_of_year` (1 on 1 January),
/// Spencer's series with a solar constant of 1366.1 W/m².
pub fn extra_radiation(day_of_year: f64) -> f64 {
    let b = 2.0 * std::f64::consts::PI * (day_of_year - 1.0) / 365.0;
    let r = 1.00011
        + 0.034221 * b.cos()
        + 0.00128 * b.sin()
        + 0.000719 * (2.0 * b).cos()
        + 7.7e-05 * (2.0 * b).sin();
    1366.1 * r
}

/// Relative air mass at zenith angle `zenith` (degrees), Kasten and Young (1989); NaN
/// with the sun below the horizon.
pub(crate) fn air_mass(zenith: f64) -> f64 {
    if !(zenith <= 90.0) {
        return f64::NAN;
    }
    1.0 / (zenith.to_radians().cos() + 0.50572 * (6.07995 + (90.0 - zenith)).powf(-1.6364))
}

/// The coefficients `(f11, f12, f13, f21, f22, f23)` of the eight clearness classes
/// (Perez et al. 1990, all-sites composite).
const PEREZ_1990: [[f64; 6]; 8] = [
    [-0.0080, 0.5880, -0.0620, -0.0600, 0.0720, -0.0220],
    [0.1300, 0.6830, -0.1510, -0.0190, 0.0660, -0.0290],
    [0.3300, 0.4870, -0.2210, 0.0550, -0.0640, -0.0260],
    [0.5680, 0.1870, -0.2950, 0.1090, -0.1520, -0.0140],
    [0.8730, -0.3920, -0.3620, 0.2260, -0.4620, 0.0010],
    [1.1320, -1.2370, -0.4120, 0.2880, -0.8230, 0.0560],
    [1.0600, -1.6000, -0.3590, 0.2640, -1.1270, 0.1310],
    [0.6780, -0.3270, -0.2500, 0.1560, -1.3770, 0.2510],
];

/// Lower bounds of the clearness classes 2 to 8 (class 1 starts at 1).
const EPSILON_BINS: [f64; 7] = [1.065, 1.23, 1.5, 1.95, 2.8, 4.5, 6.2];

/// The Perez brightening coefficients `(F1, F2)` of a sky (see the module doc); `None`
/// where they are undefined (no diffuse light, or the sun down).
pub(crate) fn perez_f1_f2(zenith: f64, dni: f64, dhi: f64, dni_extra: f64) -> Option<(f64, f64)> {
    let am = air_mass(zenith);
    if !(dhi > 0.0) || am.is_nan() {
        return None;
    }
    let z = zenith.to_radians();
    let kz3 = 1.041 * z * z * z;
    let eps = ((dhi + dni) / dhi + kz3) / (1.0 + kz3);
    let delta = dhi * am / dni_extra;
    let class = EPSILON_BINS.iter().filter(|&&b| eps >= b).count();
    let c = PEREZ_1990[class];
    let f1 = (c[0] + c[1] * delta + c[2] * z).max(0.0);
    let f2 = c[3] + c[4] * delta + c[5] * z;
    Some((f1, f2))
}

/// The diffuse light of one time step, split as the model says.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Diffuse {
    /// Radiance of the isotropic sky as an irradiance on a horizontal surface that sees
    /// all of it, W/m² (DHI for the isotropic model, `(1 − F1)·DHI` for Perez).
    pub isotropic: f64,
    /// `F1·DHI`: the circumsolar part (0 for the isotropic model).
    pub circumsolar: f64,
    /// `F2·DHI`: the horizon band (0 for the isotropic model).
    pub horizon: f64,
}

/// The diffuse light of a step split as `sky` says (all isotropic, or Perez's three
/// parts), and for Perez its horizon band (deg) and whether the fronts' band is shaded.
pub(crate) fn split_diffuse(
    sky: &Sky,
    zenith: f64,
    dni: f64,
    dhi: f64,
    dni_extra: f64,
) -> (Diffuse, Option<(f64, bool)>) {
    match *sky {
        Sky::Isotropic => (
            Diffuse {
                isotropic: dhi,
                circumsolar: 0.0,
                horizon: 0.0,
            },
            None,
        ),
        Sky::Perez {
            horizon_band,
            shade_front_horizon,
        } => match perez_f1_f2(zenith, dni, dhi, dni_extra) {
            Some((f1, f2)) => (
                Diffuse {
                    isotropic: dhi * (1.0 - f1),
                    circumsolar: dhi * f1,
                    horizon: dhi * f2,
                },
                Some((horizon_band, shade_front_horizon)),
            ),
            None => (
                Diffuse::default(),
                Some((horizon_band, shade_front_horizon)),
            ),
        },
    }
}

/// Perez's plane-of-array diffuse for a plane tilted `tilt` (deg) whose cosine of
/// incidence of the sun is `cos_aoi`: `max(0, DHI((1−F1)(1+cos t)/2 + F1 a/b + F2 sin t))`,
/// `a = max(0, cos_aoi)`, `b = max(cos z, cos 85°)`. pvfactors drops all its diffuse
/// parts on a plane where this is 0.
pub(crate) fn perez_poa_diffuse(
    d: &Diffuse,
    dhi: f64,
    tilt: f64,
    cos_aoi: f64,
    zenith: f64,
) -> f64 {
    if !(dhi > 0.0) {
        return 0.0;
    }
    let t = tilt.to_radians();
    let b = zenith.to_radians().cos().max(85f64.to_radians().cos());
    let iso = d.isotropic * 0.5 * (1.0 + t.cos());
    let circ = d.circumsolar * cos_aoi.max(0.0) / b;
    let hor = d.horizon * t.sin();
    (iso + circ + hor).max(0.0)
}
