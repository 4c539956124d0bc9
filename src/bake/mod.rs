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
//! At one θ, every node's directional density is built exactly (see [`density`]):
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
//! transform of the `n_r` cells is filtered as documented in [`wavelet`]: with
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
//! ([`tables::RowPath::Direct`]). The literal path, `n_r` cell averages, forward
//! transform, filter, inverse ([`tables::RowPath::Wavelet`]), gives the same tables
//! (tests/bake.rs checks it at every k: 711 of 967680 values differ, in the last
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
//! (`cargo run --release --example bake_params`, validation scene and a 10^4 cloud,
//! means over clusters and θ): with cap 1, `|mean τ_f - τ̄|` is 0.016 / 0.006 and
//! R2_FILTERED is within 0.012 / 0.005 (per sqrt(w)) of the R2 of the cell means of
//! the exact τ; with cap 8 (τ = 3.4e-4 per opaque segment) those are 0.41 / 0.37 and
//! 0.17 / 0.19: R2_FILTERED is 2.3 / 3.6 times the R2 of the cell means and R1 at the
//! largest scale 2.7 / 3.9 times larger, so the criterion would refine for nothing.
//! k = 3 is where `|mean τ_f - τ̄|` is smallest on both scenes. Hence a
//! default cap of 1 (semi-transparent segments of `t < e^-1` then count like opaque
//! ones in the filtered density only; τ̄ and R2_EXACT are always exact).
//!
//! Leaves get no table row (`table_row = u32::MAX`): the query uses their segments.
//! Internal nodes get rows in node order.
//!
//! # Memory
//!
//! The first pass leaves `n_theta × rows × (3 + 2^k)` `f32` (τ̄, the two R2 and the
//! filtered row per cluster and θ), more than the tables themselves, and the second
//! pass cannot finish a row before every θ of it is known. [`bake`] keeps both in
//! memory (a 10^6-segment cloud: 500 MB of per-θ results and 410 MB of tables, 1.1 GB
//! peak). [`BakePlan::run`] instead takes a [`ThetaStore`] for the per-θ results and
//! hands the finished rows to a sink a block at a time, in row order:
//! `penumbra::cache::write_plan` puts the results in the cache's own temporary file,
//! past its end, and streams the rows into the tables section, so that the bake holds
//! the scene, the hierarchy, one θ pass per thread and one block of rows (the same
//! cloud: 380 MB peak, the same bytes).

pub mod density;
pub mod hierarchy;
pub mod tables;
pub mod wavelet;

use crate::bake::hierarchy::{Hierarchy, HierarchyParams};
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Everything that changes the bytes of a bake. Recorded in the cache header.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeParams {
    /// A cluster with at most this many segments is a leaf ([`HierarchyParams`]).
    pub leaf_size: u32,
    /// Clusters at this depth (root = 0) are leaves whatever their size.
    pub max_depth: u32,
    /// θ samples over [0, π): θ_i = i π / n_theta.
    pub n_theta: u32,
    /// ρ cells per cluster over [-R, R], R the half-diagonal of the box (power of two).
    pub n_r: u32,
    /// Detail kept: Haar levels coarser than the cluster size / 2^k.
    pub k: u32,
    /// Density given to opaque segments (τ = exp(-cap)).
    pub density_cap: f64,
    /// R1 is stored for Δθ = 2^m π / n_theta, m = 0 .. r1_scales.
    pub r1_scales: u32,
}

/// Table kinds stored for each internal node, each `n_theta` f32 values.
pub mod table {
    /// τ̄(θ): mean transmittance over the box's lines (exact, unfiltered).
    pub const TAU_BAR: usize = 0;
    /// R2(θ) of the filtered density: drives the paper's criterion Γ.
    pub const R2_FILTERED: usize = 1;
    /// R2(θ) of the unfiltered density: used by the error bound.
    pub const R2_EXACT: usize = 2;
    /// R1(θ) of the filtered density at Δθ scale m is kind `R1_FIRST + m`.
    pub const R1_FIRST: usize = 3;
}

/// The result of a bake: what the cache stores.
#[derive(Clone, Debug)]
pub struct Baked {
    /// The parameters of the bake.
    pub params: BakeParams,
    /// blake3 of the scene's bytes ([`Scene::hash`]): how a stale cache is detected.
    pub scene_hash: [u8; 32],
    /// The cluster tree, with the scene's segments in leaf order.
    pub hierarchy: Hierarchy,
    /// `table_row[node]`: row of the node in `tables`, `u32::MAX` for leaves.
    pub table_row: Vec<u32>,
    /// Row-major: row r, kind k, sample i at `(r * kinds + k) * n_theta + i`,
    /// `kinds = table::R1_FIRST + r1_scales`.
    pub tables: Vec<f32>,
}

impl BakeParams {
    /// Tables per internal node: τ̄, the two R2, and one R1 per Δθ scale.
    pub fn table_kinds(&self) -> usize {
        table::R1_FIRST + self.r1_scales as usize
    }

    /// The hierarchy parameters these bake parameters stand for.
    pub fn hierarchy_params(&self) -> HierarchyParams {
        HierarchyParams {
            leaf_size: self.leaf_size as usize,
            max_depth: self.max_depth as usize,
        }
    }

    /// Bytes of the θ-tables of one internal node: `kinds × n_theta × 4`.
    pub fn table_bytes_per_cluster(&self) -> u64 {
        self.table_kinds() as u64 * self.n_theta as u64 * 4
    }

    /// Check every parameter against the limits below; the error names the field and
    /// says what to use instead.
    pub fn validate(&self) -> Result<(), BakeError> {
        let bad = |field: &'static str, value: String, rule: String| {
            Err(BakeError::Param { field, value, rule })
        };
        if self.leaf_size < 1 || self.leaf_size > MAX_LEAF_SIZE {
            return bad(
                "leaf_size",
                self.leaf_size.to_string(),
                format!("must be in 1..={MAX_LEAF_SIZE}"),
            );
        }
        if self.max_depth > MAX_DEPTH {
            return bad(
                "max_depth",
                self.max_depth.to_string(),
                format!("must be at most {MAX_DEPTH}"),
            );
        }
        if self.n_theta < 4 || self.n_theta > MAX_N_THETA {
            return bad(
                "n_theta",
                self.n_theta.to_string(),
                format!("must be in 4..={MAX_N_THETA} (default 128)"),
            );
        }
        if self.n_r < 2 || self.n_r > MAX_N_R || !self.n_r.is_power_of_two() {
            return bad(
                "n_r",
                self.n_r.to_string(),
                format!("must be a power of two in 2..={MAX_N_R}, e.g. 64 (the Haar transform halves it level by level)"),
            );
        }
        let levels = self.n_r.trailing_zeros();
        if self.k > levels {
            return bad(
                "k",
                self.k.to_string(),
                format!("must be at most log2(n_r) = {levels} (k = log2(n_r) keeps every detail)"),
            );
        }
        if !(self.density_cap.is_finite()
            && self.density_cap > 0.0
            && self.density_cap <= MAX_DENSITY_CAP)
        {
            return bad(
                "density_cap",
                self.density_cap.to_string(),
                format!("must be a number in (0, {MAX_DENSITY_CAP}] (default 1: an opaque crossing filters like a Poisson medium)"),
            );
        }
        // The R1 pass holds one cluster's rows at every θ, twice, in f64.
        if (self.n_theta as u64) << self.k > MAX_ROW_CELLS {
            return bad(
                "k",
                self.k.to_string(),
                format!(
                    "n_theta x 2^k must be at most {MAX_ROW_CELLS} (the filtered rows of one cluster): \
                     lower --k or --n-theta"
                ),
            );
        }
        // 2^(r1_scales - 1) samples either side must fit in one turn of θ.
        let max_scales = 1 + self.n_theta.ilog2();
        if self.r1_scales < 1 || self.r1_scales > max_scales {
            return bad(
                "r1_scales",
                self.r1_scales.to_string(),
                format!(
                    "must be in 1..={max_scales} for n_theta = {} (scale m covers Δθ = 2^m π / n_theta, at most π)",
                    self.n_theta
                ),
            );
        }
        Ok(())
    }
}

impl Default for BakeParams {
    /// `leaf_size` and `max_depth` are `HierarchyParams::default()`'s; the others are
    /// measured in the module docs (density cap, k) and the project's report.
    fn default() -> Self {
        let h = HierarchyParams::default();
        BakeParams {
            leaf_size: u32::try_from(h.leaf_size).unwrap_or(u32::MAX),
            max_depth: u32::try_from(h.max_depth).unwrap_or(u32::MAX),
            n_theta: 128,
            n_r: 64,
            k: 3,
            density_cap: 1.0,
            r1_scales: 6,
        }
    }
}

/// Largest `leaf_size` accepted.
pub const MAX_LEAF_SIZE: u32 = 1 << 20;
/// Largest `max_depth` accepted.
pub const MAX_DEPTH: u32 = 64;
/// Largest `n_theta` accepted.
pub const MAX_N_THETA: u32 = 1 << 16;
/// Largest `n_r` accepted.
pub const MAX_N_R: u32 = 1 << 16;
/// Beyond about 745 `exp(-cap)` is 0 in f64 anyway.
pub const MAX_DENSITY_CAP: f64 = 700.0;
/// Upper bound on `n_theta × 2^k`, the filtered row values of one cluster over all θ.
pub const MAX_ROW_CELLS: u64 = 1 << 22;
/// Upper bound on what a bake may hold in memory for its tables and filtered rows.
pub const MAX_BAKE_BYTES: u64 = 16 << 30;

/// Why a bake was refused; each variant says what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BakeError {
    /// A bake parameter is out of range: use a value within the rule given.
    #[error("bake parameter {field} = {value}: {rule}")]
    Param {
        /// The field of [`BakeParams`] (the CLI flag is the same name with dashes).
        field: &'static str,
        /// The value given.
        value: String,
        /// The allowed values.
        rule: String,
    },
    /// A scene segment cannot be baked (its index is its 0-based position in the scene
    /// file, comments and blank lines not counted): fix or remove it.
    #[error("scene segment #{index} (0-based): {what}")]
    Segment {
        /// 0-based position of the segment in the scene.
        index: usize,
        /// What is wrong with it.
        what: String,
    },
    /// The scene has more segments than the layout's u32 indices allow: split it.
    #[error("the scene has {0} segments; at most {max} can be baked", max = u32::MAX)]
    TooManySegments(usize),
    /// The hierarchy given to [`bake_hierarchy`] is not in the breadth-first layout of
    /// `Hierarchy::build`: build it with `Hierarchy::build`.
    #[error("the hierarchy is not breadth-first: {0}")]
    Hierarchy(String),
    /// The tables would not fit in memory: lower n_theta or r1_scales, or raise
    /// leaf_size (fewer clusters).
    #[error(
        "the bake would hold {need} bytes of tables ({clusters} clusters x {per} bytes, plus filtered rows), \
         more than the limit of {limit} bytes: lower --n-theta or --r1-scales, or raise --leaf-size"
    )]
    TooLarge {
        /// Bytes the bake would hold.
        need: u64,
        /// Internal clusters (each gets tables).
        clusters: usize,
        /// Table bytes per internal cluster.
        per: u64,
        /// [`MAX_BAKE_BYTES`].
        limit: u64,
    },
}

/// Bake `scene` with `params`: see the module docs.
pub fn bake(scene: &Scene, params: &BakeParams) -> Result<Baked, BakeError> {
    bake_with_progress(scene, params, &|_, _| {})
}

/// [`bake`], calling `progress(done, total)` now and then from worker threads (work
/// units: one per θ sample of the first pass, then one per table row of the second).
pub fn bake_with_progress(
    scene: &Scene,
    params: &BakeParams,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Baked, BakeError> {
    BakePlan::new(scene, params)?.bake_in_memory(progress)
}

fn check_segments(scene: &Scene) -> Result<(), BakeError> {
    if u32::try_from(scene.segments.len()).is_err() {
        return Err(BakeError::TooManySegments(scene.segments.len()));
    }
    for (index, s) in scene.segments.iter().enumerate() {
        let (a, b) = (s.seg.a, s.seg.b);
        let what = if !(a.is_finite() && b.is_finite()) {
            Some(format!(
                "coordinates ({}, {}) - ({}, {}) must be finite numbers",
                a.x, a.y, b.x, b.y
            ))
        } else if a == b {
            Some(format!(
                "its two ends are the same point ({}, {}): a segment needs a length",
                a.x, a.y
            ))
        } else if !(s.t >= 0.0 && s.t <= 1.0) {
            Some(format!(
                "transmittance {} must be in [0, 1] (0 = opaque)",
                s.t
            ))
        } else {
            None
        };
        if let Some(what) = what {
            return Err(BakeError::Segment { index, what });
        }
    }
    // Box diagonals must be finite numbers (they set every cluster's grid).
    let mut bbox = crate::geometry::Aabb::EMPTY;
    for (index, s) in scene.segments.iter().enumerate() {
        bbox = bbox.union(&crate::geometry::Aabb::from_segment(&s.seg));
        if !bbox.size().length().is_finite() {
            return Err(BakeError::Segment {
                index,
                what: "its coordinates make the scene so large that distances overflow: rescale the scene".into(),
            });
        }
    }
    Ok(())
}

/// The bake of an already built hierarchy, with a chosen row path (the tests compare
/// both). `scene_hash` is stored as is.
pub fn bake_hierarchy(
    hierarchy: Hierarchy,
    scene_hash: [u8; 32],
    params: &BakeParams,
    path: tables::RowPath,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Baked, BakeError> {
    BakePlan::from_hierarchy(hierarchy, scene_hash, params, path)?.bake_in_memory(progress)
}

/// Where the first pass leaves its per-θ results until the second pass reads them back,
/// a block of table rows at a time. Those results are larger than the tables (a 10^6
/// segment cloud: 500 MB against 410 MB), and the second pass needs every θ of a row
/// before it can finish that row, so a bake that must not hold them in memory puts them
/// in a file ([`FileStore`]).
pub trait ThetaStore: Sync {
    /// What a failed `put` or `get` reports (I/O for a file).
    type Error: Send;
    /// Keep the results of θ sample `theta` (called once per sample, from any thread).
    fn put(&self, theta: usize, out: tables::ThetaOut) -> Result<(), Self::Error>;
    /// The results of every θ sample, in θ order, for the table rows `rows` only.
    fn get(&self, rows: std::ops::Range<usize>) -> Result<Vec<tables::ThetaOut>, Self::Error>;
}

/// [`ThetaStore`] in memory.
pub struct MemoryStore {
    slots: std::sync::Mutex<Vec<Option<tables::ThetaOut>>>,
    cells: usize,
}

impl MemoryStore {
    /// Room for `n_theta` samples of rows of `cells` filtered values.
    pub fn new(n_theta: usize, cells: usize) -> Self {
        MemoryStore {
            slots: std::sync::Mutex::new((0..n_theta).map(|_| None).collect()),
            cells,
        }
    }
}

impl ThetaStore for MemoryStore {
    type Error = std::convert::Infallible;
    fn put(&self, theta: usize, out: tables::ThetaOut) -> Result<(), Self::Error> {
        // A poisoned lock only means another θ pass panicked; the data is still whole.
        let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(slot) = slots.get_mut(theta) {
            *slot = Some(out);
        }
        Ok(())
    }
    fn get(&self, rows: std::ops::Range<usize>) -> Result<Vec<tables::ThetaOut>, Self::Error> {
        let slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        let c = self.cells;
        let cell_range = rows.start.saturating_mul(c)..rows.end.saturating_mul(c);
        // A sample not yet stored, or rows beyond those stored, read as zeros: `run`
        // never asks for either, and a caller's mistake must not panic.
        Ok(slots
            .iter()
            .map(|s| {
                let stats = s.as_ref().and_then(|t| t.stats.get(rows.clone()));
                let cells = s.as_ref().and_then(|t| t.rows.get(cell_range.clone()));
                tables::ThetaOut {
                    stats: stats.map_or_else(|| vec![[0.0; 3]; rows.len()], <[_]>::to_vec),
                    rows: cells.map_or_else(|| vec![0.0; cell_range.len()], <[_]>::to_vec),
                }
            })
            .collect())
    }
}

/// [`ThetaStore`] in a file, from byte `base` on: θ sample `i` is one block of
/// `n_rows × (3 + cells)` little-endian `f32` (the stats of every row, then the
/// filtered rows), at `base + i × block`. Positional reads and writes, so the θ passes
/// write in any order without a lock and the bytes do not depend on that order.
#[cfg(unix)]
pub struct FileStore<'a> {
    file: &'a std::fs::File,
    base: u64,
    n_theta: usize,
    n_rows: usize,
    cells: usize,
}

#[cfg(unix)]
impl<'a> FileStore<'a> {
    /// The store for `plan`'s rows in `file`, from byte `base` on.
    pub fn new(file: &'a std::fs::File, base: u64, plan: &BakePlan) -> Self {
        FileStore {
            file,
            base,
            n_theta: plan.params.n_theta as usize,
            n_rows: plan.n_rows,
            cells: plan.cells(),
        }
    }
    fn block(&self) -> u64 {
        (self.n_rows * (3 + self.cells) * 4) as u64
    }
}

#[cfg(unix)]
impl ThetaStore for FileStore<'_> {
    type Error = std::io::Error;
    fn put(&self, theta: usize, out: tables::ThetaOut) -> Result<(), Self::Error> {
        use std::os::unix::fs::FileExt;
        let mut bytes = Vec::with_capacity(self.block() as usize);
        for v in out.stats.iter().flatten().chain(&out.rows) {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        self.file
            .write_all_at(&bytes, self.base + theta as u64 * self.block())
    }
    fn get(&self, rows: std::ops::Range<usize>) -> Result<Vec<tables::ThetaOut>, Self::Error> {
        use std::os::unix::fs::FileExt;
        let (c, m) = (self.cells, rows.len());
        let mut buf = vec![0u8; m * c.max(3) * 4];
        let f32s = |b: &[u8]| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|q| f32::from_le_bytes([q[0], q[1], q[2], q[3]]))
                .collect()
        };
        (0..self.n_theta)
            .map(|i| {
                let at = self.base + i as u64 * self.block();
                let stats_buf = &mut buf[..m * 12];
                self.file
                    .read_exact_at(stats_buf, at + rows.start as u64 * 12)?;
                let flat = f32s(stats_buf);
                let stats = flat.chunks_exact(3).map(|s| [s[0], s[1], s[2]]).collect();
                let rows_buf = &mut buf[..m * c * 4];
                self.file.read_exact_at(
                    rows_buf,
                    at + self.n_rows as u64 * 12 + (rows.start * c * 4) as u64,
                )?;
                Ok(tables::ThetaOut {
                    stats,
                    rows: f32s(rows_buf),
                })
            })
            .collect()
    }
}

/// Where [`BakePlan::run`] hands the finished table rows, a block at a time.
pub type TableSink<'a, E> = dyn FnMut(&[f32]) -> Result<(), E> + 'a;

/// A bake ready to run: parameters and scene checked, hierarchy built, table rows
/// numbered. [`BakePlan::run`] then computes the tables and hands them out a block of
/// rows at a time, in row order, so that a writer can stream them to a file
/// (`penumbra::cache::write_plan`) instead of holding them.
pub struct BakePlan {
    /// The parameters of the bake.
    pub params: BakeParams,
    /// blake3 of the scene's bytes, as in [`Baked::scene_hash`].
    pub scene_hash: [u8; 32],
    /// The cluster tree, with the scene's segments in leaf order.
    pub hierarchy: Hierarchy,
    /// `table_row[node]`: row of the node in the tables, `u32::MAX` for leaves.
    pub table_row: Vec<u32>,
    levels: Vec<std::ops::Range<usize>>,
    n_rows: usize,
    path: tables::RowPath,
    block_bytes: usize,
}

/// Input and output bytes of the second pass held at once (per block of rows), before
/// the block goes to the sink: large enough that the serial read and write between
/// blocks is a small part of the pass, small against the bake.
const BLOCK_BYTES: usize = 32 << 20;

impl BakePlan {
    /// Check `params` and `scene`, and build the hierarchy.
    pub fn new(scene: &Scene, params: &BakeParams) -> Result<BakePlan, BakeError> {
        params.validate()?;
        check_segments(scene)?;
        let hierarchy = Hierarchy::build(&scene.segments, &params.hierarchy_params());
        BakePlan::from_hierarchy(hierarchy, scene.hash, params, tables::RowPath::Direct)
    }

    /// A plan for an already built hierarchy (see [`bake_hierarchy`]).
    pub fn from_hierarchy(
        hierarchy: Hierarchy,
        scene_hash: [u8; 32],
        params: &BakeParams,
        path: tables::RowPath,
    ) -> Result<BakePlan, BakeError> {
        params.validate()?;
        let levels = tables::levels(&hierarchy).map_err(BakeError::Hierarchy)?;
        let mut table_row = vec![u32::MAX; hierarchy.nodes.len()];
        let mut n_rows = 0usize;
        for (n, nd) in hierarchy.nodes.iter().enumerate() {
            if !nd.is_leaf() {
                table_row[n] = n_rows as u32;
                n_rows += 1;
            }
        }
        let n_theta = params.n_theta as u64;
        let cells = 1u64 << params.k;
        let per = params.table_bytes_per_cluster();
        // Tables, plus the per-θ stats and rows kept for the second pass (in memory
        // or in a file: the bound is the same either way).
        let need = (n_rows as u64).saturating_mul(per + n_theta * (3 + cells) * 4);
        if need > MAX_BAKE_BYTES {
            return Err(BakeError::TooLarge {
                need,
                clusters: n_rows,
                per,
                limit: MAX_BAKE_BYTES,
            });
        }
        Ok(BakePlan {
            params: *params,
            scene_hash,
            hierarchy,
            table_row,
            levels,
            n_rows,
            path,
            block_bytes: BLOCK_BYTES,
        })
    }

    /// Hold about `bytes` of second-pass input and output at once instead of the
    /// default 32 MiB (at least one row is always held). For tests: the tables do not
    /// depend on it, which small blocks check at every block boundary.
    pub fn with_block_bytes(mut self, bytes: usize) -> BakePlan {
        self.block_bytes = bytes;
        self
    }

    /// Table rows: one per internal node.
    pub fn table_rows(&self) -> usize {
        self.n_rows
    }

    /// `f32` values of one table row: `kinds × n_theta`.
    pub fn row_len(&self) -> usize {
        self.params.table_kinds() * self.params.n_theta as usize
    }

    fn cells(&self) -> usize {
        1usize << self.params.k
    }

    /// Bytes a [`FileStore`] of this plan uses.
    pub fn store_bytes(&self) -> u64 {
        self.params.n_theta as u64 * (self.n_rows * (3 + self.cells()) * 4) as u64
    }

    /// Run both passes: the first leaves its results in `store`, the second reads them
    /// back a block of rows at a time and calls `sink` with the finished table rows of
    /// each block, in row order (layout of [`Baked::tables`]). The values are the same
    /// whatever the store, the block size and the thread count.
    pub fn run<S: ThetaStore>(
        &self,
        store: &S,
        progress: &(dyn Fn(u64, u64) + Sync),
        sink: &mut TableSink<'_, S::Error>,
    ) -> Result<(), S::Error> {
        let hierarchy = &self.hierarchy;
        let params = &self.params;
        let n_rows = self.n_rows;
        let n_theta = params.n_theta as usize;
        let cells = self.cells();
        let pp = tables::PassParams {
            n_theta,
            n_r: params.n_r as usize,
            k: params.k,
            fixed: density::Fixed::for_scene(&hierarchy.segments, params.density_cap),
            path: self.path,
        };
        let total = (n_theta + n_rows) as u64;
        let done = AtomicU64::new(0);
        let tick = |by: u64| {
            let d = done.fetch_add(by, Ordering::Relaxed) + by;
            progress(d, total);
        };
        progress(0, total);
        (0..n_theta)
            .into_par_iter()
            // One scratch per rayon split, reused across its θ samples: results never
            // depend on which scratch a θ gets (each pass clears what it uses).
            .try_for_each_init(tables::Scratch::default, |sc, i| {
                let out = tables::theta_pass(
                    hierarchy,
                    &self.levels,
                    &self.table_row,
                    n_rows,
                    i,
                    &pp,
                    sc,
                );
                store.put(i, out)?;
                tick(1);
                Ok(())
            })?;
        // Rows of internal nodes in node order: `internal[row]` is the node.
        let internal: Vec<usize> = (0..hierarchy.nodes.len())
            .filter(|&n| self.table_row[n] != u32::MAX)
            .collect();
        let row_len = self.row_len();
        let per_row = (row_len + n_theta * (3 + cells)) * 4;
        let block_rows = (self.block_bytes / per_row.max(1)).clamp(1, n_rows.max(1));
        // Progress is reported per chunk of rows, not per row, to keep the callback cheap.
        let chunk_rows = (n_rows / 256).clamp(1, block_rows);
        let mut out = Vec::new();
        for r0 in (0..n_rows).step_by(block_rows) {
            let r1 = (r0 + block_rows).min(n_rows);
            let inputs = store.get(r0..r1)?;
            out.clear();
            out.resize((r1 - r0) * row_len, 0.0f32);
            out.par_chunks_mut(row_len * chunk_rows)
                .enumerate()
                .for_each(|(c, chunk)| {
                    for (j, row_chunk) in chunk.chunks_mut(row_len).enumerate() {
                        let local = c * chunk_rows + j;
                        let node = internal[r0 + local];
                        let big_r = 0.5 * hierarchy.nodes[node].bbox.size().length();
                        tables::assemble_row(
                            row_chunk,
                            local,
                            &inputs,
                            big_r,
                            params.r1_scales as usize,
                            cells,
                        );
                    }
                    tick((chunk.len() / row_len) as u64);
                });
            drop(inputs);
            sink(&out)?;
        }
        Ok(())
    }

    /// Both passes in memory: the [`Baked`] value with all its tables.
    pub fn bake_in_memory(self, progress: &(dyn Fn(u64, u64) + Sync)) -> Result<Baked, BakeError> {
        let store = MemoryStore::new(self.params.n_theta as usize, self.cells());
        let mut tables_out = Vec::with_capacity(self.n_rows * self.row_len());
        let result = self.run(&store, progress, &mut |block| {
            tables_out.extend_from_slice(block);
            Ok(())
        });
        match result {
            Ok(()) => {}
            Err(never) => match never {},
        }
        Ok(Baked {
            params: self.params,
            scene_hash: self.scene_hash,
            hierarchy: self.hierarchy,
            table_row: self.table_row,
            tables: tables_out,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_hierarchy_parameters_are_the_hierarchys() {
        let h = HierarchyParams::default();
        assert_eq!(BakeParams::default().hierarchy_params(), h);
        assert!(BakeParams::default().validate().is_ok());
    }
}
