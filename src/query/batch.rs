//! Batches (formats/batch.md): parsing a batch file, and answering its requests in
//! parallel.

use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

use super::{query, query_exact, Answer, Criterion, QueryError, QueryOptions, Target};
use crate::cache::Cache;
use crate::geometry::Segment;
use crate::progress::Progress;
use crate::scene::{LineError, Lines, TextLine, MAX_ABS_COORDINATE};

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

/// How a batch is answered: every request by the tables at its own ε or target
/// ([`BatchMethod::Tables`], by `criterion`), or exactly; and who hears the progress.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatchOptions<'a> {
    /// The criterion the requests' ε threshold.
    pub criterion: Criterion,
    /// The tables, or the exact form factor ignoring them.
    pub method: BatchMethod,
    /// Told `(answers done, requests)` from worker threads, in no particular order.
    pub progress: Progress<'a>,
}

/// How the requests of a batch are answered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BatchMethod {
    /// From the tables, at each request's ε or target ([`Cache::query`]).
    #[default]
    Tables,
    /// The exact form factor, ignoring the tables and the requests' ε and targets
    /// ([`Cache::query_exact`]).
    Exact,
}

/// [`Cache::query_batch`].
pub(crate) fn query_batch<D: AsRef<[u8]> + Sync>(
    cache: &Cache<D>,
    requests: &[Request],
    opts: &BatchOptions,
) -> Vec<Result<Answer, QueryError>> {
    let total = requests.len() as u64;
    let done = AtomicU64::new(0);
    opts.progress.report(0, total);
    requests
        .par_iter()
        .map(|r| {
            let a = answer(cache, r, opts.criterion, opts.method == BatchMethod::Exact);
            opts.progress
                .report(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            a
        })
        .collect()
}

fn answer<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    r: &Request,
    criterion: Criterion,
    exact: bool,
) -> Result<Answer, QueryError> {
    if exact {
        // The exact answer meets any target: it says the one its request asked for
        // (a line with `max-error=` is answered as such, not with a null target).
        query_exact(cache, &r.s1, &r.s2).map(|a| Answer {
            target: r.target,
            ..a
        })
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
/// ignored. Lines are read by the scene format's line layer (`scene::Lines`: UTF-8, CR
/// only in CRLF, a last line may end in a bare CR). The whole file is checked before
/// anything is answered: the first bad line refuses the batch.
pub fn parse_batch(bytes: &[u8], file: &str) -> Result<Vec<Request>, BatchError> {
    let mut out = Vec::new();
    for line in Lines::new(bytes, 0, file).final_carriage_return_ends_line() {
        let line = line.map_err(|e| line_error(&e, file))?;
        line.check_carriage_return()
            .map_err(|e| line_error(&e, file))?;
        let Some(request) = parse_line(&line)? else {
            continue;
        };
        if out.len() == MAX_BATCH {
            return Err(error_at(
                &line,
                0,
                format!("more than {MAX_BATCH} requests in one batch"),
            ));
        }
        out.push(request);
    }
    Ok(out)
}

/// The lines of a batch file asking `requests` (formats/batch.md), one request a line
/// in the syntax [`parse_batch`] reads back to the same requests: S1, S2, then ε or
/// `max-error=E` / `max-rel-error=R`, every number the shortest decimal that parses back
/// to it. The caller adds any `#` header.
pub fn to_batch_text(requests: &[Request]) -> String {
    let fields = |s: &Segment| format!("{:?} {:?} {:?} {:?}", s.a.x, s.a.y, s.b.x, s.b.y);
    let mut out = String::new();
    for r in requests {
        let nine = match r.target {
            None => format!("{:?}", r.eps),
            Some(Target::Abs(e)) => format!("max-error={e:?}"),
            Some(Target::Rel(e)) => format!("max-rel-error={e:?}"),
        };
        out.push_str(&format!("{} {} {nine}\n", fields(&r.s1), fields(&r.s2)));
    }
    out
}

/// The batch error of a line that breaks a rule of the line layer. The message keeps
/// batch's wording; an invalid byte is now reported at its own column with its value
/// (it was column 1 without the byte), and where it is reached (a bad line before it
/// is reported first).
fn line_error(e: &LineError, file: &str) -> BatchError {
    let at = e.location();
    let what = match e {
        LineError::InvalidUtf8 { offset, byte, .. } => {
            format!("invalid UTF-8 at byte offset {offset} (byte 0x{byte:02x})")
        }
        LineError::LoneCarriageReturn { .. } => {
            "carriage return not followed by a line feed (use LF or CRLF line endings)".into()
        }
        other => other.to_string(),
    };
    BatchError {
        file: file.to_string(),
        line: at.line,
        column: at.column,
        what,
    }
}

fn error_at(line: &TextLine, byte: usize, what: String) -> BatchError {
    BatchError {
        file: line.file.to_string(),
        line: line.number,
        column: line.column(byte),
        what,
    }
}

/// One line's request, or `None` for a blank or comment-only line.
fn parse_line(line: &TextLine) -> Result<Option<Request>, BatchError> {
    let body = match line.text.find('#') {
        Some(k) => &line.text[..k],
        None => line.text,
    };
    let fields = split_fields(body);
    if fields.is_empty() {
        return Ok(None);
    }
    if fields.len() != 9 {
        // Too many: at the first field too many; too few: at the line's start.
        let at = fields.get(9).map_or(0, |f| f.0);
        return Err(error_at(
            line,
            at,
            format!(
                "expected 9 fields (S1 x0 y0 x1 y1, S2 x0 y0 x1 y1, eps or max-error=E or max-rel-error=R), found {}",
                fields.len()
            ),
        ));
    }
    let mut v = [0.0f64; 8];
    for (j, &(at, f)) in fields[..8].iter().enumerate() {
        v[j] = coordinate(line, j, at, f)?;
    }
    let s1 = Segment::from_coords(v[0], v[1], v[2], v[3]);
    let s2 = Segment::from_coords(v[4], v[5], v[6], v[7]);
    // The fields are finite and within the cap: what is left of the scene format's
    // rule for a segment is its length.
    if crate::scene::check_segment(&s1).is_err() {
        return Err(error_at(line, fields[0].0, "S1 has zero length".into()));
    }
    if crate::scene::check_segment(&s2).is_err() {
        return Err(error_at(line, fields[4].0, "S2 has zero length".into()));
    }
    let (eps, target) = field_nine(line, fields[8])?;
    Ok(Some(Request {
        s1,
        s2,
        eps,
        target,
        line: line.number,
    }))
}

/// Field `j` (from 0) of the eight coordinates, at byte `at` of the line.
fn coordinate(line: &TextLine, j: usize, at: usize, f: &str) -> Result<f64, BatchError> {
    match crate::scene::parse_number(f) {
        Some(x) if x.is_finite() && x.abs() <= MAX_ABS_COORDINATE => Ok(x),
        Some(x) if x.is_finite() => Err(error_at(
            line,
            at,
            format!(
                "field {} ({}): {f:?} exceeds {MAX_ABS_COORDINATE:e} in magnitude (the scene format's cap)",
                j + 1,
                BATCH_FIELDS[j]
            ),
        )),
        _ => Err(error_at(
            line,
            at,
            format!(
                "field {} ({}): {f:?} is not a finite number",
                j + 1,
                BATCH_FIELDS[j]
            ),
        )),
    }
}

/// Field 9: ε (a bare number), or `max-error=E`, or `max-rel-error=R`.
fn field_nine(
    line: &TextLine,
    (at, f9): (usize, &str),
) -> Result<(f64, Option<Target>), BatchError> {
    let bad = |what: String| error_at(line, at, what);
    let (key, num) = match f9.split_once('=') {
        Some((k, x)) => (Some(k), x),
        None => (None, f9),
    };
    let what = match key {
        None => "eps",
        Some("max-error") => "max-error",
        Some("max-rel-error") => "max-rel-error",
        // ε has no key: `eps=0.1` is not `0.1` (formats/batch.md B-F9).
        Some("eps") => {
            return Err(bad(format!(
                "field 9: ε is written as a bare number ({num}), not eps={num} \
                 (the keys are max-error=E and max-rel-error=R)"
            )))
        }
        Some(k) => {
            return Err(bad(format!(
                "field 9: unknown key {k:?} (expected a bare number for ε, max-error=E or max-rel-error=R)"
            )))
        }
    };
    let x = match crate::scene::parse_number(num) {
        Some(x) if x.is_finite() => x,
        _ => {
            return Err(bad(format!(
                "field 9 ({what}): {num:?} is not a finite number"
            )))
        }
    };
    match key {
        None if x < 0.0 => Err(bad(format!("field 9 (eps): {x} is negative"))),
        None => Ok((x, None)),
        Some(_) if !(x > 0.0) => Err(bad(format!("field 9 ({what}): {x} is not > 0"))),
        Some("max-error") => Ok((0.0, Some(Target::Abs(x)))),
        Some(_) => Ok((0.0, Some(Target::Rel(x)))),
    }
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
