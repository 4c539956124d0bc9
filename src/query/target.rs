//! The target policy (docs/design.md §5.1): start from the coarsest cut, measure its
//! error by sampling the exact integrand, open the clusters that carry most of it, until
//! the estimate meets the target; a hull whose exact sweep is predicted cheaper than
//! measuring is answered exactly, and so is a query whose measuring runs over budget.

use super::answer::{Answer, StopReason};
use super::estimate::{self, Estimate, ExactSamples, Sampling};
use super::request::RequestGeometry;
use super::walk::{cut_boxes, cut_pieces, node_bound, Cut, Walk};
use super::{cost, QueryError, Target};
use crate::geometry::DVec2;
use crate::visibility::{CutBox, CutRef, RequestPieces, Sweep};

/// Directions of the first measurement of a cut: the default sampling's strata times
/// its draws a stratum, also the fixed budget of an ε answer's estimate. A target
/// query adds strata only while the noise of the estimate, not the cut's error, keeps
/// it above the target.
pub const SAMPLE_DIRECTIONS: usize = estimate::STRATA * estimate::PER_STRATUM;

/// Most strata of a target query's sample (its finest: 4 × the first).
const MAX_STRATA: usize = 4 * estimate::STRATA;

/// Most refinement rounds of a target query (each opens at least one cluster); a query
/// that uses them all answers exactly instead.
const MAX_ROUNDS: usize = 64;

/// A target query may spend this share of the predicted exact cost measuring cuts;
/// past it, it answers exactly, so that it never costs much more than `--exact`
/// (at most 1 + this share of it, as far as the prediction holds). A tenth was
/// measured on every family (`bench_targets`): the lattice's targets went from
/// 1.22–1.24× the exact time to 0.82–1.00×, but band clouds of 4000 occluders lost
/// their approximate answers (2 of 54 targets of 3e-3 to 3e-4 stopped by the target
/// instead of a quarter or more), so it stays a fifth.
const MEASURE_SHARE: f64 = 0.2;

/// How far the quick prediction of the exact cost must clear the first measurement's
/// budget for the query to answer exactly without the full prediction: the two were
/// within 0.96–1.26 of each other on every family of `bench_targets` (the quick one
/// leaning high), and where it decided the first measurement cost at least 1.7 times
/// its share of the full prediction, so a quarter is
/// margin enough, and the decision is the full prediction's.
const QUICK_MARGIN: f64 = 1.25;

/// The coarsest cut's estimate past which a target query gives up measuring at once
/// (in units of the target), and the estimate past which it gives up once the cut's
/// sweep costs [`LATE_SWEEP`] of the exact answer.
const HOPELESS_FIRST: f64 = 30.0;
const HOPELESS_LATE: f64 = 3.0;
const LATE_SWEEP: f64 = 0.25;

/// A refinement round opens the clusters that carry this share of the attributed error
/// (at least one): measured on band 4000 against 50% and 95%, fewest sampling rounds for
/// the least over-refinement (1e-3: 322 ms against 519 ms and 292 ms; 1e-2: 52 ms
/// against 104 ms at 95%).
const REFINE_SHARE: f64 = 0.8;

/// A target query: predict the exact sweep's cost and a measurement's; if measuring
/// cannot pay, answer exactly at once. Otherwise start from the coarsest cut, measure
/// its error, and either open the clusters that carry most of it or (when the sample's
/// noise dominates) sample more strata, until the estimate is below the target; past
/// the measuring budget or the last round, answer exactly.
pub(super) fn query_target<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk<'_, D>,
    target: Target,
    sampling: &Sampling,
    seed: u64,
    ans: &mut Answer,
) -> Result<(), QueryError> {
    let scene = RequestPieces::new(&geo.prep, &walk.blockers);
    let t0 = std::time::Instant::now();
    let outcome = measure(&scene, geo.prep.len1, walk, target, sampling, seed, ans)?;
    ans.estimate_s = t0.elapsed().as_secs_f64();
    answer(geo, scale, walk, &scene, target, outcome, ans)
}

/// How a target query ends.
enum Outcome<'a> {
    /// Nothing is approximated: this cut (whose counts the answer reports) holds every
    /// leaf under the hull, and the answer is exact.
    Exact(Cut),
    /// Measuring did not reach the target within its budget or its rounds: the exact
    /// answer, from a cut opened to its leaves.
    GaveUp,
    /// The cut of this round meets the target: `f_cut` is its exact integral
    /// (normalised), `est` its measured error.
    Met {
        round: Round<'a>,
        est: Estimate,
        f_cut: f64,
    },
}

/// What one round of measuring decided.
enum Step {
    /// The estimate, checked against the cut's exact integral (`total`, unnormalised),
    /// meets the target.
    Met(Estimate, f64),
    /// The sample's noise keeps the estimate above the target: more strata were drawn,
    /// the same cut is measured again.
    Resampled,
    /// The cut errs: open the clusters that carry most of these shares of its error.
    Refine(Vec<f64>),
    /// Measuring no longer fits the budget.
    GiveUp,
}

/// A target query's budget, in predicted nanoseconds: measuring may spend
/// [`MEASURE_SHARE`] of the exact answer's cost, and nothing it does may make the
/// approximate answer dearer than the exact one.
struct Budget {
    /// The exact answer's predicted cost.
    exact_ns: f64,
    /// Past this, measuring stops.
    measure_ns: f64,
    /// What has been spent.
    spent_ns: f64,
}

impl Budget {
    fn new(exact_ns: f64) -> Self {
        Budget {
            exact_ns,
            measure_ns: MEASURE_SHARE * exact_ns,
            spent_ns: 0.0,
        }
    }

    /// Whether spending `costs` (added in order) would pass the exact answer's cost.
    fn exceeds(&self, costs: &[f64]) -> bool {
        costs.iter().fold(self.spent_ns, |s, c| s + c) > self.exact_ns
    }

    fn spend(&mut self, ns: f64) {
        self.spent_ns += ns;
    }

    /// Measuring has used its share.
    fn measuring_done(&self) -> bool {
        self.spent_ns > self.measure_ns
    }
}

/// The cut being measured, and what is known of it (each computed once per cut: more
/// strata on the same cut reuse them).
struct Round<'a> {
    cut: Cut,
    boxes: Vec<CutBox<'a>>,
    pieces: Vec<u32>,
    /// The predicted cost of its kinetic sweep (which its answer and its check need).
    sweep_ns: f64,
    /// Its exact integral, once swept.
    swept: Option<f64>,
}

impl Round<'_> {
    /// Ends a direction of this cut sorts.
    fn ends(&self) -> usize {
        2 * self.pieces.len() + 8 * self.boxes.len() + 4
    }
}

/// A target query's measuring state: the exact integrand's sample, the budget and the
/// rounds used.
struct Measure<'s, 'w, 'a, D: AsRef<[u8]>> {
    scene: &'s RequestPieces,
    walk: &'w Walk<'a, D>,
    target: Target,
    len1: f64,
    seed: u64,
    /// The sampling asked for (a second measurement starts from it again).
    asked: Sampling,
    /// The sampling in use (strata doubled while noise dominates).
    samp: Sampling,
    /// Ends a direction of the whole hull sorts.
    ends: usize,
    hull: [DVec2; 4],
    panels: Vec<(f64, f64)>,
    /// The coarsest cut's boxes: the strata follow where they can err (opened
    /// clusters' residual lies inside their parents' spans and directions).
    coarse: Vec<CutBox<'a>>,
    ex: ExactSamples,
    budget: Budget,
    rounds: usize,
}

/// Measure cuts until one meets the target or measuring stops paying; sets
/// `ans.samples` (the directions sampled) where something was measured.
fn measure<'a, D: AsRef<[u8]>>(
    scene: &RequestPieces,
    len1: f64,
    walk: &Walk<'a, D>,
    target: Target,
    sampling: &Sampling,
    seed: u64,
    ans: &mut Answer,
) -> Result<Outcome<'a>, QueryError> {
    // The first measurement samples the exact integrand and the coarsest cut.
    let first = 2.0
        * cost::sampling_ns(
            sampling.strata * sampling.per_stratum,
            2 * walk.blockers.len() + 4,
        );
    // Decided early where the quick prediction says by a margin that measuring cannot
    // pay: the full prediction (a pass over every end and a sort of 256 a stretch) was
    // 11–35% of the exact answer's instructions on the cheap families, which then
    // answer exactly anyway.
    let quick = cost::quick_exact_ns(scene, walk.blockers.len());
    if quick.is_some_and(|q| QUICK_MARGIN * MEASURE_SHARE * q < first) {
        let mut cut = Cut::default();
        cut.add(walk, 0, &mut |_| Ok(false))?;
        return Ok(Outcome::Exact(cut));
    }
    let predicted = cost::predict(scene, walk.blockers.len());
    let mut budget = Budget::new(predicted.exact_ns);
    let approximate = first <= budget.measure_ns;
    let mut cut = Cut::default();
    cut.add(walk, 0, &mut |_| Ok(approximate))?;
    if cut.boxes.is_empty() {
        return Ok(Outcome::Exact(cut));
    }
    let coarse = cut_boxes(walk, &cut, true)?;
    let ex = ExactSamples::new(scene, sampling, seed, true, &coarse);
    budget.spend(cost::sampling_ns(ex.points.len(), predicted.ends));
    let mut m = Measure {
        scene,
        walk,
        target,
        len1,
        seed,
        asked: *sampling,
        samp: *sampling,
        ends: predicted.ends,
        hull: scene.hull_points(),
        panels: scene.beam_panels(),
        coarse,
        ex,
        budget,
        rounds: 0,
    };
    let mut round = m.round(cut)?;
    loop {
        match m.step(&mut round)? {
            Step::Met(est, total) => return Ok(m.confirm(round, est, total, ans)),
            Step::GiveUp => return Ok(Outcome::GaveUp),
            Step::Resampled => {}
            Step::Refine(per_box) => {
                let mut cut = round.cut;
                open_largest_shares(walk, &mut cut, &per_box)?;
                if cut.boxes.is_empty() {
                    ans.samples = m.ex.points.len();
                    return Ok(Outcome::Exact(cut));
                }
                round = m.round(cut)?;
            }
        }
    }
}

impl<'a, D: AsRef<[u8]>> Measure<'_, '_, 'a, D> {
    fn norm(&self) -> f64 {
        1.0 / (2.0 * self.len1)
    }

    /// The absolute error the target allows, by the sample's estimate of F.
    fn allowed(&self) -> f64 {
        self.target.allowed(self.ex.integral * self.norm())
    }

    /// A new cut to measure: its boxes, its pieces and the price of its sweep.
    fn round(&self, cut: Cut) -> Result<Round<'a>, QueryError> {
        let boxes = cut_boxes(self.walk, &cut, true)?;
        let pieces = cut_pieces(self.scene, self.walk, &cut);
        let ends = self.scene.end_points(Some(&pieces), &boxes);
        let sweep_ns = cost::cut_sweep_ns(&self.hull, &self.panels, &ends);
        Ok(Round {
            cut,
            boxes,
            pieces,
            sweep_ns,
            swept: None,
        })
    }

    /// One round: measure the cut `r`, check an estimate that meets the target
    /// against the cut's exact integral, and otherwise decide between more strata and
    /// a finer cut.
    fn step(&mut self, r: &mut Round<'a>) -> Result<Step, QueryError> {
        // Finer cuts hold more ends and cost more, so once this one's sweep does not
        // fit in what the exact answer would cost, none will.
        if self.budget.exceeds(&[r.sweep_ns]) {
            return Ok(Step::GiveUp);
        }
        self.budget
            .spend(cost::sampling_ns(self.ex.points.len(), r.ends()));
        let mut est = estimate::estimate(
            self.scene,
            &self.ex,
            &r.pieces,
            &r.boxes,
            self.len1,
            self.samp.z,
            true,
        );
        let allowed = self.allowed();
        if est.error <= allowed {
            // Checked against the cut's exact integral: a sample that misses where
            // the cut's integrand lives cannot be trusted to have seen its error.
            let Some(total) = self.swept(r) else {
                return Ok(Step::GiveUp);
            };
            est.error = est.checked(total * self.norm());
            if est.error <= allowed {
                return Ok(Step::Met(est, total));
            }
        }
        if self.rounds == MAX_ROUNDS || self.budget.measuring_done() || self.hopeless(r, &est) {
            return Ok(Step::GiveUp);
        }
        self.rounds += 1;
        // The noise alone (z·SE) would miss the target while the sampled error is
        // within it: more strata, not a finer cut.
        let noise = est.error - est.correction.abs();
        if noise > 0.5 * allowed
            && est.correction.abs() < 0.5 * allowed
            && self.samp.strata < MAX_STRATA
        {
            return Ok(self.resample(r));
        }
        Ok(Step::Refine(est.per_box))
    }

    /// Whether this cut's estimate says measuring will not pay (docs/design.md §5.1):
    /// the coarsest cut errs by more than [`HOPELESS_FIRST`] times the target, or a cut
    /// whose sweep already costs [`LATE_SWEEP`] of the exact answer still errs by more
    /// than [`HOPELESS_LATE`] times it. Answering exactly then costs what the rounds
    /// it saves would have.
    fn hopeless(&self, r: &Round<'a>, est: &Estimate) -> bool {
        let ratio = est.error / self.allowed();
        (self.rounds == 0 && ratio > HOPELESS_FIRST)
            || (r.sweep_ns > LATE_SWEEP * self.budget.exact_ns && ratio > HOPELESS_LATE)
    }

    /// The cut's exact integral (unnormalised), swept once; `None` where the sweep
    /// would make the approximate answer dearer than the exact one (a failed check is
    /// rare: it costs both).
    fn swept(&mut self, r: &mut Round<'a>) -> Option<f64> {
        if let Some(total) = r.swept {
            return Some(total);
        }
        if self.budget.exceeds(&[r.sweep_ns]) {
            return None;
        }
        let (total, _) = self
            .scene
            .integrate(CutRef::new(&r.pieces, &r.boxes), Sweep::Plain, None);
        self.budget.spend(r.sweep_ns);
        r.swept = Some(total);
        Some(total)
    }

    /// Twice the strata, if the doubled sample and then this cut's sweep still come in
    /// under the exact answer (band 16000 at 1e-3 doubled twice, 240 ms, to find the
    /// sweep no longer fitted).
    fn resample(&mut self, r: &Round<'a>) -> Step {
        let more = cost::sampling_ns(2 * self.ex.points.len(), self.ends)
            + cost::sampling_ns(2 * self.ex.points.len(), r.ends());
        if self.budget.exceeds(&[more, r.sweep_ns]) {
            return Step::GiveUp;
        }
        self.samp.strata *= 2;
        self.ex = ExactSamples::new(self.scene, &self.samp, self.seed, true, &self.coarse);
        self.budget
            .spend(cost::sampling_ns(self.ex.points.len(), self.ends));
        Step::Resampled
    }

    /// The target is met, but perhaps by an estimate that is mostly the sample's
    /// noise: measured again where that is cheap (within what is left under the exact
    /// answer's cost). If the better measurement says the target is not met, the
    /// answer is exact.
    fn confirm(
        &self,
        r: Round<'a>,
        mut est: Estimate,
        total: f64,
        ans: &mut Answer,
    ) -> Outcome<'a> {
        let n = self.ex.points.len();
        ans.samples = n;
        let redo = cost::sampling_ns(n, self.ends) + cost::sampling_ns(n, r.ends());
        let exact = self.budget.exact_ns;
        let budget = (estimate::REMEASURE_SHARE * exact).min(exact - self.budget.spent_ns - redo);
        let cut_of = estimate::JudgedCut {
            pieces: &r.pieces,
            boxes: &r.boxes,
            coarse: &self.coarse,
            f_cut: total,
        };
        let again = estimate::remeasure(
            self.scene,
            &est,
            &cut_of,
            budget,
            self.len1,
            &self.asked,
            self.seed,
        );
        if let Some((tight, n)) = again {
            ans.samples += n;
            if tight.error <= self.allowed() {
                est = tight;
            } else {
                return Outcome::GaveUp;
            }
        }
        Outcome::Met {
            round: r,
            est,
            f_cut: total * self.norm(),
        }
    }
}

/// Fill the answer from how the query ended.
fn answer<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk<'_, D>,
    scene: &RequestPieces,
    target: Target,
    outcome: Outcome<'_>,
    ans: &mut Answer,
) -> Result<(), QueryError> {
    let (cut, met) = match outcome {
        Outcome::Exact(cut) => (cut, None),
        Outcome::GaveUp => {
            let mut cut = Cut::default();
            cut.add(walk, 0, &mut |_| Ok(false))?;
            ans.samples = 0;
            (cut, None)
        }
        Outcome::Met { round, est, f_cut } => (round.cut, Some((est, f_cut))),
    };
    ans.clusters_visited = cut.visited;
    ans.leaves_opened = cut.leaves.len();
    ans.clusters_approximated = cut.boxes.len();
    ans.segments = cut.blocker_count(walk);
    let Some((est, f)) = met else {
        // Nothing approximated: the exact integral of what the hull holds, by the
        // exact path's own choice of sweep (hidden ends taken out on long thin beams),
        // so that answering exactly here costs what `query_exact` costs.
        let (total, _) = scene.integrate(CutRef::EXACT, Sweep::Auto, None);
        // Times 1/(2|S1|), not divided by 2|S1|: the same bits as the measured path.
        ans.form_factor = (total * (1.0 / (2.0 * geo.prep.len1))).clamp(0.0, 1.0);
        ans.stopped_by = StopReason::Exact;
        return Ok(());
    };
    // The cut was integrated exactly by the kinetic sweep (measured faster than the
    // certified per-direction integration on cuts with many boxes, whose corners
    // multiply the kinks to certify); the estimate sampled the same cut (τ̄ of the
    // nearest table sample, as the sweep uses it).
    ans.form_factor = f.clamp(0.0, 1.0);
    ans.correction = est.correction;
    ans.error_estimate = est.error;
    for &i in &cut.boxes {
        ans.error_bound += node_bound(geo, scale, &walk.nodes[i])?;
    }
    ans.error_bound = super::answer::capped_bound(ans.error_bound);
    ans.stopped_by = if ans.error_estimate <= target.allowed(ans.form_factor) {
        StopReason::Target
    } else {
        StopReason::Rounds
    };
    Ok(())
}

/// Open the clusters of the cut that carry [`REFINE_SHARE`] of the attributed error
/// `per_box` (at least one): they leave the cut, and their children enter it.
fn open_largest_shares<D: AsRef<[u8]>>(
    walk: &Walk<'_, D>,
    cut: &mut Cut,
    per_box: &[f64],
) -> Result<(), QueryError> {
    let mut order: Vec<usize> = (0..cut.boxes.len()).collect();
    order.sort_by(|&a, &b| per_box[b].total_cmp(&per_box[a]).then(a.cmp(&b)));
    let total: f64 = per_box.iter().sum();
    let mut acc = 0.0;
    let mut open = Vec::new();
    for &k in &order {
        if !open.is_empty() && acc >= REFINE_SHARE * total {
            break;
        }
        acc += per_box[k];
        open.push(k);
    }
    open.sort_unstable();
    let opened: Vec<usize> = open.iter().map(|&k| cut.boxes[k]).collect();
    for k in open.into_iter().rev() {
        cut.boxes.remove(k);
    }
    for i in opened {
        for &c in &walk.nodes[i].children {
            cut.add(walk, c, &mut |_| Ok(true))?;
        }
    }
    Ok(())
}
