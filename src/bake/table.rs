//! The θ-tables' layout, owned by the bake that computes them (the cache stores them as
//! they are): the table kinds stored for each internal node, each `n_theta` f32 values,
//! and the row of a leaf, which has none.

/// `table_row` of a leaf: leaves get no table row (the query uses their segments).
pub const NO_ROW: u32 = u32::MAX;

/// τ̄(θ): mean transmittance over the box's lines (exact, unfiltered).
pub const TAU_BAR: usize = 0;
/// R2(θ) of the filtered density: drives the paper's criterion Γ.
pub const R2_FILTERED: usize = 1;
/// R2(θ) of the unfiltered density: used by the error bound.
pub const R2_EXACT: usize = 2;
/// R1(θ) of the filtered density at Δθ scale m is kind `R1_FIRST + m`.
pub const R1_FIRST: usize = 3;
