//! The pieces of the sweep: every segment cut at its proper crossings with the others,
//! so that the order of pieces along a line changes only at their ends, and segments
//! lying on one another cut at each other's ends into stacks of identical pieces
//! (`coincide`).

use super::coincide::{candidate_pairs, carriers, Carrier};
use crate::geometry::{cross, DVec2, Segment};

/// One piece of a segment after splitting at crossings.
#[derive(Clone, Copy, Debug)]
pub(super) struct Piece {
    pub(super) a: DVec2,
    pub(super) b: DVec2,
    /// Surface index, or [`OCCLUDER`].
    pub(super) owner: u32,
    /// Transmittance: 0 for surfaces and opaque occluders.
    pub(super) t: f64,
    /// Pieces with the same `stack` lie on one another with the same two ends (either
    /// way round): a line meets them at one point, they block no line along them, and
    /// the sweep takes them as one (formats/scene.md, S-COINCIDE). A piece alone on its
    /// stretch has a stack of its own.
    pub(super) stack: u32,
}

/// The owner of a piece of an occluder: no surface.
pub(super) const OCCLUDER: u32 = u32::MAX;

/// Split every pair of properly crossing segments at their crossing (the same point
/// for both, so the pieces meet exactly). Touching at an end is not a crossing: the
/// order along the lines does not change there. Candidates come from a uniform grid.
/// Segments lying on one another are first cut into shared stretches (`coincide`),
/// which are split once for all their members, so the members' pieces stay identical.
pub(super) fn split_at_crossings(raw: &[(Segment, u32, f64)], scale: f64) -> Vec<Piece> {
    let carriers: Vec<Carrier> = carriers(raw, scale);
    let lines: Vec<(Segment, u32, f64)> = carriers.iter().map(|c| (c.seg, 0, 0.0)).collect();
    let n = lines.len();
    let mut cuts: Vec<Vec<(f64, DVec2)>> = vec![Vec::new(); n];
    for (i, j) in candidate_pairs(&lines, scale) {
        let (s, t) = (&lines[i as usize].0, &lines[j as usize].0);
        if let Some((ti, tj, p)) = proper_crossing(s, t) {
            cuts[i as usize].push((ti, p));
            cuts[j as usize].push((tj, p));
        }
    }
    let mut out = Vec::with_capacity(n + 2 * cuts.iter().map(Vec::len).sum::<usize>());
    let mut stack = 0u32;
    for (i, c) in carriers.iter().enumerate() {
        let s = c.seg;
        let cut = &mut cuts[i];
        cut.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut prev = s.a;
        let mut push = |a: DVec2, b: DVec2| {
            for &(m, reversed) in &c.members {
                let (_, owner, t) = raw[m as usize];
                let (a, b) = if reversed { (b, a) } else { (a, b) };
                out.push(Piece {
                    a,
                    b,
                    owner,
                    t,
                    stack,
                });
            }
            stack += 1;
        };
        for &(_, p) in cut.iter() {
            if p != prev && p != s.b {
                push(prev, p);
                prev = p;
            }
        }
        push(prev, s.b);
    }
    out
}

/// Parameters along both segments and the point of a proper crossing (interiors meet
/// at a single point), `None` otherwise.
fn proper_crossing(s: &Segment, t: &Segment) -> Option<(f64, f64, DVec2)> {
    let (d1, d2) = (s.b - s.a, t.b - t.a);
    let o1 = cross(d1, t.a - s.a);
    let o2 = cross(d1, t.b - s.a);
    let o3 = cross(d2, s.a - t.a);
    let o4 = cross(d2, s.b - t.a);
    if !((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0)) {
        return None;
    }
    if !((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0)) {
        return None;
    }
    let ti = o3 / (o3 - o4);
    let tj = o1 / (o1 - o2);
    let p = s.a + d1 * ti;
    Some((ti, tj, p))
}
