//! The sweep's static geometry: the distinct end points of the pieces (shared corners
//! are one point, so that a closed polygon's walls meet at one end of the ρ-order), the
//! pieces incident to each, and the classes of pieces that lie on one another.

use super::super::pieces::{Piece, OCCLUDER};
use crate::geometry::DVec2;

/// No coincident partner: the piece is alone on its stretch of line.
pub(super) const ALONE: u32 = u32::MAX;

/// What a flush reads of a piece, in one record: its start and direction, owner,
/// transmittance and coincidence class (the pieces, ends and points arrays apart cost
/// a cache miss each).
#[derive(Clone, Copy, Debug)]
pub(super) struct Crossed {
    pub(super) a: DVec2,
    pub(super) b: DVec2,
    pub(super) d: DVec2,
    pub(super) t: f64,
    pub(super) owner: u32,
    pub(super) class: u32,
}

/// Points, incidences and coincidence classes of the pieces.
pub(in crate::enclosure::matrix) struct Geometry {
    /// Distinct end points, sorted by (x, y) so that their numbering is deterministic.
    pub(in crate::enclosure::matrix) points: Vec<DVec2>,
    /// The two end points of each piece.
    pub(super) ends: Vec<[u32; 2]>,
    /// Pieces incident to point p: `incident[first[p]..first[p + 1]]`.
    first: Vec<u32>,
    incident: Vec<u32>,
    /// For each piece, the class of the pieces overlapping it on one line (a two-sided
    /// plate's faces, an occluder lying on a surface), or [`ALONE`].
    pub(super) class: Vec<u32>,
    /// Per piece, what a flush reads.
    pub(super) crossed: Vec<Crossed>,
    /// Per point, whether a surface's piece ends there.
    pub(super) surface_end: Vec<bool>,
    /// Number of surfaces K.
    pub(super) k: usize,
}

impl Geometry {
    /// The geometry of `pieces` (from `split_at_crossings`), `k` surfaces.
    pub(in crate::enclosure::matrix) fn new(pieces: &[Piece], k: usize) -> Self {
        let mut corners: Vec<(DVec2, u32)> = Vec::with_capacity(2 * pieces.len());
        for (i, p) in pieces.iter().enumerate() {
            corners.push((p.a, 2 * i as u32));
            corners.push((p.b, 2 * i as u32 + 1));
        }
        corners.sort_by(|x, y| {
            (x.0.x.total_cmp(&y.0.x))
                .then(x.0.y.total_cmp(&y.0.y))
                .then(x.1.cmp(&y.1))
        });
        let mut points = Vec::new();
        let mut ends = vec![[0u32; 2]; pieces.len()];
        for (i, &(pt, code)) in corners.iter().enumerate() {
            if i == 0 || pt != corners[i - 1].0 {
                points.push(pt);
            }
            ends[(code >> 1) as usize][(code & 1) as usize] = (points.len() - 1) as u32;
        }
        let mut first = vec![0u32; points.len() + 1];
        for e in &ends {
            first[e[0] as usize + 1] += 1;
            first[e[1] as usize + 1] += 1;
        }
        for p in 0..points.len() {
            first[p + 1] += first[p];
        }
        let mut fill = first.clone();
        let mut incident = vec![0u32; 2 * pieces.len()];
        for (i, e) in ends.iter().enumerate() {
            for &p in e {
                incident[fill[p as usize] as usize] = i as u32;
                fill[p as usize] += 1;
            }
        }
        let class = coincidence_classes(pieces);
        let crossed = pieces
            .iter()
            .zip(&class)
            .map(|(p, &class)| Crossed {
                a: p.a,
                b: p.b,
                d: p.b - p.a,
                t: p.t,
                owner: p.owner,
                class,
            })
            .collect();
        let mut surface_end = vec![false; points.len()];
        for (p, e) in pieces.iter().zip(&ends) {
            if p.owner != OCCLUDER {
                surface_end[e[0] as usize] = true;
                surface_end[e[1] as usize] = true;
            }
        }
        Geometry {
            surface_end,
            points,
            ends,
            first,
            incident,
            class,
            crossed,
            k,
        }
    }

    /// The pieces with an end at point p.
    #[inline]
    pub(super) fn incident(&self, p: u32) -> &[u32] {
        &self.incident[self.first[p as usize] as usize..self.first[p as usize + 1] as usize]
    }

    /// The end of piece c that is not p.
    #[inline]
    pub(super) fn other(&self, c: u32, p: u32) -> u32 {
        let e = self.ends[c as usize];
        if e[0] == p {
            e[1]
        } else {
            e[0]
        }
    }
}

/// The class of each piece: its stack ([`Piece::stack`], the pieces lying on one
/// another with the same two ends), or [`ALONE`] for a piece alone on its stretch.
fn coincidence_classes(pieces: &[Piece]) -> Vec<u32> {
    let stacks = pieces
        .iter()
        .map(|p| p.stack as usize + 1)
        .max()
        .unwrap_or(0);
    let mut members = vec![0u32; stacks];
    for p in pieces {
        members[p.stack as usize] += 1;
    }
    pieces
        .iter()
        .map(|p| {
            if members[p.stack as usize] > 1 {
                p.stack
            } else {
                ALONE
            }
        })
        .collect()
}
