//! The errors of the View2D reader and converter.

use crate::scene::{LineError, Location, SceneError};

/// A View2D file that cannot be converted. Display is one line,
/// `FILE:LINE:COLUMN: message`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ImportError {
    /// The file breaks a rule of its lines (the scene format's): too large, not UTF-8
    /// before `End of data`, a lone carriage return, a line too long (View2D records
    /// are short: check that this is a View2D file).
    #[error(transparent)]
    Line(#[from] LineError),

    /// A record type View2D's 2D reader does not define. Use T, C, G, V, S, O, E, `!`
    /// or `/` (comments).
    #[error("{at}: unknown record type '{text}' (View2D 2D records: T C G V S O E, comments ! /)")]
    UnknownRecord {
        /// Where the error is.
        at: Location,
        /// The line's first word, as written.
        text: String,
    },

    /// An `X` record: coordinate transformations are not converted. Apply the
    /// transformation to the vertices and remove the record.
    #[error("{at}: X record (coordinate transformation) is not supported: transform the vertices and remove it")]
    Transformation {
        /// Where the `X` record is.
        at: Location,
    },

    /// A `G` record other than `G 2`. Only 2D files convert (penumbra is 2D); a 3D file
    /// is View3D's.
    #[error("{at}: G {text}: {why}")]
    Geometry {
        /// Where the error is.
        at: Location,
        /// The value after `G`, as written.
        text: String,
        /// Why it cannot be converted.
        why: &'static str,
    },

    /// A record with fewer fields than its type needs. The message lists them.
    #[error(
        "{at}: {record} record needs {expected}, found {found} field(s) after the record type"
    )]
    MissingField {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The fields the record type takes, for the message.
        expected: &'static str,
        /// How many fields follow the record type.
        found: usize,
    },

    /// A record with more fields than its type has. Remove them (or start a comment
    /// with `!`).
    #[error("{at}: {record} record: unexpected field '{text}' (expected {expected}; a comment starts with !)")]
    ExtraField {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The first extra field, as written.
        text: String,
        /// The fields the record type takes, for the message.
        expected: &'static str,
    },

    /// A field that must be a number is not one (Fortran-style reals like `.25`, `1.e-4`
    /// or `1.0D-3` are). Fix the field.
    #[error("{at}: {record} record, field {field}: '{text}' is not {kind}")]
    NotANumber {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The field's View2D name (`n`, `v1`, `x`, `emit`, ...).
        field: &'static str,
        /// The offending text as written (control characters escaped, cut short).
        text: String,
        /// What the field must be (`an integer`, `a number ...`).
        kind: &'static str,
    },

    /// A number outside what the scene format accepts (coordinates up to
    /// [`MAX_ABS_COORDINATE`](crate::scene::MAX_ABS_COORDINATE), finite). Rescale the model.
    #[error("{at}: {record} record, field {field}: {text} is outside {range}")]
    OutOfRange {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The field's View2D name (`n`, `v1`, `x`, `emit`, ...).
        field: &'static str,
        /// The number, as written.
        text: String,
        /// The accepted range, for the message.
        range: String,
    },

    /// Vertices and surfaces are numbered 1, 2, … in file order (`O` surfaces continue
    /// after the `S` ones). Renumber the records.
    #[error("{at}: {record} record number {n} out of sequence (expected {expected})")]
    Sequence {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The number as written.
        n: i64,
        /// The number the record should have (1 more than the last).
        expected: usize,
    },

    /// A surface refers to a vertex that no earlier `V` record defines. Define the
    /// vertex first, or fix the number.
    #[error("{at}: {field} = {n}: no vertex {n} before this record ({count} defined so far)")]
    UnknownVertex {
        /// Where the error is.
        at: Location,
        /// `v1` or `v2`.
        field: &'static str,
        /// The vertex number, as written.
        n: i64,
        /// Vertices defined before this record.
        count: usize,
    },

    /// An `S` record after an `O` record: View2D wants every radiating surface first.
    /// Move the `O` records to the end.
    #[error(
        "{at}: S record after an O record (line {o_line}): all O records come after all S records"
    )]
    SurfaceAfterObstruction {
        /// Where the error is.
        at: Location,
        /// Line of the first `O` record.
        o_line: usize,
    },

    /// `obs`, `bas` or `cmb` names a surface it may not name. The message says why.
    #[error("{at}: {field} = {n}: {why}")]
    BadReference {
        /// Where the error is.
        at: Location,
        /// `obs`, `bas` or `cmb`.
        field: &'static str,
        /// The surface number, as written.
        n: i64,
        /// Which surface the field may name instead.
        why: String,
    },

    /// A subsurface that does not lie on its base, faces the other way, or overlaps
    /// another subsurface; or subsurfaces that cover their base entirely. Fix the
    /// vertices.
    #[error("{at}: subsurface {n} of base {base}: {why}")]
    Subsurface {
        /// Where the error is.
        at: Location,
        /// The subsurface's View2D number.
        n: usize,
        /// The base's View2D number.
        base: usize,
        /// What is wrong with the subsurface.
        why: &'static str,
    },

    /// A surface whose two vertices are at the same point. Remove it or fix a vertex.
    #[error("{at}: surface {n} has zero length (both vertices at ({x}, {y}))")]
    ZeroLength {
        /// Where the error is.
        at: Location,
        /// The surface's View2D number.
        n: usize,
        /// x of the common vertex (shortest round-trip decimal).
        x: String,
        /// y of the common vertex (shortest round-trip decimal).
        y: String,
    },

    /// A surface name penumbra's scene format cannot hold (formats/scene.md S-NAME), or
    /// one that stays taken after renaming a repeat. Rename the surface.
    #[error("{at}: name '{text}': {why}")]
    BadName {
        /// Where the error is.
        at: Location,
        /// The name, as written or as renamed.
        text: String,
        /// Which rule the name breaks.
        why: &'static str,
    },

    /// Two `C` records. Keep one.
    #[error("{at}: second C record (the first is on line {first_line})")]
    DuplicateControl {
        /// Where the second `C` record is.
        at: Location,
        /// Line of the first `C` record.
        first_line: usize,
    },

    /// No `C` (run control) record, which View2D requires. Add one, e.g. `C 1 0 1e-4 8 0 0`.
    #[error("{at}: no C (run control) record before the end of data (View2D needs one, e.g. `C 1 0 1e-4 8 0 0`)")]
    NoControl {
        /// The last line read.
        at: Location,
    },

    /// The file ends in the middle of a line and has no end record (`End of data` or
    /// `*`): it was cut short. Restore the rest of the file (a complete file may end
    /// without `End of data`, but at a line ending).
    #[error("{at}: the file ends here, in the middle of line {line}, with no `End of data` record: it looks truncated (restore the rest of the file)")]
    Truncated {
        /// The end of the file: just after the last character of its last line.
        at: Location,
        /// The line the file ends in.
        line: usize,
    },

    /// `encl` is 1 but there is no `S` surface to enclose anything. Add the surfaces or
    /// set `encl` to 0.
    #[error("{at}: encl = 1 but the file has no S (radiating) surface")]
    EnclosureWithoutSurfaces {
        /// Where the `encl` field is.
        at: Location,
    },

    /// No `S` or `O` record before the end of data: the scene would be empty.
    #[error("{at}: no S or O record before the end of data: nothing to convert")]
    Empty {
        /// Line 1, column 1: the file as a whole.
        at: Location,
    },

    /// The converted text was refused by the scene reader (a bug of the converter:
    /// please report it with the input file).
    #[error("converted scene refused by the reader (converter bug): {0}")]
    Scene(#[from] SceneError),

    /// The output path names the input file (directly or through a link): writing it
    /// would destroy the View2D file. Choose another output.
    #[error("{}: the output is the input file: refusing to overwrite the View2D file (choose another -o)", .0.display())]
    OutputIsInput(std::path::PathBuf),
}
