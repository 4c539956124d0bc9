//! The bake parameters, their limits, and why a bake is refused.

use super::hierarchy::HierarchyParams;
use super::table;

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
        if self.leaf_size < 1 || self.leaf_size > BakeParams::MAX_LEAF_SIZE {
            return bad(
                "leaf_size",
                self.leaf_size.to_string(),
                format!(
                    "must be in 1..={max_leaf_size}",
                    max_leaf_size = BakeParams::MAX_LEAF_SIZE
                ),
            );
        }
        if self.max_depth > BakeParams::MAX_DEPTH {
            return bad(
                "max_depth",
                self.max_depth.to_string(),
                format!(
                    "must be at most {max_depth}",
                    max_depth = BakeParams::MAX_DEPTH
                ),
            );
        }
        if self.n_theta < 4 || self.n_theta > BakeParams::MAX_N_THETA {
            return bad(
                "n_theta",
                self.n_theta.to_string(),
                format!(
                    "must be in 4..={max_n_theta} (default 128)",
                    max_n_theta = BakeParams::MAX_N_THETA
                ),
            );
        }
        if self.n_r < 2 || self.n_r > BakeParams::MAX_N_R || !self.n_r.is_power_of_two() {
            return bad(
                "n_r",
                self.n_r.to_string(),
                format!("must be a power of two in 2..={max_n_r}, e.g. 64 (the Haar transform halves it level by level)", max_n_r = BakeParams::MAX_N_R),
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
            && self.density_cap <= BakeParams::MAX_DENSITY_CAP)
        {
            return bad(
                "density_cap",
                self.density_cap.to_string(),
                format!("must be a number in (0, {max_density_cap}] (default 1: an opaque crossing filters like a Poisson medium)", max_density_cap = BakeParams::MAX_DENSITY_CAP),
            );
        }
        // The R1 pass holds one cluster's rows at every θ, twice, in f64.
        if (self.n_theta as u64) << self.k > BakeParams::MAX_ROW_CELLS {
            return bad(
                "k",
                self.k.to_string(),
                format!(
                    "n_theta x 2^k must be at most {max_row_cells} (the filtered rows of one cluster): \
                     lower --k or --n-theta",
                    max_row_cells = BakeParams::MAX_ROW_CELLS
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

/// The limits every parameter is checked against ([`BakeParams::validate`]).
impl BakeParams {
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
}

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
    /// A scene segment cannot be baked: fix or remove it. The message numbers it from 1
    /// among the scene's segments (comments and blank lines not counted), as every
    /// message numbers surfaces and segments.
    #[error("scene segment {}: {what}", index + 1)]
    Segment {
        /// 0-based position of the segment in the scene.
        index: usize,
        /// What is wrong with it.
        what: String,
    },
    /// The scene has more segments than the layout's u32 indices allow: split it.
    #[error("the scene has {0} segments; at most {max} can be baked", max = u32::MAX)]
    TooManySegments(usize),
    /// A hierarchy given to the bake as built is not in the breadth-first layout of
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
        /// [`BakeParams::MAX_BAKE_BYTES`].
        limit: u64,
    },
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
