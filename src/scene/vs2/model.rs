//! What a View2D 2D input file holds once read: its records, before conversion.

use crate::geometry::DVec2;

/// An `S` or `O` record as read.
#[derive(Clone, Debug, PartialEq)]
pub struct Vs2Surface {
    /// View2D surface number (1-based; `O` surfaces follow the `S` ones).
    pub number: usize,
    /// The segment, from vertex v1 to vertex v2 (front: its left).
    pub v1: DVec2,
    /// The segment's end, vertex v2.
    pub v2: DVec2,
    /// `true` for an `O` (obstruction-only) record.
    pub obstruction: bool,
    /// View2D's `obs`: 0, or the number of the `O` surface that stands for this one
    /// (fields `obs`, `bas`, `cmb` are 0 for `O` records).
    pub obs: usize,
    /// View2D's `bas`: 0, or the number of the base surface this one is a subsurface of.
    pub base: usize,
    /// View2D's `cmb`: 0, or the number of the earlier surface this one is combined into.
    pub combine: usize,
    /// Emissivity as written (before View2D's clamp; 0 for `O` records).
    pub emissivity: f64,
    /// The name as written (empty for `O` records).
    pub name: String,
    /// 1-based line of the record in the file.
    pub line: usize,
    /// 1-based column (in characters) of the v1 field.
    pub column: usize,
}

/// A View2D 2D input file, as read and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Vs2 {
    /// The `T` record's text (empty without one).
    pub title: String,
    /// View2D's `encl`: the surfaces form a closed enclosure.
    pub enclosure: bool,
    /// The `V` records' vertices in file order: vertex n is `vertices[n - 1]`.
    pub vertices: Vec<DVec2>,
    /// Every `S` record then every `O` record, in file order.
    pub surfaces: Vec<Vs2Surface>,
    /// The file has an end record (`End of data` or `*`); without one it was read to
    /// its end, as View2D does.
    pub end_of_data: bool,
}
