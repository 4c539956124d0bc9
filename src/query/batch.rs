//! Batches (formats/batch.md): parsing a batch file, and answering its requests in
//! parallel.

use rayon::prelude::*;

use super::{query, query_exact, Answer, Criterion, QueryError, QueryOptions, Target};
use crate::cache::Cache;
use crate::geometry::Segment;
use crate::scene::MAX_ABS_COORDINATE;

/// One line of a batch: S1, S2, and ε or an error target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Request {
    /// The emitter.
    pub s1: Segment,
    /// The receiver.
    pub s2: Segment,
    /// ε (0 when a target is given).
    pub eps: f64,
    /// The error target, if the line gave one.
    pub target: Option<Target>,
    /// Line of the batch file it came from (0 when built in memory).
    pub line: usize,
}

/// Answer requests in parallel; answers come in the order of the requests, and each is
/// the same whatever the number of threads (every request is computed on its own).
pub fn query_batch<D: AsRef<[u8]> + Sync>(
    cache: &Cache<D>,
    requests: &[Request],
    criterion: Criterion,
    exact: bool,
) -> Vec<Result<Answer, QueryError>> {
    requests
        .par_iter()
        .map(|r| {
            if exact {
                query_exact(cache, &r.s1, &r.s2)
            } else {
                query(
                    cache,
                    &r.s1,
                    &r.s2,
                    &QueryOptions {
                        eps: r.eps,
                        criterion,
                        target: r.target,
                    },
                )
            }
        })
        .collect()
}

/// A malformed line of a batch file.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}:{line}:{column}: {what}")]
pub struct BatchError {
    /// The batch file's name as given.
    pub file: String,
    /// Line, from 1.
    pub line: usize,
    /// Column (characters), from 1.
    pub column: usize,
    /// What is wrong.
    pub what: String,
}

/// Most requests one batch file may hold (a guard against a runaway input).
pub const MAX_BATCH: usize = 1 << 24;

const BATCH_FIELDS: [&str; 9] = [
    "s1.x0", "s1.y0", "s1.x1", "s1.y1", "s2.x0", "s2.y0", "s2.x1", "s2.y1", "eps",
];

/// Parse a batch file (formats/batch.md): one request a line,
/// `x0 y0 x1 y1 x0 y0 x1 y1 F9` (S1, S2, then ε or `max-error=E` or
/// `max-rel-error=R`), numbers as in the scene format, `#` comments and blank lines
/// ignored. The whole
/// file is checked before anything is answered: the first bad line refuses the batch.
pub fn parse_batch(bytes: &[u8], file: &str) -> Result<Vec<Request>, BatchError> {
    let err = |line: usize, column: usize, what: String| BatchError {
        file: file.to_string(),
        line,
        column,
        what,
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let off = e.valid_up_to();
        let line = bytes[..off].iter().filter(|&&b| b == b'\n').count() + 1;
        err(line, 1, format!("invalid UTF-8 at byte offset {off}"))
    })?;
    let mut out = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let lineno = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        // One rule with the scene format (formats/scene.md, S-CR): a CR is only part
        // of a CRLF line ending.
        if let Some(k) = line.find('\r') {
            return Err(err(
                lineno,
                line[..k].chars().count() + 1,
                "carriage return not followed by a line feed (use LF or CRLF line endings)".into(),
            ));
        }
        let body = match line.find('#') {
            Some(k) => &line[..k],
            None => line,
        };
        let fields = split_fields(body);
        if fields.is_empty() {
            continue;
        }
        let col = |byte: usize| line[..byte].chars().count() + 1;
        if fields.len() != 9 {
            return Err(err(
                lineno,
                1,
                format!(
                    "expected 9 fields (S1 x0 y0 x1 y1, S2 x0 y0 x1 y1, eps or max-error=E or max-rel-error=R), found {}",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0f64; 8];
        for (j, (at, f)) in fields[..8].iter().enumerate() {
            match crate::scene::parse_number(f) {
                Some(x) if x.is_finite() && x.abs() <= MAX_ABS_COORDINATE => v[j] = x,
                Some(x) if x.is_finite() => {
                    return Err(err(
                        lineno,
                        col(*at),
                        format!(
                            "field {} ({}): {f:?} exceeds {MAX_ABS_COORDINATE:e} in magnitude (the scene format's cap)",
                            j + 1,
                            BATCH_FIELDS[j]
                        ),
                    ))
                }
                _ => {
                    return Err(err(
                        lineno,
                        col(*at),
                        format!(
                            "field {} ({}): {f:?} is not a finite number",
                            j + 1,
                            BATCH_FIELDS[j]
                        ),
                    ))
                }
            }
        }
        let s1 = Segment::from_coords(v[0], v[1], v[2], v[3]);
        let s2 = Segment::from_coords(v[4], v[5], v[6], v[7]);
        if s1.a == s1.b {
            return Err(err(lineno, col(fields[0].0), "S1 has zero length".into()));
        }
        if s2.a == s2.b {
            return Err(err(lineno, col(fields[4].0), "S2 has zero length".into()));
        }
        // Field 9: ε, or `max-error=E`, or `max-rel-error=R`.
        let (at9, f9) = fields[8];
        let (key, num) = match f9.split_once('=') {
            Some((k, x)) => (Some(k), x),
            None => (None, f9),
        };
        let what = match key {
            None => "eps",
            Some("max-error") => "max-error",
            Some("max-rel-error") => "max-rel-error",
            Some(k) => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!(
                        "field 9: unknown key {k:?} (expected eps, max-error=E or max-rel-error=R)"
                    ),
                ))
            }
        };
        let x = match crate::scene::parse_number(num) {
            Some(x) if x.is_finite() => x,
            _ => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!("field 9 ({what}): {num:?} is not a finite number"),
                ))
            }
        };
        let (eps, target) = match key {
            None if x < 0.0 => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!("field 9 (eps): {x} is negative"),
                ))
            }
            None => (x, None),
            Some(_) if !(x > 0.0) => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!("field 9 ({what}): {x} is not > 0"),
                ))
            }
            Some("max-error") => (0.0, Some(Target::Abs(x))),
            Some(_) => (0.0, Some(Target::Rel(x))),
        };
        if out.len() == MAX_BATCH {
            return Err(err(
                lineno,
                1,
                format!("more than {MAX_BATCH} requests in one batch"),
            ));
        }
        out.push(Request {
            s1,
            s2,
            eps,
            target,
            line: lineno,
        });
    }
    Ok(out)
}

/// The fields of a line's body (comment removed), split at spaces and tabs, each with
/// its byte offset in the line.
fn split_fields(body: &str) -> Vec<(usize, &str)> {
    let mut fields: Vec<(usize, &str)> = Vec::new();
    let mut start = None;
    for (k, ch) in body
        .char_indices()
        .chain(std::iter::once((body.len(), ' ')))
    {
        let ws = ch == ' ' || ch == '\t';
        match (start, ws) {
            (None, false) => start = Some(k),
            (Some(s), true) => {
                fields.push((s, &body[s..k]));
                start = None;
            }
            _ => {}
        }
    }
    fields
}
