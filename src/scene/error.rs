//! The errors of the scene reader, and how they quote what the file says.

use super::lines::{LineError, Location};
use super::model::MAX_ABS_COORDINATE;

/// A scene file that breaks a rule of `formats/scene.md`. Display is always one line,
/// `FILE:LINE:COLUMN: message`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    /// The line does not have the shape of a segment line (wrong number of fields).
    /// Write `x0 y0 x1 y1` or `x0 y0 x1 y1 t`, separated by spaces or tabs.
    #[error("{file}:{line}:{column}: {what}")]
    Syntax {
        /// The file as named by the caller.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
        /// What is wrong, and what was expected.
        what: String,
    },

    /// The file breaks a rule of its lines: too large, not UTF-8, a lone carriage
    /// return, a line too long.
    #[error(transparent)]
    Line(#[from] LineError),

    /// A field is not a decimal number of the spec's grammar (no `inf`, `nan`, hex,
    /// `_`, or decimal comma). Write it like `-1.5`, `.5`, `2e-3`.
    #[error("{at}: field {field} ({name}): '{text}' is not a number{hint}")]
    NotANumber {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field's name: `x0`, `y0`, `x1`, `y1`, `t`, or the key it is the value of.
        name: &'static str,
        /// The offending text as written (control characters escaped, cut to 40 characters).
        text: String,
        /// A guess at what was meant, with its leading space (appended to the message).
        hint: &'static str,
    },

    /// A number is too large for a 64-bit float. Rescale the scene.
    #[error("{at}: field {field} ({name}): {text} overflows a 64-bit float")]
    Overflow {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field's name: `x0`, `y0`, `x1`, `y1`, `t`, or the key it is the value of.
        name: &'static str,
        /// The offending text as written (control characters escaped, cut to 40 characters).
        text: String,
    },

    /// A coordinate's magnitude exceeds [`MAX_ABS_COORDINATE`]. Rescale the scene.
    #[error(
        "{at}: field {field} ({name}): {text} is beyond the coordinate limit of ±{limit:e}",
        limit = MAX_ABS_COORDINATE
    )]
    CoordinateTooLarge {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field's name: `x0`, `y0`, `x1`, `y1`, `t`, or the key it is the value of.
        name: &'static str,
        /// The offending text as written (control characters escaped, cut to 40 characters).
        text: String,
    },

    /// A transmittance outside [0, 1]. Use 0 for opaque, 1 for fully transparent.
    #[error("{at}: field 5 (t): transmittance {text} is outside [0, 1]")]
    Transmittance {
        /// Where the error is.
        at: Location,
        /// The transmittance as written.
        text: String,
    },

    /// Both ends of a segment are the same point once parsed. Remove the line or fix
    /// its coordinates.
    #[error("{at}: zero-length segment: both ends are at ({x}, {y})")]
    ZeroLength {
        /// Where the error is.
        at: Location,
        /// x of the common end point, as parsed (shortest round-trip decimal).
        x: String,
        /// y of the common end point, as parsed (shortest round-trip decimal).
        y: String,
    },

    /// More segments than the cap. Split or simplify the scene.
    #[error("{at}: more than {limit} segments")]
    TooManySegments {
        /// Where the error is.
        at: Location,
        /// The cap on segments ([`Limits::max_segments`](super::Limits::max_segments)).
        limit: usize,
    },

    /// No segment line at all (empty file, or only blanks and comments). Add at least
    /// one line `x0 y0 x1 y1 [t]`.
    #[error("{at}: no segment: a scene needs at least one line `x0 y0 x1 y1 [t]`")]
    Empty {
        /// Where the error is.
        at: Location,
    },

    /// Line 1 starts with `#penumbra-scene` but does not name a version this reader
    /// knows. Write `#penumbra-scene 2` (or `1`), or upgrade penumbra for newer files.
    #[error(
        "{at}: version line: '{text}' is not a scene format version this reader knows (1 or 2)"
    )]
    Version {
        /// Where the error is.
        at: Location,
        /// The version token after `#penumbra-scene`, as written.
        text: String,
    },

    /// A `key=value` field in a file without the version 2 line. Put the line
    /// `#penumbra-scene 2` first in the file.
    #[error("{at}: field {field} '{text}': key=value fields need format version 2: put the line `#penumbra-scene 2` first in the file{found}")]
    NeedsVersion2 {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The `key=value` field, as written.
        text: String,
        /// ` (line 1 says version 1)` when line 1 declares version 1, else empty.
        found: &'static str,
    },

    /// A field after the numbers that is not `key=value` (numbers after keys, an empty
    /// key or an empty value). Write numbers first, then `key=value` fields.
    #[error("{at}: field {field} '{text}': {what}")]
    KeyField {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field, as written.
        text: String,
        /// What is wrong with the field's shape.
        what: &'static str,
    },

    /// A key the format does not define (spelling?). Use one of those the message lists.
    #[error("{at}: field {field}: unknown key '{key}' (known keys: {known})")]
    UnknownKey {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The unknown key, as written.
        key: String,
        /// The keys the format defines, for the message.
        known: &'static str,
    },

    /// A key given twice on one line. Keep one of the two.
    #[error(
        "{at}: field {field}: key '{key}' given twice on the line (first at column {first_column})"
    )]
    DuplicateKey {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The key given twice.
        key: &'static str,
        /// 1-based column (in characters) of its first occurrence.
        first_column: usize,
    },

    /// A segment key on a directive line, or the directive key on a segment line.
    /// Surface keys follow a segment's numbers; `enclosure=1` stands on a line of its own.
    #[error("{at}: field {field}: key '{key}' {what}")]
    MisplacedKey {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The misplaced key.
        key: &'static str,
        /// Where the key belongs instead.
        what: &'static str,
    },

    /// A key's number outside its range (the message gives the range). Fix the value.
    #[error("{at}: field {field} ({key}): {text} is outside {range}")]
    KeyOutOfRange {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The key, as the format spells it.
        key: &'static str,
        /// The value, as written.
        text: String,
        /// The key's range, for the message.
        range: &'static str,
    },

    /// A surface's emitted flux, emission × length, overflows a 64-bit float (S-FLUX):
    /// alone, or summed over the surfaces combined into one. Scale the emission or the
    /// lengths down.
    #[error("{at}: field {field} (emission): flux {text} × length {length:e}{group} overflows a 64-bit float: scale the emission or the lengths down")]
    FluxOverflow {
        /// Where the `emission=` field is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The emission, as written.
        text: String,
        /// The surface's length (shortest round-trip decimal in the message).
        length: f64,
        /// Empty for the surface's own flux; for a combined surface,
        /// `, summed with the other surfaces of 'NAME',` (NAME the surface combined into).
        group: String,
    },

    /// Both `reflectance=` and `emissivity=` on one surface (one is `1 -` the other).
    /// Keep one of the two.
    #[error("{at}: field {field}: '{key}' and '{other}' on one surface (emissivity is 1 - reflectance): give one")]
    ConflictingKeys {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// This field's key.
        key: &'static str,
        /// The key given earlier on the line that conflicts with it.
        other: &'static str,
    },

    /// A surface name that is too long or holds a character names may not hold.
    #[error("{at}: field {field} ({key}): '{text}' is not a valid surface name ({why})")]
    BadName {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// `name` or `combine`.
        key: &'static str,
        /// The name, as written (escaped and cut like all quoted text).
        text: String,
        /// Which rule of S-NAME the name breaks.
        why: &'static str,
    },

    /// Two surfaces with the same name (given, or the default `surfaceN`). Rename one.
    #[error("{at}: surface name '{name}' is already the name of the surface on line {first_line}")]
    DuplicateName {
        /// Where the error is.
        at: Location,
        /// The name used twice.
        name: String,
        /// Line of the surface that already has the name.
        first_line: usize,
    },

    /// `combine=` names no surface of the scene. Name an earlier surface.
    #[error("{at}: combine={name}: no surface of that name")]
    CombineUnknown {
        /// Where the error is.
        at: Location,
        /// The name after `combine=`.
        name: String,
    },

    /// `combine=` names the surface itself or a later one. Combine into an earlier
    /// surface (swap the lines if needed).
    #[error("{at}: combine={name}: the surface on line {line} is not earlier than this one (combine into an earlier surface)")]
    CombineNotEarlier {
        /// Where the error is.
        at: Location,
        /// The name after `combine=`.
        name: String,
        /// Line of the surface that the name belongs to.
        line: usize,
    },

    /// `combine=` names a surface that is itself combined (a chain). Combine into the
    /// end of the chain directly.
    #[error("{at}: combine={name}: '{name}' is itself combined into '{into}' (no chains: write combine={into})")]
    CombineChain {
        /// Where the error is.
        at: Location,
        /// The name after `combine=`.
        name: String,
        /// The surface that the named one is combined into.
        into: String,
    },

    /// Surface keys on a segment that lets light through: surfaces are opaque. Drop the
    /// transmittance or the keys.
    #[error(
        "{at}: field 5 (t): transmittance {text} on a surface (surfaces are opaque: t must be 0)"
    )]
    TransmittingSurface {
        /// Where the error is.
        at: Location,
        /// The transmittance as written.
        text: String,
    },

    /// Two `enclosure=` directives. Keep one.
    #[error("{at}: enclosure= given twice (first on line {first_line})")]
    DuplicateEnclosure {
        /// Where the error is.
        at: Location,
        /// Line of the first `enclosure=` directive.
        first_line: usize,
    },

    /// `enclosure=1` in a scene without surfaces. Mark the enclosure's segments as
    /// surfaces (`name=...`), or drop the directive.
    #[error("{at}: enclosure=1 but the scene has no surface (give the enclosure's segments key=value fields such as name=)")]
    EnclosureWithoutSurfaces {
        /// Where the `enclosure=1` directive is.
        at: Location,
    },

    /// Two thermal conditions on one surface, or one beside `emission=` (S-THERMAL).
    /// Keep one.
    #[error("{at}: field {field}: '{key}' and '{other}' on one surface ({why})")]
    ThermalConflict {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// This field's key.
        key: &'static str,
        /// The key given earlier on the line that conflicts with it.
        other: &'static str,
        /// Why the two cannot stand together.
        why: &'static str,
    },

    /// Two `surroundings=` directives (S-SURROUNDINGS). Keep one.
    #[error("{at}: surroundings= given twice (first on line {first_line})")]
    DuplicateSurroundings {
        /// Where the error is.
        at: Location,
        /// Line of the first `surroundings=` directive.
        first_line: usize,
    },

    /// A file that gives thermal conditions leaves a surface without one (S-THERMAL).
    /// Give it `T=` (kelvin) or `q=` (W/m²; `q=0` for a re-radiating surface).
    #[error("{at}: surface '{name}' has neither T= nor q=: in a file that gives thermal conditions, every surface needs one (T= in kelvin, or q= in W/m², q=0 for a re-radiating wall), or combine= into a surface that has one")]
    MissingCondition {
        /// Where the surface's key fields start.
        at: Location,
        /// The surface's name.
        name: String,
    },

    /// A surface combined into another gives a thermal condition that is not its
    /// union's (S-THERMAL): the union has one temperature or one flux, given on the
    /// surface combined into. Drop the member's condition or make it the same.
    #[error("{at}: surface '{name}' is combined into '{into}' {why}")]
    CombinedCondition {
        /// Where the member's `T=` or `q=` field is.
        at: Location,
        /// The member's name.
        name: String,
        /// The surface it is combined into.
        into: String,
        /// What is wrong, for the message.
        why: String,
    },
}

impl SceneError {
    /// `(file, line, column)` of the error, whatever its kind.
    pub fn location(&self) -> (&str, usize, usize) {
        use SceneError::*;
        match self {
            Syntax {
                file, line, column, ..
            } => (file, *line, *column),
            Line(e) => {
                let at = e.location();
                (&at.file, at.line, at.column)
            }
            NotANumber { at, .. }
            | Overflow { at, .. }
            | CoordinateTooLarge { at, .. }
            | Transmittance { at, .. }
            | ZeroLength { at, .. }
            | TooManySegments { at, .. }
            | Empty { at }
            | Version { at, .. }
            | NeedsVersion2 { at, .. }
            | KeyField { at, .. }
            | UnknownKey { at, .. }
            | DuplicateKey { at, .. }
            | MisplacedKey { at, .. }
            | KeyOutOfRange { at, .. }
            | FluxOverflow { at, .. }
            | ConflictingKeys { at, .. }
            | BadName { at, .. }
            | DuplicateName { at, .. }
            | CombineUnknown { at, .. }
            | CombineNotEarlier { at, .. }
            | CombineChain { at, .. }
            | TransmittingSurface { at, .. }
            | DuplicateEnclosure { at, .. }
            | EnclosureWithoutSurfaces { at }
            | ThermalConflict { at, .. }
            | DuplicateSurroundings { at, .. }
            | MissingCondition { at, .. }
            | CombinedCondition { at, .. } => (&at.file, at.line, at.column),
        }
    }
}

/// Field text quoted in a message is cut to this many characters, so that the message
/// stays short whatever the line holds.
const QUOTE_CHARS: usize = 40;

/// Field text for a message: control characters escaped, cut to [`QUOTE_CHARS`].
pub(crate) fn quote(text: &str) -> String {
    let mut out = String::new();
    for (n, c) in text.chars().enumerate() {
        if n == QUOTE_CHARS {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}
