//! The exact directional density of a cluster at one θ (DESIGN.md §3).
//!
//! At a fixed θ, `D_C(r) = -ln τ_C(r)` in the cluster's frame `r = ρ - c·u(θ)` is
//! piecewise constant in `r`: it jumps only where a line passes through a segment's
//! end. A [`Profile`] stores it exactly as the sorted list of those jumps. Each segment
//! whose ρ-range `[r0, r1]` has positive length contributes a `+d` event at `r0` and a
//! `-d` event at `r1` (`d = -ln t`); a segment whose range has zero length at this θ is
//! parallel to the lines, meets a set of lines of measure zero, and is skipped; a fully
//! transparent segment (`t = 1`, `d = 0`) changes nothing and is skipped too.
//!
//! # The event encoding
//!
//! The task's event is `(r, opaque_delta: i32, log_delta: f64)`. Here it is 16 bytes
//! instead of 24 (the lists of a 10^6-segment bake are what dominates its memory
//! traffic): `q` is the density delta in fixed point, `round(d · 2^40)` with its sign,
//! and an opaque segment's delta is `±OPAQUE` (`i64::MAX`), so the opaque count is
//! recovered exactly from the sign of a sentinel.
//!
//! # Why fixed point
//!
//! The running sum of `±d` along a sweep is the density. In floating point a `+d`
//! followed, thousands of events later, by its `-d` does not cancel exactly, so an
//! empty stretch after a dense one would show a small residual density, and the sum
//! would depend on the merge order. Summing the integers `q` in an `i128` is exact: the
//! density over any piece is *exactly* the sum of the (quantised) densities of the
//! segments open there, whatever the order and however long the sweep. The
//! quantisation is at most `2^-41` per segment (about `5e-13`), far below the `f32`
//! the tables are stored in; `|q| <= 745 · 2^40 < 2^50` (a positive `t` has
//! `d <= 745`), so an `i128` cannot overflow for any number of segments.

use crate::geometry::DVec2;
use crate::scene::SceneSegment;

/// Fixed-point scale of densities: `q = round(d · SCALE)`.
pub const SCALE: f64 = (1u64 << 40) as f64;
/// The delta of an opaque segment's start (its end is `-OPAQUE`).
pub const OPAQUE: i64 = i64::MAX;

/// A jump of the density at `r`: see the module docs for the encoding of `q`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub r: f64,
    pub q: i64,
}

/// Quantised density of a transmittance `t` in `(0, 1)`, or `OPAQUE` for `t == 0`, or
/// 0 for `t == 1` (and for anything else that is not a valid transmittance: the bake
/// validates the scene first).
pub fn quantise(t: f64) -> i64 {
    if t == 0.0 {
        return OPAQUE;
    }
    if !(t > 0.0 && t < 1.0) {
        return 0;
    }
    let q = (-t.ln() * SCALE).round();
    // d <= 745 for any positive f64, so this never saturates; `as` saturates anyway.
    q as i64
}

/// The quantised density cap: what an opaque segment (or a denser one) counts for in
/// the filtered density.
pub fn quantise_cap(cap: f64) -> i64 {
    (cap * SCALE).round() as i64
}

/// The state of a sweep: exact counts of what covers the current piece.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cover {
    /// Opaque segments covering the piece.
    pub opaque: i64,
    /// Sum of the `q` of the semi-transparent segments covering it.
    pub q: i128,
    /// Same, each segment's `q` capped at the density cap (opaque ones are counted in
    /// `opaque` and weigh the cap each).
    pub q_capped: i128,
}

impl Cover {
    #[inline]
    pub fn apply(&mut self, q: i64, qcap: i64) {
        if q == OPAQUE {
            self.opaque += 1;
        } else if q == -OPAQUE {
            self.opaque -= 1;
        } else {
            self.q += q as i128;
            self.q_capped += q.clamp(-qcap, qcap) as i128;
        }
    }

    /// `τ = exp(-D)`, 0 under an opaque segment.
    #[inline]
    pub fn tau(&self) -> f64 {
        if self.opaque > 0 {
            0.0
        } else if self.q == 0 {
            1.0
        } else {
            (-(self.q as f64) / SCALE).exp()
        }
    }

    /// The capped density `D_cap`: every opaque segment weighs `cap`, every other one
    /// `min(d, cap)`.
    #[inline]
    pub fn capped_density(&self, qcap: i64) -> f64 {
        (self.opaque as i128 * qcap as i128 + self.q_capped) as f64 / SCALE
    }
}

/// Events of `segments` at the direction `u = u(θ)`, in the frame centred at `centre`,
/// sorted by `r`. Appends to `out` (cleared first).
pub fn leaf_events(segments: &[SceneSegment], centre: DVec2, u: DVec2, out: &mut Vec<Event>) {
    out.clear();
    for s in segments {
        let q = quantise(s.t);
        if q == 0 {
            continue;
        }
        let ra = (s.seg.a - centre).dot(u);
        let rb = (s.seg.b - centre).dot(u);
        if ra == rb {
            continue;
        }
        let (r0, r1) = if ra < rb { (ra, rb) } else { (rb, ra) };
        out.push(Event { r: r0, q });
        out.push(Event { r: r1, q: -q });
    }
    // Stable, so equal positions keep the segments' order: the list, hence every later
    // merge and sum, depends on nothing but the input.
    out.sort_by(|a, b| a.r.total_cmp(&b.r));
}

/// Merge the sorted lists `parts`, each shifted by its offset (a child's list moved
/// into its parent's frame: `r + (c_i - c)·u`), into `out` (cleared first). Ties go to
/// the earlier part, so the result is deterministic.
pub fn merge_shifted(parts: &[(&[Event], f64)], out: &mut Vec<Event>) {
    out.clear();
    out.reserve(parts.iter().map(|p| p.0.len()).sum());
    match parts {
        [] => {}
        [(a, sa)] => out.extend(a.iter().map(|e| Event {
            r: e.r + sa,
            q: e.q,
        })),
        [(a, sa), (b, sb)] => merge2(a, *sa, b, *sb, out),
        _ => {
            // Up to four children: scanning the heads is cheaper than a heap.
            let mut pos = vec![0usize; parts.len()];
            loop {
                let mut best: Option<(usize, f64)> = None;
                for (k, (list, shift)) in parts.iter().enumerate() {
                    if let Some(e) = list.get(pos[k]) {
                        let r = e.r + shift;
                        if best.is_none_or(|(_, br)| r < br) {
                            best = Some((k, r));
                        }
                    }
                }
                let Some((k, r)) = best else { break };
                out.push(Event {
                    r,
                    q: parts[k].0[pos[k]].q,
                });
                pos[k] += 1;
            }
        }
    }
}

fn merge2(a: &[Event], sa: f64, b: &[Event], sb: f64, out: &mut Vec<Event>) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let ra = a[i].r + sa;
        let rb = b[j].r + sb;
        if rb < ra {
            out.push(Event { r: rb, q: b[j].q });
            j += 1;
        } else {
            out.push(Event { r: ra, q: a[i].q });
            i += 1;
        }
    }
    out.extend(a[i..].iter().map(|e| Event {
        r: e.r + sa,
        q: e.q,
    }));
    out.extend(b[j..].iter().map(|e| Event {
        r: e.r + sb,
        q: e.q,
    }));
}

/// Call `piece(r0, r1, cover)` for every maximal piece `[r0, r1]` of `[lo, hi]` (with
/// `r0 < r1`) on which the density is constant. Events outside `[lo, hi]` are clamped
/// to it (rounding may move a shifted event a hair outside its box).
pub fn for_each_piece(
    events: &[Event],
    lo: f64,
    hi: f64,
    qcap: i64,
    mut piece: impl FnMut(f64, f64, &Cover),
) {
    let mut cover = Cover::default();
    let mut x = lo;
    let mut k = 0;
    while k < events.len() {
        let r = events[k].r.clamp(lo, hi);
        if r > x {
            piece(x, r, &cover);
            x = r;
        }
        // Apply every event at this position before the next piece.
        while k < events.len() && events[k].r.clamp(lo, hi) <= x {
            cover.apply(events[k].q, qcap);
            k += 1;
        }
    }
    if hi > x {
        piece(x, hi, &cover);
    }
}

/// The exact τ̄ and `R2 = sqrt(∫ (τ - τ̄)² dr)` over `|r| <= half` (`half > 0`).
/// `pieces` is scratch space.
pub fn tau_bar_and_r2(events: &[Event], half: f64, pieces: &mut Vec<(f64, f64)>) -> (f64, f64) {
    pieces.clear();
    for_each_piece(events, -half, half, 0, |a, b, c| {
        pieces.push((b - a, c.tau()))
    });
    // Two passes (mean, then squared deviations) rather than E[τ²] - τ̄², which loses
    // every digit when the cluster is nearly homogeneous, the case that matters.
    let (mut len, mut sum) = (0.0, 0.0);
    for &(l, t) in pieces.iter() {
        len += l;
        sum += l * t;
    }
    if !(len > 0.0) {
        return (1.0, 0.0);
    }
    let mean = (sum / len).clamp(0.0, 1.0);
    let var: f64 = pieces
        .iter()
        .map(|&(l, t)| l * (t - mean) * (t - mean))
        .sum();
    (mean, var.sqrt())
}

/// Boundary `j` of the `n` equal cells of `[-big_r, big_r]`. Exactly antisymmetric
/// (`edge(n - j) == -edge(j)`: `2j/n` is exact for a power of two `n`) so that the
/// θ + π reversal of a row is a plain reversal of its cells.
#[inline]
pub fn cell_edge(big_r: f64, j: usize, n: usize) -> f64 {
    big_r * ((2 * j) as f64 / n as f64 - 1.0)
}

/// Averages of the capped density over the `cells.len()` equal cells of
/// `[-big_r, big_r]` (`big_r > 0`), written to `cells`.
pub fn capped_cell_averages(events: &[Event], big_r: f64, qcap: i64, cells: &mut [f64]) {
    let n = cells.len();
    cells.fill(0.0);
    if n == 0 {
        return;
    }
    let mut ci = 0usize;
    let mut ci_end = cell_edge(big_r, 1, n);
    for_each_piece(events, -big_r, big_r, qcap, |a, b, c| {
        let dens = c.capped_density(qcap);
        // Pieces come in order, so the cell cursor only moves forward.
        while ci + 1 < n && a >= ci_end {
            ci += 1;
            ci_end = cell_edge(big_r, ci + 1, n);
        }
        if dens == 0.0 {
            return;
        }
        let mut x = a;
        loop {
            let end = if ci + 1 < n { ci_end.min(b) } else { b };
            cells[ci] += dens * (end - x);
            if end >= b || ci + 1 >= n {
                break;
            }
            x = end;
            ci += 1;
            ci_end = cell_edge(big_r, ci + 1, n);
        }
    });
    let h = 2.0 * big_r / n as f64;
    for v in cells.iter_mut() {
        *v /= h;
    }
}

/// `R2` of a row that is constant on the equal cells of `[-big_r, big_r]` (values
/// `tau[j]`), over `|r| <= half`, partial cells weighted by their overlap.
pub fn row_r2(tau: &[f64], big_r: f64, half: f64) -> f64 {
    let n = tau.len();
    if !(half > 0.0) || n == 0 {
        return 0.0;
    }
    let overlap = |j: usize| {
        let a = cell_edge(big_r, j, n).max(-half);
        let b = cell_edge(big_r, j + 1, n).min(half);
        (b - a).max(0.0)
    };
    let (mut len, mut sum) = (0.0, 0.0);
    for (j, &t) in tau.iter().enumerate() {
        let l = overlap(j);
        len += l;
        sum += l * t;
    }
    if !(len > 0.0) {
        return 0.0;
    }
    let mean = sum / len;
    let var: f64 = tau
        .iter()
        .enumerate()
        .map(|(j, &t)| overlap(j) * (t - mean) * (t - mean))
        .sum();
    var.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{u, Segment};
    use crate::rng::Rng;

    fn seg(x0: f64, y0: f64, x1: f64, y1: f64, t: f64) -> SceneSegment {
        SceneSegment {
            seg: Segment::from_coords(x0, y0, x1, y1),
            t,
        }
    }

    fn random_segments(rng: &mut Rng, n: usize) -> Vec<SceneSegment> {
        (0..n)
            .map(|i| {
                let (x, y) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                let a = rng.range(0.0, 6.3);
                let l = rng.range(0.01, 0.4);
                let t = if i % 3 == 0 { 0.0 } else { rng.range(0.0, 1.0) };
                seg(x, y, x + l * a.cos(), y + l * a.sin(), t)
            })
            .collect()
    }

    /// Density at `r` straight from the segments, in f64 (the reference the sweep's
    /// exact sums must agree with).
    fn direct_tau(segs: &[SceneSegment], c: DVec2, th: f64, r: f64) -> f64 {
        let uu = u(th);
        let mut tau = 1.0;
        for s in segs {
            let (ra, rb) = ((s.seg.a - c).dot(uu), (s.seg.b - c).dot(uu));
            if r > ra.min(rb) && r < ra.max(rb) {
                tau *= s.t;
            }
        }
        tau
    }

    #[test]
    fn sweep_matches_the_direct_product() {
        let mut rng = Rng::new(5);
        let segs = random_segments(&mut rng, 400);
        let c = DVec2::new(0.1, -0.05);
        let mut ev = Vec::new();
        for i in 0..16 {
            let th = i as f64 * std::f64::consts::PI / 16.0;
            leaf_events(&segs, c, u(th), &mut ev);
            assert!(ev.windows(2).all(|w| w[0].r <= w[1].r));
            let mut worst: f64 = 0.0;
            let mut pieces = 0;
            for_each_piece(&ev, -2.0, 2.0, 0, |a, b, cov| {
                pieces += 1;
                let want = direct_tau(&segs, c, th, 0.5 * (a + b));
                worst = worst.max((cov.tau() - want).abs() / want.max(1e-300));
            });
            assert!(pieces > 100);
            assert!(worst < 1e-9, "θ {th}: relative error {worst}");
        }
    }

    #[test]
    fn density_returns_exactly_to_zero() {
        // Thousands of overlapping semi-transparent segments, then a gap: the gap's
        // density must be exactly 0, not a rounding residue.
        let mut rng = Rng::new(9);
        let mut segs: Vec<SceneSegment> = (0..3000)
            .map(|_| {
                let x = rng.range(-1.0, 0.0);
                seg(x, 0.0, x + rng.range(0.0, 0.9), 1.0, rng.range(1e-6, 1.0))
            })
            .collect();
        segs.push(seg(1.5, 0.0, 2.0, 0.0, 0.5));
        let mut ev = Vec::new();
        leaf_events(&segs, DVec2::ZERO, u(0.0), &mut ev);
        let mut gap = None;
        for_each_piece(&ev, -2.0, 3.0, 0, |a, b, c| {
            if a <= 1.2 && b >= 1.2 {
                gap = Some(*c);
            }
        });
        let gap = gap.expect("a piece inside the gap");
        assert_eq!(gap, Cover::default());
        assert_eq!(gap.tau(), 1.0);
    }

    #[test]
    fn merging_shifted_children_equals_the_parent_built_directly() {
        let mut rng = Rng::new(21);
        let segs = random_segments(&mut rng, 300);
        let th = 0.7;
        let uu = u(th);
        let centres = [
            DVec2::new(0.3, 0.1),
            DVec2::new(-0.4, 0.2),
            DVec2::new(0.0, -0.6),
        ];
        let parent_c = DVec2::new(0.05, -0.02);
        let chunks: Vec<&[SceneSegment]> = segs.chunks(100).collect();
        let lists: Vec<Vec<Event>> = chunks
            .iter()
            .zip(&centres)
            .map(|(s, &c)| {
                let mut v = Vec::new();
                leaf_events(s, c, uu, &mut v);
                v
            })
            .collect();
        let parts: Vec<(&[Event], f64)> = lists
            .iter()
            .zip(&centres)
            .map(|(l, &c)| (l.as_slice(), (c - parent_c).dot(uu)))
            .collect();
        let mut merged = Vec::new();
        merge_shifted(&parts, &mut merged);
        let mut direct = Vec::new();
        leaf_events(&segs, parent_c, uu, &mut direct);
        assert_eq!(merged.len(), direct.len());
        assert!(merged.windows(2).all(|w| w[0].r <= w[1].r));
        let (mut pieces, mut s) = (Vec::new(), Vec::new());
        let a = tau_bar_and_r2(&merged, 1.6, &mut pieces);
        let b = tau_bar_and_r2(&direct, 1.6, &mut s);
        assert!(
            (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12,
            "{a:?} vs {b:?}"
        );
        // Two-way merge path.
        merge_shifted(&parts[..2], &mut merged);
        assert_eq!(merged.len(), lists[0].len() + lists[1].len());
        assert!(merged.windows(2).all(|w| w[0].r <= w[1].r));
    }

    #[test]
    fn tau_bar_and_r2_by_hand() {
        // One opaque segment covering [0, 1] of a box spanning [-1, 1]: τ̄ = 1/2,
        // R2² = 2 · (1/2)² = 1/2.
        let segs = [seg(0.0, 0.0, 1.0, 0.0, 0.0)];
        let mut ev = Vec::new();
        leaf_events(&segs, DVec2::ZERO, u(0.0), &mut ev);
        let (tb, r2) = tau_bar_and_r2(&ev, 1.0, &mut Vec::new());
        assert!((tb - 0.5).abs() < 1e-15);
        assert!((r2 - 0.5f64.sqrt()).abs() < 1e-15);
        // A segment parallel to the lines is skipped; t = 1 is skipped.
        leaf_events(
            &[seg(0.0, 0.0, 0.0, 1.0, 0.0), seg(0.0, 0.0, 1.0, 0.0, 1.0)],
            DVec2::ZERO,
            u(0.0),
            &mut ev,
        );
        assert!(ev.is_empty());
    }

    #[test]
    fn capped_cell_averages_by_hand() {
        // t = 0.5 on [-1, 0.5] and opaque on [0, 1], over [-1, 1] in 4 cells, cap 3.
        let d = std::f64::consts::LN_2;
        let segs = [seg(-1.0, 0.0, 0.5, 0.0, 0.5), seg(0.0, 5.0, 1.0, 5.0, 0.0)];
        let mut ev = Vec::new();
        leaf_events(&segs, DVec2::ZERO, u(0.0), &mut ev);
        let mut cells = [0.0; 4];
        capped_cell_averages(&ev, 1.0, quantise_cap(3.0), &mut cells);
        let want = [d, d, d + 3.0, 3.0];
        for (a, b) in cells.iter().zip(&want) {
            assert!((a - b).abs() < 1e-11, "{cells:?} vs {want:?}");
        }
        // A denser-than-cap transparent segment counts as the cap.
        leaf_events(
            &[seg(-1.0, 0.0, 1.0, 0.0, 1e-9)],
            DVec2::ZERO,
            u(0.0),
            &mut ev,
        );
        capped_cell_averages(&ev, 1.0, quantise_cap(3.0), &mut cells);
        assert!(cells.iter().all(|&c| (c - 3.0).abs() < 1e-11), "{cells:?}");
    }

    #[test]
    fn row_r2_weights_partial_cells() {
        // Cells of [-2, 2]: [-2,-1] [-1,0] [0,1] [1,2] with τ 9, 0, 1, 9; over |r| <= 0.5
        // only halves of the middle cells count: mean 1/2, R2² = 1 · (1/2)² = 1/4.
        let r2 = row_r2(&[9.0, 0.0, 1.0, 9.0], 2.0, 0.5);
        assert!((r2 - 0.5).abs() < 1e-15, "{r2}");
        assert_eq!(row_r2(&[0.0, 1.0], 1.0, 0.0), 0.0);
    }
}
