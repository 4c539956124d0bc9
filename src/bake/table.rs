//! Table kinds stored for each internal node, each `n_theta` f32 values.

/// τ̄(θ): mean transmittance over the box's lines (exact, unfiltered).
pub const TAU_BAR: usize = 0;
/// R2(θ) of the filtered density: drives the paper's criterion Γ.
pub const R2_FILTERED: usize = 1;
/// R2(θ) of the unfiltered density: used by the error bound.
pub const R2_EXACT: usize = 2;
/// R1(θ) of the filtered density at Δθ scale m is kind `R1_FIRST + m`.
pub const R1_FIRST: usize = 3;
