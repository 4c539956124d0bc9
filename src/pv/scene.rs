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

use super::model::{Albedo, Extent, Profile, PvArray, Side, TorqueTube};
use super::sweep::{Carrier, Piece, Points, NONE};
use crate::geometry::{cross, perp, DVec2};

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

/// A geometry that cannot be modelled: the rows or tubes overlap or touch, or something
/// is at or below the ground.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// Two rows cross or touch.
    #[error("rows {a} and {b} overlap (with rotation {rotation_deg:.6}° they cross or touch); increase the pitch or lower the rotation")]
    RowsOverlap {
        /// First row (0-based).
        a: usize,
        /// Second row.
        b: usize,
        /// The rotation of the step, degrees.
        rotation_deg: f64,
    },
    /// A row reaches the ground.
    #[error("row {row} reaches the ground (its lowest edge at y = {y:.6} m is not above the ground's {ground:.6} m); raise it or lower the rotation")]
    RowBelowGround {
        /// The row.
        row: usize,
        /// Height of its lowest point found at or under the ground.
        y: f64,
        /// The ground's height there.
        ground: f64,
    },
    /// A torque tube meets a row or the ground.
    #[error("the torque tube of row {row} meets {what}; make the tube smaller or move it")]
    TubeOverlap {
        /// The row whose tube it is.
        row: usize,
        /// What it meets.
        what: String,
    },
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

/// The ground's straight parts before any cut: the terrain's corners, the directions it
/// goes on in at both ends, and its pieces (finite, or half-lines).
struct BaseGround {
    corners: Vec<DVec2>,
    left: DVec2,
    right: DVec2,
    pieces: Vec<(DVec2, DVec2, bool)>,
}

fn base_ground(array: &PvArray) -> BaseGround {
    let (corners, left, right) = match &array.ground.profile {
        Profile::Flat => (Vec::new(), DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0)),
        Profile::Slope(deg) => {
            let (s, c) = deg.to_radians().sin_cos();
            (Vec::new(), DVec2::new(-c, -s), DVec2::new(c, s))
        }
        Profile::Polyline(p) => {
            let n = p.len();
            let l = (p[0] - p[1]).normalize();
            let r = (p[n - 1] - p[n - 2]).normalize();
            let inner = if n > 2 {
                p[1..n - 1].to_vec()
            } else {
                Vec::new()
            };
            (inner, l, r)
        }
    };
    let y = |x: f64| array.ground_y(x);
    let mut pieces = Vec::new();
    match array.ground.extent {
        Extent::Infinite => {
            let first = corners.first().copied().unwrap_or(DVec2::new(0.0, y(0.0)));
            let last = corners.last().copied().unwrap_or(first);
            pieces.push((first, left, true));
            for w in corners.windows(2) {
                pieces.push((w[0], w[1], false));
            }
            pieces.push((last, right, true));
        }
        Extent::Truncated { from, to } => {
            let mut xs = vec![from];
            xs.extend(corners.iter().map(|c| c.x).filter(|&x| x > from && x < to));
            xs.push(to);
            for w in xs.windows(2) {
                pieces.push((DVec2::new(w[0], y(w[0])), DVec2::new(w[1], y(w[1])), false));
            }
        }
    }
    BaseGround {
        corners,
        left,
        right,
        pieces,
    }
}

/// Where the ray `p − λ·dir` (λ > 0) first meets the ground, if it does.
fn ground_hit(base: &BaseGround, p: DVec2, dir: DVec2) -> Option<DVec2> {
    let mut best: Option<(f64, DVec2)> = None;
    for &(a, b, inf) in &base.pieces {
        let v = if inf { b } else { b - a };
        let den = cross(-dir, v);
        if den == 0.0 {
            continue;
        }
        // p − λ dir = a + μ v
        let r = a - p;
        let lambda = cross(r, v) / den;
        let mu = cross(r, -dir) / den;
        let inside = if inf {
            mu >= 0.0
        } else {
            (0.0..=1.0).contains(&mu)
        };
        if lambda > 0.0 && inside && best.is_none_or(|(l, _)| lambda < l) {
            best = Some((lambda, p - lambda * dir));
        }
    }
    best.map(|b| b.1)
}

/// Where the line through `a` and `b` meets the ground's pieces.
fn line_ground_hits(base: &BaseGround, a: DVec2, b: DVec2, out: &mut Vec<f64>) {
    let d = b - a;
    for &(p, q, inf) in &base.pieces {
        let v = if inf { q } else { q - p };
        let den = cross(d, v);
        if den == 0.0 {
            continue;
        }
        let r = p - a;
        let mu = cross(r, d) / den;
        let inside = if inf {
            mu >= 0.0
        } else {
            (0.0..=1.0).contains(&mu)
        };
        if inside {
            out.push(p.x + mu * v.x);
        }
    }
}

/// An item of the beam sweep: a segment (or half-line), its transmittance and whether
/// the light on it is asked for.
struct BeamItem {
    a: DVec2,
    b: DVec2,
    inf: bool,
    t: f64,
    receiver: bool,
}

/// The fraction of the beam reaching each receiver, as intervals `(u0, u1, fraction)`
/// of `u = x·perp(sun)`: in each stretch of `u` between two ends, the segments met by
/// the rays are ordered towards the sun and the transmittances multiplied down.
fn beam_sweep(items: &[BeamItem], sun: DVec2) -> Vec<Vec<(f64, f64, f64)>> {
    let sp = perp(sun);
    let mut out: Vec<Vec<(f64, f64, f64)>> = items.iter().map(|_| Vec::new()).collect();
    // (lo, hi, depth at lo side, slope of depth in u, item)
    struct Span {
        lo: f64,
        hi: f64,
        ua: f64,
        wa: f64,
        slope: f64,
        item: usize,
    }
    let mut spans: Vec<Span> = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let ua = it.a.dot(sp);
        let wa = it.a.dot(sun);
        let (ub, slope) = if it.inf {
            let du = it.b.dot(sp);
            if du == 0.0 {
                continue;
            }
            (
                if du > 0.0 {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                },
                it.b.dot(sun) / du,
            )
        } else {
            let ub = it.b.dot(sp);
            if ub == ua {
                continue;
            }
            (ub, (it.b.dot(sun) - wa) / (ub - ua))
        };
        spans.push(Span {
            lo: ua.min(ub),
            hi: ua.max(ub),
            ua,
            wa,
            slope,
            item: i,
        });
    }
    let mut cuts: Vec<f64> = spans
        .iter()
        .flat_map(|s| [s.lo, s.hi])
        .filter(|u| u.is_finite())
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    spans.sort_by(|a, b| a.lo.total_cmp(&b.lo));
    let mut bounds = Vec::with_capacity(cuts.len() + 2);
    bounds.push(f64::NEG_INFINITY);
    bounds.extend_from_slice(&cuts);
    bounds.push(f64::INFINITY);
    let mut active: Vec<usize> = Vec::new();
    let mut next = 0;
    let mut ordered: Vec<(f64, usize)> = Vec::new();
    for w in bounds.windows(2) {
        let (l, r) = (w[0], w[1]);
        if l == r {
            continue;
        }
        while next < spans.len() && spans[next].lo <= l {
            active.push(next);
            next += 1;
        }
        active.retain(|&s| spans[s].hi > l);
        let um = match (l.is_finite(), r.is_finite()) {
            (true, true) => 0.5 * (l + r),
            (true, false) => l + 1.0,
            (false, true) => r - 1.0,
            (false, false) => 0.0,
        };
        ordered.clear();
        for &s in &active {
            let sp = &spans[s];
            if sp.lo <= um && um <= sp.hi {
                ordered.push((sp.wa + (um - sp.ua) * sp.slope, s));
            }
        }
        ordered.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut t = 1.0;
        for &(_, s) in &ordered {
            let it = spans[s].item;
            if items[it].receiver {
                out[it].push((l, r, t));
            }
            t *= items[it].t;
        }
    }
    out
}

/// Merge intervals of equal fraction; the points where the fraction changes, in the
/// order of the intervals, and the fraction of each stretch between.
fn changes(mut iv: Vec<(f64, f64, f64)>) -> Vec<(f64, f64, f64)> {
    iv.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    for (l, r, f) in iv {
        match out.last_mut() {
            Some(last) if last.2 == f && last.1 == l => last.1 = r,
            _ => out.push((l, r, f)),
        }
    }
    out
}

/// The ground's own line ids start after the rows' and the tubes' edges.
const GROUND_LINE_BASE: u32 = 1 << 30;
const TUBE_LINE_BASE: u32 = 1 << 29;

/// Checks of a step's geometry (see [`GeometryError`]).
fn check_geometry(
    array: &PvArray,
    rows: &[[DVec2; 2]],
    rotation: &[f64],
    base: &BaseGround,
) -> Result<(), GeometryError> {
    for (k, r) in rows.iter().enumerate() {
        for p in r {
            let g = array.ground_y(p.x);
            if !(p.y > g) {
                return Err(GeometryError::RowBelowGround {
                    row: k,
                    y: p.y,
                    ground: g,
                });
            }
        }
        let (lo, hi) = (r[0].x.min(r[1].x), r[0].x.max(r[1].x));
        for c in &base.corners {
            if c.x > lo && c.x < hi {
                let y = r[0].y + (c.x - r[0].x) * (r[1].y - r[0].y) / (r[1].x - r[0].x);
                if !(y > c.y) {
                    return Err(GeometryError::RowBelowGround {
                        row: k,
                        y,
                        ground: c.y,
                    });
                }
            }
        }
    }
    // Rows sorted by their left ends: each against those whose x-extents overlap.
    let mut by_left: Vec<usize> = (0..rows.len()).collect();
    let lo = |k: usize| rows[k][0].x.min(rows[k][1].x);
    let hi = |k: usize| rows[k][0].x.max(rows[k][1].x);
    by_left.sort_by(|&a, &b| lo(a).total_cmp(&lo(b)));
    for (i, &a) in by_left.iter().enumerate() {
        for &b in &by_left[i + 1..] {
            if lo(b) > hi(a) {
                break;
            }
            if segments_meet(rows[a], rows[b]) {
                let (a, b) = (a.min(b), a.max(b));
                return Err(GeometryError::RowsOverlap {
                    a,
                    b,
                    rotation_deg: rotation[a].to_degrees(),
                });
            }
        }
    }
    Ok(())
}

/// Whether two segments cross or touch.
fn segments_meet(p: [DVec2; 2], q: [DVec2; 2]) -> bool {
    let d1 = cross(p[1] - p[0], q[0] - p[0]);
    let d2 = cross(p[1] - p[0], q[1] - p[0]);
    let d3 = cross(q[1] - q[0], p[0] - q[0]);
    let d4 = cross(q[1] - q[0], p[1] - q[0]);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: DVec2, b: DVec2, c: DVec2, d: f64| {
        d == 0.0
            && c.x >= a.x.min(b.x)
            && c.x <= a.x.max(b.x)
            && c.y >= a.y.min(b.y)
            && c.y <= a.y.max(b.y)
    };
    on(p[0], p[1], q[0], d1)
        || on(p[0], p[1], q[1], d2)
        || on(q[0], q[1], p[0], d3)
        || on(q[0], q[1], p[1], d4)
}

fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
    (a + t * d - p).length()
}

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

/// What a ground piece needs to know of the light and the terrain.
struct GroundLight<'a> {
    beam: &'a [Interval],
    albedo: Option<f64>,
    runs: &'a [DVec2],
}

impl GroundLight<'_> {
    /// The straight run of the terrain that `x` lies on (0 before its first corner).
    fn run_of(&self, x: f64) -> u32 {
        self.runs.iter().filter(|c| c.x <= x).count() as u32
    }
}

/// The scale of the ground's cut merging at `x`.
fn ground_scale(x: f64) -> f64 {
    x.abs().max(1.0)
}

/// The pieces of a face of `cells` cells, cut where the beam changes when the face is lit
/// (`beam`), each with its cell and its fraction of the beam.
fn face_pieces(cells: u32, beam: Option<&[Interval]>) -> Vec<FacePiece> {
    let mut cuts: Vec<f64> = (0..=cells).map(|i| i as f64 / cells as f64).collect();
    if let Some(beam) = beam {
        for &(l, h, _) in beam {
            cuts.push(l);
            cuts.push(h);
        }
    }
    merge_cuts(&mut cuts, |_| 1.0);
    // Snap the ends.
    if let Some(f) = cuts.first_mut() {
        *f = 0.0;
    }
    if let Some(l) = cuts.last_mut() {
        *l = 1.0;
    }
    cuts.windows(2)
        .map(|p| {
            let mid = 0.5 * (p[0] + p[1]);
            let cell = ((mid * cells as f64) as u32).min(cells - 1);
            let lit = beam.map_or(0.0, |b| {
                b.iter()
                    .find(|&&(l, h, _)| l <= mid && mid <= h)
                    .map_or(1.0, |x| x.2)
            });
            (p[0], p[1], cell, lit)
        })
        .collect()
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

    /// Each row's torque tube as a polygon, refused where it meets the ground, a row or
    /// another tube.
    fn place_tubes(
        &mut self,
        array: &PvArray,
        tube: &TorqueTube,
        rotation: &[f64],
    ) -> Result<(), GeometryError> {
        for (k, r) in self.rows.iter().enumerate() {
            let phi = rotation[k];
            let front = DVec2::new(-phi.sin(), phi.cos());
            let centre = 0.5 * (r[0] + r[1]) - tube.offset * front;
            let n = tube.sides as usize;
            let corners: Vec<DVec2> = (0..n)
                .map(|j| {
                    let a = phi + std::f64::consts::TAU * j as f64 / n as f64;
                    centre + tube.radius * DVec2::new(a.cos(), a.sin())
                })
                .collect();
            for v in &corners {
                let g = array.ground_y(v.x);
                if !(v.y > g) {
                    return Err(GeometryError::TubeOverlap {
                        row: k,
                        what: "the ground".into(),
                    });
                }
            }
            for (j, o) in self.rows.iter().enumerate() {
                if point_segment_distance(centre, o[0], o[1]) <= tube.radius {
                    return Err(GeometryError::TubeOverlap {
                        row: k,
                        what: if j == k {
                            "its own row (offset ≤ radius)".into()
                        } else {
                            format!("row {j}")
                        },
                    });
                }
            }
            self.tubes.push(corners);
        }
        let centre = |t: &[DVec2]| t.iter().copied().sum::<DVec2>() / t.len() as f64;
        for a in 0..self.tubes.len() {
            for b in a + 1..self.tubes.len() {
                if (centre(&self.tubes[a]) - centre(&self.tubes[b])).length() <= 2.0 * tube.radius {
                    return Err(GeometryError::TubeOverlap {
                        row: a,
                        what: format!("the tube of row {b}"),
                    });
                }
            }
        }
        Ok(())
    }

    /// The beam on every row and on the ground, and pvfactors' shadow ends.
    fn cast_beam(&self, array: &PvArray, base: &BaseGround, sun: DVec2) -> Beam {
        let tau = array.modules.transmittance;
        let mut items: Vec<BeamItem> = Vec::new();
        for r in &self.rows {
            items.push(BeamItem {
                a: r[0],
                b: r[1],
                inf: false,
                t: tau,
                receiver: true,
            });
        }
        for t in &self.tubes {
            for j in 0..t.len() {
                items.push(BeamItem {
                    a: t[j],
                    b: t[(j + 1) % t.len()],
                    inf: false,
                    t: 0.0,
                    receiver: false,
                });
            }
        }
        let first_ground_item = items.len();
        for &(a, b, inf) in &base.pieces {
            items.push(BeamItem {
                a,
                b,
                inf,
                t: 0.0,
                receiver: true,
            });
        }
        let lit = beam_sweep(&items, sun);
        let sp = perp(sun);
        let mut beam = Beam {
            rows: vec![Vec::new(); self.rows.len()],
            ..Beam::default()
        };
        for (k, r) in self.rows.iter().enumerate() {
            let (u1, u2) = (r[0].dot(sp), r[1].dot(sp));
            if u1 == u2 {
                continue;
            }
            let iv = lit[k]
                .iter()
                .map(|&(l, h, f)| {
                    let (a, b) = ((l - u1) / (u2 - u1), (h - u1) / (u2 - u1));
                    (a.min(b).max(0.0), a.max(b).min(1.0), f)
                })
                .collect();
            beam.rows[k] = changes(iv);
        }
        for (j, &(a, b, inf)) in base.pieces.iter().enumerate() {
            let v = if inf { b } else { b - a };
            let du = v.dot(sp);
            if du == 0.0 {
                continue;
            }
            let ua = a.dot(sp);
            for &(l, h, f) in &lit[first_ground_item + j] {
                let xl = a.x + (l - ua) / du * v.x;
                let xh = a.x + (h - ua) / du * v.x;
                beam.ground.push((xl.min(xh), xl.max(xh), f));
            }
        }
        beam.ground = changes(std::mem::take(&mut beam.ground));
        // pvfactors' shadow ends: each row's shadow, its far end dropped where the
        // next shadow begins before it.
        let mut shadows: Vec<(f64, f64)> = Vec::new();
        for r in &self.rows {
            let h1 = ground_hit(base, r[0], sun);
            let h2 = ground_hit(base, r[1], sun);
            if let (Some(p), Some(q)) = (h1, h2) {
                shadows.push((p.x.min(q.x), p.x.max(q.x)));
            }
        }
        shadows.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (i, s) in shadows.iter().enumerate() {
            beam.shadow_cuts.push(s.0);
            let covered = shadows.get(i + 1).is_some_and(|n| s.1 > n.0);
            if !covered {
                beam.shadow_cuts.push(s.1);
            }
        }
        beam
    }

    /// Row `k`'s two faces (cut into cells and, on the lit face, where the beam
    /// changes), its plate and the carriers of its two faces.
    fn add_row(&mut self, array: &PvArray, k: usize, front_lit: Option<bool>, beam: &[Interval]) {
        let row = &array.rows[k];
        let mut faces: [Vec<FacePiece>; 2] = [Vec::new(), Vec::new()];
        for (fi, side) in [Side::Front, Side::Back].into_iter().enumerate() {
            let cells = match side {
                Side::Front => row.cells_front,
                Side::Back => row.cells_back,
            };
            let lit_here = front_lit.is_some_and(|front| front == (side == Side::Front));
            faces[fi] = face_pieces(cells.max(1), if lit_here { Some(beam) } else { None });
        }
        let ids = self.push_faces(array, k, &faces);
        self.push_plate(array, k, &faces, &ids);
        self.push_carriers(array, k, &faces, &ids);
    }

    /// The surfaces of row `k`'s faces; their ids, face by face.
    fn push_faces(
        &mut self,
        array: &PvArray,
        k: usize,
        faces: &[Vec<FacePiece>; 2],
    ) -> [Vec<u32>; 2] {
        let r = self.rows[k];
        let w = (r[1] - r[0]).length();
        let nf = perp(r[1] - r[0]) / w;
        let at = |s: f64| r[0] + s * (r[1] - r[0]);
        let mut ids: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
        for (fi, side) in [Side::Front, Side::Back].into_iter().enumerate() {
            let (rho, normal) = match side {
                Side::Front => (array.modules.reflectance_front, nf),
                Side::Back => (array.modules.reflectance_back, -nf),
            };
            for &(s0, s1, cell, beam) in &faces[fi] {
                ids[fi].push(self.surfaces.len() as u32);
                self.surfaces.push(Surface {
                    kind: SurfaceKind::Row {
                        row: k as u32,
                        side,
                        cell,
                    },
                    a: at(s0),
                    b: at(s1),
                    infinite: false,
                    length: (s1 - s0) * w,
                    normal,
                    beam,
                    reflectance: rho,
                    transmittance: array.modules.transmittance,
                });
            }
        }
        ids
    }

    /// Row `k`'s plate: every cut of either face, each stretch with its two faces.
    fn push_plate(
        &mut self,
        array: &PvArray,
        k: usize,
        faces: &[Vec<FacePiece>; 2],
        ids: &[Vec<u32>; 2],
    ) {
        let r = self.rows[k];
        let nf = perp(r[1] - r[0]) / (r[1] - r[0]).length();
        let at = |s: f64| r[0] + s * (r[1] - r[0]);
        let mut cuts: Vec<f64> = faces
            .iter()
            .flat_map(|f| f.iter().flat_map(|p| [p.0, p.1]))
            .collect();
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut prev = self.points.push(at(cuts[0]), false);
        let face_at = |fi: usize, mid: f64| -> u32 {
            let i = faces[fi]
                .iter()
                .position(|p| p.0 <= mid && mid <= p.1)
                .unwrap_or(0);
            ids[fi][i]
        };
        for p in cuts.windows(2) {
            let next = self.points.push(at(p[1]), false);
            let mid = 0.5 * (p[0] + p[1]);
            self.pieces.push(Piece {
                a: prev,
                b: next,
                t: array.modules.transmittance,
                front: face_at(0, mid),
                back: face_at(1, mid),
                line: k as u32,
                normal: nf,
            });
            prev = next;
        }
    }

    /// The carriers of row `k`'s front (from `b1`) and back (from `b2`), with the
    /// neighbouring rows that may hide parts of the scene from them (opaque modules only).
    fn push_carriers(
        &mut self,
        array: &PvArray,
        k: usize,
        faces: &[Vec<FacePiece>; 2],
        ids: &[Vec<u32>; 2],
    ) {
        let r = self.rows[k];
        let w = (r[1] - r[0]).length();
        let dir = (r[1] - r[0]) / w;
        let blockers: Vec<([DVec2; 2], u32)> = if array.modules.transmittance == 0.0 {
            [k.wrapping_sub(1), k + 1]
                .into_iter()
                .filter_map(|j| self.rows.get(j).map(|r| (*r, j as u32)))
                .collect()
        } else {
            Vec::new()
        };
        self.carriers.push(Carrier {
            origin: r[0],
            dir,
            length: w,
            line: k as u32,
            pieces: faces[0]
                .iter()
                .zip(&ids[0])
                .map(|(p, &id)| (p.1 * w, id))
                .collect(),
            blockers: blockers.clone(),
        });
        self.carriers.push(Carrier {
            origin: r[1],
            dir: -dir,
            length: w,
            line: k as u32,
            pieces: faces[1]
                .iter()
                .zip(&ids[1])
                .rev()
                .map(|(p, &id)| ((1.0 - p.0) * w, id))
                .collect(),
            blockers,
        });
    }

    /// The tubes' edges: absorbing pieces, each on a line of its own.
    fn add_tube_pieces(&mut self) {
        for k in 0..self.tubes.len() {
            let first = self.points.p.len() as u32;
            for j in 0..self.tubes[k].len() {
                let v = self.tubes[k][j];
                self.points.push(v, false);
            }
            let t = &self.tubes[k];
            let n = t.len() as u32;
            for j in 0..n {
                let (a, b) = (first + j, first + (j + 1) % n);
                let d = t[((j + 1) % n) as usize] - t[j as usize];
                self.pieces.push(Piece {
                    a,
                    b,
                    t: 0.0,
                    front: NONE,
                    back: NONE,
                    line: TUBE_LINE_BASE + (k as u32) * n + j,
                    normal: perp(d).normalize(),
                });
            }
        }
    }

    /// Where the ground is cut: the terrain's corners, where the beam changes, the
    /// shadows' ends, where each row's plane meets it, where the albedo changes, and the
    /// far cells; sorted and merged.
    fn ground_cuts(&self, array: &PvArray, base: &BaseGround, beam: &Beam) -> Vec<f64> {
        let mut xs: Vec<f64> = base.corners.iter().map(|c| c.x).collect();
        xs.extend(beam.ground.iter().flat_map(|&(l, h, _)| [l, h]));
        xs.extend_from_slice(&beam.shadow_cuts);
        for r in &self.rows {
            if r[0].y != r[1].y {
                line_ground_hits(base, r[0], r[1], &mut xs);
            }
        }
        if let Albedo::Pieces(p) = &array.ground.albedo {
            xs.extend(p.iter().map(|q| q.0));
        }
        merge_cuts(&mut xs, ground_scale);
        if array.ground.far_cells > 0 && !xs.is_empty() {
            let (lo, hi) = (xs[0], xs[xs.len() - 1]);
            let mut d = 0.0;
            let mut step = array.ground.far_first;
            for _ in 0..array.ground.far_cells {
                d += step;
                step *= 2.0;
                xs.push(lo - d);
                xs.push(hi + d);
            }
            merge_cuts(&mut xs, ground_scale);
        }
        xs
    }

    /// A finite piece of ground from the point `pa` at `xa` to the point `pb` at `xb`.
    fn push_ground_piece(
        &mut self,
        array: &PvArray,
        light: &GroundLight,
        (pa, xa): (u32, f64),
        (pb, xb): (u32, f64),
    ) {
        let y = |x: f64| array.ground_y(x);
        let (a, b) = (DVec2::new(xa, y(xa)), DVec2::new(xb, y(xb)));
        let id = self.surfaces.len() as u32;
        let mid = 0.5 * (xa + xb);
        let normal = perp(b - a).normalize();
        self.surfaces.push(Surface {
            kind: SurfaceKind::Ground,
            a,
            b,
            infinite: false,
            length: (b - a).length(),
            normal,
            beam: beam_at(light.beam, mid),
            reflectance: albedo_at(array, light.albedo, mid),
            transmittance: 0.0,
        });
        self.pieces.push(Piece {
            a: pa,
            b: pb,
            t: 0.0,
            front: id,
            back: NONE,
            line: GROUND_LINE_BASE + light.run_of(mid),
            normal,
        });
    }

    /// The ground from `from` to `to`, cut at `xs`.
    fn add_truncated_ground(
        &mut self,
        array: &PvArray,
        light: &GroundLight,
        mut xs: Vec<f64>,
        from: f64,
        to: f64,
    ) {
        xs.retain(|&x| x > from && x < to);
        xs.insert(0, from);
        xs.push(to);
        merge_cuts(&mut xs, ground_scale);
        if xs.len() < 2 {
            xs = vec![from, to];
        }
        let y = |x: f64| array.ground_y(x);
        let mut prev = self.points.push(DVec2::new(xs[0], y(xs[0])), false);
        for w in xs.windows(2) {
            let next = self.points.push(DVec2::new(w[1], y(w[1])), false);
            self.push_ground_piece(array, light, (prev, w[0]), (next, w[1]));
            prev = next;
        }
    }

    /// The ground without end, cut at `xs`: a half-line, the finite pieces, a half-line.
    fn add_infinite_ground(
        &mut self,
        array: &PvArray,
        light: &GroundLight,
        base: &BaseGround,
        mut xs: Vec<f64>,
    ) {
        if xs.is_empty() {
            xs.push(array.rows.first().map_or(0.0, |r| r.x));
        }
        let y = |x: f64| array.ground_y(x);
        let pts: Vec<u32> = xs
            .iter()
            .map(|&x| self.points.push(DVec2::new(x, y(x)), false))
            .collect();
        let left_dir = self.points.push(base.left, true);
        let right_dir = self.points.push(base.right, true);
        let (x0, xn) = (xs[0], xs[xs.len() - 1]);
        let half_line = |at: f64, dir: DVec2, normal: DVec2, beam_x: f64, albedo_x: f64| Surface {
            kind: SurfaceKind::Ground,
            a: DVec2::new(at, y(at)),
            b: dir,
            infinite: true,
            length: f64::INFINITY,
            normal,
            beam: beam_at(light.beam, beam_x),
            reflectance: albedo_at(array, light.albedo, albedo_x),
            transmittance: 0.0,
        };
        let nl = perp(-base.left);
        let left = self.surfaces.len() as u32;
        self.surfaces
            .push(half_line(x0, base.left, nl, x0 - 1.0, f64::NEG_INFINITY));
        self.pieces.push(Piece {
            a: left_dir,
            b: pts[0],
            t: 0.0,
            front: left,
            back: NONE,
            line: GROUND_LINE_BASE,
            normal: nl,
        });
        for (i, w) in xs.windows(2).enumerate() {
            self.push_ground_piece(array, light, (pts[i], w[0]), (pts[i + 1], w[1]));
        }
        let nr = perp(base.right);
        let right = self.surfaces.len() as u32;
        self.surfaces
            .push(half_line(xn, base.right, nr, xn + 1.0, f64::INFINITY));
        self.pieces.push(Piece {
            a: pts[pts.len() - 1],
            b: right_dir,
            t: 0.0,
            front: right,
            back: NONE,
            line: GROUND_LINE_BASE + base.corners.len() as u32,
            normal: nr,
        });
        self.far = Some((left, right));
    }

    /// One carrier per straight run of finite ground pieces.
    fn add_ground_carriers(&mut self) {
        let mut i = self.first_ground;
        while i < self.surfaces.len() {
            if self.surfaces[i].infinite {
                i += 1;
                continue;
            }
            let line = self.ground_line(i);
            let start = i;
            let mut j = i;
            while j + 1 < self.surfaces.len()
                && !self.surfaces[j + 1].infinite
                && self.ground_line(j + 1) == line
            {
                j += 1;
            }
            let origin = self.surfaces[start].a;
            let end = self.surfaces[j].b;
            let length = (end - origin).length();
            let dir = (end - origin) / length;
            let pieces = (start..=j)
                .map(|s| {
                    let e = if s == j {
                        length
                    } else {
                        (self.surfaces[s].b - origin).length()
                    };
                    (e, s as u32)
                })
                .collect();
            self.carriers.push(Carrier {
                origin,
                dir,
                length,
                line,
                pieces,
                blockers: Vec::new(),
            });
            i = j + 1;
        }
    }

    fn ground_line(&self, surface: usize) -> u32 {
        self.pieces
            .iter()
            .find(|p| p.front == surface as u32)
            .map_or(NONE, |p| p.line)
    }

    /// The fraction of the horizon band (elevations 0 to `band` degrees, on the side the
    /// surface faces) hidden from its middle by everything else of the scene.
    pub fn horizon_hidden(&self, surface: usize, band: f64) -> f64 {
        let s = &self.surfaces[surface];
        let side = s.normal.x.signum();
        if s.normal.x == 0.0 || !(band > 0.0) {
            return 0.0;
        }
        let own = match s.kind {
            SurfaceKind::Row { row, .. } => Some(row),
            SurfaceKind::Ground => None,
        };
        let p = s.centroid();
        let beta = band.to_radians();
        let angle = |q: DVec2, inf: bool| -> f64 {
            let d = if inf { q } else { q - p };
            d.y.atan2(side * d.x)
        };
        let mut spans: Vec<(f64, f64)> = Vec::new();
        let mut add = |a1: f64, a2: f64| {
            let (lo, hi) = (a1.min(a2), a1.max(a2));
            let parts: [(f64, f64); 2] = if hi - lo <= std::f64::consts::PI {
                [(lo, hi), (0.0, -1.0)]
            } else {
                [(hi, std::f64::consts::PI), (-std::f64::consts::PI, lo)]
            };
            for (l, h) in parts {
                let (l, h) = (l.max(0.0), h.min(beta));
                if h > l {
                    spans.push((l, h));
                }
            }
        };
        for (k, r) in self.rows.iter().enumerate() {
            if own == Some(k as u32) {
                continue;
            }
            add(angle(r[0], false), angle(r[1], false));
        }
        for t in &self.tubes {
            for j in 0..t.len() {
                add(angle(t[j], false), angle(t[(j + 1) % t.len()], false));
            }
        }
        for g in &self.surfaces[self.first_ground..] {
            add(angle(g.a, false), angle(g.b, g.infinite));
        }
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut hidden = 0.0;
        let mut reach = f64::NEG_INFINITY;
        for (l, h) in spans {
            let l = l.max(reach);
            if h > l {
                hidden += h - l;
            }
            reach = reach.max(h);
        }
        (hidden / beta).clamp(0.0, 1.0)
    }
}

fn beam_at(iv: &[(f64, f64, f64)], x: f64) -> f64 {
    iv.iter()
        .find(|&&(l, h, _)| l <= x && x <= h)
        .map_or(0.0, |p| p.2)
}

fn albedo_at(array: &PvArray, series: Option<f64>, x: f64) -> f64 {
    match &array.ground.albedo {
        Albedo::Uniform(a) => series.unwrap_or(*a),
        Albedo::Pieces(p) => p.iter().find(|q| x < q.0).or(p.last()).map_or(0.0, |q| q.1),
    }
}
