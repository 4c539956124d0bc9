//! The exact directional density of a cluster at one θ (docs/design.md §3).
//!
//! At a fixed θ, `D_C(r) = -ln τ_C(r)` in the cluster's frame `r = ρ - c·u(θ)` is
//! piecewise constant in `r`: it jumps only where a line passes through a segment's
//! end. It is stored exactly as the sorted list of those jumps ([`Event`]s). Each segment
//! whose ρ-range `[r0, r1]` has positive length contributes a `+d` event at `r0` and a
//! `-d` event at `r1` (`d = -ln t`); a segment whose range has zero length at this θ is
//! parallel to the lines, meets a set of lines of measure zero, and is skipped; a fully
//! transparent segment (`t = 1`, `d = 0`) changes nothing and is skipped too.
//!
//! # The event encoding
//!
//! The task's event is `(r, opaque_delta: i32, log_delta: f64)`. Here it is 16 bytes
//! instead of 24 (the lists of a 10^6-segment bake are what dominates its memory
//! traffic): `q` is the density delta in fixed point, `round(d · 2^s)` with its sign,
//! and an opaque segment's delta is `±OPAQUE` (`i64::MAX`), so the opaque count is
//! recovered exactly from the sign of a sentinel.
//!
//! # Why fixed point
//!
//! The running sum of `±d` along a sweep is the density. In floating point a `+d`
//! followed, thousands of events later, by its `-d` does not cancel exactly, so an
//! empty stretch after a dense one would show a small residual density, and the sum
//! would depend on the merge order. Summing the integers `q` is exact: the density over
//! any piece is *exactly* the sum of the (quantised) densities of the segments open
//! there, whatever the order and however long the sweep.
//!
//! The sums are `i64` (an `i128` costs a software conversion to `f64` at every piece,
//! 10% of a bake). [`Fixed::for_scene`] picks the scale `2^s`, `s <= 40`, so that even
//! the sum of *all* the scene's densities (capped ones included) stays below `2^62`:
//! no cover can overflow. For ordinary scenes `s = 40` (quantisation at most `2^-41`,
//! 5e-13, per segment); it only drops for scenes with a huge total density (10^6
//! segments all of `t = 1e-300`: `s = 32`, 1e-10 per segment), always far below the
//! `f32` the tables are stored in.

use crate::geometry::DVec2;
use crate::scene::SceneSegment;

/// The delta of an opaque segment's start (its end is `-OPAQUE`).
pub(crate) const OPAQUE: i64 = i64::MAX;

/// A jump of the density at `r`: see the module docs for the encoding of `q`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Event {
    /// Where the density jumps, in the cluster's frame.
    pub(crate) r: f64,
    /// The jump in fixed point, or `±OPAQUE` for an opaque segment's start and end.
    pub(crate) q: i64,
}

/// The fixed-point representation of densities for one bake (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Fixed {
    /// `2^s`: `q = round(d · scale)`.
    pub(crate) scale: f64,
    /// `1 / scale` (exact: a power of two).
    pub(crate) inv: f64,
    /// The density cap in fixed point: what an opaque segment, or a denser one, counts
    /// for in the filtered density.
    pub(crate) qcap: i64,
}

impl Fixed {
    /// The finest scale `2^s` (`s <= 40`) at which no sum of the segments' densities
    /// and capped densities can reach `2^62`. `cap` must be positive and at most a few
    /// thousand (the bake allows 700).
    pub(crate) fn for_scene(segments: &[SceneSegment], cap: f64) -> Fixed {
        // Per segment, the most it adds to |q| + |q_capped| + its share of opaque·qcap,
        // plus 1 for rounding.
        let total: f64 = segments
            .iter()
            .map(|g| {
                let d = if g.t == 0.0 {
                    cap
                } else if g.t > 0.0 && g.t < 1.0 {
                    -g.t.ln() + (-g.t.ln()).min(cap)
                } else {
                    0.0
                };
                d + 1.0
            })
            .sum();
        let mut s = 40i32;
        while s > 0 && total * (s as f64).exp2() >= (62f64).exp2() {
            s -= 1;
        }
        let scale = (s as f64).exp2();
        Fixed {
            scale,
            inv: 1.0 / scale,
            qcap: (cap * scale).round() as i64,
        }
    }

    /// Quantised density of a transmittance `t` in `(0, 1)`, or `OPAQUE` for `t == 0`,
    /// or 0 for `t == 1` (and for anything else that is not a valid transmittance: the
    /// bake validates the scene first).
    pub(crate) fn quantise(&self, t: f64) -> i64 {
        if t == 0.0 {
            return OPAQUE;
        }
        if !(t > 0.0 && t < 1.0) {
            return 0;
        }
        // d <= 745 for any positive f64 and scale <= 2^40: no saturation.
        (-t.ln() * self.scale).round() as i64
    }
}

/// The state of a sweep: exact counts of what covers the current piece.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Cover {
    /// Opaque segments covering the piece.
    pub(crate) opaque: i64,
    /// Sum of the `q` of the semi-transparent segments covering it.
    pub(crate) q: i64,
    /// Same, each segment's `q` capped at the density cap (opaque ones are counted in
    /// `opaque` and weigh the cap each).
    pub(crate) q_capped: i64,
}

impl Cover {
    /// Pass one event of delta `q`; `qcap` is the cap in fixed point ([`Fixed::qcap`]).
    #[inline]
    pub(crate) fn apply(&mut self, q: i64, qcap: i64) {
        if q == OPAQUE {
            self.opaque += 1;
        } else if q == -OPAQUE {
            self.opaque -= 1;
        } else {
            self.q += q;
            self.q_capped += q.clamp(-qcap, qcap);
        }
    }

    /// `τ = exp(-D)`, 0 under an opaque segment.
    #[inline]
    pub(crate) fn tau(&self, fx: &Fixed) -> f64 {
        if self.opaque > 0 {
            0.0
        } else if self.q == 0 {
            1.0
        } else {
            (-(self.q as f64) * fx.inv).exp()
        }
    }

    /// The capped density `D_cap`: every opaque segment weighs `cap`, every other one
    /// `min(d, cap)`.
    #[inline]
    pub(crate) fn capped_density(&self, fx: &Fixed) -> f64 {
        (self.opaque * fx.qcap + self.q_capped) as f64 * fx.inv
    }
}

/// Events of `segments` at the direction `u = u(θ)`, in the frame centred at `centre`,
/// sorted by `r`, appended to `out` (what `out` already holds is left alone).
pub(crate) fn leaf_events(
    segments: &[SceneSegment],
    centre: DVec2,
    u: DVec2,
    fx: &Fixed,
    out: &mut Vec<Event>,
) {
    let start = out.len();
    for s in segments {
        let q = fx.quantise(s.t);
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
    out[start..].sort_by(|a, b| a.r.total_cmp(&b.r));
}

/// Merge the sorted lists `parts`, each shifted by its offset (a child's list moved
/// into its parent's frame: `r + (c_i - c)·u`), appending the result to `out` (what it
/// already holds is left alone). Ties go to the earlier part, so the result is
/// deterministic. `scratch` holds the intermediate lists of more than two parts (merged
/// pairwise: branch-free two-way merges beat scanning four heads per event).
pub(crate) fn merge_shifted(
    parts: &[(&[Event], f64)],
    out: &mut Vec<Event>,
    scratch: &mut [Vec<Event>; 2],
) {
    out.reserve(parts.iter().map(|p| p.0.len()).sum());
    let [t0, t1] = scratch;
    t0.clear();
    t1.clear();
    match parts {
        [] => {}
        [(a, sa)] => out.extend(a.iter().map(|e| Event {
            r: e.r + sa,
            q: e.q,
        })),
        [(a, sa), (b, sb)] => merge2(a, *sa, b, *sb, out),
        [(a, sa), (b, sb), (c, sc)] => {
            merge2(a, *sa, b, *sb, t0);
            merge2(t0, 0.0, c, *sc, out);
        }
        [(a, sa), (b, sb), (c, sc), (d, sd)] => {
            merge2(a, *sa, b, *sb, t0);
            merge2(c, *sc, d, *sd, t1);
            merge2(t0, 0.0, t1, 0.0, out);
        }
        [first, rest @ ..] => {
            // More than four children (not built by `Hierarchy::build`, but valid):
            // fold them in one at a time.
            t0.extend(first.0.iter().map(|e| Event {
                r: e.r + first.1,
                q: e.q,
            }));
            for (list, shift) in rest {
                t1.clear();
                merge2(t0, 0.0, list, *shift, t1);
                std::mem::swap(t0, t1);
            }
            out.extend_from_slice(t0);
        }
    }
}

fn merge2(a: &[Event], sa: f64, b: &[Event], sb: f64, out: &mut Vec<Event>) {
    out.reserve(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        let (ea, eb) = (a[i], b[j]);
        let (ra, rb) = (ea.r + sa, eb.r + sb);
        // Branch-free selection: which list goes next is a coin flip on random
        // scenes, so a branch would mispredict half the time.
        let take_b = rb < ra;
        let (r, q) = if take_b { (rb, eb.q) } else { (ra, ea.q) };
        out.push(Event { r, q });
        j += take_b as usize;
        i += !take_b as usize;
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
#[cfg(test)]
pub(crate) fn for_each_piece(
    events: &[Event],
    lo: f64,
    hi: f64,
    qcap: i64,
    mut piece: impl FnMut(f64, f64, &Cover),
) {
    let mut cover = Cover::default();
    let mut x = lo;
    for e in events {
        let r = e.r.clamp(lo, hi);
        // Events at one position produce no piece between them: only the cover after
        // all of them is ever seen over a positive length.
        if r > x {
            piece(x, r, &cover);
            x = r;
        }
        cover.apply(e.q, qcap);
    }
    if hi > x {
        piece(x, hi, &cover);
    }
}

/// The state of [`sweep_node`] between pieces.
struct Sweep<'a> {
    half: f64,
    big_r: f64,
    inv_n: f64,
    /// The cell the sweep is in, and its right edge.
    ci: usize,
    ci_end: f64,
    fx: Fixed,
    cells: &'a mut [f64],
    pieces: &'a mut Vec<(f64, f64)>,
}

impl Sweep<'_> {
    /// `cell_edge`, with the exact power-of-two reciprocal instead of a division.
    #[inline(always)]
    fn edge(&self, j: usize) -> f64 {
        self.big_r * ((2 * j) as f64 * self.inv_n - 1.0)
    }

    #[inline(always)]
    fn piece(&mut self, a: f64, b: f64, c: &Cover) {
        let (ta, tb) = (a.max(-self.half), b.min(self.half));
        if tb > ta {
            self.pieces.push((tb - ta, c.tau(&self.fx)));
        }
        let n = self.cells.len();
        if n == 0 {
            return;
        }
        // Pieces come in order, so the cell cursor only moves forward.
        while self.ci + 1 < n && a >= self.ci_end {
            self.ci += 1;
            self.ci_end = self.edge(self.ci + 1);
        }
        if c.opaque == 0 && c.q_capped == 0 {
            return;
        }
        let dens = c.capped_density(&self.fx);
        let mut x = a;
        loop {
            let end = if self.ci + 1 < n {
                self.ci_end.min(b)
            } else {
                b
            };
            self.cells[self.ci] += dens * (end - x);
            if end >= b || self.ci + 1 >= n {
                break;
            }
            x = end;
            self.ci += 1;
            self.ci_end = self.edge(self.ci + 1);
        }
    }
}

/// One sweep of a node's events giving the exact τ̄ and
/// `R2 = sqrt(∫ (τ - τ̄)² dr)` over `|r| <= half` (`(1, 0)` if `half` is 0), and the
/// averages of the capped density over the `cells.len()` equal cells of
/// `[-big_r, big_r]` (`half <= big_r`), written to `cells`. `pieces` is scratch space.
pub(crate) fn sweep_node(
    events: &[Event],
    half: f64,
    big_r: f64,
    fx: &Fixed,
    cells: &mut [f64],
    pieces: &mut Vec<(f64, f64)>,
) -> (f64, f64) {
    pieces.clear();
    cells.fill(0.0);
    let n = cells.len();
    let (lo, hi) = if n > 0 {
        (-big_r, big_r)
    } else {
        (-half, half)
    };
    let mut st = Sweep {
        half,
        big_r,
        inv_n: 1.0 / n.max(1) as f64,
        ci: 0,
        ci_end: 0.0,
        fx: *fx,
        cells,
        pieces,
    };
    st.ci_end = st.edge(1);
    // The loop of `for_each_piece`, written out so that the piece handler is inlined
    // and its state stays in registers (a third of the bake's time is spent here).
    let mut cover = Cover::default();
    let mut x = lo;
    for e in events {
        let r = e.r.clamp(lo, hi);
        if r > x {
            st.piece(x, r, &cover);
            x = r;
        }
        cover.apply(e.q, fx.qcap);
    }
    if hi > x {
        st.piece(x, hi, &cover);
    }
    let Sweep { cells, pieces, .. } = st;
    if n > 0 {
        let inv_h = n as f64 / (2.0 * big_r);
        for v in cells.iter_mut() {
            *v *= inv_h;
        }
    }
    // Two passes (mean, then squared deviations) rather than E[τ²] - τ̄², which loses
    // every digit when the cluster is nearly homogeneous, the case that matters.
    let (mut len, mut sum) = (0.0, 0.0);
    for &(l, t) in pieces.iter() {
        len += l;
        sum += l * t;
    }
    if len <= 0.0 {
        return (1.0, 0.0);
    }
    let mean = (sum / len).clamp(0.0, 1.0);
    let var: f64 = pieces
        .iter()
        .map(|&(l, t)| l * (t - mean) * (t - mean))
        .sum();
    (mean, var.sqrt())
}

/// The exact τ̄ and `R2` over `|r| <= half`: [`sweep_node`] without cells.
pub(crate) fn tau_bar_and_r2(
    events: &[Event],
    half: f64,
    fx: &Fixed,
    pieces: &mut Vec<(f64, f64)>,
) -> (f64, f64) {
    sweep_node(events, half, half, fx, &mut [], pieces)
}

/// Boundary `j` of the `n` equal cells of `[-big_r, big_r]`. Exactly antisymmetric
/// (`edge(n - j) == -edge(j)`: `2j/n` is exact for a power of two `n`) so that the
/// θ + π reversal of a row is a plain reversal of its cells.
#[inline]
pub(crate) fn cell_edge(big_r: f64, j: usize, n: usize) -> f64 {
    big_r * ((2 * j) as f64 / n as f64 - 1.0)
}

/// Averages of the capped density over the `cells.len()` equal cells of
/// `[-big_r, big_r]` (`big_r > 0`): [`sweep_node`] without τ̄.
#[cfg(test)]
pub(crate) fn capped_cell_averages(events: &[Event], big_r: f64, fx: &Fixed, cells: &mut [f64]) {
    sweep_node(events, 0.0, big_r, fx, cells, &mut Vec::new());
}

/// `R2` of a row that is constant on the equal cells of `[-big_r, big_r]` (values
/// `tau[j]`), over `|r| <= half`, partial cells weighted by their overlap.
pub(crate) fn row_r2(tau: &[f64], big_r: f64, half: f64) -> f64 {
    let n = tau.len();
    if half <= 0.0 || n == 0 {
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
    if len <= 0.0 {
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
