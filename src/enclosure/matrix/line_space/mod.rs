//! The exact matrix in one kinetic sweep of line space (docs/design.md §5.3).
//!
//! Over θ in [θ0, θ0 + π) every pair of end points swaps once in the ρ-order
//! (`ρ_i − ρ_j = |p_i − p_j| sin(θ − φ_ij)`). Between swaps the order of the ends is
//! fixed, and inside each ρ-slab between two adjacent ends the lines cross the same
//! pieces in the same order; a swap of two adjacent ends changes only the slab between
//! them. Each life of a slab gives every facing pair along its lines (consecutive
//! surfaces, or surfaces with only semi-transparent occluders between, weighted by the
//! product of their transmittances) the integral of its width `w(θ) = (q − p)·u(θ)`
//! over the life, in closed form. That is the visibility complex's sweep (Orti,
//! Rivière, Durand and Puech 1996; Pocchiola and Vegter 1996), here without its
//! output-sensitive pruning: every swap is followed, `O(E² d)` for E end points and d
//! pieces per line, with memory `O(E d)` for the slabs besides the result. Only a
//! slab's life that is known to give nothing (`slabs::carry`: the verdict of the life
//! before, which the swap cannot have changed) skips its widths and its flush.
//!
//! Where is what: `points` (distinct ends, incidences, coincident pieces), `events`
//! (the kinetic order over one stretch of θ), `queue` (its pending swaps), `slabs` (a slab's width integral, and
//! what it gives its pairs), `content` (a slab's pieces).
//!
//! θ is cut into a fixed number of stretches, each started with a full sort and summed
//! into its own array; the arrays are added in stretch order, so the result does not
//! depend on the number of threads.

mod content;
mod events;
mod points;
mod slabs;

use super::integrate::{sum_chunks, FIRST_DIRECTION};
use super::Progress;
use events::Stretch;
pub(super) use points::Geometry;
use slabs::pair_index;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};

/// Stretches of θ: fixed, so that the sums do not depend on the threads. Each costs a
/// sort, the slabs' first contents and a last flush of every live slab: at 64 that was
/// about a tenth of the 40 × 1000 sweep, at 16 (eight a thread on two) a few percent.
const STRETCHES: usize = 16;

/// The rounding estimate of an entry, relative to it: every term is a closed-form
/// integral good to a few ulps, and they are all positive.
const ROUNDING: f64 = 64.0 * f64::EPSILON;

/// Swaps between two progress reports of a stretch.
const REPORT_EVERY: u64 = 1 << 16;

/// The sweep's directions are `FIRST_DIRECTION + t`, t in [0, π): the start of stretch
/// c in t, and its start in θ.
fn stretch_start_t(c: usize) -> f64 {
    PI * c as f64 / STRETCHES as f64
}
fn stretch_start(c: usize) -> f64 {
    FIRST_DIRECTION + PI * c as f64 / STRETCHES as f64
}

/// The sweep over the directions `FIRST_DIRECTION + t`, t in `[t_lo, t_hi)` (within
/// [0, π]): every pair's raw sum `∫∫ χ V dρ dθ` over those directions, by
/// [`pair_index`], and the swaps followed. The fixed stretches that the range covers
/// whole are swept as the whole half-turn sweeps them; a stretch the range cuts is
/// swept from the cut, so the sums of ranges that partition [0, π) add up to the whole
/// (docs/design.md §5.3). The stretches' sums are added in θ order; `progress` hears
/// the swaps done against those predicted (`E (E − 1) / 2` over the half-turn, in
/// proportion to the range) as the work goes.
pub(super) fn sweep_range(
    g: &Geometry,
    t_lo: f64,
    t_hi: f64,
    progress: Progress,
) -> (Vec<f64>, u64) {
    let k = g.k;
    let tri = k * k.saturating_sub(1) / 2;
    let mut parts: Vec<(f64, f64)> = Vec::new();
    for c in 0..STRETCHES {
        let (a, b) = (stretch_start_t(c), stretch_start_t(c + 1));
        let (lo, hi) = (t_lo.max(a), t_hi.min(b));
        if lo < hi {
            let start = if lo == a {
                stretch_start(c)
            } else {
                FIRST_DIRECTION + lo
            };
            let end = if hi == b {
                stretch_start(c + 1)
            } else {
                FIRST_DIRECTION + hi
            };
            parts.push((start, end));
        }
    }
    let e = g.points.len() as f64;
    let total = ((0.5 * e * (e - 1.0) * (t_hi - t_lo) / PI) as u64).max(1);
    let swaps = AtomicU64::new(0);
    progress(0, total);
    let tick = |n: u64| {
        let done = swaps.fetch_add(n, Ordering::Relaxed) + n;
        progress(done.min(total), total);
    };
    let sums = sum_chunks(parts.len(), tri, &|_, _| {}, |c| {
        let mut sums = vec![0.0; tri];
        Stretch::new(g, parts[c].0, parts[c].1).run(&mut sums, &tick);
        vec![sums]
    });
    progress(total, total);
    let sums = sums.into_iter().next().unwrap_or_else(|| vec![0.0; tri]);
    (sums, swaps.into_inner())
}

/// `F_ij` by rows from the raw sums of the whole half-turn, and its rounding estimate.
pub(super) fn normalise(k: usize, sums: &[f64], lengths: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut f = vec![0.0; k * k];
    for i in 0..k {
        for j in i + 1..k {
            let s = sums[pair_index(k, i, j)];
            f[i * k + j] = s / (2.0 * lengths[i]);
            f[j * k + i] = s / (2.0 * lengths[j]);
        }
    }
    let err = f.iter().map(|x| ROUNDING * x.abs()).collect();
    (f, err)
}

/// The exact matrix: `F_ij` by rows, its rounding estimate, and the swaps followed.
pub(super) fn exact(
    g: &Geometry,
    lengths: &[f64],
    progress: Progress,
) -> (Vec<f64>, Vec<f64>, u64) {
    let (sums, swaps) = sweep_range(g, 0.0, PI, progress);
    let (f, err) = normalise(g.k, &sums, lengths);
    (f, err, swaps)
}
