//! The error of a cut, measured (docs/design.md §5.1).
//!
//! Replacing a cluster's transmittance by its mean τ̄ errs, along one direction θ, by
//! `∫ (τ_C − τ̄_C)(W − W̄) dρ` over its span (W is the rest of the integrand): a
//! covariance that changes sign with θ and with the cluster, so worst-case bounds on
//! `|τ − τ̄|` are 10³–10⁵ times the true error. Instead the error
//! `C = F_exact − F_cut = 1/(2|S1|) ∫ (m_exact(θ) − m_cut(θ)) dθ` is estimated by
//! sampling the difference of the two integrands at stratified random directions: the
//! beam's θ-range is cut into `strata` equal strata with `per_stratum` uniform samples
//! each. Per direction both integrands are one exact sort-and-sweep
//! (`RequestPieces::eval`), so the estimate
//!
//! ```text
//! Ĉ = 1/(2|S1|) Σ_j h_j · mean_j(m_exact − m_cut),   SE² = 1/(2|S1|)² Σ_j h_j² s_j² / n_j
//! ```
//!
//! is unbiased, with a standard error from the spread inside each stratum. The reported
//! estimate of the cut's error is `(1 + m)|Ĉ| + z·SE` (m = [`REL_MARGIN`]): it holds when the sample does not
//! underestimate `|C|` by more than z standard errors, and it tracks `|C|` when the
//! cut's error is larger than its noise (the usual case for the cuts a target query
//! stops at). The samples are drawn from a generator seeded by the request, so the
//! answer is deterministic.
//!
//! The same samples attribute the error to clusters: at each direction the difference
//! of the two running integrals over a cluster's ρ-span is its share, and a target
//! query opens the clusters with the largest shares first.

use super::cost;
use crate::rng::Rng;
use crate::visibility::{CutBox, CutRef, RequestPieces, Scratch, Sweep};

/// How many directions to sample and how far to trust them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    /// Equal strata of the beam's θ-range.
    pub strata: usize,
    /// Uniform draws in each stratum (≥ 2 for a standard error).
    pub per_stratum: usize,
    /// Standard errors added to `|Ĉ|` in the estimate.
    pub z: f64,
}

/// Strata of the default sampling (the fixed budget of an ε answer, the first
/// measurement of a target query, which doubles them while noise dominates): 32, a
/// quarter of the former fixed 128 × 4 = 512 directions' strata, which cost 20–30× the
/// cut they judged.
pub const STRATA: usize = 32;
/// Draws per stratum of the default sampling: the fewest that give each stratum its
/// own spread (≥ 2); the pooled standard error still has about `STRATA` degrees of
/// freedom.
pub const PER_STRATUM: usize = 2;

impl Default for Sampling {
    fn default() -> Self {
        Sampling {
            strata: STRATA,
            per_stratum: PER_STRATUM,
            z: 3.0,
        }
    }
}

/// A share of `|Ĉ|` added to the estimate. Two draws a stratum see none of the jumps
/// that fall between them (the cut's τ̄ switches table sample at fixed directions), so
/// where the integrand difference is smooth elsewhere the spread inside the strata,
/// and with it SE, is too small: on the bundled room Ĉ was 1.2% off `C` with z·SE at
/// 0.5% of it (2 misses in 13 answers).
pub const REL_MARGIN: f64 = 0.05;

/// The exact integrand at the sample directions, computed once per request and reused
/// by every cut that is compared with it.
pub struct ExactSamples {
    /// (θ, stratum, weight h_j / n_j)
    pub points: Vec<(f64, usize, f64)>,
    /// As in [`Sampling`].
    pub strata: usize,
    /// As in [`Sampling`].
    pub per_stratum: usize,
    /// `m_exact(θ)` at each sample.
    pub m: Vec<f64>,
    /// Running integral over ρ of the exact integrand, per sample.
    pub profiles: Vec<Vec<(f64, f64)>>,
    /// The stratified estimate of `∫ m_exact dθ` (a rough F, for relative targets).
    pub integral: f64,
    /// Which directions have `m` evaluated (all but after [`ExactSamples::first_draws`]).
    filled: Vec<bool>,
}

/// Cells of the grid on which the density of the strata is tabulated: 32 per stratum
/// of the default sampling, and 7 over the 0.7% of θ where the strip's coarse box leaks
/// light (the case the density was made for). 4096 cells cost 22% of an ε .03 answer
/// on band 4000 (one box span per cell and box).
const DENSITY_CELLS: usize = 1024;

/// The directions of the sample: `strata` strata over the θ-panels where the beam is
/// not empty, `per_stratum` uniform draws in each. Without `density` the strata are
/// equal in θ; with it they hold equal shares of half the θ-measure plus half the
/// density's mass, so that directions go where the density says the residual can
/// live (the estimate stays unbiased: each stratum is weighted by its width).
pub fn sample_directions(
    panels: &[(f64, f64)],
    sampling: &Sampling,
    seed: u64,
    density: Option<&dyn Fn(f64) -> f64>,
) -> Vec<(f64, usize, f64)> {
    let total: f64 = panels.iter().map(|p| p.1 - p.0).sum();
    if !(total > 0.0) || sampling.strata == 0 || sampling.per_stratum == 0 {
        return Vec::new();
    }
    // Position along the concatenated panels → θ.
    let theta_of = |x: f64| {
        let mut left = x;
        for p in panels {
            let len = p.1 - p.0;
            if left < len {
                return p.0 + left;
            }
            left -= len;
        }
        panels.last().map(|p| p.1).unwrap_or(0.0)
    };
    // Stratum edges along the concatenated panels.
    let ns = sampling.strata;
    let mut edges: Vec<f64> = (0..=ns).map(|j| total * j as f64 / ns as f64).collect();
    if let Some(g) = density {
        let cell = total / DENSITY_CELLS as f64;
        let mass: Vec<f64> = (0..DENSITY_CELLS)
            .map(|k| {
                let x = (k as f64 + 0.5) * cell;
                let v = g(theta_of(x)) * cell;
                if v.is_finite() && v > 0.0 {
                    v
                } else {
                    0.0
                }
            })
            .collect();
        let gsum: f64 = mass.iter().sum();
        if gsum > 0.0 {
            // Half uniform, half the density: no stratum is wider than twice the
            // uniform one, and where the density lives the strata are fine.
            let mix: Vec<f64> = mass
                .iter()
                .map(|m| 0.5 * cell / total + 0.5 * m / gsum)
                .collect();
            let mut acc = 0.0;
            let mut k = 0;
            for (j, e) in edges.iter_mut().enumerate().skip(1).take(ns - 1) {
                let want = j as f64 / ns as f64;
                while k < DENSITY_CELLS && acc + mix[k] < want {
                    acc += mix[k];
                    k += 1;
                }
                let inside = if k < DENSITY_CELLS && mix[k] > 0.0 {
                    ((want - acc) / mix[k]).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                *e = ((k as f64 + inside) * cell).min(total);
            }
        }
    }
    let mut rng = Rng::new(seed);
    let mut out = Vec::with_capacity(ns * sampling.per_stratum);
    for j in 0..ns {
        let (lo, hi) = (edges[j], edges[j + 1].max(edges[j]));
        let w = (hi - lo) / sampling.per_stratum as f64;
        for _ in 0..sampling.per_stratum {
            let x = lo + rng.f64() * (hi - lo);
            out.push((theta_of(x), j, w));
        }
    }
    out
}

/// Where the error of approximating `boxes` can live, per direction: a box's
/// transmittance differs from its mean τ̄ by at most `2τ̄(1 − τ̄)` on average over its
/// lines, so `Σ_b 2τ̄_b(1 − τ̄_b) · span_b(θ)` (τ̄ the larger of the two table samples
/// around θ, which also covers the table's own step) bounds how much the cut's
/// integrand can move at θ. It is zero where every box is opaque or clear.
pub fn residual_density(scene: &RequestPieces, boxes: &[CutBox], theta: f64) -> f64 {
    let mut g = 0.0;
    let Some((uu, beam)) = scene.beam_range(theta) else {
        return 0.0;
    };
    for bx in boxes {
        let Some((lo, hi)) = scene.box_span_in(bx, uu, beam) else {
            continue;
        };
        let n = bx.tau_bar.len();
        if n == 0 {
            continue;
        }
        let x = theta.rem_euclid(std::f64::consts::PI) / std::f64::consts::PI * n as f64;
        let i = (x.floor() as usize) % n;
        let v = |k: usize| {
            let t = (bx.tau_bar[k % n] as f64).clamp(0.0, 1.0);
            2.0 * t * (1.0 - t)
        };
        g += v(i).max(v(i + 1)).max(v(i + n - 1)) * (hi - lo).max(0.0);
    }
    g
}

impl ExactSamples {
    /// Sample the exact integrand of `scene` (all its pieces); `profiles` keeps the
    /// running integrals needed to attribute errors to clusters.
    /// With `boxes` (the coarsest cut the samples will judge), the strata follow
    /// [`residual_density`] of those boxes.
    pub fn new(
        scene: &RequestPieces,
        sampling: &Sampling,
        seed: u64,
        profiles: bool,
        boxes: &[CutBox],
    ) -> Self {
        Self::new_over(scene, &scene.beam_panels(), sampling, seed, profiles, boxes)
    }

    /// [`ExactSamples::new`] over the θ-panels `panels` only (disjoint, sorted, where
    /// the beam is not empty): the strata cut their concatenation.
    pub fn new_over(
        scene: &RequestPieces,
        panels: &[(f64, f64)],
        sampling: &Sampling,
        seed: u64,
        profiles: bool,
        boxes: &[CutBox],
    ) -> Self {
        let mut ex = Self::drawn(scene, panels, sampling, seed, profiles, boxes);
        ex.complete(scene);
        ex
    }

    /// [`ExactSamples::new`] with the exact integrand evaluated at the first draw of
    /// each stratum only ([`estimate_first_draws`] judges a cut by them);
    /// [`ExactSamples::complete`] evaluates the others, and the sample is then the
    /// same as `new`'s.
    pub fn first_draws(
        scene: &RequestPieces,
        sampling: &Sampling,
        seed: u64,
        boxes: &[CutBox],
    ) -> Self {
        let mut ex = Self::drawn(scene, &scene.beam_panels(), sampling, seed, false, boxes);
        let n = ex.per_stratum;
        ex.fill(scene, |i| i % n == 0);
        ex
    }

    /// The directions drawn, nothing evaluated yet.
    fn drawn(
        scene: &RequestPieces,
        panels: &[(f64, f64)],
        sampling: &Sampling,
        seed: u64,
        profiles: bool,
        boxes: &[CutBox],
    ) -> Self {
        let density = |t: f64| residual_density(scene, boxes, t);
        let points = sample_directions(
            panels,
            sampling,
            seed,
            if boxes.is_empty() {
                None
            } else {
                Some(&density)
            },
        );
        let n = points.len();
        ExactSamples {
            points,
            strata: sampling.strata,
            per_stratum: sampling.per_stratum,
            m: vec![0.0; n],
            profiles: if profiles {
                vec![Vec::new(); n]
            } else {
                Vec::new()
            },
            integral: 0.0,
            filled: vec![false; n],
        }
    }

    /// Evaluate the exact integrand at every direction not yet evaluated.
    pub fn complete(&mut self, scene: &RequestPieces) {
        self.fill(scene, |_| true);
    }

    fn fill(&mut self, scene: &RequestPieces, want: impl Fn(usize) -> bool) {
        let mut sc = Scratch::default();
        for i in 0..self.points.len() {
            if self.filled[i] || !want(i) {
                continue;
            }
            let prof = self.profiles.get_mut(i);
            let (v, _) = scene.eval_profile(self.points[i].0, None, &[], &mut sc, prof);
            self.m[i] = v;
            self.filled[i] = true;
        }
        self.integral = if self.filled.iter().all(|&f| f) {
            self.points.iter().zip(&self.m).map(|(p, v)| p.2 * v).sum()
        } else {
            // The first draws alone, each standing for its whole stratum.
            let n = self.per_stratum;
            (0..self.strata)
                .map(|j| self.points[j * n].2 * n as f64 * self.m[j * n])
                .sum()
        };
    }
}

/// The measured error of one cut, in form-factor units.
#[derive(Clone, Debug, Default)]
pub struct Estimate {
    /// Ĉ: the estimated `F_exact − F_cut`.
    pub correction: f64,
    /// `(1 + m)|Ĉ| + z·SE` (m = [`REL_MARGIN`]).
    pub error: f64,
    /// Per box of the cut: `|Ĉ_b| + z·SE_b`, its share of the error (for refining).
    pub per_box: Vec<f64>,
    /// The sample's estimate of the cut's own form factor, `1/(2|S1|) Σ w·m_cut`:
    /// compared with the cut's exact integral by [`Estimate::checked`].
    pub cut_sampled: f64,
    /// `z` standard errors of `cut_sampled` (the spread of `m_cut` inside the strata).
    pub cut_noise: f64,
    /// `z·SE`: the part of `error` that is the sample's noise, not the cut's error.
    pub noise: f64,
}

impl Estimate {
    /// The estimate, checked against the cut's exact integral `f_cut` (the kinetic
    /// sweep's, unclamped): the same directions estimate `∫ m_cut` too, and by how
    /// much they miss it is a realized sampling error of this very sample on an
    /// integrand next to the one it judges. A miss within `z` of its own standard
    /// errors is the sample behaving as sampled integrands do, and says nothing about
    /// `Ĉ`; a larger one means the sample did not see where the cut's integrand lives
    /// (all draws zero while the cut transmits), and then it is added to
    /// `|Ĉ| + z·SE`, so that a target query refines or answers exactly. (Adding every
    /// miss made the estimate 10³ times the true error on the room, 2× on the strip.)
    pub fn checked(&self, f_cut: f64) -> f64 {
        let miss = (f_cut - self.cut_sampled).abs();
        if miss > self.cut_noise {
            self.error + miss
        } else {
            self.error
        }
    }
}

/// Value of a running integral (piecewise linear in ρ) at ρ.
fn running_at(profile: &[(f64, f64)], rho: f64) -> f64 {
    if profile.is_empty() {
        return 0.0;
    }
    let j = profile.partition_point(|p| p.0 <= rho);
    if j == 0 {
        return profile[0].1;
    }
    if j == profile.len() {
        return profile[j - 1].1;
    }
    let (a, b) = (profile[j - 1], profile[j]);
    if b.0 > a.0 {
        a.1 + (b.1 - a.1) * (rho - a.0) / (b.0 - a.0)
    } else {
        b.1
    }
}

/// Stratified mean and standard error of per-sample values `x` (weights `w`).
fn stratified(ex: &ExactSamples, x: &[f64]) -> (f64, f64) {
    let (total, parts) = stratified_parts(ex, x);
    (total, parts.iter().sum::<f64>().sqrt())
}

/// Stratified mean of `x` and each stratum's share of its variance.
fn stratified_parts(ex: &ExactSamples, x: &[f64]) -> (f64, Vec<f64>) {
    let n = ex.per_stratum;
    let mut total = 0.0;
    let mut parts = vec![0.0; ex.strata];
    for (j, var) in parts.iter_mut().enumerate() {
        let vals = &x[j * n..(j + 1) * n];
        let w = ex.points[j * n].2; // h_j / n_j
        let mean = vals.iter().sum::<f64>() / n as f64;
        total += w * n as f64 * mean;
        if n > 1 {
            let s2 = vals.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
            // Var(h_j · mean_j) = h_j² s_j² / n_j, and h_j = w n.
            *var = (w * n as f64) * (w * n as f64) * s2 / n as f64;
        }
    }
    (total, parts)
}

/// The error of the cut made of `pieces` (exact) and `boxes` (approximated), against
/// the exact samples. `len1` is |S1|; `attribute` asks for the per-box shares.
pub fn estimate(
    scene: &RequestPieces,
    ex: &ExactSamples,
    pieces: &[u32],
    boxes: &[CutBox],
    len1: f64,
    z: f64,
    attribute: bool,
) -> Estimate {
    estimate_knowing(scene, ex, pieces, boxes, len1, z, attribute, &[])
}

/// [`estimate`], with `m_cut` at the first draw of each stratum already known
/// (`first_cut`, one a stratum, as [`estimate_first_draws`] evaluated them; empty if
/// not): those directions are not evaluated again. The same values, so the same bits.
#[allow(clippy::too_many_arguments)]
pub fn estimate_knowing(
    scene: &RequestPieces,
    ex: &ExactSamples,
    pieces: &[u32],
    boxes: &[CutBox],
    len1: f64,
    z: f64,
    attribute: bool,
    first_cut: &[f64],
) -> Estimate {
    let norm = 1.0 / (2.0 * len1);
    if boxes.is_empty() || ex.points.is_empty() {
        return Estimate {
            per_box: vec![0.0; boxes.len()],
            ..Estimate::default()
        };
    }
    let mut sc = Scratch::default();
    let mut diff = Vec::with_capacity(ex.points.len());
    let mut share = if attribute {
        vec![0.0; boxes.len() * ex.points.len()]
    } else {
        Vec::new()
    };
    let mut prof = Vec::new();
    let mut cut_sampled = 0.0;
    let mut cut_values = Vec::with_capacity(ex.points.len());
    let n = ex.per_stratum.max(1);
    let known = |s: usize| {
        (s % n == 0)
            .then(|| first_cut.get(s / n).copied())
            .flatten()
    };
    for (s, &(theta, _, w)) in ex.points.iter().enumerate() {
        let want = attribute && !ex.profiles.is_empty();
        let mc = match known(s) {
            Some(mc) if !want => mc,
            _ => {
                scene
                    .eval_profile(
                        theta,
                        Some(pieces),
                        boxes,
                        &mut sc,
                        if want { Some(&mut prof) } else { None },
                    )
                    .0
            }
        };
        cut_sampled += w * mc;
        cut_values.push(mc);
        diff.push(ex.m[s] - mc);
        if want {
            let pe = &ex.profiles[s];
            for (b, bx) in boxes.iter().enumerate() {
                if let Some((lo, hi)) = scene.box_span(bx, theta) {
                    let de = running_at(pe, hi) - running_at(pe, lo);
                    let dc = running_at(&prof, hi) - running_at(&prof, lo);
                    share[b * ex.points.len() + s] = de - dc;
                }
            }
        }
    }
    let (c, parts) = stratified_parts(ex, &diff);
    let se = parts.iter().sum::<f64>().sqrt();
    let (_, cut_se) = stratified(ex, &cut_values);
    let mut per_box = vec![0.0; boxes.len()];
    if attribute && !ex.profiles.is_empty() {
        let np = ex.points.len();
        for (b, out) in per_box.iter_mut().enumerate() {
            let (cb, seb) = stratified(ex, &share[b * np..(b + 1) * np]);
            *out = (cb.abs() + z * seb) * norm;
        }
    }
    Estimate {
        correction: c * norm,
        error: (c.abs() * (1.0 + REL_MARGIN) + z * se) * norm,
        per_box,
        cut_sampled: cut_sampled * norm,
        cut_noise: z * cut_se * norm,
        noise: z * se * norm,
    }
}

/// An answer whose estimate is mostly the sample's noise may spend this share of the
/// predicted exact cost measuring its error again, exactly where that is cheap
/// ([`remeasure`]).
pub const REMEASURE_SHARE: f64 = 0.1;

/// [`remeasure`] is made only when the exact windows cover at least this share of the
/// beam's directions, so that the fresh sample is at least 4 times as dense as the
/// first on what is left. On long beams the swaps crowd into the grazing directions
/// and this holds (the strip: 94%); on band clouds the swaps, and so the cost, spread
/// over θ, and a tenth of the exact cost buys about a tenth of it.
pub const REMEASURE_MIN_EXACT: f64 = 0.75;

/// Windows per sweep stretch that [`remeasure`] chooses from: on the strip the swaps of
/// the two grazing stretches crowd into their last quarter (the swap density grows as
/// 1/sin² of the angle to the strip), and the three quarters before it are cheap.
const REMEASURE_PARTS: usize = 4;

/// Mixed into the request's seed for the second measurement, so that its directions
/// are drawn afresh.
const REMEASURE_SEED: u64 = 0x5b1d_7a3c_e4f2_9061;

/// A cut as a second measurement judges it.
pub struct JudgedCut<'a, 'b> {
    /// Its exact pieces.
    pub pieces: &'a [u32],
    /// Its approximated boxes.
    pub boxes: &'a [CutBox<'b>],
    /// The coarsest cut's boxes, which the strata follow (as in [`ExactSamples::new`]).
    pub coarse: &'a [CutBox<'b>],
    /// Its exact integral, unnormalised (the kinetic sweep's).
    pub f_cut: f64,
}

/// Measure the error of `cut` again when the first estimate `first` is mostly its
/// sample's noise (z·SE above |Ĉ|, so that it says twice the error or more): exactly
/// on the stretches of θ whose sweep is cheapest, within `budget` (ns, the cost
/// model's), and by a fresh sample of `sampling` on the rest. Made only where the exact
/// windows cover [`REMEASURE_MIN_EXACT`] of the directions, and only on long thin beams
/// (`RequestPieces::is_long_beam`, where the exact path buries hidden ends for the same
/// reason). Returns the new estimate
/// and its sampled directions, or `None` when it was not made.
///
/// Measured on the long strip (4000 occluders between plates 1000 × 1, jittered
/// requests): the first estimate was 12 times the true error (median); the residual's
/// spread lives where lines cross the strip at a slant, the swaps in the 6% of θ
/// where they graze it, and the second estimate is 1.16–2.09 times the true error
/// (median, over 21 pairs of scene and request seeds; every answer covered).
pub fn remeasure(
    scene: &RequestPieces,
    first: &Estimate,
    cut: &JudgedCut,
    budget: f64,
    len1: f64,
    sampling: &Sampling,
    seed: u64,
) -> Option<(Estimate, usize)> {
    // Only long thin beams crowd their swaps into a few directions; elsewhere even
    // pricing the windows (a pass over the ends per window) would cost a sampled
    // answer a third of its time (band 4000, ε .03).
    if !(first.noise > first.correction.abs()) || !(budget > 0.0) || !scene.is_long_beam() {
        return None;
    }
    let windows = scene.stretches(REMEASURE_PARTS);
    let costs = cost::window_exact_ns(scene, &windows, REMEASURE_PARTS);
    let split = split_stretches(&windows, &costs, budget);
    if split.exact_share() < REMEASURE_MIN_EXACT {
        return None;
    }
    Some(split_estimate(
        scene,
        &split,
        cut,
        len1,
        sampling,
        seed ^ REMEASURE_SEED,
    ))
}

/// How far the exact path's answer may be from the true form factor (it equals the
/// independent panel sweep to 1e-12 in the tests): what an error measured against it
/// adds to be an estimate that covers the true error.
pub const EXACT_TOLERANCE: f64 = 1e-12;

/// The θ-windows of a split measurement: `exact` where the exact integral is cheap
/// enough to compute, `sampled` the rest. Both sorted and disjoint (adjacent
/// stretches merged).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Split {
    /// Measured exactly.
    pub exact: Vec<(f64, f64)>,
    /// Sampled.
    pub sampled: Vec<(f64, f64)>,
    /// The predicted cost of the exact windows (ns).
    pub cost: f64,
}

impl Split {
    /// The share of the θ-measure of all the windows that is measured exactly.
    pub fn exact_share(&self) -> f64 {
        let len = |w: &[(f64, f64)]| w.iter().map(|p| p.1 - p.0).sum::<f64>();
        let (e, s) = (len(&self.exact), len(&self.sampled));
        if e + s > 0.0 {
            e / (e + s)
        } else {
            0.0
        }
    }
}

/// Split `stretches` (sorted, as [`RequestPieces::stretches`] gives them) by their
/// predicted exact costs `costs`: the cheapest first into the exact windows while
/// their total stays within `budget`, the others sampled. Where the beam is long,
/// the swaps crowd into the few stretches of grazing directions, and the rest of θ,
/// where most of the residual's spread lives, is nearly free to measure exactly.
pub fn split_stretches(stretches: &[(f64, f64)], costs: &[f64], budget: f64) -> Split {
    let mut order: Vec<usize> = (0..stretches.len().min(costs.len())).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]).then(a.cmp(&b)));
    let mut exact = vec![false; stretches.len()];
    let mut cost = 0.0;
    for k in order {
        if !(cost + costs[k] <= budget) {
            break;
        }
        cost += costs[k];
        exact[k] = true;
    }
    let mut split = Split {
        cost,
        ..Split::default()
    };
    for (k, &w) in stretches.iter().enumerate() {
        let to = if exact[k] {
            &mut split.exact
        } else {
            &mut split.sampled
        };
        match to.last_mut() {
            Some(last) if last.1 == w.0 => last.1 = w.1,
            _ => to.push(w),
        }
    }
    split
}

/// The error of `cut_of` measured exactly over `split.exact` (the exact integrand and
/// the cut's, each by the plain kinetic sweep over those windows) and sampled over
/// `split.sampled` with `sampling`. The exact part
/// has no noise, so where it holds most of the residual's spread the estimate tracks
/// an error far below what the same number of directions over all of θ can see.
pub fn split_estimate(
    scene: &RequestPieces,
    split: &Split,
    cut_of: &JudgedCut,
    len1: f64,
    sampling: &Sampling,
    seed: u64,
) -> (Estimate, usize) {
    let JudgedCut {
        pieces,
        boxes,
        coarse,
        f_cut,
    } = *cut_of;
    let norm = 1.0 / (2.0 * len1);
    let (exact, cut) = if split.exact.is_empty() {
        (0.0, 0.0)
    } else {
        (
            scene
                .integrate(CutRef::EXACT, Sweep::Plain, Some(&split.exact))
                .0,
            scene
                .integrate(CutRef::new(pieces, boxes), Sweep::Plain, Some(&split.exact))
                .0,
        )
    };
    let known = (exact - cut) * norm;
    if split.sampled.is_empty() {
        return (
            Estimate {
                correction: known,
                error: known.abs() + EXACT_TOLERANCE,
                per_box: vec![0.0; boxes.len()],
                ..Estimate::default()
            },
            0,
        );
    }
    let ex = ExactSamples::new_over(scene, &split.sampled, sampling, seed, false, coarse);
    let rest = estimate(scene, &ex, pieces, boxes, len1, sampling.z, false);
    let correction = known + rest.correction;
    let mut est = Estimate {
        correction,
        error: correction.abs() * (1.0 + REL_MARGIN) + rest.noise,
        per_box: vec![0.0; boxes.len()],
        cut_sampled: rest.cut_sampled,
        cut_noise: rest.cut_noise,
        noise: rest.noise,
    };
    // The sample is checked against the cut's exact integral over what it sampled.
    est.error = est.checked((f_cut - cut) * norm);
    est.cut_sampled = rest.cut_sampled + cut * norm;
    (est, ex.points.len())
}

/// The error of the cut made of `pieces` and `boxes` judged by the first draw of each
/// stratum alone (half the directions of the default sample; `ex` from
/// [`ExactSamples::first_draws`] or complete). Each draw stands for its stratum's
/// width h, so Ĉ stays unbiased; one draw a stratum gives no spread, so strata are
/// collapsed in pairs (a, b) with the variance `(h_a² + h_b²)(d_a − d_b)²/2`, whose mean
/// is at least the true one (it adds the difference of the two strata's means).
/// `None` when the strata do not pair up or a stratum has a single draw; otherwise the
/// estimate and `m_cut` at each stratum's first draw (for [`estimate_knowing`]).
pub fn estimate_first_draws(
    scene: &RequestPieces,
    ex: &ExactSamples,
    pieces: &[u32],
    boxes: &[CutBox],
    len1: f64,
    z: f64,
) -> Option<(Estimate, Vec<f64>)> {
    let n = ex.per_stratum;
    if n < 2 || ex.strata < 2 || ex.strata % 2 != 0 || ex.points.len() != n * ex.strata {
        return None;
    }
    let norm = 1.0 / (2.0 * len1);
    if boxes.is_empty() {
        return Some((Estimate::default(), Vec::new()));
    }
    let mut sc = Scratch::default();
    // (h, exact − cut, cut) at each stratum's first draw.
    let draws: Vec<(f64, f64, f64)> = (0..ex.strata)
        .map(|j| {
            let (theta, _, w) = ex.points[j * n];
            let (mc, _) = scene.eval_profile(theta, Some(pieces), boxes, &mut sc, None);
            (w * n as f64, ex.m[j * n] - mc, mc)
        })
        .collect();
    let (mut c, mut cut, mut var, mut cut_var) = (0.0, 0.0, 0.0, 0.0);
    for pair in draws.chunks(2) {
        let (a, b) = (pair[0], pair[1]);
        c += a.0 * a.1 + b.0 * b.1;
        cut += a.0 * a.2 + b.0 * b.2;
        let hh = 0.5 * (a.0 * a.0 + b.0 * b.0);
        var += hh * (a.1 - b.1) * (a.1 - b.1);
        cut_var += hh * (a.2 - b.2) * (a.2 - b.2);
    }
    let se = var.sqrt();
    let est = Estimate {
        correction: c * norm,
        error: (c.abs() * (1.0 + REL_MARGIN) + z * se) * norm,
        per_box: vec![0.0; boxes.len()],
        cut_sampled: cut * norm,
        cut_noise: z * cut_var.sqrt() * norm,
        noise: z * se * norm,
    };
    Some((est, draws.iter().map(|d| d.2).collect()))
}

/// A seed for the sample of one request: the same request, the same directions.
pub fn request_seed(values: &[f64]) -> u64 {
    let mut h = blake3::Hasher::new();
    for v in values {
        h.update(&v.to_bits().to_le_bytes());
    }
    let b = h.finalize();
    u64::from_le_bytes(b.as_bytes()[..8].try_into().expect("8 bytes"))
}

#[cfg(test)]
mod tests {
    use super::{
        estimate, estimate_first_draws, estimate_knowing, split_stretches, Estimate, ExactSamples,
        Sampling,
    };
    use crate::geometry::{DVec2, Segment};
    use crate::visibility::{request_for_tests, CutBox, CutRef, Sweep};

    /// The first draws' estimate (half the directions, strata collapsed in pairs) is
    /// unbiased and its noise covers its miss: over 24 seeds on a band with an extra
    /// absorbing box in the cut (whose error is then known exactly), the estimate is
    /// above the true error every time, Ĉ is within its z·SE of C, and the mean of Ĉ
    /// is within 4 standard errors of the mean of C. It needs pairs of strata with two
    /// draws each.
    #[test]
    fn first_draws_estimate_covers_the_error_and_needs_pairs_of_strata() {
        let (prep, scene) = request_for_tests(
            Segment::from_coords(0.0, 0.0, 1.0, 0.0),
            Segment::from_coords(1.2, 2.0, -0.2, 2.0),
            &crate::scene::generate::band_cloud(300, 9),
        );
        let tau = vec![0.8f32; 64];
        let o = DVec2::new(0.1, 0.9) - prep.origin;
        let boxes = [CutBox {
            min: o,
            max: o + DVec2::new(0.5, 0.2),
            tau_bar: &tau,
            nearest: true,
        }];
        let all: Vec<u32> = (0..scene.piece_count() as u32).collect();
        let norm = 1.0 / (2.0 * prep.len1);
        let c = (scene.integrate(CutRef::EXACT, Sweep::Plain, None).0
            - scene
                .integrate(CutRef::new(&all, &boxes), Sweep::Plain, None)
                .0)
            * norm;
        assert!(c.abs() > 1e-3, "the box must matter: {c}");
        let sampling = Sampling::default();
        let mut sum = (0.0, 0.0);
        let seeds = 24;
        for seed in 0..seeds {
            let ex = ExactSamples::first_draws(&scene, &sampling, seed, &boxes);
            let (est, _) = estimate_first_draws(&scene, &ex, &all, &boxes, prep.len1, sampling.z)
                .expect("32 strata of 2");
            assert!(est.error >= c.abs(), "seed {seed}: {est:?} vs {c}");
            assert!(
                (est.correction - c).abs() <= est.noise,
                "seed {seed}: {est:?} vs {c}"
            );
            sum.0 += est.correction;
            sum.1 += (est.noise / sampling.z).powi(2);
        }
        let (mean, se) = (sum.0 / seeds as f64, sum.1.sqrt() / seeds as f64);
        assert!((mean - c).abs() <= 4.0 * se, "mean {mean} vs {c} (se {se})");
        // Completed, the sample is the full one: the same estimate as `new`'s.
        let mut ex = ExactSamples::first_draws(&scene, &sampling, 5, &boxes);
        ex.complete(&scene);
        let full = ExactSamples::new(&scene, &sampling, 5, false, &boxes);
        assert_eq!(ex.m, full.m);
        assert_eq!(ex.integral, full.integral);
        let (_, first_cut) =
            estimate_first_draws(&scene, &ex, &all, &boxes, prep.len1, 3.0).unwrap();
        let (a, b, c) = (
            estimate(&scene, &ex, &all, &boxes, prep.len1, 3.0, false),
            estimate(&scene, &full, &all, &boxes, prep.len1, 3.0, false),
            estimate_knowing(&scene, &ex, &all, &boxes, prep.len1, 3.0, false, &first_cut),
        );
        assert_eq!((a.correction, a.error), (b.correction, b.error));
        assert_eq!((c.correction, c.error), (b.correction, b.error));
        // Odd strata or one draw a stratum: no first-draws estimate.
        for (strata, per) in [(31, 2), (32, 1)] {
            let s = Sampling {
                strata,
                per_stratum: per,
                z: 3.0,
            };
            let ex = ExactSamples::first_draws(&scene, &s, 1, &boxes);
            assert!(estimate_first_draws(&scene, &ex, &all, &boxes, prep.len1, 3.0).is_none());
        }
    }

    /// The split measurement takes the cheapest stretches first while they fit the
    /// budget, merges neighbours into windows, and leaves the rest to be sampled.
    #[test]
    fn split_takes_the_cheapest_stretches_within_the_budget_and_merges_neighbours() {
        let st = [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 4.0), (5.0, 6.0)];
        let costs = [1.0, 2.0, 100.0, 1.0, 3.0];
        let s = split_stretches(&st, &costs, 4.5);
        assert_eq!(s.exact, vec![(0.0, 2.0), (3.0, 4.0)]);
        assert_eq!(s.sampled, vec![(2.0, 3.0), (5.0, 6.0)]);
        assert_eq!(s.cost, 4.0);
        assert!((s.exact_share() - 3.0 / 5.0).abs() < 1e-15);
        // Ties go by position; a zero budget measures nothing exactly.
        let s = split_stretches(&st, &[1.0; 5], 2.0);
        assert_eq!(s.exact, vec![(0.0, 2.0)]);
        let s = split_stretches(&st, &costs, 0.0);
        assert!(s.exact.is_empty() && s.exact_share() == 0.0);
        assert_eq!(s.sampled, vec![(0.0, 4.0), (5.0, 6.0)]);
        // A NaN budget (a cost model gone wrong) measures nothing exactly either.
        assert!(split_stretches(&st, &costs, f64::NAN).exact.is_empty());
        let s = split_stretches(&st, &costs, 1e9);
        assert!(s.sampled.is_empty() && s.exact_share() == 1.0);
    }

    /// The room regression: the check of a sample against the cut's exact integral
    /// added its whole miss, the noise of `m_cut`'s own sample, and made an estimate
    /// 5000 times the true error. A miss within `cut_noise` (z standard errors of
    /// that sample) is not added; a larger one (draws that never saw where the cut's
    /// integrand lives, e.g. all zero while the cut transmits) still is, in full.
    #[test]
    fn check_adds_a_miss_only_beyond_the_samples_noise() {
        let est = Estimate {
            correction: 1e-5,
            error: 2e-5,
            per_box: Vec::new(),
            cut_sampled: 0.5,
            cut_noise: 1e-3,
            noise: 1e-5,
        };
        assert_eq!(est.checked(0.5), 2e-5);
        assert_eq!(est.checked(0.5 + 0.9e-3), 2e-5);
        assert_eq!(est.checked(0.5 - 0.9e-3), 2e-5);
        for f_cut in [0.5 + 2e-3, 0.5 - 2e-3] {
            let miss = (f_cut - 0.5f64).abs();
            assert_eq!(est.checked(f_cut), 2e-5 + miss);
        }
        // A sample with no spread (every draw the same, say 0) trusts nothing.
        let blind = Estimate {
            cut_noise: 0.0,
            cut_sampled: 0.0,
            ..est
        };
        assert_eq!(blind.checked(1e-6), 2e-5 + 1e-6);
    }
}
