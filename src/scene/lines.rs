//! Line reading shared by the line formats (the scene file, View2D's `.vs2`; the batch
//! file can use it too): where a line is, and the rules every line obeys before its
//! fields mean anything. A byte order mark is skipped and never counted in a column;
//! the text is UTF-8; a line ends at LF, and a CR is only allowed as the first half of
//! CRLF (formats/scene.md S-UTF8, S-CR); a line is at most a cap long.

use std::fmt;
use std::io::Read;
use std::path::Path;

/// Largest file accepted, in bytes (2^32).
pub const MAX_FILE_BYTES: u64 = 1 << 32;
/// Longest line accepted, in bytes, not counting its LF or CRLF.
pub const MAX_LINE_BYTES: usize = 4096;

/// The UTF-8 byte order mark, which a file may start with.
const BOM: &[u8] = b"\xEF\xBB\xBF";

/// Where an error is: the file as named by the caller, the 1-based line, and the
/// 1-based column counted in characters (a byte order mark does not count).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file as named by the caller.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters (a byte order mark does not count).
    pub column: usize,
}

impl Location {
    /// Line `line`, column `column` of `file`.
    pub(crate) fn new(file: &str, line: usize, column: usize) -> Location {
        Location {
            file: file.to_string(),
            line,
            column,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// A file that breaks a rule of the lines themselves, before any field is read. Display
/// is one line, `FILE:LINE:COLUMN: message`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LineError {
    /// The file is larger than the cap. Split the file, or simplify what it holds.
    #[error("{at}: file is {size} bytes, more than the limit of {limit} bytes")]
    FileTooLarge {
        /// Where the error is (line 1, column 1: the file as a whole).
        at: Location,
        /// The file's size, in bytes.
        size: u64,
        /// The cap, in bytes ([`MAX_FILE_BYTES`] unless a caller set another).
        limit: u64,
    },

    /// The file is not UTF-8. Re-save it as UTF-8 (an ASCII file is UTF-8).
    #[error("{at}: invalid UTF-8 at byte offset {offset} (byte 0x{byte:02x})")]
    InvalidUtf8 {
        /// Where the error is.
        at: Location,
        /// Offset of the bad byte from the start of the file (a byte order mark counts), in bytes.
        offset: usize,
        /// The first byte that is not valid UTF-8.
        byte: u8,
    },

    /// A carriage return that is not part of a CRLF (old Mac line endings?). Convert
    /// the file to LF or CRLF line endings.
    #[error("{at}: carriage return not followed by a line feed (use LF or CRLF line endings)")]
    LoneCarriageReturn {
        /// Where the carriage return is.
        at: Location,
    },

    /// A line is longer than the cap. Shorten it (long comments can be split; a line
    /// format's records are short, so check that the file is of the expected kind).
    #[error("{at}: line is {length} bytes long, more than the limit of {limit} bytes")]
    LineTooLong {
        /// Where the error is.
        at: Location,
        /// The line's length in bytes, without its line ending.
        length: usize,
        /// The cap, in bytes ([`MAX_LINE_BYTES`] unless a caller set another).
        limit: usize,
    },

    /// A line of an input that is not a regular file (a pipe, a FIFO, a device such as
    /// `/dev/zero`) ran past the line cap: reading stopped there instead of reading an
    /// input that may never end. Check that the input is a file of the expected kind.
    #[error("{at}: line is longer than the limit of {limit} bytes (the input is not a regular file: reading stopped there)")]
    StreamLineTooLong {
        /// Column 1 of the line.
        at: Location,
        /// The cap, in bytes ([`MAX_LINE_BYTES`] unless a caller set another).
        limit: usize,
    },
}

impl LineError {
    /// Where the error is.
    pub fn location(&self) -> &Location {
        match self {
            LineError::FileTooLarge { at, .. }
            | LineError::InvalidUtf8 { at, .. }
            | LineError::LoneCarriageReturn { at }
            | LineError::LineTooLong { at, .. }
            | LineError::StreamLineTooLong { at, .. } => at,
        }
    }
}

/// Refuse a file of `size` bytes beyond `limit`.
pub(crate) fn check_size(size: u64, limit: u64, file: &str) -> Result<(), LineError> {
    if size > limit {
        return Err(LineError::FileTooLarge {
            at: Location::new(file, 1, 1),
            size,
            limit,
        });
    }
    Ok(())
}

/// Where the text of `bytes` starts: after a byte order mark, if there is one.
pub(crate) fn text_start(bytes: &[u8]) -> usize {
    if bytes.starts_with(BOM) {
        BOM.len()
    } else {
        0
    }
}

/// Line and column of byte `bad` of `body` (valid UTF-8 up to `bad`): where S-UTF8
/// reports the first bad byte.
fn utf8_error_position(body: &[u8], bad: usize) -> (usize, usize) {
    let valid = body.get(..bad).unwrap_or_default();
    // The prefix is valid UTF-8 by construction; lossy keeps this panic-free.
    let prefix = String::from_utf8_lossy(valid);
    let line_start = prefix.rfind('\n').map_or(0, |i| i + 1);
    let line = 1 + prefix.bytes().filter(|&b| b == b'\n').count();
    let column = 1 + prefix.get(line_start..).map_or(0, |s| s.chars().count());
    (line, column)
}

/// `body` as text, or the error at its first byte that is not UTF-8. `body` starts at
/// byte `offset` of the file and at line `first_line`.
fn decode<'a>(
    body: &'a [u8],
    offset: usize,
    first_line: usize,
    file: &str,
) -> Result<&'a str, LineError> {
    std::str::from_utf8(body).map_err(|e| {
        let bad = e.valid_up_to();
        let (line, column) = utf8_error_position(body, bad);
        LineError::InvalidUtf8 {
            at: Location::new(file, first_line + line - 1, column),
            offset: offset + bad,
            byte: body.get(bad).copied().unwrap_or(0),
        }
    })
}

/// The whole text of `bytes` from byte `start` on, for a format that refuses a file
/// with a bad byte anywhere, before reporting anything of its lines.
pub(crate) fn check_utf8(bytes: &[u8], start: usize, file: &str) -> Result<(), LineError> {
    decode(bytes.get(start..).unwrap_or_default(), start, 1, file).map(|_| ())
}

/// 1-based character column of byte `i` of `line` (`i` is a char boundary).
pub(crate) fn column_of(line: &str, i: usize) -> usize {
    1 + line.get(..i).map_or(0, |s| s.chars().count())
}

/// One line as read: its text without the LF or CRLF that ends it, and where it is.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TextLine<'a> {
    /// The line without its ending (a CR inside it, or a last CR, is still there).
    pub(crate) text: &'a str,
    /// 1-based line number.
    pub(crate) number: usize,
    /// The file as named by the caller.
    pub(crate) file: &'a str,
}

impl TextLine<'_> {
    /// 1-based character column of byte `byte` of the line.
    pub(crate) fn column(&self, byte: usize) -> usize {
        column_of(self.text, byte)
    }

    /// The location of byte `byte` of the line.
    pub(crate) fn at(&self, byte: usize) -> Location {
        Location::new(self.file, self.number, self.column(byte))
    }

    /// The byte of the line's first CR: one that does not end a CRLF (S-CR).
    pub(crate) fn lone_carriage_return(&self) -> Option<usize> {
        self.text.find('\r')
    }

    /// Refuse a CR that is not part of a CRLF.
    pub(crate) fn check_carriage_return(&self) -> Result<(), LineError> {
        match self.lone_carriage_return() {
            Some(i) => Err(LineError::LoneCarriageReturn { at: self.at(i) }),
            None => Ok(()),
        }
    }

    /// Refuse a line longer than `limit` bytes.
    pub(crate) fn check_length(&self, limit: usize) -> Result<(), LineError> {
        if self.text.len() > limit {
            return Err(LineError::LineTooLong {
                at: self.at(0),
                length: self.text.len(),
                limit,
            });
        }
        Ok(())
    }
}

/// The lines of a file, each checked to be UTF-8 when it is reached, so that whatever
/// follows the point where a reader stops is never looked at. Only a CR right before an
/// LF is taken off with it (unless [`Lines::final_carriage_return_ends_line`]); a last
/// line without LF is a line too.
pub(crate) struct Lines<'a> {
    bytes: &'a [u8],
    offset: usize,
    number: usize,
    file: &'a str,
    final_carriage_return_ends_line: bool,
}

impl<'a> Lines<'a> {
    /// The lines of `bytes` from byte `start` on (see [`text_start`]); `file` names it
    /// in errors.
    pub(crate) fn new(bytes: &'a [u8], start: usize, file: &'a str) -> Self {
        Lines {
            bytes,
            offset: start,
            number: 0,
            file,
            final_carriage_return_ends_line: false,
        }
    }

    /// Also take off a CR that ends the file: the View2D reader (and the batch reader)
    /// accept a last line ending in a bare CR, where the scene format refuses it.
    pub(crate) fn final_carriage_return_ends_line(mut self) -> Self {
        self.final_carriage_return_ends_line = true;
        self
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = Result<TextLine<'a>, LineError>;

    fn next(&mut self) -> Option<Self::Item> {
        let rest = self.bytes.get(self.offset..).filter(|r| !r.is_empty())?;
        self.number += 1;
        let start = self.offset;
        let raw = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => {
                self.offset += i + 1;
                let raw = rest.get(..i).unwrap_or_default();
                raw.strip_suffix(b"\r").unwrap_or(raw)
            }
            None => {
                self.offset = self.bytes.len();
                match rest.strip_suffix(b"\r") {
                    Some(raw) if self.final_carriage_return_ends_line => raw,
                    _ => rest,
                }
            }
        };
        Some(
            decode(raw, start, self.number, self.file).map(|text| TextLine {
                text,
                number: self.number,
                file: self.file,
            }),
        )
    }
}

/// Read a whole file of at most `limit` bytes, with its size checked before it is read
/// and at most one byte past the cap read, in case the file grows meanwhile. A size
/// beyond the cap is reported as the reader's error `E`; `refuse_directory` names a
/// directory as such instead of leaving it to the operating system's read error.
///
/// An input that is not a regular file (a pipe, a FIFO, a device) has no size to check
/// first and may never end (`/dev/zero`): it is read in chunks, and reading stops with
/// [`LineError::StreamLineTooLong`] as soon as a line runs past `max_line` bytes (the
/// formats that read through here refuse such a line anyway), so that an endless input
/// without line feeds fails at once. One of endless short lines still stops at `limit`.
pub(crate) fn read_capped<E>(
    path: &Path,
    limit: u64,
    max_line: usize,
    refuse_directory: bool,
) -> Result<Vec<u8>, super::LoadError>
where
    E: From<LineError>,
    super::LoadError: From<E>,
{
    let io = |e| -> super::LoadError { crate::fs::Error::io(path, e).into() };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if refuse_directory && meta.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "is a directory, not an input file",
        )));
    }
    let name = path.display().to_string();
    check_size(meta.len(), limit, &name).map_err(E::from)?;
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    let mut capped = file.take(limit.saturating_add(1));
    if meta.is_file() {
        capped.read_to_end(&mut bytes).map_err(io)?;
        return Ok(bytes);
    }
    // Slack for a CR before the LF and a byte order mark on line 1: a line the format
    // accepts never stops the read; a longer one that slips through is refused by the
    // format's reader.
    let run_cap = max_line.saturating_add(BOM.len() + 1);
    let mut chunk = vec![0u8; 1 << 16];
    let (mut line, mut line_start) = (1usize, 0usize);
    loop {
        let n = match capped.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(io(e)),
        };
        let new = chunk.get(..n).unwrap_or_default();
        for (i, _) in new.iter().enumerate().filter(|(_, &b)| b == b'\n') {
            line += 1;
            line_start = bytes.len() + i + 1;
        }
        bytes.extend_from_slice(new);
        if bytes.len() - line_start > run_cap {
            return Err(E::from(LineError::StreamLineTooLong {
                at: Location::new(&name, line, 1),
                limit: max_line,
            })
            .into());
        }
    }
    Ok(bytes)
}
