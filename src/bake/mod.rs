//! The bake (DESIGN.md §3, §4): hierarchy, directional density propagated bottom-up,
//! wavelet filtering, and per-cluster θ-tables.

use crate::hierarchy::Hierarchy;

/// Everything that changes the bytes of a bake. Recorded in the cache header.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeParams {
    pub leaf_size: u32,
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
    pub params: BakeParams,
    pub scene_hash: [u8; 32],
    pub hierarchy: Hierarchy,
    /// `table_row[node]`: row of the node in `tables`, `u32::MAX` for leaves.
    pub table_row: Vec<u32>,
    /// Row-major: row r, kind k, sample i at `(r * kinds + k) * n_theta + i`,
    /// `kinds = table::R1_FIRST + r1_scales`.
    pub tables: Vec<f32>,
}

impl BakeParams {
    pub fn table_kinds(&self) -> usize {
        table::R1_FIRST + self.r1_scales as usize
    }
}
