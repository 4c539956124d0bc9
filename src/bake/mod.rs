//! The bake (docs/design.md §3, §4): hierarchy, directional density propagated bottom-up,
//! wavelet filtering, and per-cluster θ-tables.
//!
//! # What is computed
//!
//! θ samples are `θ_i = i π / n_theta`. Everything at one θ is independent of every
//! other θ, so the first pass runs the θ samples in parallel (rayon), each producing its
//! own results; nothing is ever summed across threads, so the tables are bit-identical
//! whatever the thread count.
//!
//! At one θ, every node's directional density is built exactly (see `bake/density.rs`):
//! a leaf's from its segments, an internal node's by merging its children's sorted
//! event lists, each shifted into the parent's frame by `(c_i - c)·u(θ)`. A child's
//! list is dropped once merged, so a θ pass holds at most two events per segment.
//! From the exact piecewise-constant `τ = exp(-D)` (0 under an opaque segment):
//!
//! - `TAU_BAR`: `τ̄ = (1/w) ∫_{|r|<=w/2} τ dr`, `w = W|cos θ| + H|sin θ|`, exact.
//! - `R2_EXACT`: `sqrt(∫_{|r|<=w/2} (τ - τ̄)² dr)`, exact.
//! - A box of zero width at θ (all its segments on one line parallel to the lines of
//!   θ; it happens at θ = 0 for a cluster of collinear vertical segments): `τ̄` is the
//!   limit of `τ̄(θ')` as `θ' → θ`, which is the mean of the transmittance along the box
//!   (along `v(θ)`); `R2_EXACT` and `R2_FILTERED` are their limit, 0.
//!
//! The filtered density (docs/design.md §4) lives on a fixed grid per cluster: `n_r` equal
//! cells over `[-R, R]`, `R` half the box diagonal (so rows at every θ share one grid,
//! and the θ + π symmetry `τ(r, θ + π) = τ(-r, θ)` is a reversal of the cells). The
//! cells hold the averages of the *capped* density: every opaque segment counts for
//! `density_cap`, every other segment for `min(d, density_cap)` (the default cap, 1, is
//! measured below). The averaging Haar
//! transform of the `n_r` cells is filtered as documented in `bake/wavelet.rs`: with
//! `n_r = 2^J`, the levels `j = 0 .. J-1` (level `j` compares the halves of blocks of
//! width `2R / 2^j`) are kept for `j < k` and dropped for `j >= k`. The result is
//! constant on `2^k` blocks of width `2R / 2^k` (the cluster's diagonal over `2^k`),
//! each holding its cells' mean; `k = 0` keeps only the mean, `k = J` is the identity.
//! `τ_f = exp(-D_f)` on those blocks gives:
//!
//! - `R2_FILTERED`: `sqrt(∫_{|r|<=w/2} (τ_f - mean_w τ_f)² dr)`, the blocks that the
//!   interval only partly covers weighted by their overlap.
//! - `R1_FIRST + m`, `m < r1_scales`: the max over `|j - i| <= 2^m` (θ_j wrapping
//!   around π with the reversal) of `‖τ_f(·, θ_j) - τ_f(·, θ_i)‖_L2([-R, R])`, i.e.
//!   `R1` for `Δθ_m = 2^m π / n_theta`.
//!
//! Only the `2^k` block values of each row are kept per node and θ (that is all that
//! the inverse transform leaves), which is what the second pass needs to compute R1:
//! `internal nodes × n_theta × 2^k` `f32` on top of the tables themselves.
//!
//! Since the averaging Haar filter leaves exactly the block means, the bake
//! integrates the `2^k` block means of the capped density straight from the events
//! (`RowPath::Direct` in `bake/tables.rs`). The literal path, `n_r` cell averages, forward
//! transform, filter, inverse (`RowPath::Wavelet`, compiled for the tests only), gives the same tables
//! (the bake's unit tests check it at every k: 711 of 967680 values differ, in the last
//! bit) and costs 21% more bake time (criterion, 10^4 segments: 699 ms against
//! 578 ms), so it serves as the check. Either way the tables do not depend on `n_r`
//! beyond its bound `k <= log2 n_r`.
//!
//! # The density cap
//!
//! `τ_f = exp(-mean of D)` over a cell is not the mean of `τ` over it (Jensen: it is
//! darker), and the cap decides by how much. For opaque segments placed at random,
//! the number of them that a line crosses is Poisson, and the expected mean
//! transmittance over a cell is `exp(-mean count)`: an opaque crossing should weigh 1.
//! Measured
//! (`cargo test --release --lib bake::tests::measure -- --ignored --nocapture`, validation scene and a 10^4 cloud,
//! means over clusters and θ): with cap 1, `|mean τ_f - τ̄|` is 0.016 / 0.006 and
//! R2_FILTERED is within 0.012 / 0.005 (per sqrt(w)) of the R2 of the cell means of
//! the exact τ; with cap 8 (τ = 3.4e-4 per opaque segment) those are 0.41 / 0.37 and
//! 0.17 / 0.19: R2_FILTERED is 2.3 / 3.6 times the R2 of the cell means and R1 at the
//! largest scale 2.7 / 3.9 times larger, so the criterion would refine for nothing.
//! k = 3 is where `|mean τ_f - τ̄|` is smallest on both scenes. Hence a
//! default cap of 1 (semi-transparent segments of `t < e^-1` then count like opaque
//! ones in the filtered density only; τ̄ and R2_EXACT are always exact).
//!
//! Leaves get no table row (`table_row` is [`table::NO_ROW`]):
//! the query uses their segments.
//! Internal nodes get rows in node order.
//!
//! # Memory
//!
//! The first pass leaves `n_theta × rows × (3 + 2^k)` `f32` (τ̄, the two R2 and the
//! filtered row per cluster and θ), more than the tables themselves, and the second
//! pass cannot finish a row before every θ of it is known. [`Scene::bake`] keeps both in
//! memory (a 10^6-segment cloud: 500 MB of per-θ results and 410 MB of tables, 1.1 GB
//! peak). A [`BakePlan`] run by [`BakePlan::write`] instead puts the per-θ
//! results in the cache's own temporary file, past its end, and streams the finished
//! rows into the tables section a block at a time, in row order, so that the bake holds
//! the scene, the hierarchy, one θ pass per thread and one block of rows (the same
//! cloud: 380 MB peak, the same bytes).

mod density;
pub(crate) mod hierarchy;
pub(crate) mod params;
mod plan;
mod store;
pub(crate) mod tables;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod wavelet;

pub use hierarchy::{Hierarchy, HierarchyParams, Node};
pub use params::{BakeError, BakeParams};
pub use plan::BakePlan;
// The cache writer streams a plan through the file store, or through the memory store
// where positional file I/O is missing.
#[cfg(unix)]
pub(crate) use store::FileStore;
#[cfg(not(unix))]
pub(crate) use store::{MemoryStore, ThetaStore};

use crate::scene::Scene;

pub mod table;

/// The result of a bake: what the cache stores.
#[derive(Clone, Debug)]
pub struct Baked {
    /// The parameters of the bake.
    pub params: BakeParams,
    /// blake3 of the scene's bytes ([`Scene::hash`]): how a stale cache is detected.
    pub scene_hash: [u8; 32],
    /// The cluster tree, with the scene's segments in leaf order.
    pub hierarchy: Hierarchy,
    /// `table_row[node]`: row of the node in `tables`, [`table::NO_ROW`] for leaves.
    pub table_row: Vec<u32>,
    /// Row-major: row r, kind k, sample i at `(r * kinds + k) * n_theta + i`,
    /// `kinds = table::R1_FIRST + r1_scales`.
    pub tables: Vec<f32>,
}

impl Scene {
    /// Bake the scene with `params` (see the module docs): its cluster hierarchy and
    /// θ-tables, in memory, ready to be written ([`Baked::write`]). The same scene and
    /// parameters give the same bake on any number of threads. [`BakePlan`] bakes with
    /// progress, or streams a large scene's cache to its file.
    pub fn bake(&self, params: &BakeParams) -> Result<Baked, BakeError> {
        bake(self, params)
    }
}

/// [`Scene::bake`].
pub(crate) fn bake(scene: &Scene, params: &BakeParams) -> Result<Baked, BakeError> {
    BakePlan::new(scene, params)?.bake_in_memory(&|_, _| {})
}
