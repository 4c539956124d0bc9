//! The panel sweep: the first exact integrator, kept only as an independent cross-check
//! of the kinetic sweep in the tests.
//!
//! It shares with the kinetic sweep only the request ([`Prepared`], [`Blocker`]) and
//! the rule of the integrand ([`Coverage::transmittance`]).
//! Everything else is its own, the closed forms of a swap and of a sinusoid's integral
//! among it (in angles, where the kinetic sweep keys its events by `tan` in each
//! stretch's frame): θ is cut into panels at every *critical direction* (lines through two fixed points:
//! S1'/S2' endpoints, occluder endpoints, and where an occluder's line meets S1's and
//! S2's), each panel is sorted afresh, and which parts of an occluder block is decided
//! from the hit points at the panel's middle ([`Frame::push_blocker`]) rather than from
//! the pieces cut once for all θ. That is why its inner loop stays distinct from the
//! kinetic sweep's: sharing it would make the two agree by construction.

use super::coverage::Coverage;
use super::kinetic::RECOMPUTE_EVERY;
use super::pieces::Blocker;
use super::request::{normal_angle_of_line, Prepared};
use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{u, v, DVec2, Segment};
use std::f64::consts::PI;

/// The first θ in [now, end) at which an end at `p + d` passes below one at `p`
/// (moving as `q·u(θ)`), or `None`.
fn next_swap(d: DVec2, now: f64, end: f64) -> Option<f64> {
    if d == DVec2::ZERO {
        return None; // the same point: never apart, never swapped
    }
    // d·u(θ) = |d| cos(θ − φ) falls through zero at θ = φ + π/2 (mod 2π).
    let phi = d.y.atan2(d.x);
    let mut t = phi + 0.5 * PI;
    let two_pi = 2.0 * PI;
    // Rounding can leave a pair just out of order: its swap is then "now".
    let slack = REL_SLACK;
    while t < now - slack {
        t += two_pi;
    }
    while t - two_pi >= now - slack {
        t -= two_pi;
    }
    (t < end).then(|| t.max(now))
}

/// `∫_a^b (A cos θ + B sin θ) dθ = 2 sin(h) (A cos c + B sin c)`, `c = (a + b) / 2`,
/// `h = (b - a) / 2`, for `ab = (A, B)`.
///
/// The product form has no cancellation. `A (sin b - sin a) - B (cos b - cos a)` loses
/// `ε |(A, B)|` to the differences of sines, and on a short emitter the pieces from an
/// S1 end to a far end (S2's, an occluder's) have `|(A, B)|` of the distance while the
/// whole integral is of `|S1|`: at `|S1|` = 2e-11 that lost five digits. Here the error
/// is relative to `h |(A, B)|`, and such pieces only live on stretches of width `|S1|`
/// over the distance.
fn sinusoid_integral(ab: DVec2, a: f64, b: f64) -> f64 {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    2.0 * h.sin() * (ab.x * c.cos() + ab.y * c.sin())
}

/// A pending swap of the ends at positions k and k+1 at angle `theta` (`stamp` marks
/// it stale when the pair changed since).
#[derive(Clone, Copy, Debug)]
struct Swap {
    theta: f64,
    k: usize,
    stamp: u32,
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

/// One end of a ρ-interval: the fixed point whose `ρ = point·u(θ)` the end follows as
/// θ turns.
#[derive(Clone, Copy, Debug)]
struct Event {
    point: DVec2,
    /// +1 where an opaque interval starts, -1 where it ends.
    opaque: i32,
    /// Density added (start) or removed (end) for semi-transparent intervals.
    density: f64,
}

impl Event {
    /// Events for an interval between the ends `a` and `b` of factor `exp(-density)`
    /// (∞ = opaque).
    fn push_interval(out: &mut Vec<Event>, a: DVec2, b: DVec2, density: f64) {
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
struct Frame {
    /// `u(θ)`, the lines' normal: a point `q` lies on the line `ρ = q·u`.
    u: DVec2,
    /// `v(θ)`, the direction along the lines.
    v: DVec2,
    /// Lower end of the ρ-range, with the endpoint of S1' or S2' it comes from.
    lo: (f64, DVec2),
    /// Upper end of the ρ-range, with the endpoint of S1' or S2' it comes from.
    hi: (f64, DVec2),
    s1: (DVec2, DVec2, f64, f64),
    s2: (DVec2, DVec2, f64, f64),
}

impl Frame {
    /// `None` when no line of angle θ meets both segments with positive measure.
    fn new(prep: &Prepared, theta: f64) -> Option<Frame> {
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
    fn hits(&self, rho: f64) -> (DVec2, DVec2) {
        (Frame::hit(&self.s1, rho), Frame::hit(&self.s2, rho))
    }

    /// Push the ρ-intervals on which `b` lies strictly between the two hit points.
    fn push_blocker(&self, b: &Blocker, out: &mut Vec<Event>) {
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

/// Counters of one panel sweep.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PanelStats {
    /// Panels between critical directions where the beam exists.
    pub(super) panels: usize,
    /// Swaps of adjacent interval ends followed inside the panels.
    pub(super) swaps: usize,
}

/// `∫ m(θ) dθ` over [0, π), exactly.
///
/// The set of interval ends, and which of the ≤ 3 pieces of each occluder's range are
/// blocked, change only at critical directions. Between consecutive critical directions
/// the ends form a fixed set of points moving as `ρ = q·u(θ)`; their order changes only
/// when two adjacent ends swap, which for a pair happens at most once in an interval
/// shorter than π. A kinetic sorted list follows those swaps; between two swaps `m` is
/// one closed-form sinusoid, integrated exactly.
pub(super) fn integrate_exact(prep: &Prepared, blockers: &[Blocker]) -> (f64, PanelStats) {
    let mut stats = PanelStats::default();
    let bounds = critical_directions(prep, blockers);
    let mut list = PanelList::default();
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
        total += list.integrate(&frame, &events, a, b, &mut stats);
    }
    (total, stats)
}

/// Panel bounds in [0, π]: 0, π and every critical direction (see [`integrate_exact`]).
pub(super) fn critical_directions(prep: &Prepared, blockers: &[Blocker]) -> Vec<f64> {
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

/// One interval end in the panel's sorted list, and what it adds to the coverage.
#[derive(Clone, Copy, Debug)]
struct PanelEnd {
    point: DVec2,
    /// The beam's lower end enters both S1''s and S2''s ranges, its upper end leaves
    /// them; an occluder's ends open or close an opaque interval or add a density.
    delta: Coverage,
}

/// Reused buffers of the panel's sorted list.
#[derive(Default)]
struct PanelList {
    ends: Vec<PanelEnd>,
    keyed: Vec<(f64, PanelEnd)>,
    coverage: Vec<Coverage>,
    stamp: Vec<u32>,
    heap: std::collections::BinaryHeap<Swap>,
}

impl PanelList {
    /// Stretch k runs from end k to end k+1 with the coverage after end k.
    fn piece(&self, k: usize) -> DVec2 {
        let v = self.coverage[k].transmittance();
        if v == 0.0 {
            DVec2::ZERO
        } else {
            (self.ends[k + 1].point - self.ends[k].point) * v
        }
    }

    fn recompute(&mut self) -> DVec2 {
        let mut st = Coverage::OUTSIDE;
        let mut ab = DVec2::ZERO;
        for k in 0..self.ends.len() {
            st = st.add(self.ends[k].delta);
            self.coverage[k] = st;
        }
        for k in 0..self.ends.len().saturating_sub(1) {
            ab += self.piece(k);
        }
        ab
    }

    /// The next θ ≥ `now` (before `end`) at which end k+1 passes below end k.
    fn schedule(&mut self, k: usize, now: f64, end: f64) {
        let d = self.ends[k + 1].point - self.ends[k].point;
        if let Some(theta) = next_swap(d, now, end) {
            self.stamp[k] = self.stamp[k].wrapping_add(1);
            self.heap.push(Swap {
                theta,
                k,
                stamp: self.stamp[k],
            });
        }
    }

    /// The panel's ends, sorted just after its start `a` (ties at a critical direction
    /// are broken the way they open up inside the panel).
    fn sort_panel(&mut self, frame: &Frame, events: &[Event], a: f64, b: f64) {
        self.ends.clear();
        // Entering the beam enters both S1''s and S2''s ranges.
        let beam = |s: i32| Coverage {
            block: -2 * s,
            density: 0.0,
        };
        self.ends.push(PanelEnd {
            point: frame.lo.1,
            delta: beam(1),
        });
        for e in events {
            self.ends.push(PanelEnd {
                point: e.point,
                delta: Coverage {
                    block: e.opaque,
                    density: e.density,
                },
            });
        }
        self.ends.push(PanelEnd {
            point: frame.hi.1,
            delta: beam(-1),
        });
        let t0 = a + 1e-9 * (b - a);
        let u0 = u(t0);
        self.keyed.clear();
        self.keyed
            .extend(self.ends.iter().map(|e| (e.point.dot(u0), *e)));
        self.keyed.sort_unstable_by(|x, y| {
            x.0.total_cmp(&y.0)
                .then(x.1.point.x.total_cmp(&y.1.point.x))
                .then(x.1.point.y.total_cmp(&y.1.point.y))
                .then(x.1.delta.block.cmp(&y.1.delta.block))
                .then(x.1.delta.density.total_cmp(&y.1.delta.density))
        });
        self.ends.clear();
        self.ends.extend(self.keyed.iter().map(|k| k.1));
    }

    fn integrate(
        &mut self,
        frame: &Frame,
        events: &[Event],
        a: f64,
        b: f64,
        stats: &mut PanelStats,
    ) -> f64 {
        self.sort_panel(frame, events, a, b);
        let n = self.ends.len();
        self.coverage.clear();
        self.coverage.resize(n, Coverage::OUTSIDE);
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
            total += sinusoid_integral(ab, now, sw.theta);
            now = sw.theta;
            // Stretches k-1, k, k+1 change; everything else stays.
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(n - 2);
            for j in lo..=hi {
                ab -= self.piece(j);
            }
            self.ends.swap(k, k + 1);
            let before = if k == 0 {
                Coverage::OUTSIDE
            } else {
                self.coverage[k - 1]
            };
            self.coverage[k] = before.add(self.ends[k].delta);
            for j in lo..=hi {
                ab += self.piece(j);
            }
            stats.swaps += 1;
            since += 1;
            if since == RECOMPUTE_EVERY {
                ab = self.recompute();
                since = 0;
            }
            self.stamp[k] = self.stamp[k].wrapping_add(1);
            if k > 0 {
                self.schedule(k - 1, now, b);
            }
            if k + 2 < n {
                self.schedule(k + 1, now, b);
            }
        }
        total + sinusoid_integral(ab, now, b)
    }
}

/// Does the panel sweep see a beam at θ? (For the test that the request's own beam
/// test, which the query uses, agrees.)
pub(super) fn frame_exists(prep: &Prepared, theta: f64) -> bool {
    Frame::new(prep, theta).is_some()
}
