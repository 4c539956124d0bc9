//! Segments that lie on one another: a two-sided plate's two faces, a surface's
//! reversed twin, an occluder lying on a surface, collinear segments that overlap
//! (formats/scene.md, S-COINCIDE).
//!
//! A line meets a stack of coincident segments at one point, so which of them is
//! "first" along the line is not a matter of geometry but of definition. The sweep
//! needs the members of a stack to enter and leave together, so the segments of each
//! collinear overlapping group are cut at one another's ends into *carriers*: stretches
//! of the common line with identical ends, each covered by a list of members. The sweep
//! then treats a carrier's members as one stack (`sweeper::emit`).
//!
//! Both this search and the cutting of pieces at their crossings (`pieces.rs`) start
//! from [`candidate_pairs`]: the pairs of segments that share a cell of a grid.

use crate::geometry::tolerance::COINCIDE_SLACK;
use crate::geometry::{Aabb, DVec2, Segment};

/// A stretch of a line and the input segments that cover it.
#[derive(Clone, Debug)]
pub(super) struct Carrier {
    /// The stretch, oriented like its group's first member.
    pub(super) seg: Segment,
    /// `(index into the input, runs the other way)`: each member's piece of this
    /// stretch is `seg` or `seg` reversed, which keeps the member's front.
    pub(super) members: Vec<(u32, bool)>,
}

/// The carriers of `raw`: one per segment that overlaps no other, with the segment's
/// own ends (so that such scenes are swept exactly as before), and the elementary
/// stretches of every group of segments lying on one another ([`Segment::lies_on`], the
/// rule every path shares), in the order of each group's first member. Ends of a group
/// closer along the line than the tolerance of its longest member are merged (to the
/// first).
pub(super) fn carriers(raw: &[(Segment, u32, f64)], scale: f64) -> Vec<Carrier> {
    let n = raw.len();
    let mut root: Vec<u32> = (0..n as u32).collect();
    let mut any = false;
    for (i, j) in candidate_pairs(raw, scale) {
        if raw[i as usize].0.lies_on(&raw[j as usize].0) {
            union(&mut root, i, j);
            any = true;
        }
    }
    let plain = |i: usize| Carrier {
        seg: raw[i].0,
        members: vec![(i as u32, false)],
    };
    if !any {
        return (0..n).map(plain).collect();
    }
    let mut groups: Vec<Vec<u32>> = vec![Vec::new(); n];
    for i in 0..n as u32 {
        let r = find(&mut root, i);
        groups[r as usize].push(i);
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let r = find(&mut root, i as u32) as usize;
        if groups[r].first() != Some(&(i as u32)) {
            continue; // emitted with its group's first member
        }
        if groups[r].len() == 1 {
            out.push(plain(i));
        } else {
            let longest = groups[r]
                .iter()
                .map(|&m| raw[m as usize].0.length())
                .fold(0.0, f64::max);
            stretches(raw, &groups[r], COINCIDE_SLACK * longest, &mut out);
        }
    }
    out
}

/// Cut the members of one group at every end of every member (ends within `tol` along
/// the line merged), and push the stretches covered by at least one member.
fn stretches(raw: &[(Segment, u32, f64)], group: &[u32], tol: f64, out: &mut Vec<Carrier>) {
    let first = raw[group[0] as usize].0;
    let o = first.a;
    let d = (first.b - first.a).normalize();
    let at = |p: DVec2| (p - o).dot(d);
    // (position along the line, member slot, which end)
    let mut ends: Vec<(f64, usize, usize)> = Vec::with_capacity(2 * group.len());
    for (slot, &m) in group.iter().enumerate() {
        let s = raw[m as usize].0;
        ends.push((at(s.a), slot, 0));
        ends.push((at(s.b), slot, 1));
    }
    ends.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    // The merged ends (their first point stands for all) and, per member end, its rank.
    let mut points: Vec<(f64, DVec2)> = Vec::new();
    let mut rank = vec![[0usize; 2]; group.len()];
    for &(x, slot, end) in &ends {
        if points.last().is_none_or(|&(px, _)| x - px > tol) {
            let s = raw[group[slot] as usize].0;
            points.push((x, if end == 0 { s.a } else { s.b }));
        }
        rank[slot][end] = points.len() - 1;
    }
    for k in 0..points.len().saturating_sub(1) {
        let members: Vec<(u32, bool)> = group
            .iter()
            .zip(&rank)
            .filter(|(_, r)| r[0].min(r[1]) <= k && k < r[0].max(r[1]))
            .map(|(&m, r)| (m, r[1] < r[0]))
            .collect();
        if !members.is_empty() {
            out.push(Carrier {
                seg: Segment::new(points[k].1, points[k + 1].1),
                members,
            });
        }
    }
}

fn find(root: &mut [u32], mut i: u32) -> u32 {
    while root[i as usize] != i {
        let up = root[root[i as usize] as usize];
        root[i as usize] = up;
        i = up;
    }
    i
}

/// Join the groups of `i` and `j` under the smaller root, so that a group's root is
/// its first member.
fn union(root: &mut [u32], i: u32, j: u32) {
    let (a, b) = (find(root, i), find(root, j));
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    root[hi as usize] = lo;
}

/// Side of the candidate grid at most (cells per axis): about √n cells per axis
/// below it.
const MAX_GRID: usize = 2048;
/// Smallest cell side, relative to the scene's size: a scene of parallel segments has
/// no extent across them, and a cell of zero size would put every point in one bin.
const MIN_CELL: f64 = 1e-9;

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
