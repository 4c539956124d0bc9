//! The records of a View2D file: their words, and the fields View2D's reader takes
//! (Fortran-style reals, integers).

use super::error::ImportError;
use crate::scene::{self, quote, Location, TextLine, MAX_ABS_COORDINATE};

/// Emissivity bounds of View2D's reader: it replaces values above 0.99901 with 0.999 and
/// below 0.00099 with 0.001.
pub(crate) const EMISSIVITY_MIN: f64 = 0.001;
/// Upper bound of the emissivity clamp (see [`EMISSIVITY_MIN`]).
pub(crate) const EMISSIVITY_MAX: f64 = 0.999;

/// One vertex reference or number with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct At<T> {
    pub(crate) value: T,
    pub(crate) line: usize,
    pub(crate) column: usize,
}

impl<T> At<T> {
    /// Where the value was written.
    pub(crate) fn location(&self, file: &str) -> Location {
        Location::new(file, self.line, self.column)
    }
}

/// Fields of each record after its type, for messages.
pub(crate) const S_FIELDS: &str = "8 fields: n v1 v2 obs bas cmb emit name";
pub(crate) const O_FIELDS: &str = "3 fields: n v1 v2";
pub(crate) const V_FIELDS: &str = "3 fields: n x y";
pub(crate) const C_FIELDS: &str = "5 or 6 fields: encl list eps maxr [minr] emit";
pub(crate) const G_FIELDS: &str = "1 field: 2";

/// The words of a line (split at spaces and tabs) with their byte offsets; a word
/// starting with `!` starts a comment.
pub(crate) fn words(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in line
        .char_indices()
        .chain(std::iter::once((line.len(), ' ')))
    {
        if c == ' ' || c == '\t' {
            if let Some(s) = start.take() {
                out.push((s, line.get(s..i).unwrap_or_default()));
            }
        } else if start.is_none() {
            if c == '!' && !out.is_empty() {
                break;
            }
            start = Some(i);
        }
    }
    out
}

/// A Fortran-style real: the scene grammar (formats/scene.md S-NUM), with `d`/`D` also
/// allowed as the exponent letter. `None` if not a number; may be infinite.
pub(crate) fn fortran_real(text: &str) -> Option<f64> {
    let e = text.replace(['d', 'D'], "e");
    // The replacement must not turn a non-number into one: only one letter, as exponent.
    if text.bytes().filter(|b| b.is_ascii_alphabetic()).count() > 1 {
        return None;
    }
    scene::parse_number(&e)
}

/// An integer field: optional sign and ASCII digits.
fn integer(text: &str) -> Option<i64> {
    let digits = text.strip_prefix(['+', '-']).unwrap_or(text);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    text.parse().ok()
}

/// One record: a line that is not blank, its words, and its type (the first character
/// of its first word, upper case).
pub(crate) struct Record<'a> {
    pub(crate) line: TextLine<'a>,
    pub(crate) kind: char,
    pub(crate) words: Vec<(usize, &'a str)>,
}

impl<'a> Record<'a> {
    /// The record of `line`, or `None` for a blank line.
    pub(crate) fn new(line: TextLine<'a>) -> Option<Self> {
        let words = words(line.text);
        let &(_, first) = words.first()?;
        let kind = first.chars().next().unwrap_or(' ').to_ascii_uppercase();
        Some(Record { line, kind, words })
    }

    /// The location of byte `byte` of the record's line.
    pub(crate) fn at(&self, byte: usize) -> Location {
        self.line.at(byte)
    }

    /// The location of word `k`.
    pub(crate) fn word_at(&self, k: usize) -> Location {
        self.at(self.word(k).0)
    }

    /// Exactly the number of fields `counts` allows (after the record type).
    pub(crate) fn check_count(
        &self,
        counts: &[usize],
        expected: &'static str,
    ) -> Result<(), ImportError> {
        let found = self.words.len().saturating_sub(1);
        let max = counts.iter().copied().max().unwrap_or(0);
        if found > max {
            let (start, text) = self.words.get(max + 1).copied().unwrap_or_default();
            return Err(ImportError::ExtraField {
                at: self.at(start),
                record: self.kind,
                text: quote(text),
                expected,
            });
        }
        if !counts.contains(&found) {
            let end = self.words.last().map_or(0, |(s, w)| s + w.len());
            return Err(ImportError::MissingField {
                at: self.at(end),
                record: self.kind,
                expected,
                found,
            });
        }
        Ok(())
    }

    pub(crate) fn word(&self, k: usize) -> (usize, &'a str) {
        self.words.get(k).copied().unwrap_or_default()
    }

    pub(crate) fn int(&self, k: usize, field: &'static str) -> Result<At<i64>, ImportError> {
        let (start, text) = self.word(k);
        match integer(text) {
            Some(value) => Ok(At {
                value,
                line: self.line.number,
                column: self.line.column(start),
            }),
            None => Err(ImportError::NotANumber {
                at: self.at(start),
                record: self.kind,
                field,
                text: quote(text),
                kind: "an integer",
            }),
        }
    }

    pub(crate) fn real(
        &self,
        k: usize,
        field: &'static str,
        max_abs: f64,
    ) -> Result<f64, ImportError> {
        let (start, text) = self.word(k);
        let Some(x) = fortran_real(text) else {
            return Err(ImportError::NotANumber {
                at: self.at(start),
                record: self.kind,
                field,
                text: quote(text),
                kind: "a number (like 1.5, .25, 1.e-4 or 1.0D-3)",
            });
        };
        if x.abs() > max_abs {
            return Err(ImportError::OutOfRange {
                at: self.at(start),
                record: self.kind,
                field,
                text: quote(text),
                range: if max_abs == MAX_ABS_COORDINATE {
                    format!("±{MAX_ABS_COORDINATE:e} (the scene format's coordinate limit)")
                } else {
                    "the finite 64-bit floats".into()
                },
            });
        }
        Ok(if x == 0.0 { 0.0 } else { x })
    }
}

/// The emissivity after View2D's clamp.
pub(crate) fn clamp_emissivity(e: f64) -> f64 {
    // View2D compares in single precision against 0.99901 and 0.00099.
    if e > 0.99901 {
        EMISSIVITY_MAX
    } else if e < 0.00099 {
        EMISSIVITY_MIN
    } else {
        e
    }
}
