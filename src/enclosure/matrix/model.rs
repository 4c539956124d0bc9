//! What the matrix is and how to ask for it: the options, the result and its identities.

/// How to compute the matrix.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MatrixOptions<'a> {
    /// Largest accepted error estimate of any entry (sampled path); `None`:
    /// [`DEFAULT_MAX_ERROR`].
    pub max_error: Option<f64>,
    /// The exact sweep, the sampled path, or whichever costs less.
    pub method: Method,
    /// Post-process the matrix to satisfy reciprocity or closure exactly.
    pub enforce: Option<Enforce>,
    /// Told `(chunks of directions done, chunks)` now and then from worker threads;
    /// each pass of the sampled path counts again from 0.
    pub progress: crate::progress::Progress<'a>,
}

/// Which computation gives the matrix.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// The exact sweep where it is predicted to cost less than sampling to `max_error`
    /// (see [`exact_is_cheaper_for`](super::exact_is_cheaper_for)), the sampled path elsewhere.
    #[default]
    Auto,
    /// The kinetic sweep of line space: exact up to rounding, `O(E² d)` for `E` end
    /// points and `d` pieces per line (`max_error` is then ignored).
    Exact,
    /// Sampled directions, doubled until every estimate is below `max_error`.
    Sampled,
}

/// Identities imposed on the computed matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Enforce {
    /// `A_i F_ij = A_j F_ji`: replace both by their mean.
    Reciprocity,
    /// Rows sum to 1 (closed enclosure with nothing absorbing inside) while keeping
    /// reciprocity: symmetric scaling `x_i G_ij x_j` of `G_ij = A_i F_ij`.
    Closure,
}

/// Default `max_error` of the fast path.
pub const DEFAULT_MAX_ERROR: f64 = 1e-5;
/// Directions of the first pass of the fast path.
pub const START_DIRECTIONS: usize = 256;
/// The fast path gives up (with
/// [`MatrixError::NotConverged`](super::MatrixError::NotConverged)) beyond this many.
pub const MAX_DIRECTIONS: usize = 1 << 18;
/// Largest number of swaps (about `E²/2` for `E` end points) the exact sweep accepts:
/// beyond it the sweep would run for hours.
pub const MAX_EXACT_SWAPS: u64 = 1 << 34;

/// The K × K view-factor matrix of a set of surfaces.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    /// Surface names, one per row (of combined surfaces: the first member's).
    pub names: Vec<String>,
    /// Surface lengths `A_i`, in scene units (of combined surfaces: the sum).
    pub lengths: Vec<f64>,
    /// Row-major, `f[i * K + j] = F_ij`, the fraction of what leaves the front of
    /// surface i that reaches the front of surface j.
    pub f: Vec<f64>,
    /// Same shape: an estimate of `|F_ij - exact|`. From the sampled path, the size of
    /// the fine−coarse differences, fitted so that at least 95% of the entries that err
    /// are within theirs and every entry within the largest (docs/design.md §5.3);
    /// from the exact sweep, an estimate of the rounding of the sums.
    pub error_estimate: Vec<f64>,
    /// Whether the exact sweep computed it (else the sampled path).
    pub exact: bool,
    /// θ-samples of the last pass (exact sweep: swaps followed).
    pub directions: usize,
    /// Wall-clock time of the computation in seconds.
    pub time_s: f64,
}

impl Matrix {
    /// Number of surfaces K.
    pub fn k(&self) -> usize {
        self.names.len()
    }
    /// `F_ij`: the fraction of what leaves surface i that reaches surface j.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.f[i * self.k() + j]
    }
    /// `Σ_j F_ij`: 1 for a closed enclosure with nothing absorbing inside, in exact arithmetic.
    pub fn row_sum(&self, i: usize) -> f64 {
        let k = self.k();
        self.f[i * k..(i + 1) * k].iter().sum()
    }
    /// `max |A_i F_ij - A_j F_ji|` over all pairs.
    pub fn reciprocity_defect(&self) -> f64 {
        let k = self.k();
        let mut worst = 0.0f64;
        for i in 0..k {
            for j in i + 1..k {
                let d = (self.lengths[i] * self.get(i, j) - self.lengths[j] * self.get(j, i)).abs();
                worst = worst.max(d);
            }
        }
        worst
    }
    /// The largest entry of `error_estimate`.
    pub fn max_error_estimate(&self) -> f64 {
        self.error_estimate.iter().cloned().fold(0.0, f64::max)
    }
}
