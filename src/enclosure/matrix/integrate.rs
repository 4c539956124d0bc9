//! The θ-integral of every pair's measure `m_ij(θ)` from the sweep's sinusoids: the
//! sampled path at N directions (doubled until the estimate meets `max_error`), summed
//! over a fixed number of chunks of directions in chunk order (the exact sweep,
//! `line_space`, sums its stretches the same way).

use super::sweeper::{Scratch, Sinusoids, Sweeper};
use super::{MatrixError, Progress, MAX_DIRECTIONS, START_DIRECTIONS};
use crate::geometry::{u, DVec2};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};

/// Number of chunks of directions: fixed so that the sums do not depend on threads.
const CHUNKS: usize = 64;

/// Memory the chunks of one wave of [`sum_chunks`] may hold at once, and the arrays a
/// chunk returns at most (the sampled path's three).
const WAVE_BYTES: usize = 1 << 28;
const ARRAYS_PER_CHUNK: usize = 3;

/// `∫_a^b (A cos θ + B sin θ) dθ`, written with half-angle products so that short
/// intervals do not lose digits to cancellation.
pub(super) fn sinusoid_integral(s: DVec2, a: f64, b: f64) -> f64 {
    let h = 0.5 * (b - a);
    let m = 0.5 * (a + b);
    let sh = h.sin();
    2.0 * sh * (s.x * m.cos() + s.y * m.sin())
}

/// `∫ m` over [t0, t1] from the sinusoids at its ends: exact when the interval holds
/// at most one kink (the two sinusoids then cross at the kink).
pub(super) fn interval_integral(sa: DVec2, sb: DVec2, t0: f64, t1: f64) -> f64 {
    if sa == sb {
        return sinusoid_integral(sa, t0, t1);
    }
    let d = sa - sb;
    let (d0, d1) = (d.dot(u(t0)), d.dot(u(t1)));
    if (d0 <= 0.0 && d1 >= 0.0) || (d0 >= 0.0 && d1 <= 0.0) {
        // d·u(θ) = |d| cos(θ − φ): roots at φ ± π/2, one of them in [t0, t1].
        let phi = d.y.atan2(d.x);
        let mut r = phi + 0.5 * PI;
        while r > t1 {
            r -= PI;
        }
        while r < t0 {
            r += PI;
        }
        let r = r.clamp(t0, t1);
        return sinusoid_integral(sa, t0, r) + sinusoid_integral(sb, r, t1);
    }
    0.5 * (sinusoid_integral(sa, t0, t1) + sinusoid_integral(sb, t0, t1))
}

/// How much the interval's integral `r` depends on its kinks being a single one: `r`
/// against the mean of the two end sinusoids extended over the whole interval.
fn kink_term(sa: DVec2, sb: DVec2, r: f64, t0: f64, t1: f64) -> f64 {
    r - 0.5 * (sinusoid_integral(sa, t0, t1) + sinusoid_integral(sb, t0, t1))
}

/// Visit the pairs present in any of three sorted lists, with a zero sinusoid for the
/// absent.
fn merge3(
    a: &Sinusoids,
    b: &Sinusoids,
    c: &Sinusoids,
    mut f: impl FnMut(u32, DVec2, DVec2, DVec2),
) {
    let (mut i, mut j, mut l) = (0, 0, 0);
    let head = |list: &Sinusoids, idx: usize| list.get(idx).map_or(u32::MAX, |x| x.0);
    loop {
        let (ka, kb, kc) = (head(a, i), head(b, j), head(c, l));
        let key = ka.min(kb).min(kc);
        if key == u32::MAX {
            return;
        }
        let take = |k: u32, list: &Sinusoids, idx: &mut usize| {
            if k != key {
                return DVec2::ZERO;
            }
            *idx += 1;
            list[*idx - 1].1
        };
        let sa = take(ka, a, &mut i);
        let sb = take(kb, b, &mut j);
        let sc = take(kc, c, &mut l);
        f(key, sa, sb, sc);
    }
}

/// First sample direction: off every axis and simple fraction of π, where scenes put
/// their critical directions, so that no sample sits exactly on a kink.
pub(super) const FIRST_DIRECTION: f64 = 0.000_318_309_886_183_790_7;

/// Sum `chunk(c)` over c in 0..chunks in chunk order, `threads` chunks at a time;
/// each chunk returns several arrays of `len` sums, added array by array.
/// `progress(done, chunks)` hears each chunk as it finishes, from the worker that ran
/// it (the sums are still added in chunk order).
pub(super) fn sum_chunks(
    chunks: usize,
    len: usize,
    progress: Progress,
    chunk: impl Fn(usize) -> Vec<Vec<f64>> + Sync,
) -> Vec<Vec<f64>> {
    let mut total: Vec<Vec<f64>> = Vec::new();
    let done = AtomicU64::new(0);
    progress(0, chunks as u64);
    // As many chunks at a time as their arrays fit in WAVE_BYTES (at least one per
    // thread): chunks differ in work (axis-aligned scenes swap in bursts at 0 and
    // π/2), and a wave of one chunk per thread waits for its slowest.
    let per_chunk = (len * ARRAYS_PER_CHUNK * std::mem::size_of::<f64>()).max(1);
    let wave = (WAVE_BYTES / per_chunk)
        .max(rayon::current_num_threads())
        .clamp(1, chunks.max(1));
    let mut c0 = 0;
    while c0 < chunks {
        let c1 = (c0 + wave).min(chunks);
        // `progress` is called before each chunk too: a caller may unwind from it to
        // abandon the matrix (the Python binding's Ctrl-C), and no queued chunk then runs.
        let parts: Vec<Vec<Vec<f64>>> = (c0..c1)
            .into_par_iter()
            .map(|c| {
                progress(done.load(Ordering::Relaxed), chunks as u64);
                let part = chunk(c);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, chunks as u64);
                part
            })
            .collect();
        for part in parts {
            if total.is_empty() {
                total = vec![vec![0.0; len]; part.len()];
            }
            for (t, p) in total.iter_mut().zip(&part) {
                for (x, y) in t.iter_mut().zip(p) {
                    *x += y;
                }
            }
        }
        c0 = c1;
    }
    total
}

/// The fast path at N directions: per pair key, the sum of `∫ m_ij` at N directions
/// (fine), and of the differences `δ` between the fine and the coarse (N/2 directions)
/// integral over each coarse interval: their sum and the sum of their squares (see
/// [`estimates`]).
fn at_directions(sw: &Sweeper, n: usize, progress: Progress) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = sw.k;
    let h = PI / n as f64;
    let chunks = CHUNKS.min(n / 2);
    // Chunk bounds on even samples so that every coarse interval is inside one chunk.
    let bound = |c: usize| 2 * ((c * (n / 2)) / chunks);
    let theta = |i: usize| FIRST_DIRECTION + i as f64 * h;
    let mut sums = sum_chunks(chunks, k * k, progress, |c| {
        let (k0, k1) = (bound(c), bound(c + 1));
        let mut sc = sw.scratch();
        let mut fine = vec![0.0; k * k];
        let mut diff = vec![0.0; k * k];
        let mut squares = vec![0.0; k * k];
        let mut hist: [Sinusoids; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let sample = |i: usize, sc: &mut Scratch, out: &mut Sinusoids| {
            if i == n {
                // θ0 + π holds the lines of θ0 reversed: m is the same, so the
                // sinusoid in (cos, sin) of θ changes sign.
                sw.sweep(theta(0), sc, out);
                for x in out.iter_mut() {
                    x.1 = -x.1;
                }
            } else {
                sw.sweep(theta(i), sc, out);
            }
        };
        for i in k0..=k1 {
            hist.rotate_left(1);
            let mut cur = std::mem::take(&mut hist[2]);
            sample(i, &mut sc, &mut cur);
            hist[2] = cur;
            if i >= k0 + 2 && (i - k0) % 2 == 0 {
                let (t0, t1, t2) = (theta(i - 2), theta(i - 1), theta(i));
                merge3(&hist[0], &hist[1], &hist[2], |key, a, b, c| {
                    let key = key as usize;
                    let r01 = interval_integral(a, b, t0, t1);
                    let r12 = interval_integral(b, c, t1, t2);
                    fine[key] += r01;
                    fine[key] += r12;
                    let d = r01 + r12 - interval_integral(a, c, t0, t2);
                    diff[key] += d;
                    // Only one half changes: δ is 0 whatever that half holds, so its
                    // own kink term stands in (see `estimates`).
                    let blind = match (a != b, b != c) {
                        (true, false) => BLIND_WEIGHT * kink_term(a, b, r01, t0, t1),
                        (false, true) => BLIND_WEIGHT * kink_term(b, c, r12, t1, t2),
                        _ => 0.0,
                    };
                    squares[key] += d * d + blind * blind;
                });
            }
        }
        vec![fine, diff, squares]
    });
    let squares = sums.pop().unwrap_or_default();
    let diff = sums.pop().unwrap_or_default();
    let fine = sums.pop().unwrap_or_default();
    (fine, diff, squares)
}

/// The fast path: the fine sums and their error estimates per pair key, and N, at the
/// first N whose worst estimate meets `max_error`.
///
///
/// The sweep's owners may be unions of surfaces (`groups::Accumulated`): a union's
/// entry is then estimated like any other, from the union's own measure, which is what
/// is reported; its key `i * K + i` holds the pairs inside union i.
pub(super) fn adaptive(
    sw: &Sweeper,
    lengths: &[f64],
    max_error: f64,
    progress: Progress,
) -> Result<(Vec<f64>, Vec<f64>, usize), MatrixError> {
    let boxes = boxes(sw);
    let rounding = rounding(sw.reach);
    let mut n = START_DIRECTIONS;
    // Progress counts directions over every pass: those done, this pass, and the passes
    // the cost model expects after it (`super::sampled_directions`), so that the bar
    // does not start again at each pass.
    let expected = super::sampled_directions(max_error, sw.k) as u64;
    let mut before = 0u64;
    loop {
        let mut later = 0u64;
        let mut m = 2 * n as u64;
        while m <= expected.max(n as u64) {
            later += m;
            m *= 2;
        }
        let total = before + n as u64 + later;
        let pass = n as u64;
        let report = move |done: u64, chunks: u64| {
            progress(before + done * pass / chunks.max(1), total);
        };
        let (fine, diff, squares) = at_directions(sw, n, &report);
        before += n as u64;
        let (mut err, worst) = estimates(sw.k, lengths, &diff, &squares);
        raise_to_floor(sw.k, lengths, &mut err, worst);
        for e in err.iter_mut() {
            *e += rounding;
        }
        let worst = add_hidden_window(&boxes, lengths, &mut err, PI / n as f64);
        if worst <= max_error {
            progress(before, before);
            return Ok((fine, err, n));
        }
        if n * 2 > MAX_DIRECTIONS {
            return Err(MatrixError::NotConverged {
                requested: max_error,
                reached: worst,
                directions: n,
            });
        }
        // Jump to the N the error predicts instead of doubling through every pass:
        // the estimate falls like h^2 to h^3 (kinks), so assume the slower h^2.
        let mut next = n * 2;
        let want = n as f64 * (worst / max_error).sqrt();
        while (next as f64) < want && next * 2 <= MAX_DIRECTIONS {
            next *= 2;
        }
        n = next;
    }
}

/// The rounding of the sampled path, per pair key (in the units of its integrals), for
/// pieces whose coordinates reach `reach` in magnitude.
///
/// Every ρ of a direction is a projection rounded by about `ε reach`, and two ends
/// closer than that may come in either order: each end of an interval of a pair's
/// measure moves by up to `2 ε reach`. With a few such intervals per direction (four
/// counted) over the half-turn, `16 ε reach π` bounds what the directions alone cannot
/// see; it is a constant per pair, so that in F units it is `/ (2 A)`: nothing for
/// surfaces of ordinary length (1e-13 for walls 0.05 long in a unit scene), but the
/// whole answer for a surface shorter than the coordinates' rounding (a surface 1e-14
/// long at 0.5 lost 3e-4 of its F, with an estimate of 8e-6 before this term).
pub(super) fn rounding(reach: f64) -> f64 {
    16.0 * f64::EPSILON * reach * PI
}

/// The rounding of [`rounding`] in F units for a surface of length `a` (its pairs with
/// longer surfaces are divided by `2 a`).
pub(super) fn rounding_in_f(reach: f64, a: f64) -> f64 {
    rounding(reach) / (2.0 * a)
}

/// What an integral of pair key `i * K + j` is divided by to give F (`super::per_surface`)
/// at its smaller side: `2 min(A_i, A_j)`, or `A_i` inside union i.
fn to_f(lengths: &[f64], i: usize, j: usize) -> f64 {
    if i == j {
        lengths[i]
    } else {
        2.0 * lengths[i].min(lengths[j])
    }
}

/// The error estimate per pair key, and the worst one in F units.
///
/// A fine interval errs only if it holds two kinks or more of the pair's measure (one
/// is integrated exactly, [`interval_integral`]), and such errors have either sign: a
/// pair's error is a sum of a few contributions of random sign. The differences `δ`
/// between the fine and the coarse integral over each coarse interval sample the same
/// process one level up; the root of the sum of their squares tracks the typical size
/// of the fine error, `|Σ δ|` (the plain fine−coarse difference) the entries where one
/// interval dominates. Neither sees kinks inside one half of a coarse interval whose
/// other half has none (the fine and coarse reconstructions are then the same): there
/// the half's kink term, at [`BLIND_WEIGHT`], enters the squares instead; the floor
/// ([`raise_to_floor`]) and the bound on a hidden window ([`add_hidden_window`]) cover
/// windows no sample sees. The old estimate, the
/// larger of `|Σ δ|` and the sum of every interval's kink term, was 5 to 40 times the
/// worst true error and a median 20 to 700 times each entry's, growing with N, since
/// the kink term is as large on an interval with one kink (no error) as on one with
/// two; measured figures in docs/design.md §5.2.
fn estimates(k: usize, lengths: &[f64], diff: &[f64], squares: &[f64]) -> (Vec<f64>, f64) {
    let err: Vec<f64> = diff
        .iter()
        .zip(squares)
        .map(|(d, s)| ESTIMATE_SCALE * (s + (DIFF_WEIGHT * d) * (DIFF_WEIGHT * d)).sqrt())
        .collect();
    let mut worst = 0.0f64;
    for i in 0..k {
        for j in i..k {
            let e = err[i * k + j] / to_f(lengths, i, j);
            worst = worst.max(e);
        }
    }
    (err, worst)
}

/// The scale of [`estimates`], the weight of `|Σ δ|` in it and that of a lone
/// changing half's kink term, fitted on boxes of 20 to 200 walls around 500 to 2000
/// opaque and semi-transparent occluders and on the bundled room, at 256 to 16384
/// directions (docs/design.md §5.2, `studies/matrix_estimate_study.rs`). With the
/// floor and the hidden window ([`add_hidden_window`]) at least 95% of the entries
/// (98.3% at worst) have an estimate above their error at every N the refinement stops
/// at, and the worst estimate stays above the worst error (1.1 to 2.4 times it on the
/// cluttered boxes). The scale was 0.75 before the hidden window was added: that term
/// covers part of what the statistics had to, and at 0.6 the refinement stops at the
/// same N or half of it. The median entry's estimate is 4.4 to 8.9 times its error on
/// the cluttered boxes: with errors of random sign no estimate of their size can have
/// a median much below 3 and cover 95% (for a normal error, covering 95% takes
/// 1.96 σ, and the median |error| is 0.67 σ).
const ESTIMATE_SCALE: f64 = 0.6;
const DIFF_WEIGHT: f64 = 0.5;
const BLIND_WEIGHT: f64 = 0.2;

/// Share of the worst estimate that every entry gets at least ([`raise_to_floor`]).
const FLOOR_SHARE: f64 = 0.2;

/// Add to every entry the largest integral a window of its pair hidden between two
/// samples can have, and return the worst estimate in F units.
///
/// A pair can see each other through a gap that opens and closes again between two
/// directions `h` apart: both samples, at either resolution, then hold the same
/// sinusoid, the differences are 0, and no statistic of them sees the window (in
/// random boxes of plates such windows made the largest error up to 2.9 times the
/// largest estimate). The window is bounded all the same. It opens where two ends p, q swap in
/// ρ, on a line from surface i to surface j, so both lie in the box of the two
/// surfaces, of diagonal D; its width is at most `|p − q| |θ − θ_pq|`, so over a
/// window of length at most h it is at most `D h / 2`, and at most the smaller
/// surface's length: its integral is at most `min(D h² / 4, h min(A_i, A_j))`. On
/// 15000 random boxes of plates (`studies/plates_study.rs`, the estimate without
/// this term) every entry's error beyond its estimate was at most 0.49 of this, so
/// one such window per pair covers what was seen: with it no entry of them erred by
/// more than its estimate. It falls like h², as fast as the statistics, so it moves
/// the stopping N little on cluttered enclosures; on scenes of few kinks per pair it
/// is most of the estimate, which is then 5 to 40 times the error (`--exact` costs
/// milliseconds there).
fn add_hidden_window(boxes: &[(DVec2, DVec2)], lengths: &[f64], err: &mut [f64], h: f64) -> f64 {
    let k = boxes.len();
    let mut worst = 0.0f64;
    for i in 0..k {
        for j in i..k {
            let d = (boxes[i].1.max(boxes[j].1) - boxes[i].0.min(boxes[j].0)).length();
            let window = (0.25 * d * h * h).min(h * lengths[i].min(lengths[j]));
            let e = &mut err[i * k + j];
            *e += window;
            worst = worst.max(*e / to_f(lengths, i, j));
        }
    }
    worst
}

/// Each surface's (or union's) box: `(lo, hi)` of its pieces' ends.
fn boxes(sw: &Sweeper) -> Vec<(DVec2, DVec2)> {
    let mut b = vec![(DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)); sw.k];
    for p in sw.pieces {
        if let Some((lo, hi)) = b.get_mut(p.owner as usize) {
            *lo = lo.min(p.a).min(p.b);
            *hi = hi.max(p.a).max(p.b);
        }
    }
    b
}

/// Give every entry at least [`FLOOR_SHARE`] of the `worst` estimate (in F units). A
/// pair can see through a gap over a θ-window narrower than the sample spacing and miss
/// it at both resolutions, so its own differences can be 0 while its error is not; such
/// a window is of the size of the features that the sampling does resolve or smaller
/// (a wall grazing a plate's face in tests/api/zero_thickness.rs: 0.12 of the worst
/// estimate; windows larger than the worst estimate are [`add_hidden_window`]'s). The
/// floor was the worst estimate itself, which gave most entries an
/// estimate 100 times their error; at 0.2 it raises the median entry's by about 20%.
fn raise_to_floor(k: usize, lengths: &[f64], err: &mut [f64], worst: f64) {
    for i in 0..k {
        for j in i..k {
            let floor = FLOOR_SHARE * worst * to_f(lengths, i, j);
            err[i * k + j] = err[i * k + j].max(floor);
        }
    }
}
