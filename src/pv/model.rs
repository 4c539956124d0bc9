//! What an array is, in its cross-section: the rows, how they are mounted, the ground,
//! the modules' optics, the torque tubes, the sky model and the reflections. The file
//! format (`formats/pv.md`) is read into these types; a program builds them directly.
//!
//! Frame: `x` runs across the rows towards the azimuth `axis_azimuth + 90°` (east for a
//! north–south axis), `y` is up. A row's *rotation* `φ` is the angle of its width from
//! `+x`, counter-clockwise; its front faces `(−sin φ, cos φ)`, so a negative rotation
//! turns the front towards `+x`. pvlib's `tracker_theta` is `−φ`.

use crate::geometry::DVec2;

/// One row of modules, seen end-on.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// `x` of the row's centre (its rotation axis), m.
    pub x: f64,
    /// Height of the centre above the ground at `x`, m.
    pub height: f64,
    /// Width of the modules across the row, m.
    pub width: f64,
    /// Cells the front is cut into, equal in width, numbered from the end at `−width/2`
    /// along the rotated row (the lower end of a row tilted towards `−x`).
    pub cells_front: u32,
    /// Cells the back is cut into (numbered as the front's).
    pub cells_back: u32,
}

/// How the rows are turned.
#[derive(Clone, Debug, PartialEq)]
pub enum Mounting {
    /// Every row at one tilt (deg, 0–90) facing `surface_azimuth` (deg), which must be
    /// `axis_azimuth ± 90°` when the tilt is not 0.
    Fixed {
        /// Tilt from horizontal, degrees.
        tilt: f64,
        /// Azimuth the front faces, degrees clockwise from north.
        surface_azimuth: f64,
    },
    /// Single-axis trackers: every time step gives the rotation (with the backtracking
    /// already in it).
    Tracker,
}

/// The ground's shape across the rows.
#[derive(Clone, Debug, PartialEq)]
pub enum Profile {
    /// `y = 0`.
    Flat,
    /// `y = x tan(slope)`, slope in degrees (positive: rising towards `+x`).
    Slope(f64),
    /// A polyline through these points, `x` strictly increasing, continued beyond its
    /// ends along its first and last pieces.
    Polyline(Vec<DVec2>),
}

/// How far the ground goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Extent {
    /// Without end: two half-lines beyond the outermost ground cuts, exact.
    Infinite,
    /// Only between these `x` (pvfactors uses −100 m to 100 m); light that passes
    /// beyond the ends goes to the sky.
    Truncated {
        /// Left end, m.
        from: f64,
        /// Right end, m.
        to: f64,
    },
}

/// The ground's reflectance.
#[derive(Clone, Debug, PartialEq)]
pub enum Albedo {
    /// The same everywhere (a time series, when given, replaces it).
    Uniform(f64),
    /// In stretches along `x`: `(end, albedo)`, ends increasing; the last stretch goes
    /// on to `+∞`, the first comes from `−∞`.
    Pieces(Vec<(f64, f64)>),
}

/// The ground.
#[derive(Clone, Debug, PartialEq)]
pub struct Ground {
    /// Its shape.
    pub profile: Profile,
    /// Its extent.
    pub extent: Extent,
    /// Its reflectance.
    pub albedo: Albedo,
    /// Extra cuts beyond the outermost rows, each side: at `first, 2·first, 4·first …`
    /// from the outermost cut (`far_cells` of them), so that the uniform radiosity of
    /// the far ground does not stand in for ground the array still shades. 0: none.
    pub far_cells: u32,
    /// Length of the first far cell, m.
    pub far_first: f64,
}

/// The modules' optics (the same on every row).
#[derive(Clone, Debug, PartialEq)]
pub struct Modules {
    /// Diffuse reflectance of the front, in [0, 1).
    pub reflectance_front: f64,
    /// Diffuse reflectance of the back, in [0, 1).
    pub reflectance_back: f64,
    /// Fraction of the light that passes straight through a module (gaps between
    /// cells, glass–glass modules), in [0, 1); what passes goes on to what is behind.
    pub transmittance: f64,
}

/// A torque tube under every row: a regular polygon that absorbs what it meets.
#[derive(Clone, Debug, PartialEq)]
pub struct TorqueTube {
    /// Radius of the circle through its corners, m.
    pub radius: f64,
    /// Distance of its centre below the modules' plane, m (more than `radius`).
    pub offset: f64,
    /// Number of sides (at least 3).
    pub sides: u32,
}

/// The sky's diffuse light.
#[derive(Clone, Debug, PartialEq)]
pub enum Sky {
    /// Uniform radiance: the diffuse horizontal irradiance through each surface's view
    /// factor to the sky.
    Isotropic,
    /// Perez et al. (1990): the isotropic part through the view factor to the sky, the
    /// circumsolar part as from the sun (shaded like the beam), the horizon band on the
    /// rows as pvfactors' hybrid model does.
    Perez {
        /// Elevation of the top of the horizon band, degrees (pvlib passes 15).
        horizon_band: f64,
        /// Shade the band on the fronts too (pvfactors shades only the backs).
        shade_front_horizon: bool,
    },
}

/// How much of the reflected light is followed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reflections {
    /// Every reflection between rows and ground (radiosity, solved).
    Multi,
    /// One reflection, from the ground only, as pvlib's infinite-sheds model.
    Single,
}

/// A PV array in its cross-section (see the module doc for the frame).
#[derive(Clone, Debug, PartialEq)]
pub struct PvArray {
    /// The rows, ordered by `x`.
    pub rows: Vec<Row>,
    /// Azimuth of the rows' axis, degrees clockwise from north.
    pub axis_azimuth: f64,
    /// Fixed tilt or trackers.
    pub mounting: Mounting,
    /// The ground.
    pub ground: Ground,
    /// The modules' optics.
    pub modules: Modules,
    /// A torque tube under each row, if any.
    pub tube: Option<TorqueTube>,
    /// The sky model.
    pub sky: Sky,
    /// Multi-bounce or single-bounce.
    pub reflections: Reflections,
}

/// A row's face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// The face of `(−sin φ, cos φ)`.
    Front,
    /// The other face.
    Back,
}

impl Side {
    /// `front` or `back`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Front => "front",
            Side::Back => "back",
        }
    }
}

impl PvArray {
    /// An array of `count` equal rows `pitch` apart from `x = 0`, on flat ground: the
    /// shape pvfactors and pvlib model, with their defaults (albedo 0.2, reflectances
    /// 0.03 front and 0.05 back as pvlib's `pvfactors_timeseries`, isotropic sky,
    /// multi-bounce, infinite ground).
    pub fn uniform(count: usize, pitch: f64, height: f64, width: f64, mounting: Mounting) -> Self {
        let rows = (0..count)
            .map(|i| Row {
                x: i as f64 * pitch,
                height,
                width,
                cells_front: 1,
                cells_back: 1,
            })
            .collect();
        PvArray {
            rows,
            axis_azimuth: 0.0,
            mounting,
            ground: Ground {
                profile: Profile::Flat,
                extent: Extent::Infinite,
                albedo: Albedo::Uniform(0.2),
                far_cells: 0,
                far_first: 1.0,
            },
            modules: Modules {
                reflectance_front: 0.03,
                reflectance_back: 0.05,
                transmittance: 0.0,
            },
            tube: None,
            sky: Sky::Isotropic,
            reflections: Reflections::Multi,
        }
    }

    /// The ground's height at `x`.
    pub fn ground_y(&self, x: f64) -> f64 {
        match &self.ground.profile {
            Profile::Flat => 0.0,
            Profile::Slope(deg) => x * deg.to_radians().tan(),
            Profile::Polyline(p) => polyline_y(p, x),
        }
    }

    /// The rotation (rad) of every row for a fixed mounting, or `None` for trackers.
    pub fn fixed_rotation(&self) -> Option<f64> {
        match self.mounting {
            Mounting::Fixed {
                tilt,
                surface_azimuth,
            } => Some(rotation_from_tilt(tilt, surface_azimuth, self.axis_azimuth)),
            Mounting::Tracker => None,
        }
    }
}

/// `y` of the polyline `p` at `x`, continued along the end pieces.
pub(crate) fn polyline_y(p: &[DVec2], x: f64) -> f64 {
    match p.len() {
        0 => 0.0,
        1 => p[0].y,
        n => {
            let i = match p.iter().position(|v| v.x > x) {
                None => n - 2,
                Some(0) => 0,
                Some(i) => i - 1,
            };
            let (a, b) = (p[i], p[i + 1]);
            a.y + (x - a.x) * (b.y - a.y) / (b.x - a.x)
        }
    }
}

/// The rotation (rad) of a surface tilted `tilt` degrees facing `surface_azimuth`, for
/// rows along `axis_azimuth`: `−tilt` when it faces `+x`.
pub(crate) fn rotation_from_tilt(tilt: f64, surface_azimuth: f64, axis_azimuth: f64) -> f64 {
    let towards_x = (surface_azimuth - axis_azimuth - 90.0).to_radians().cos();
    if towards_x >= 0.0 {
        -tilt.to_radians()
    } else {
        tilt.to_radians()
    }
}

/// How far (deg) `surface_azimuth` is from facing along `±x` (`axis_azimuth ± 90°`): a
/// 2D cross-section holds only surfaces that do.
pub(crate) fn azimuth_misalignment(surface_azimuth: f64, axis_azimuth: f64) -> f64 {
    let d = (surface_azimuth - axis_azimuth - 90.0).to_radians();
    d.sin().abs().asin().to_degrees()
}
