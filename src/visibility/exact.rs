//! Exact form factors with occlusion (docs/design.md §2).
//!
//! `F(S1 → S2) = 1 / (2 |S1|) ∫∫ χ V dρ dθ`. At a fixed θ every point where a line meets
//! a segment moves linearly with ρ, so each occluder blocks at most two ρ-intervals whose
//! ends are the ρ of *fixed points*: an endpoint of a segment, or the intersection of an
//! occluder's supporting line with the line of S1 or S2. The visible measure
//! `m(θ) = ∫ χ V dρ` is a sweep over those sorted ends, and because every end is
//! `ρ = q·u(θ)` for a fixed point `q`,
//!
//! ```text
//! m(θ) = Σ_k V_k (ρ_{k+1} - ρ_k) = A cos θ + B sin θ,   (A, B) = Σ_k V_k (q_{k+1} - q_k)
//! ```
//!
//! holds exactly for every θ with the same order of events. The θ-integral is then
//! computed in closed form piece by piece, `A (sin b - sin a) - B (cos b - cos a)`:
//! panels are cut at the critical directions where the set of ends changes, and inside
//! a panel a kinetic sorted list follows every swap of two adjacent ends (see
//! [`integrate_exact`]). The result is exact up to rounding, with no quadrature error
//! to tune. (A first version probed panel ends for changes of `(A, B)` instead; it
//! missed shadow overlaps that open and close inside one panel.)

use crate::geometry::{u, v, DVec2, Segment};
use crate::scene::SceneSegment;
use std::f64::consts::PI;

/// S1 and S2 clipped to each other's front (docs/design.md §2), translated so that the
/// midpoint of S1' is the origin: the sweep then works on small numbers even when the
/// scene sits at huge coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Prepared {
    /// S1' in local coordinates.
    pub s1: Segment,
    /// S2' in local coordinates.
    pub s2: Segment,
    /// Translation from world to local coordinates (local = world - origin).
    pub origin: DVec2,
    /// |S1| of the unclipped S1: the normalisation of the form factor.
    pub len1: f64,
    /// Full (unclipped) S1, in world coordinates, to recognise it in a scene.
    pub world_s1: Segment,
    /// Full S2, in world coordinates.
    pub world_s2: Segment,
}

impl Prepared {
    /// `None` when nothing of S1 faces anything of S2: the form factor is 0.
    pub fn new(s1: &Segment, s2: &Segment) -> Option<Prepared> {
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
    pub fn hull(&self) -> [DVec2; 4] {
        // S1' and S2' face each other, so a → b of one runs opposite to the other along
        // the hull boundary; (s1.a, s1.b, s2.a, s2.b) is a simple quadrilateral.
        [self.s1.a, self.s1.b, self.s2.a, self.s2.b]
    }

    /// Does the world-space segment `s` touch the convex hull of S1' and S2'? Segments
    /// that do not can never block a line between the two.
    pub fn hull_touches(&self, s: &Segment) -> bool {
        convex_hulls_touch(&self.hull(), &[s.a - self.origin, s.b - self.origin])
    }

    /// Does the box (local coordinates) touch the hull of S1' and S2'?
    pub fn hull_touches_box(&self, min: DVec2, max: DVec2) -> bool {
        let corners = [min, DVec2::new(max.x, min.y), max, DVec2::new(min.x, max.y)];
        convex_hulls_touch(&self.hull(), &corners)
    }

    /// Is `s` (world space) S1 or S2 itself, either way round? Such a scene segment is
    /// not an occluder of this request.
    pub fn is_query_segment(&self, s: &Segment) -> bool {
        same_segment(s, &self.world_s1) || same_segment(s, &self.world_s2)
    }
}

fn same_segment(x: &Segment, y: &Segment) -> bool {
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
                // A little slack: culling must never drop what touches the hull.
                let slack = 1e-12 * ahi.abs().max(alo.abs()).max(blo.abs()).max(bhi.abs());
                if bhi < alo - slack || blo > ahi + slack {
                    return false;
                }
            }
        }
    }
    true
}

/// An occluder ready for the sweep, in local coordinates.
#[derive(Clone, Copy, Debug)]
pub struct Blocker {
    /// First end, in local coordinates.
    pub p: DVec2,
    /// Second end, in local coordinates.
    pub q: DVec2,
    /// Density `-ln t`; `f64::INFINITY` for an opaque segment.
    pub density: f64,
    /// Where the occluder's line meets the line of S1 (`None` if parallel): the ρ of
    /// the line through it is where the occluder's hit point crosses S1's (`x2`: S2's).
    pub x1: Option<DVec2>,
    /// Where the occluder's line meets the line of S2 (`None` if parallel).
    pub x2: Option<DVec2>,
}

impl Blocker {
    /// `None` when the segment can never block this request: it is S1 or S2, it is
    /// fully transparent, it lies on the line of S1 or S2 (a line meets that line once,
    /// at its hit point, which is not strictly between), or it misses the hull.
    pub fn new(prep: &Prepared, s: &SceneSegment) -> Option<Blocker> {
        if s.t >= 1.0 || prep.is_query_segment(&s.seg) || !prep.hull_touches(&s.seg) {
            return None;
        }
        let p = s.seg.a - prep.origin;
        let q = s.seg.b - prep.origin;
        let seg = Segment::new(p, q);
        let on_line = |l: &Segment| {
            let scale = l
                .length()
                .max(seg.length())
                .max(p.abs().max_element())
                .max(q.abs().max_element());
            l.side(p).abs() <= 1e-13 * scale && l.side(q).abs() <= 1e-13 * scale
        };
        if on_line(&prep.s1) || on_line(&prep.s2) {
            return None;
        }
        let density = if s.t <= 0.0 { f64::INFINITY } else { -s.t.ln() };
        Some(Blocker {
            p,
            q,
            density,
            x1: seg.line_intersection(&prep.s1),
            x2: seg.line_intersection(&prep.s2),
        })
    }
}

/// One end of a ρ-interval: the fixed point whose `ρ = point·u(θ)` the end follows as
/// θ turns (the kinetic sweep orders ends by it).
#[derive(Clone, Copy, Debug)]
pub struct Event {
    /// The fixed point the end follows, in local coordinates.
    pub point: DVec2,
    /// +1 where an opaque interval starts, -1 where it ends.
    pub opaque: i32,
    /// Density added (start) or removed (end) for semi-transparent intervals.
    pub density: f64,
}

impl Event {
    /// Events for an interval between the ends `a` and `b` of factor `exp(-density)`
    /// (∞ = opaque).
    pub fn push_interval(out: &mut Vec<Event>, a: DVec2, b: DVec2, density: f64) {
        if density == f64::INFINITY {
            out.push(Event {
                point: a,
                opaque: 1,
                density: 0.0,
            });
            out.push(Event {
                point: b,
                opaque: -1,
                density: 0.0,
            });
        } else if density > 0.0 {
            out.push(Event {
                point: a,
                opaque: 0,
                density,
            });
            out.push(Event {
                point: b,
                opaque: 0,
                density: -density,
            });
        }
    }
}

/// The lines of angle θ meeting both S1' and S2': their ρ-range as (ρ, point) ends,
/// and the hit points on S1' and S2' as functions of ρ.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// The direction θ of the lines, in radians.
    pub theta: f64,
    /// `u(θ)`, the lines' normal: a point `q` lies on the line `ρ = q·u`.
    pub u: DVec2,
    /// `v(θ)`, the direction along the lines.
    pub v: DVec2,
    /// Lower end of the ρ-range, with the endpoint of S1' or S2' it comes from.
    pub lo: (f64, DVec2),
    /// Upper end of the ρ-range, with the endpoint of S1' or S2' it comes from.
    pub hi: (f64, DVec2),
    s1: (DVec2, DVec2, f64, f64),
    s2: (DVec2, DVec2, f64, f64),
}

impl Frame {
    /// `None` when no line of angle θ meets both segments with positive measure.
    pub fn new(prep: &Prepared, theta: f64) -> Option<Frame> {
        let uu = u(theta);
        let ends = |s: &Segment| {
            let (ra, rb) = (s.a.dot(uu), s.b.dot(uu));
            if ra <= rb {
                ((ra, s.a), (rb, s.b))
            } else {
                ((rb, s.b), (ra, s.a))
            }
        };
        let (l1, h1) = ends(&prep.s1);
        let (l2, h2) = ends(&prep.s2);
        let lo = if l1.0 >= l2.0 { l1 } else { l2 };
        let hi = if h1.0 <= h2.0 { h1 } else { h2 };
        if !(hi.0 > lo.0) {
            return None;
        }
        Some(Frame {
            theta,
            u: uu,
            v: v(theta),
            lo,
            hi,
            s1: (l1.1, h1.1, l1.0, h1.0),
            s2: (l2.1, h2.1, l2.0, h2.0),
        })
    }

    fn hit(s: &(DVec2, DVec2, f64, f64), rho: f64) -> DVec2 {
        let t = (rho - s.2) / (s.3 - s.2);
        s.0 + (s.1 - s.0) * t
    }

    /// The hit points of the line ρ on S1' and S2'.
    pub fn hits(&self, rho: f64) -> (DVec2, DVec2) {
        (Frame::hit(&self.s1, rho), Frame::hit(&self.s2, rho))
    }

    /// Push the ρ-intervals on which `b` lies strictly between the two hit points.
    pub fn push_blocker(&self, b: &Blocker, out: &mut Vec<Event>) {
        let (rp, rq) = (b.p.dot(self.u), b.q.dot(self.u));
        if rp == rq {
            return; // the occluder is parallel to the lines: it meets a null set of them
        }
        let (op, oq) = if rp < rq {
            ((rp, b.p), (rq, b.q))
        } else {
            ((rq, b.q), (rp, b.p))
        };
        let start = if op.0 > self.lo.0 { op } else { self.lo };
        let end = if oq.0 < self.hi.0 { oq } else { self.hi };
        if !(end.0 > start.0) {
            return;
        }
        // Split where the occluder's hit point crosses S1's or S2's: at most two roots.
        let mut cuts: [(f64, DVec2); 4] = [start, start, start, end];
        let mut n = 1;
        for x in [b.x1, b.x2].into_iter().flatten() {
            let r = x.dot(self.u);
            if r > start.0 && r < end.0 {
                cuts[n] = (r, x);
                n += 1;
            }
        }
        cuts[n] = end;
        let cuts = &mut cuts[..=n];
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut open: Option<(f64, DVec2)> = None;
        for w in 0..n {
            let (a, z) = (cuts[w], cuts[w + 1]);
            let mid = 0.5 * (a.0 + z.0);
            let blocked = if z.0 > a.0 {
                let po = b.p + (b.q - b.p) * ((mid - rp) / (rq - rp));
                let (h1, h2) = self.hits(mid);
                let f = (po - h1).dot(self.v);
                let g = (po - h2).dot(self.v);
                opposite_signs(f, g)
            } else {
                false
            };
            match (blocked, open) {
                (true, None) => open = Some(a),
                (false, Some(s)) => {
                    Event::push_interval(out, s.1, a.1, b.density);
                    open = None;
                }
                _ => {}
            }
        }
        if let Some(s) = open {
            Event::push_interval(out, s.1, cuts[n].1, b.density);
        }
    }
}

/// `f g < 0` without the product, which underflows to 0 when both are tiny (a short
/// emitter's hit points are that close).
fn opposite_signs(f: f64, g: f64) -> bool {
    (f < 0.0 && g > 0.0) || (f > 0.0 && g < 0.0)
}

/// Statistics of one exact evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExactStats {
    /// Stretches of θ started with a fresh sort (where the beam exists, cut at π/2).
    pub panels: usize,
    /// Swaps of adjacent interval ends followed by the kinetic sweep.
    pub swaps: usize,
    /// Occluders left after culling to the hull of S1' and S2'.
    pub occluders: usize,
}

/// The exact form factor from S1 to S2 with the given scene segments as occluders.
/// Scene segments equal to S1 or S2 (either way round) are ignored.
pub fn form_factor(s1: &Segment, s2: &Segment, scene: &[SceneSegment]) -> f64 {
    form_factor_with_stats(s1, s2, scene).0
}

///
/// Every length in the form factor scales with the request, so a request whose S1 is
/// too short for f64 (products of its coordinates fall into subnormals below about
/// 2^-800) is first moved to S1's midpoint and scaled by a power of two, which is
/// exact. The result is `NaN` only when |S1| is below about 2^-1297 of the request's
/// extent (for example |S1| = 5e-324 with S2 farther than 1e67): no f64 frame holds
/// both then; [`check_request`] says so with an error.
pub fn form_factor_with_stats(
    s1: &Segment,
    s2: &Segment,
    scene: &[SceneSegment],
) -> (f64, ExactStats) {
    match Rescale::of(s1, s2) {
        Rescale::None => sweep_request(s1, s2, scene),
        Rescale::OutOfRange => (f64::NAN, ExactStats::default()),
        Rescale::By(r) => {
            let occluders: Vec<SceneSegment> = scene
                .iter()
                .filter(|o| !same_segment(&o.seg, s1) && !same_segment(&o.seg, s2))
                .filter_map(|o| r.occluder(o))
                .collect();
            sweep_request(&r.segment(s1), &r.segment(s2), &occluders)
        }
    }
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
}

/// `Err` when [`form_factor`] cannot compute the request in f64 (it returns `NaN`
/// then): only when |S1| is below about 2^-1297 of the distance to S2.
pub fn check_request(s1: &Segment, s2: &Segment) -> Result<(), ExactError> {
    match Rescale::of(s1, s2) {
        Rescale::OutOfRange => Err(ExactError::OutOfRange {
            len1: s1.length(),
            extent: [s2.a, s2.b]
                .iter()
                .map(|p| crate::geometry::length(*p - s1.midpoint()))
                .fold(0.0, f64::max),
        }),
        _ => Ok(()),
    }
}

/// Below this |S1| the sweep's products of S1-sized numbers (its coordinates times a
/// small sine, two of its sides in a sign test) can fall into subnormals and lose
/// digits; above it the request is swept as given, bit for bit as before.
pub const MIN_SWEPT_S1: f64 = 6.668014432879854e-241; // 2^-800

/// A scaled request keeps its extent below 2^500, so that products of two coordinates
/// (crossings, hull axes) stay below 2^1000.
const MAX_EXTENT_LOG2: i32 = 500;

/// The change of frame `p -> (p - centre) 2^k` of a request whose S1 is too short.
#[derive(Clone, Copy, Debug)]
struct Frame2k {
    centre: DVec2,
    k: i32,
    /// Occluders are clipped to this half-width around the centre (4× the request's
    /// extent) before scaling: only their part near S1 and S2 can block, and far ends
    /// would overflow.
    reach: f64,
}

enum Rescale {
    None,
    By(Frame2k),
    OutOfRange,
}

impl Rescale {
    fn of(s1: &Segment, s2: &Segment) -> Rescale {
        let sigma = s1.length();
        if sigma.is_nan() || sigma >= MIN_SWEPT_S1 || sigma <= 0.0 {
            return Rescale::None;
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
        if k <= 0 || scale_2k(sigma, k) < 2.0 * MIN_SWEPT_S1 {
            return Rescale::OutOfRange;
        }
        Rescale::By(Frame2k {
            centre,
            k,
            reach: 4.0 * extent,
        })
    }
}

/// `x 2^k` in two exact steps (2^k alone overflows for k > 1023).
fn scale_2k(x: f64, k: i32) -> f64 {
    let h = k / 2;
    x * 2f64.powi(h) * 2f64.powi(k - h)
}

impl Frame2k {
    fn point(&self, p: DVec2) -> DVec2 {
        let d = p - self.centre;
        DVec2::new(scale_2k(d.x, self.k), scale_2k(d.y, self.k))
    }

    fn segment(&self, s: &Segment) -> Segment {
        Segment::new(self.point(s.a), self.point(s.b))
    }

    /// The occluder in the scaled frame, clipped to `reach` around the centre; `None`
    /// when nothing of it is that close (it cannot touch the hull of S1 and S2).
    fn occluder(&self, o: &SceneSegment) -> Option<SceneSegment> {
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
        let sc = |p: DVec2| DVec2::new(scale_2k(p.x, self.k), scale_2k(p.y, self.k));
        Some(SceneSegment {
            seg: Segment::new(sc(seg.a), sc(seg.b)),
            t: o.t,
        })
    }
}

fn sweep_request(s1: &Segment, s2: &Segment, scene: &[SceneSegment]) -> (f64, ExactStats) {
    let Some(prep) = Prepared::new(s1, s2) else {
        return (0.0, ExactStats::default());
    };
    let blockers: Vec<Blocker> = scene
        .iter()
        .filter_map(|s| Blocker::new(&prep, s))
        .collect();
    // The panel-free kinetic sweep over fixed piece ends (measured 4-5x faster than
    // [`integrate_exact`], which re-sorts at every critical direction; that one stays
    // as an independent cross-check in the tests).
    let scene = crate::visibility::perdir::Scene::new(&prep, &blockers);
    let (total, ks) = scene.integrate_kinetic(None, &[]);
    let stats = ExactStats {
        panels: ks.panels,
        swaps: ks.swaps,
        occluders: blockers.len(),
    };
    ((total / (2.0 * prep.len1)).clamp(0.0, 1.0), stats)
}

/// `∫ m(θ) dθ` over [0, π), exactly.
///
/// The set of interval ends, and which of the ≤ 3 pieces of each occluder's range are
/// blocked, change only at *critical directions*: lines through two of the fixed points
/// S1'/S2' endpoints, occluder endpoints, and the points X1, X2 where an occluder's
/// line meets S1's and S2's. Between consecutive critical directions the ends form a
/// fixed set of points moving as `ρ = q·u(θ)`; their order changes only when two
/// adjacent ends swap, which for a pair happens at most once in an interval shorter
/// than π. A kinetic sorted list follows those swaps; between two swaps `m` is one
/// closed-form sinusoid, integrated exactly.
pub fn integrate_exact(prep: &Prepared, blockers: &[Blocker]) -> (f64, ExactStats) {
    integrate(prep, blockers)
}

/// The panel sweep itself (see [`integrate_exact`]).
fn integrate(prep: &Prepared, blockers: &[Blocker]) -> (f64, ExactStats) {
    let mut stats = ExactStats::default();
    let bounds = critical_directions(prep, blockers);
    let mut kin = Kinetic::default();
    let mut events = Vec::new();
    let mut total = 0.0;
    for w in bounds.windows(2) {
        let (a, b) = (w[0], w[1]);
        if !(b > a) {
            continue;
        }
        let mid = 0.5 * (a + b);
        let Some(frame) = Frame::new(prep, mid) else {
            continue; // no line of these directions meets both: m = 0 on the panel
        };
        events.clear();
        for bl in blockers {
            frame.push_blocker(bl, &mut events);
        }
        stats.panels += 1;
        total += kin.integrate(&frame, &events, a, b, &mut stats);
    }
    (total, stats)
}

/// Panel bounds in [0, π]: 0, π and every critical direction (see `integrate_exact`).
pub fn critical_directions(prep: &Prepared, blockers: &[Blocker]) -> Vec<f64> {
    let ends = [prep.s1.a, prep.s1.b, prep.s2.a, prep.s2.b];
    let mut th = Vec::with_capacity(8 + blockers.len() * 17);
    th.push(0.0);
    th.push(PI);
    let mut add = |p: DVec2, q: DVec2| {
        if let Some(t) = normal_angle_of_line(p, q) {
            th.push(t);
        }
    };
    for i in 0..4 {
        for j in i + 1..4 {
            add(ends[i], ends[j]);
        }
    }
    for bl in blockers {
        add(bl.p, bl.q);
        for e in ends {
            add(bl.p, e);
            add(bl.q, e);
            if let Some(x) = bl.x1 {
                add(x, e);
            }
            if let Some(x) = bl.x2 {
                add(x, e);
            }
        }
    }
    th.retain(|t| (0.0..=PI).contains(t));
    th.sort_by(|a, b| a.total_cmp(b));
    th.dedup();
    th
}

/// θ in [0, π) of the normal of the line through p and q.
pub fn normal_angle_of_line(p: DVec2, q: DVec2) -> Option<f64> {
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

/// `∫_a^b (A cos θ + B sin θ) dθ = 2 sin(h) (A cos c + B sin c)`, `c = (a + b) / 2`,
/// `h = (b - a) / 2`.
///
/// The product form has no cancellation. `A (sin b - sin a) - B (cos b - cos a)` loses
/// `ε |(A, B)|` to the differences of sines, and on a short emitter the pieces from an
/// S1 end to a far end (S2's, an occluder's) have `|(A, B)|` of the distance while the
/// whole integral is of `|S1|`: at `|S1|` = 2e-11 that lost five digits. Here the error
/// is relative to `h |(A, B)|`, and such pieces only live on panels of width `|S1|` over
/// the distance.
fn closed_form(a_: f64, b_: f64, a: f64, b: f64) -> f64 {
    let (sc, cc) = (0.5 * (a + b)).sin_cos();
    2.0 * (0.5 * (b - a)).sin() * (a_ * cc + b_ * sc)
}

/// One interval end in the kinetic list.
#[derive(Clone, Copy, Debug)]
struct KEvent {
    point: DVec2,
    chi: i32,
    opaque: i32,
    density: f64,
}

#[derive(Clone, Copy, Debug, Default)]
struct KState {
    chi: i32,
    opaque: i32,
    density: f64,
}

impl KState {
    fn after(self, e: &KEvent) -> KState {
        let mut density = self.density + e.density;
        if density < 1e-12 {
            density = density.max(0.0); // rounding once every interval has closed
        }
        KState {
            chi: self.chi + e.chi,
            opaque: self.opaque + e.opaque,
            density,
        }
    }
    fn visibility(&self) -> f64 {
        if self.chi <= 0 || self.opaque > 0 {
            0.0
        } else if self.density > 0.0 {
            (-self.density).exp()
        } else {
            1.0
        }
    }
}

/// Reused buffers of the kinetic sweep.
#[derive(Default)]
struct Kinetic {
    ev: Vec<KEvent>,
    keyed: Vec<(f64, KEvent)>,
    state: Vec<KState>,
    stamp: Vec<u32>,
    heap: std::collections::BinaryHeap<Swap>,
}

/// A pending swap of the ends at positions k and k+1 at angle `theta` (both kinetic
/// sweeps use it; `stamp` marks it stale when the pair changed since).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Swap {
    pub(crate) theta: f64,
    pub(crate) k: usize,
    pub(crate) stamp: u32,
}

/// The first θ in [now, end) at which an end at `p + d` passes below one at `p`
/// (moving as `q·u(θ)`), or `None`.
pub(crate) fn next_swap(d: DVec2, now: f64, end: f64) -> Option<f64> {
    if d == DVec2::ZERO {
        return None; // the same point: never apart, never swapped
    }
    // d·u(θ) = |d| cos(θ − φ) falls through zero at θ = φ + π/2 (mod 2π).
    let phi = d.y.atan2(d.x);
    let mut t = phi + 0.5 * PI;
    let two_pi = 2.0 * PI;
    // Rounding can leave a pair just out of order: its swap is then "now".
    let slack = 1e-12;
    while t < now - slack {
        t += two_pi;
    }
    while t - two_pi >= now - slack {
        t -= two_pi;
    }
    (t < end).then(|| t.max(now))
}
impl PartialEq for Swap {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Swap {}
impl PartialOrd for Swap {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Swap {
    // Min-heap on θ, then position: deterministic whatever the insertion order.
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.theta.total_cmp(&self.theta).then(o.k.cmp(&self.k))
    }
}

impl Kinetic {
    /// Piece k runs from end k to end k+1 with the state after end k.
    fn piece(&self, k: usize) -> DVec2 {
        let v = self.state[k].visibility();
        if v == 0.0 {
            DVec2::ZERO
        } else {
            (self.ev[k + 1].point - self.ev[k].point) * v
        }
    }

    fn recompute(&mut self) -> DVec2 {
        let mut st = KState::default();
        let mut ab = DVec2::ZERO;
        for k in 0..self.ev.len() {
            st = st.after(&self.ev[k]);
            self.state[k] = st;
        }
        for k in 0..self.ev.len().saturating_sub(1) {
            ab += self.piece(k);
        }
        ab
    }

    /// The next θ ≥ `now` (before `end`) at which end k+1 passes below end k.
    fn schedule(&mut self, k: usize, now: f64, end: f64) {
        let d = self.ev[k + 1].point - self.ev[k].point;
        if let Some(theta) = next_swap(d, now, end) {
            self.stamp[k] = self.stamp[k].wrapping_add(1);
            self.heap.push(Swap {
                theta,
                k,
                stamp: self.stamp[k],
            });
        }
    }

    fn integrate(
        &mut self,
        frame: &Frame,
        events: &[Event],
        a: f64,
        b: f64,
        stats: &mut ExactStats,
    ) -> f64 {
        self.ev.clear();
        self.ev.push(KEvent {
            point: frame.lo.1,
            chi: 1,
            opaque: 0,
            density: 0.0,
        });
        for e in events {
            self.ev.push(KEvent {
                point: e.point,
                chi: 0,
                opaque: e.opaque,
                density: e.density,
            });
        }
        self.ev.push(KEvent {
            point: frame.hi.1,
            chi: -1,
            opaque: 0,
            density: 0.0,
        });
        // Order just after the panel's start (ties at a critical direction are broken
        // the way they open up inside the panel).
        let t0 = a + 1e-9 * (b - a);
        let u0 = u(t0);
        self.keyed.clear();
        self.keyed
            .extend(self.ev.iter().map(|e| (e.point.dot(u0), *e)));
        self.keyed.sort_unstable_by(|x, y| {
            x.0.total_cmp(&y.0)
                .then(x.1.point.x.total_cmp(&y.1.point.x))
                .then(x.1.point.y.total_cmp(&y.1.point.y))
                .then(x.1.chi.cmp(&y.1.chi))
                .then(x.1.opaque.cmp(&y.1.opaque))
                .then(x.1.density.total_cmp(&y.1.density))
        });
        self.ev.clear();
        self.ev.extend(self.keyed.iter().map(|k| k.1));
        let n = self.ev.len();
        self.state.clear();
        self.state.resize(n, KState::default());
        self.stamp.clear();
        self.stamp.resize(n, 0);
        self.heap.clear();
        let mut ab = self.recompute();
        for k in 0..n - 1 {
            self.schedule(k, a, b);
        }
        let mut total = 0.0;
        let mut now = a;
        let mut since = 0u32;
        while let Some(sw) = self.heap.pop() {
            if sw.stamp != self.stamp[sw.k] {
                continue;
            }
            let k = sw.k;
            total += closed_form(ab.x, ab.y, now, sw.theta);
            now = sw.theta;
            // Pieces k-1, k, k+1 change; everything else stays.
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(n - 2);
            for j in lo..=hi {
                ab -= self.piece(j);
            }
            self.ev.swap(k, k + 1);
            let before = if k == 0 {
                KState::default()
            } else {
                self.state[k - 1]
            };
            self.state[k] = before.after(&self.ev[k]);
            for j in lo..=hi {
                ab += self.piece(j);
            }
            stats.swaps += 1;
            since += 1;
            if since == 512 {
                // Bound the drift of the running sums.
                ab = self.recompute();
                since = 0;
            }
            // The swapped pair is now in order; its neighbours have new partners.
            self.stamp[k] = self.stamp[k].wrapping_add(1);
            if k > 0 {
                self.schedule(k - 1, now, b);
            }
            if k + 2 < n {
                self.schedule(k + 1, now, b);
            }
        }
        total + closed_form(ab.x, ab.y, now, b)
    }
}

/// The unoccluded form factor by Hottel's crossed strings on S1' and S2'.
///
/// The strings are summed in pairs that share an end of the shorter segment, each
/// difference `|x - p| - |y - p|` written as `(x - y)·(x + y - 2p) / (|x - p| + |y - p|)`:
/// the plain sum of four lengths of the distance cancels down to a result of the short
/// segment's length and loses `ε distance / length` of it.
///
/// Scaled like [`form_factor_with_stats`] when S1 is very short (`NaN` out of range).
pub fn crossed_strings(s1: &Segment, s2: &Segment) -> f64 {
    match Rescale::of(s1, s2) {
        Rescale::None => {}
        Rescale::OutOfRange => return f64::NAN,
        Rescale::By(r) => return crossed_strings(&r.segment(s1), &r.segment(s2)),
    }
    let Some(p) = Prepared::new(s1, s2) else {
        return 0.0;
    };
    // S1' = (a1, b1), S2' = (a2, b2) face each other, so a1→b2 and b1→a2 are the
    // uncrossed strings and a1→a2, b1→b2 the crossed ones.
    let (a1, b1, a2, b2) = (p.s1.a, p.s1.b, p.s2.a, p.s2.b);
    let len = crate::geometry::length;
    // |x - p| - |y - p| without cancellation.
    let diff = |x: DVec2, y: DVec2, q: DVec2| {
        let den = len(x - q) + len(y - q);
        if den > 0.0 {
            (x - y).dot(x + y - q * 2.0) / den
        } else {
            0.0
        }
    };
    let sum = if p.s1.length() <= p.s2.length() {
        // (|a1 - a2| - |b1 - a2|) + (|b1 - b2| - |a1 - b2|)
        diff(a1, b1, a2) + diff(b1, a1, b2)
    } else {
        // (|a1 - a2| - |a1 - b2|) + (|b1 - b2| - |b1 - a2|)
        diff(a2, b2, a1) + diff(b2, a2, b1)
    };
    (sum / (2.0 * p.len1)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn facing_unit_segments() {
        let s1 = Segment::from_coords(1.0, 0.0, 0.0, 0.0); // front is -y... flip below
        let s1 = s1.reversed(); // (0,0)->(1,0): front +y
        let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0); // front -y
        let f = form_factor(&s1, &s2, &[]);
        assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-13, "{f}");
        assert!((crossed_strings(&s1, &s2) - f).abs() < 1e-13);
    }

    #[test]
    fn cross_is_antisymmetric_helper() {
        assert_eq!(crate::geometry::cross(DVec2::X, DVec2::Y), 1.0);
    }
}
