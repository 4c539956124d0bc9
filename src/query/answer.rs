//! The answer to one request, and the names of what decided it. An answer is built in
//! one place ([`Answer::for_options`], [`Answer::for_exact`]); the query fills in what
//! it measured.

use std::fmt;

use super::{Criterion, QueryOptions, Target};

/// Why a query stopped refining. Displays and serializes as `exact`, `eps`, `target`
/// or `rounds`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StopReason {
    /// Nothing was approximated: the answer is exact.
    Exact,
    /// The paper's criterion decided the cut (an ε query).
    Eps,
    /// The estimated error reached the target.
    Target,
    /// A target query used its most refinement rounds, or the estimate met the target
    /// for the sampled F but not for the final one: the estimate is above the target.
    Rounds,
}

impl StopReason {
    /// The name printed by the CLI and written in the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::Exact => "exact",
            StopReason::Eps => "eps",
            StopReason::Target => "target",
            StopReason::Rounds => "rounds",
        }
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What decided an answer's cut. Displays and serializes as `paper`, `bound`, `target`
/// or `exact`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CutCriterion {
    /// The paper's Γ < ε ([`Criterion::Paper`]).
    Paper,
    /// The line-space bound < ε ([`Criterion::Bound`]).
    Bound,
    /// The measured error against a target.
    Target,
    /// Nothing: the exact path ignored the tables.
    Exact,
}

impl CutCriterion {
    /// The name written in the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            CutCriterion::Paper => "paper",
            CutCriterion::Bound => "bound",
            CutCriterion::Target => "target",
            CutCriterion::Exact => "exact",
        }
    }
}

impl fmt::Display for CutCriterion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl From<Criterion> for CutCriterion {
    fn from(c: Criterion) -> Self {
        match c {
            Criterion::Paper => CutCriterion::Paper,
            Criterion::Bound => CutCriterion::Bound,
        }
    }
}

/// The target as the JSON has always written it: `["max_error", E]`.
fn target_pair<S: serde::Serializer>(t: &Option<Target>, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&t.map(|t| (t.name(), t.value())), s)
}

/// One answer.
///
/// `error_estimate` estimates `|form_factor − F_exact|` from a stratified sample of the
/// exact integrand (docs/design.md §5.1): `|Ĉ| + 3·SE` of the sampled correction Ĉ (the
/// cut itself is integrated exactly, so there is no θ-integration error to add).
/// `error_bound` is the worst-case line-space bound
/// summed over the approximated clusters (`δθ √δρ (R1 + R2) / |S1|`, docs/design.md §5;
/// 1 when the tables have no angular scale wide enough, or when the sum exceeds 1: a
/// form factor and its exact value both lie in [0, 1], so their difference is at most
/// 1 and the bound is always a finite number). Both are 0 when nothing was approximated.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Answer {
    /// F(S1 → S2) of the cut (exact when nothing was approximated).
    pub form_factor: f64,
    /// Estimate of `|form_factor − F_exact|` (see above).
    pub error_estimate: f64,
    /// Worst-case bound of the same error (see above).
    pub error_bound: f64,
    /// Ĉ: the sampled estimate of `F_exact − form_factor` (0 if nothing approximated).
    /// `form_factor + correction` is usually closer to the truth; its own error is
    /// of the order of the standard error, which is not reported separately.
    pub correction: f64,
    /// Clusters whose criterion was evaluated or that were refined because their box
    /// meets S1' or S2' (culled clusters are not counted).
    pub clusters_visited: usize,
    /// Clusters replaced by their mean transmittance.
    pub clusters_approximated: usize,
    /// Leaves whose exact segments entered the integral.
    pub leaves_opened: usize,
    /// Exact segments that entered the integral.
    pub segments: usize,
    /// ε of the request (0 for a target query).
    pub eps: f64,
    /// The target, if one was asked (serialized as `["max_error", E]` or
    /// `["max_rel_error", R]`).
    #[serde(serialize_with = "target_pair")]
    pub target: Option<Target>,
    /// Why refining stopped.
    pub stopped_by: StopReason,
    /// Directions sampled for the estimate (both samples' when a noisy first estimate
    /// was measured again, docs/design.md §5.1). 0 when something was approximated means
    /// the error was measured against the exact answer, predicted cheaper than
    /// sampling it: `error_estimate` is then the true error (plus 1e-12, the exact
    /// path's tolerance) and `form_factor + correction` the exact form factor.
    pub samples: usize,
    /// Computed by the exact path (`--exact`), ignoring the tables.
    pub exact: bool,
    /// What decided the cut.
    pub criterion: CutCriterion,
    /// Wall-clock time of the query, in seconds.
    pub time_s: f64,
    /// Of `time_s`, the seconds spent sampling the error estimate (and, for a target
    /// query, predicting the costs). Not written in the JSON (its bytes are unchanged).
    #[serde(skip)]
    pub estimate_s: f64,
}

impl Answer {
    /// The answer to `opts` before anything is measured: nothing approximated, no
    /// form factor yet.
    pub(crate) fn for_options(opts: &QueryOptions) -> Answer {
        match opts.target {
            Some(target) => Answer {
                target: Some(target),
                criterion: CutCriterion::Target,
                ..Answer::blank()
            },
            None => Answer {
                // ε = -0 is ε = 0 (IEEE equal, and the same cut): said as 0, so that
                // no answer echoes a sign its request could not mean.
                eps: if opts.eps == 0.0 { 0.0 } else { opts.eps },
                criterion: opts.criterion.into(),
                ..Answer::blank()
            },
        }
    }

    /// The answer of the exact path, which ignores the tables, before it is computed.
    pub(crate) fn for_exact() -> Answer {
        Answer {
            exact: true,
            criterion: CutCriterion::Exact,
            ..Answer::blank()
        }
    }

    fn blank() -> Answer {
        Answer {
            form_factor: 0.0,
            error_estimate: 0.0,
            error_bound: 0.0,
            correction: 0.0,
            clusters_visited: 0,
            clusters_approximated: 0,
            leaves_opened: 0,
            segments: 0,
            eps: 0.0,
            target: None,
            stopped_by: StopReason::Exact,
            samples: 0,
            exact: false,
            criterion: CutCriterion::Exact,
            time_s: 0.0,
            estimate_s: 0.0,
        }
    }
}

/// A worst-case bound as the answer reports it: at most 1 (a form factor and its exact
/// value both lie in [0, 1]), so never infinite or NaN (which JSON writes as `null`).
pub(super) fn capped_bound(b: f64) -> f64 {
    if b <= 1.0 {
        b
    } else {
        1.0
    }
}
