//! The geometry of one request S1 → S2: both segments clipped to each other's front in a
//! local frame, the hull that culls occluders, the beam of lines meeting both, and the
//! power-of-two change of frame of a request whose S1 is too short for f64.

use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{u, DVec2, Segment};
use std::f64::consts::PI;

/// S1 and S2 clipped to each other's front (docs/design.md §2), translated so that the
/// midpoint of S1' is the origin: the kinetic sweep then works on small numbers even when the
/// scene sits at huge coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prepared {
    /// S1' in local coordinates.
    pub(crate) s1: Segment,
    /// S2' in local coordinates.
    pub(crate) s2: Segment,
    /// Translation from world to local coordinates (local = world - origin).
    pub(crate) origin: DVec2,
    /// |S1| of the unclipped S1: the normalisation of the form factor.
    pub(crate) len1: f64,
    /// Full (unclipped) S1, in world coordinates, to recognise it in a scene.
    pub(crate) world_s1: Segment,
    /// Full S2, in world coordinates.
    pub(crate) world_s2: Segment,
}

impl Prepared {
    /// `None` when nothing of S1 faces anything of S2, or when the two lie on one
    /// another (a plate's two faces, formats/scene.md S-COINCIDE): the form factor is 0.
    pub(crate) fn new(s1: &Segment, s2: &Segment) -> Option<Prepared> {
        if s1.lies_on(s2) {
            return None;
        }
        let c1 = s1.clip_front(s2)?;
        let c2 = s2.clip_front(s1)?;
        let origin = c1.midpoint();
        let local = |s: Segment| Segment::new(s.a - origin, s.b - origin);
        Some(Prepared {
            s1: local(c1),
            s2: local(c2),
            origin,
            len1: s1.length(),
            world_s1: *s1,
            world_s2: *s2,
        })
    }

    /// The quadrilateral hull of S1' and S2' in local coordinates: every point that lies
    /// between the two hit points of some line meeting both is inside it.
    pub(crate) fn hull(&self) -> [DVec2; 4] {
        // S1' and S2' face each other, so a → b of one runs opposite to the other along
        // the hull boundary; (s1.a, s1.b, s2.a, s2.b) is a simple quadrilateral.
        [self.s1.a, self.s1.b, self.s2.a, self.s2.b]
    }

    /// Does the world-space segment `s` touch the convex hull of S1' and S2'? Segments
    /// that do not can never block a line between the two.
    pub(crate) fn hull_touches(&self, s: &Segment) -> bool {
        convex_hulls_touch(&self.hull(), &[s.a - self.origin, s.b - self.origin])
    }

    /// Does the box (local coordinates) touch the hull of S1' and S2'?
    pub(crate) fn hull_touches_box(&self, min: DVec2, max: DVec2) -> bool {
        let corners = [min, DVec2::new(max.x, min.y), max, DVec2::new(min.x, max.y)];
        convex_hulls_touch(&self.hull(), &corners)
    }

    /// Is `s` (world space) S1 or S2 itself, either way round? Such a scene segment is
    /// not an occluder of this request.
    pub(crate) fn is_query_segment(&self, s: &Segment) -> bool {
        same_segment(s, &self.world_s1) || same_segment(s, &self.world_s2)
    }

    /// The directions in [0, π], sorted, where the beam (the lines meeting both S1' and
    /// S2') can appear, vanish or change its ends: 0, π and the normals of the lines
    /// through two of the four ends.
    pub(crate) fn beam_directions(&self) -> Vec<f64> {
        let mut th = directions_of_four_ends(&self.hull());
        th.retain(|t| (0.0..=PI).contains(t));
        th.sort_by(|a, b| a.total_cmp(b));
        th.dedup();
        th
    }

    /// Does some line of direction θ meet both S1' and S2' with positive measure?
    pub(crate) fn has_beam(&self, theta: f64) -> bool {
        beam_ends(&self.hull(), u(theta)).is_some()
    }
}

/// 0, π and the normal angles of the lines through two of `ends` (S1'.a, S1'.b, S2'.a,
/// S2'.b), unsorted: where the beam's ends can change.
pub(super) fn directions_of_four_ends(ends: &[DVec2; 4]) -> Vec<f64> {
    let mut out = vec![0.0, PI];
    for i in 0..4 {
        for j in i + 1..4 {
            if let Some(t) = normal_angle_of_line(ends[i], ends[j]) {
                out.push(t);
            }
        }
    }
    out
}

/// The beam on the lines of normal `uu`: its lower and upper end as (ρ, index in `ends`),
/// or `None` when no such line meets both S1' = (ends 0, 1) and S2' = (ends 2, 3).
pub(super) fn beam_ends(ends: &[DVec2; 4], uu: DVec2) -> Option<((f64, u32), (f64, u32))> {
    let r = |i: u32| (ends[i as usize].dot(uu), i);
    let (a1, b1, a2, b2) = (r(0), r(1), r(2), r(3));
    let (l1, h1) = if a1.0 <= b1.0 { (a1, b1) } else { (b1, a1) };
    let (l2, h2) = if a2.0 <= b2.0 { (a2, b2) } else { (b2, a2) };
    let lo = if l1.0 >= l2.0 { l1 } else { l2 };
    let hi = if h1.0 <= h2.0 { h1 } else { h2 };
    (hi.0 > lo.0).then_some((lo, hi))
}

/// θ in [0, π) of the normal of the line through p and q.
pub(crate) fn normal_angle_of_line(p: DVec2, q: DVec2) -> Option<f64> {
    let d = q - p;
    if d == DVec2::ZERO {
        return None;
    }
    let mut t = d.y.atan2(d.x) + 0.5 * PI;
    while t >= PI {
        t -= PI;
    }
    while t < 0.0 {
        t += PI;
    }
    Some(t)
}

/// The same segment, either way round.
pub(super) fn same_segment(x: &Segment, y: &Segment) -> bool {
    (x.a == y.a && x.b == y.b) || (x.a == y.b && x.b == y.a)
}

/// Closed test: do the convex hulls of two small point sets touch? Points may repeat
/// (S1' and S2' sharing an end, a zero-length box side). A separating axis, if any, is
/// normal to an edge of one hull, and every edge is among the pairs of its points, so
/// testing the normals of all pairs of both sets is exact.
fn convex_hulls_touch(a: &[DVec2], b: &[DVec2]) -> bool {
    let span = |pts: &[DVec2], ax: DVec2| {
        pts.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let x = p.dot(ax);
                (lo.min(x), hi.max(x))
            })
    };
    for set in [a, b] {
        for i in 0..set.len() {
            for j in i + 1..set.len() {
                let e = set[j] - set[i];
                if e == DVec2::ZERO {
                    continue;
                }
                let ax = DVec2::new(-e.y, e.x);
                let ((alo, ahi), (blo, bhi)) = (span(a, ax), span(b, ax));
                // Culling must never drop what touches the hull: take the rounding of
                // the projections on the side of "touches".
                let slack = REL_SLACK * ahi.abs().max(alo.abs()).max(blo.abs()).max(bhi.abs());
                if bhi < alo - slack || blo > ahi + slack {
                    return false;
                }
            }
        }
    }
    true
}

/// A request the exact form factor cannot compute in f64.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// S1 is shorter than about 2^-1297 (1e-390) of the request's extent: no f64 frame
    /// holds S1's ends apart and S2 in range at once. Lengthen S1 or bring S2 closer
    /// (the form factor depends only on their ratio).
    #[error("S1 is {len1:e} long and S2 lies {extent:e} away: below 2^-1297 of the distance, no f64 frame holds both; lengthen S1 or bring S2 closer (only the ratio matters)")]
    OutOfRange {
        /// |S1|, in scene units.
        len1: f64,
        /// Distance from S1's midpoint to the farther end of S2, in scene units.
        extent: f64,
    },
    /// A coordinate of S1 or S2 is NaN or infinite.
    #[error("{which} has a coordinate that is not a finite number")]
    NotFinite {
        /// `S1` or `S2`.
        which: &'static str,
    },
    /// S1 or S2 has zero length: a point has no form factor (F divides by |S1|).
    #[error("{which} has zero length (both ends at the same point)")]
    ZeroLength {
        /// `S1` or `S2`.
        which: &'static str,
    },
    /// An occluder has a NaN or infinite coordinate, or a transmittance outside [0, 1]
    /// (or NaN): what it blocks is not defined, and leaving it out would answer for
    /// another scene.
    #[error("occluder {index} (counted from 0): {field} {fault}")]
    Occluder {
        /// Its place in the occluders given.
        index: usize,
        /// The field at fault: `seg.a.x`, `seg.a.y`, `seg.b.x`, `seg.b.y` or `t`.
        field: &'static str,
        /// What is wrong with it.
        fault: OccluderFault,
    },
}

/// What is wrong with an occluder's field ([`ExactError::Occluder`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum OccluderFault {
    /// A coordinate is NaN or infinite.
    #[error("is not a finite number")]
    NotFinite,
    /// The transmittance is below 0, above 1 or NaN.
    #[error("is outside [0, 1] (a transmittance: 0 opaque, 1 transparent)")]
    Transmittance,
}

/// `Err` at the first occluder with a coordinate that is not finite or a transmittance
/// outside [0, 1], naming its field. The scene format's rules for a segment
/// (`SceneSegment::check`) without the two that cannot mislead the sweep: a point
/// blocks nothing, and coordinates beyond the format's limit are still f64s whose
/// products the request's local frame keeps in range.
pub fn check_occluders(scene: &[crate::scene::SceneSegment]) -> Result<(), ExactError> {
    for (index, o) in scene.iter().enumerate() {
        let coordinates = [
            ("seg.a.x", o.seg.a.x),
            ("seg.a.y", o.seg.a.y),
            ("seg.b.x", o.seg.b.x),
            ("seg.b.y", o.seg.b.y),
        ];
        let fault = if let Some(&(field, _)) = coordinates.iter().find(|c| !c.1.is_finite()) {
            Some((field, OccluderFault::NotFinite))
        } else if !(0.0..=1.0).contains(&o.t) {
            Some(("t", OccluderFault::Transmittance))
        } else {
            None
        };
        if let Some((field, fault)) = fault {
            return Err(ExactError::Occluder {
                index,
                field,
                fault,
            });
        }
    }
    Ok(())
}

/// `Err` when [`form_factor`](super::form_factor) cannot compute the request: a NaN or
/// infinite coordinate, a zero-length S1 or S2, or |S1| below about 2^-1297 of the
/// distance to S2 (no f64 frame holds both).
pub fn check_request(s1: &Segment, s2: &Segment) -> Result<(), ExactError> {
    for (which, s) in [("S1", s1), ("S2", s2)] {
        if ![s.a.x, s.a.y, s.b.x, s.b.y].iter().all(|c| c.is_finite()) {
            return Err(ExactError::NotFinite { which });
        }
        if s.a == s.b {
            return Err(ExactError::ZeroLength { which });
        }
    }
    match Rescaling::of(s1, s2) {
        Rescaling::OutOfRange => Err(ExactError::OutOfRange {
            len1: s1.length(),
            extent: [s2.a, s2.b]
                .iter()
                .map(|p| crate::geometry::length(*p - s1.midpoint()))
                .fold(0.0, f64::max),
        }),
        _ => Ok(()),
    }
}

/// Below this |S1| the kinetic sweep's products of S1-sized numbers (its coordinates times a
/// small sine, two of its sides in a sign test) can fall into subnormals and lose
/// digits; above it the request is swept as given, bit for bit as before.
pub(crate) const MIN_SWEPT_S1: f64 = 6.668014432879854e-241; // 2^-800

/// A scaled request keeps its extent below 2^500, so that products of two coordinates
/// (crossings, hull axes) stay below 2^1000.
const MAX_EXTENT_LOG2: i32 = 500;

/// The change of frame `p -> (p - centre) 2^k` of a request whose S1 is too short.
#[derive(Clone, Copy, Debug)]
pub(super) struct PowerOfTwoFrame {
    centre: DVec2,
    k: i32,
    /// Occluders are clipped to this half-width around the centre (4× the request's
    /// extent) before scaling: only their part near S1 and S2 can block, and far ends
    /// would overflow.
    reach: f64,
}

/// How a request is swept: as given, in a power-of-two frame, or not at all.
pub(super) enum Rescaling {
    /// |S1| is at least [`MIN_SWEPT_S1`] (or degenerate): swept as given.
    AsGiven,
    /// S1 is too short: swept in this frame, where every length is scaled exactly.
    Scaled(PowerOfTwoFrame),
    /// No f64 frame holds S1's ends apart and S2 in range.
    OutOfRange,
}

impl Rescaling {
    pub(super) fn of(s1: &Segment, s2: &Segment) -> Rescaling {
        let sigma = s1.length();
        if sigma.is_nan() || sigma >= MIN_SWEPT_S1 || sigma <= 0.0 {
            return Rescaling::AsGiven;
        }
        let centre = s1.midpoint();
        let extent = [s1.a, s1.b, s2.a, s2.b]
            .iter()
            .map(|p| (*p - centre).abs().max_element())
            .fold(0.0f64, f64::max);
        // log2 rounded out: ⌊log2 σ⌋ and ⌈log2 extent⌉ (σ ≤ extent·2, both > 0).
        let k_unit = -sigma.log2().floor() as i32;
        let k_cap = MAX_EXTENT_LOG2 - 3 - extent.log2().ceil() as i32;
        let k = k_unit.min(k_cap);
        // Twice the floor: the scaled request must not need scaling again.
        if k <= 0 || times_power_of_two(sigma, k) < 2.0 * MIN_SWEPT_S1 {
            return Rescaling::OutOfRange;
        }
        Rescaling::Scaled(PowerOfTwoFrame {
            centre,
            k,
            reach: 4.0 * extent,
        })
    }
}

/// `x 2^k` in two exact steps (2^k alone overflows for k > 1023).
fn times_power_of_two(x: f64, k: i32) -> f64 {
    let h = k / 2;
    x * 2f64.powi(h) * 2f64.powi(k - h)
}

impl PowerOfTwoFrame {
    fn point(&self, p: DVec2) -> DVec2 {
        let d = p - self.centre;
        DVec2::new(
            times_power_of_two(d.x, self.k),
            times_power_of_two(d.y, self.k),
        )
    }

    pub(super) fn segment(&self, s: &Segment) -> Segment {
        Segment::new(self.point(s.a), self.point(s.b))
    }

    /// The occluder in the scaled frame, clipped to `reach` around the centre; `None`
    /// when nothing of it is that close (it cannot touch the hull of S1 and S2).
    pub(super) fn occluder(
        &self,
        o: &crate::scene::SceneSegment,
    ) -> Option<crate::scene::SceneSegment> {
        let (a, b) = (o.seg.a - self.centre, o.seg.b - self.centre);
        let r = self.reach;
        let seg = if a.abs().max_element() <= r && b.abs().max_element() <= r {
            Segment::new(a, b)
        } else {
            let bx = crate::geometry::Aabb {
                min: DVec2::splat(-r),
                max: DVec2::splat(r),
            };
            let (t0, t1) = bx.clip_segment(&Segment::new(a, b))?;
            let (p, q) = (a + (b - a) * t0, a + (b - a) * t1);
            if p == q {
                return None; // touches the box at one point: blocks no line
            }
            Segment::new(p, q)
        };
        let scaled = |p: DVec2| {
            DVec2::new(
                times_power_of_two(p.x, self.k),
                times_power_of_two(p.y, self.k),
            )
        };
        Some(crate::scene::SceneSegment {
            seg: Segment::new(scaled(seg.a), scaled(seg.b)),
            t: o.t,
        })
    }
}
