//! One time step's scene: the rows turned, the beam's shadows cast, every face and the
//! ground cut where the light on it changes, and the segments and source lines of the
//! view-factor sweeps (`sweep.rs`).
//!
//! The ground is cut where the beam reaching it changes (exact shadows of the rows, the
//! torque tubes and the terrain, through semi-transparent modules), at the ends of each
//! row's own shadow as pvfactors cuts them (a shadow's far end is dropped where the next
//! row's shadow already covers it), where each row's plane meets it (pvfactors' "cut
//! points", which separate what a row's front and back can see), at the terrain's
//! corners, where the albedo changes, and at the optional far cells. A row's face is cut
//! into its cells and, on the face the sun shines on, where the beam reaching it
//! changes. Every piece then has one beam fraction, one reflectance and one radiosity.
//! Cuts closer than a billionth of the scale to another are merged, so that no sliver
//! piece stands for a rounding error.
//!
//! Its parts: the rows' faces, plates and carriers (`rows.rs`), the torque tubes
//! (`tubes.rs`), the beam and its shadows (`beam.rs`), the ground's pieces and cuts
//! (`ground.rs`), what the geometry must satisfy (`checks.rs`) and the horizon band a
//! surface sees (`horizon.rs`); `build` here puts them together in that order.

mod beam;
mod checks;
mod ground;
mod horizon;
mod rows;
mod tubes;

pub use checks::GeometryError;

use super::model::{Extent, PvArray, Side};
use super::sweep::{Carrier, Piece, Points};
use crate::geometry::{perp, DVec2};
use checks::check_geometry;
use ground::{base_ground, GroundLight};

/// Cuts closer than this, relative to the scale (a row's width, or `max(1, |x|)` on
/// the ground), are one cut.
const SNAP: f64 = 1e-9;

/// What a surface of a step is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceKind {
    /// A piece of a row's face.
    Row {
        /// The row (its index in the array).
        row: u32,
        /// Its face.
        side: Side,
        /// The cell of the face it lies in.
        cell: u32,
    },
    /// A piece of the ground.
    Ground,
}

/// A surface of one time step: a straight piece of a row's face or of the ground.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// What it is.
    pub kind: SurfaceKind,
    /// Its first end.
    pub a: DVec2,
    /// Its second end, or, when `infinite`, the unit direction it goes on in.
    pub b: DVec2,
    /// A half-line of ground going on without end.
    pub infinite: bool,
    /// Its length, m (`∞` for a half-line).
    pub length: f64,
    /// Unit normal of the face.
    pub normal: DVec2,
    /// Fraction of the beam that reaches it (the product of the transmittances of what
    /// stands between it and the sun; 0 on the face turned away from the sun).
    pub beam: f64,
    /// Diffuse reflectance.
    pub reflectance: f64,
    /// Fraction of the light that crosses it (modules; 0 for the ground).
    pub transmittance: f64,
}

impl Surface {
    /// A point of the surface: its middle, or a point one metre along a half-line.
    pub fn centroid(&self) -> DVec2 {
        if self.infinite {
            self.a + self.b
        } else {
            0.5 * (self.a + self.b)
        }
    }
}

/// One time step's scene, ready for the sweeps.
#[derive(Clone, Debug, Default)]
pub(crate) struct StepScene {
    pub surfaces: Vec<Surface>,
    pub points: Points,
    pub pieces: Vec<Piece>,
    pub carriers: Vec<Carrier>,
    /// The ground's view factors come from sweeps of its own (terrain, tubes or
    /// transparency: reciprocity and closure are not enough).
    pub ground_swept: bool,
    /// Index of the first ground surface (rows' faces come first).
    pub first_ground: usize,
    /// The two half-lines of an infinite ground (left, right).
    pub far: Option<(u32, u32)>,
    /// Each row's ends `b1` (at `−width/2`) and `b2`.
    pub rows: Vec<[DVec2; 2]>,
    /// Each row's rotation, rad.
    pub rotation: Vec<f64>,
    /// Each tube's corners.
    pub tubes: Vec<Vec<DVec2>>,
}

/// The ground's own line ids start after the rows' and the tubes' edges.
const GROUND_LINE_BASE: u32 = 1 << 30;
const TUBE_LINE_BASE: u32 = 1 << 29;

/// Sort and merge cuts closer than the snap tolerance.
fn merge_cuts(v: &mut Vec<f64>, scale: impl Fn(f64) -> f64) {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = Vec::with_capacity(v.len());
    for &x in v.iter() {
        match out.last() {
            Some(&l) if x - l <= SNAP * scale(x) => {}
            _ => out.push(x),
        }
    }
    *v = out;
}

/// An interval `(from, to, fraction of the beam)`: of `σ ∈ [0, 1]` from a row's `b1`, or
/// of `x` on the ground.
type Interval = (f64, f64, f64);

/// A piece of a row's face: `(σ0, σ1, cell, fraction of the beam)`.
type FacePiece = (f64, f64, u32, f64);

/// The beam of a step (see `StepScene::cast_beam`).
#[derive(Default)]
struct Beam {
    /// Per row, where the light on its lit face changes.
    rows: Vec<Vec<Interval>>,
    /// Where the light on the ground changes.
    ground: Vec<Interval>,
    /// pvfactors' shadow ends on the ground.
    shadow_cuts: Vec<f64>,
}

impl StepScene {
    /// The scene of a step: rows at `rotation` (rad, one per row), lit by the beam from
    /// the unit direction `sun` (in the cross-section) when given.
    pub fn build(
        array: &PvArray,
        rotation: &[f64],
        sun: Option<DVec2>,
        albedo: Option<f64>,
    ) -> Result<StepScene, GeometryError> {
        let mut sc = StepScene::default();
        for (k, row) in array.rows.iter().enumerate() {
            let phi = rotation[k];
            let c = DVec2::new(row.x, array.ground_y(row.x) + row.height);
            let half = 0.5 * row.width * DVec2::new(phi.cos(), phi.sin());
            sc.rows.push([c - half, c + half]);
        }
        sc.rotation = rotation.to_vec();
        let base = base_ground(array);
        check_geometry(array, &sc.rows, rotation, &base)?;
        if let Some(tube) = &array.tube {
            sc.place_tubes(array, tube, rotation)?;
        }
        let beam = match sun {
            Some(sun) => sc.cast_beam(array, &base, sun),
            None => Beam {
                rows: vec![Vec::new(); array.rows.len()],
                ..Beam::default()
            },
        };
        for k in 0..array.rows.len() {
            let r = sc.rows[k];
            let front_lit = sun.map(|s| perp(r[1] - r[0]).dot(s) > 0.0);
            sc.add_row(array, k, front_lit, &beam.rows[k]);
        }
        sc.add_tube_pieces();
        sc.first_ground = sc.surfaces.len();
        let xs = sc.ground_cuts(array, &base, &beam);
        let ground = GroundLight {
            beam: &beam.ground,
            albedo,
            runs: &base.corners,
        };
        match array.ground.extent {
            Extent::Truncated { from, to } => sc.add_truncated_ground(array, &ground, xs, from, to),
            Extent::Infinite => sc.add_infinite_ground(array, &ground, &base, xs),
        }
        let tau = array.modules.transmittance;
        sc.ground_swept = array.tube.is_some() || tau > 0.0 || !base.corners.is_empty();
        if sc.ground_swept {
            sc.add_ground_carriers();
        }
        Ok(sc)
    }
}
