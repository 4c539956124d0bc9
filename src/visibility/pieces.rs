//! Occluders cut into pieces with fixed ends (docs/design.md §2.3).
//!
//! An occluder is cut where its supporting line crosses the lines of S1 and S2. On a line
//! that meets S1' and S2', the points strictly between the two hits are exactly the
//! points of that line in front of both supporting lines (S2' lies in front of S1's line
//! and S1' in front of S2's), so a piece blocks wherever it is hit if its midpoint is in
//! front of both lines, and never otherwise. Every ρ-interval end is then the ρ of a
//! *fixed point* (a piece end or an end of S1', S2'), `ρ = q·u(θ)`, for every θ.

use super::request::{beam_ends, directions_of_four_ends, Prepared};
use crate::geometry::{u, DVec2, Segment};
use crate::scene::SceneSegment;
use std::f64::consts::PI;

/// An occluder lying on the line of S1 or S2 up to this multiple of the coordinates'
/// scale meets each line of the beam once, at its hit point, never strictly between:
/// it is dropped. Tighter than [`crate::geometry::tolerance::REL_SLACK`], because
/// dropping an occluder that does block would be wrong, not just conservative.
const ON_LINE_SLACK: f64 = 1e-13;

/// An occluder ready for the kinetic sweep, in local coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Blocker {
    /// First end, in local coordinates.
    pub(crate) p: DVec2,
    /// Second end, in local coordinates.
    pub(crate) q: DVec2,
    /// Density `-ln t`; `f64::INFINITY` for an opaque segment.
    pub(crate) density: f64,
    /// Where the occluder's line meets the line of S1 (`None` if parallel): the ρ of
    /// the line through it is where the occluder's hit point crosses S1's (`x2`: S2's).
    pub(crate) x1: Option<DVec2>,
    /// Where the occluder's line meets the line of S2 (`None` if parallel).
    pub(crate) x2: Option<DVec2>,
}

impl Blocker {
    /// `None` when the segment can never block this request: it is S1 or S2, it is
    /// fully transparent, it lies on the line of S1 or S2 (a line meets that line once,
    /// at its hit point, which is not strictly between), or it misses the hull.
    pub(crate) fn new(prep: &Prepared, s: &SceneSegment) -> Option<Blocker> {
        if s.t >= 1.0 || prep.is_query_segment(&s.seg) || !prep.hull_touches(&s.seg) {
            return None;
        }
        let p = s.seg.a - prep.origin;
        let q = s.seg.b - prep.origin;
        let seg = Segment::new(p, q);
        // Against the lines of the whole S1 and S2, as given, not of S1' and S2': a
        // clipped end is rounded, and on a short S1' (a sliver facing S2 near its
        // line) that turns the line's direction by ε over |S1'|, enough to lift an
        // occluder the request lies on (a module's plate behind one of its cells) by
        // more than the slack, where it then covered S1' and blocked nearly
        // everything.
        let scale = seg
            .length()
            .max(prep.s1.length())
            .max(prep.s2.length())
            .max(p.abs().max_element())
            .max(q.abs().max_element());
        let on_line = |l: &Segment| {
            l.side(s.seg.a).abs() <= ON_LINE_SLACK * scale
                && l.side(s.seg.b).abs() <= ON_LINE_SLACK * scale
        };
        if on_line(&prep.world_s1) || on_line(&prep.world_s2) {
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

/// An approximated cluster: its box (local coordinates) and its τ̄ table.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CutBox<'a> {
    /// Lower-left corner, local coordinates.
    pub(crate) min: DVec2,
    /// Upper-right corner, local coordinates.
    pub(crate) max: DVec2,
    /// τ̄ at θ_i = iπ/n, i in 0..n (period π).
    pub(crate) tau_bar: &'a [f32],
    /// Use the nearest sample instead of interpolating (the kinetic sweep's
    /// convention, so that samples of a cut it integrated describe the same cut).
    pub(crate) nearest: bool,
}

impl CutBox<'_> {
    /// The corners with the least and the greatest ρ on the lines of normal `uu`
    /// (θ in [0, π], so `uu.y >= 0`; which ones changes at π/2).
    pub(crate) fn extreme_corners(&self, uu: DVec2) -> (DVec2, DVec2) {
        if uu.x >= 0.0 {
            (self.min, self.max)
        } else {
            (
                DVec2::new(self.max.x, self.min.y),
                DVec2::new(self.min.x, self.max.y),
            )
        }
    }

    /// τ̄ at θ: the nearest sample, or linear between samples so that the integrand
    /// stays continuous.
    pub(crate) fn tau_at(&self, theta: f64) -> f64 {
        let n = self.tau_bar.len();
        if self.nearest {
            let i = ((theta.rem_euclid(PI) / (PI / n as f64)).round() as usize) % n;
            return (self.tau_bar[i] as f64).clamp(0.0, 1.0);
        }
        let x = theta.rem_euclid(PI) / PI * n as f64;
        let f = x.floor();
        let i = (f as usize) % n;
        let j = (i + 1) % n;
        let w = x - f;
        ((1.0 - w) * self.tau_bar[i] as f64 + w * self.tau_bar[j] as f64).clamp(0.0, 1.0)
    }
}

/// One blocking piece: its two ends (indices into [`RequestPieces::points`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Piece {
    pub(super) start: u32,
    pub(super) end: u32,
    /// `-ln t`; infinite for opaque.
    pub(super) density: f64,
}

/// The fixed geometry of one request: S1', S2' and the blocking pieces of its exact
/// occluders, in the request's local frame.
#[derive(Clone, Debug)]
pub(crate) struct RequestPieces {
    /// Points 0..4 are S1'.a, S1'.b, S2'.a, S2'.b; the rest are piece ends.
    pub(super) points: Vec<DVec2>,
    pub(super) pieces: Vec<Piece>,
    /// Pieces of blocker i are `first_piece[i]..first_piece[i + 1]`.
    first_piece: Vec<u32>,
}

impl RequestPieces {
    /// The blocking pieces of `blockers` for the request `prep`.
    pub(crate) fn new(prep: &Prepared, blockers: &[Blocker]) -> RequestPieces {
        let mut out = RequestPieces {
            points: prep.hull().to_vec(),
            pieces: Vec::with_capacity(blockers.len()),
            first_piece: Vec::with_capacity(blockers.len() + 1),
        };
        for b in blockers {
            out.first_piece.push(out.pieces.len() as u32);
            out.push_pieces_of(prep, b);
        }
        out.first_piece.push(out.pieces.len() as u32);
        out
    }

    /// Cut `b` at the lines of S1 and S2 and keep the parts in front of both; two
    /// adjacent blocking parts share their common end.
    fn push_pieces_of(&mut self, prep: &Prepared, b: &Blocker) {
        let d = b.q - b.p;
        let dd = d.length_squared();
        if !(dd > 0.0) {
            return;
        }
        let mut cuts: [(f64, DVec2); 4] = [(0.0, b.p), (1.0, b.q), (2.0, b.q), (2.0, b.q)];
        let mut n = 1;
        for x in [b.x1, b.x2].into_iter().flatten() {
            let t = (x - b.p).dot(d) / dd;
            if t > 0.0 && t < 1.0 {
                n += 1;
                cuts[n] = cuts[n - 1];
                cuts[n - 1] = (t, x);
            }
        }
        let cuts = &mut cuts[..=n];
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut prev: Option<u32> = None;
        for w in 0..n {
            let (s, e) = (cuts[w].1, cuts[w + 1].1);
            if s == e {
                continue;
            }
            let mid = 0.5 * (s + e);
            let blocks = prep.s1.side(mid) > 0.0 && prep.s2.side(mid) > 0.0;
            if !blocks {
                prev = None;
                continue;
            }
            let start = match prev {
                Some(i) => i,
                None => {
                    self.points.push(s);
                    (self.points.len() - 1) as u32
                }
            };
            self.points.push(e);
            let end = (self.points.len() - 1) as u32;
            self.pieces.push(Piece {
                start,
                end,
                density: b.density,
            });
            prev = Some(end);
        }
    }

    /// The pieces of blockers `range` (in the order given to [`RequestPieces::new`]).
    pub(crate) fn pieces_of(&self, range: std::ops::Range<usize>) -> std::ops::Range<u32> {
        self.first_piece[range.start]..self.first_piece[range.end]
    }

    /// The ends of `pieces` (every piece when `None`) and the four corners of each box:
    /// what a kinetic sweep of that cut sorts (the cost model counts their swaps).
    pub(crate) fn end_points(&self, pieces: Option<&[u32]>, boxes: &[CutBox]) -> Vec<DVec2> {
        let mut out = Vec::new();
        let mut push = |pc: &Piece| {
            out.push(self.points[pc.start as usize]);
            out.push(self.points[pc.end as usize]);
        };
        match pieces {
            Some(ids) => ids.iter().for_each(|&k| push(&self.pieces[k as usize])),
            None => self.pieces.iter().for_each(&mut push),
        }
        for b in boxes {
            out.extend([
                b.min,
                DVec2::new(b.max.x, b.min.y),
                b.max,
                DVec2::new(b.min.x, b.max.y),
            ]);
        }
        out
    }

    /// The opaque pieces, as their two ends.
    pub(crate) fn opaque_pieces(&self) -> Vec<(DVec2, DVec2)> {
        self.pieces
            .iter()
            .filter(|pc| pc.density == f64::INFINITY)
            .map(|pc| (self.points[pc.start as usize], self.points[pc.end as usize]))
            .collect()
    }

    /// S1'.a, S1'.b, S2'.a, S2'.b, for the cost model.
    pub(crate) fn hull_points(&self) -> [DVec2; 4] {
        self.request_ends()
    }

    /// Number of blocking pieces.
    #[cfg(test)]
    pub(crate) fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// S1'.a, S1'.b, S2'.a, S2'.b.
    pub(super) fn request_ends(&self) -> [DVec2; 4] {
        [
            self.points[0],
            self.points[1],
            self.points[2],
            self.points[3],
        ]
    }

    /// The directions where the beam is not empty, as disjoint panels of [0, π].
    pub(crate) fn beam_panels(&self) -> Vec<(f64, f64)> {
        let mut b = directions_of_four_ends(&self.request_ends());
        b.push(0.5 * PI);
        b.retain(|t| (0.0..=PI).contains(t));
        b.sort_by(|x, y| x.total_cmp(y));
        b.dedup();
        let mut out: Vec<(f64, f64)> = Vec::new();
        for w in b.windows(2) {
            if w[1] > w[0] && self.beam(u(0.5 * (w[0] + w[1]))).is_some() {
                match out.last_mut() {
                    Some(last) if last.1 == w[0] => last.1 = w[1],
                    _ => out.push((w[0], w[1])),
                }
            }
        }
        out
    }

    /// The beam at θ: its ends (ρ, point index), or `None` when empty.
    pub(super) fn beam(&self, uu: DVec2) -> Option<((f64, u32), (f64, u32))> {
        beam_ends(&self.request_ends(), uu)
    }

    /// Does the box lie between S1' and S2' on the line (ρ, θ)? (It does not meet
    /// S1' or S2', so on each line it is wholly between or wholly outside.)
    pub(super) fn box_between(&self, bx: &CutBox, uu: DVec2, rho: f64) -> bool {
        let vv = DVec2::new(-uu.y, uu.x);
        let p0 = uu * rho;
        let (mut s0, mut s1) = (f64::NEG_INFINITY, f64::INFINITY);
        for (o, d, lo, hi) in [
            (p0.x, vv.x, bx.min.x, bx.max.x),
            (p0.y, vv.y, bx.min.y, bx.max.y),
        ] {
            if d == 0.0 {
                if o < lo || o > hi {
                    return false;
                }
                continue;
            }
            let (a, b) = ((lo - o) / d, (hi - o) / d);
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
        }
        if !(s1 >= s0) {
            return false;
        }
        let c = p0 + vv * (0.5 * (s0 + s1));
        let [a1, b1, a2, b2] = self.request_ends();
        let side = |a: DVec2, b: DVec2, p: DVec2| crate::geometry::cross(b - a, p - a);
        side(a1, b1, c) > 0.0 && side(a2, b2, c) > 0.0
    }
}
