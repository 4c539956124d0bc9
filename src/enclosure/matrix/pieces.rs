//! The pieces of the sweep: every segment cut at its proper crossings with the others,
//! so that the order of pieces along a line changes only at their ends, and segments
//! lying on one another cut at each other's ends into stacks of identical pieces
//! (`coincide`).

use super::coincide::{carriers, Carrier};
use crate::geometry::{cross, Aabb, DVec2, Segment};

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

/// Side of the candidate grid at most (cells per axis): about √n cells per axis
/// below it.
const MAX_GRID: usize = 2048;
/// Smallest cell side, relative to the scene's size: a scene of parallel segments has
/// no extent across them, and a cell of zero size would put every point in one bin.
const MIN_CELL: f64 = 1e-9;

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

/// Pairs of segments that share a cell of a uniform grid, sorted and without repeats:
/// every crossing pair is among them.
pub(super) fn candidate_pairs(raw: &[(Segment, u32, f64)], scale: f64) -> Vec<(u32, u32)> {
    let n = raw.len();
    let (lo, hi) = raw.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), (s, _, _)| (lo.min(s.a).min(s.b), hi.max(s.a).max(s.b)),
    );
    let g = ((n as f64).sqrt().ceil() as usize).clamp(1, MAX_GRID);
    let size = ((hi - lo) / g as f64).max(DVec2::splat(scale * MIN_CELL));
    let cell = |p: DVec2| {
        let c = ((p - lo) / size).floor();
        (
            (c.x.max(0.0) as usize).min(g - 1),
            (c.y.max(0.0) as usize).min(g - 1),
        )
    };
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); g * g];
    for (i, (s, _, _)) in raw.iter().enumerate() {
        let (x0, y0) = cell(s.a.min(s.b));
        let (x1, y1) = cell(s.a.max(s.b));
        for y in y0..=y1 {
            for x in x0..=x1 {
                // Padded: `lo + g · size` can round below the largest coordinate, and
                // a segment along the scene's top or right edge would fall out of every
                // cell (and miss the segments lying on it, `coincide`).
                let bmin = lo + size * DVec2::new(x as f64, y as f64);
                let pad = DVec2::splat(scale * MIN_CELL);
                let cb = Aabb {
                    min: bmin - pad,
                    max: bmin + size + pad,
                };
                if cb.intersects_segment(s) {
                    bins[y * g + x].push(i as u32);
                }
            }
        }
    }
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for b in &bins {
        for x in 0..b.len() {
            for y in x + 1..b.len() {
                pairs.push((b[x], b[y]));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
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
