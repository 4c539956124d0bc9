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

/// The exact matrix: `F_ij` by rows, its rounding estimate, and the swaps followed.
pub(super) fn exact(
    g: &Geometry,
    lengths: &[f64],
    progress: Progress,
) -> (Vec<f64>, Vec<f64>, u64) {
    let k = g.k;
    let tri = k * k.saturating_sub(1) / 2;
    let swaps = AtomicU64::new(0);
    let bound = |c: usize| FIRST_DIRECTION + PI * c as f64 / STRETCHES as f64;
    let parts = sum_chunks(STRETCHES, tri, progress, |c| {
        let mut sums = vec![0.0; tri];
        let n = Stretch::new(g, bound(c), bound(c + 1)).run(&mut sums);
        swaps.fetch_add(n, Ordering::Relaxed);
        vec![sums]
    });
    let sums = parts.into_iter().next().unwrap_or_default();
    let mut f = vec![0.0; k * k];
    for i in 0..k {
        for j in i + 1..k {
            let s = sums[pair_index(k, i, j)];
            f[i * k + j] = s / (2.0 * lengths[i]);
            f[j * k + i] = s / (2.0 * lengths[j]);
        }
    }
    let err = f.iter().map(|x| ROUNDING * x.abs()).collect();
    (f, err, swaps.into_inner())
}
