//! The θ-tables' layout, owned by the bake that computes them (the cache stores them as
//! they are): the table kinds stored for each internal node, each `n_theta` f32 values,
//! the row of a leaf, which has none, and where a table's values are in the tables
//! (`TableLayout`, read through a `TableView`).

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

/// Where the values of the θ-tables are: row `r`, kind `k`, sample `i` at
/// `(r * kinds + k) * n_theta + i`, in the bake's `tables` and in the cache's tables
/// section alike (`kinds = R1_FIRST + r1_scales`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct TableLayout {
    /// Table kinds per row.
    pub kinds: usize,
    /// θ samples per table.
    pub n_theta: usize,
}

impl TableLayout {
    /// The layout of a bake with `params`.
    pub fn of(params: &super::BakeParams) -> Self {
        TableLayout {
            kinds: params.table_kinds(),
            n_theta: params.n_theta as usize,
        }
    }

    /// The index of the first value of table `kind` of row `row`.
    pub fn start(&self, row: usize, kind: usize) -> usize {
        (row * self.kinds + kind) * self.n_theta
    }
}

/// The θ-tables of a bake in memory, read by row and kind.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TableView<'a> {
    values: &'a [f32],
    layout: TableLayout,
}

impl<'a> TableView<'a> {
    /// The tables `values` laid out as `layout` says.
    pub fn new(values: &'a [f32], layout: TableLayout) -> Self {
        TableView { values, layout }
    }

    /// The `n_theta` values of table `kind` of row `row` (`None` past the tables).
    pub fn table(&self, row: u32, kind: usize) -> Option<&'a [f32]> {
        if kind >= self.layout.kinds {
            return None;
        }
        let start = self.layout.start(row as usize, kind);
        self.values.get(start..start + self.layout.n_theta)
    }
}
