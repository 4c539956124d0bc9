//! Rules every subcommand that writes a file shares: never write over one of its own
//! inputs, always replace atomically, and report a failed standard output as an error.

use std::io::Write;
use std::path::Path;

/// Refuse `output` when it is the same file as one of `inputs`: writing it would
/// destroy the input before (or while) it is read, and an atomic rename over a symlink
/// would silently replace the link. Existing files are compared by device and inode,
/// which sees through symlinks, hard links and `./` spellings; a missing output is
/// compared by canonical folder and file name.
pub fn refuse_same_file(output: &Path, inputs: &[&Path]) -> super::Result<()> {
    for input in inputs {
        if penumbra::scene::same_file(output, input) {
            return Err(super::Error::Request(format!(
                "{}: the output is the input file {}; writing it would destroy the input: \
                 give another output path",
                output.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

/// Replace `path` with `bytes` atomically (temp file + rename, as the cache writer
/// does): a full disk or a crash leaves the old file whole, never a truncated one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> super::Result<()> {
    penumbra::write_atomic(path, bytes).map_err(|e| match e {
        penumbra::cache::CacheError::Io { path, source } => {
            penumbra::Error::io(path, source).into()
        }
        e => e.into(),
    })
}

/// Write `bytes` as they are to standard output, with the error handling of [`out_line`].
pub fn out_bytes(bytes: &[u8]) -> super::Result<()> {
    write_out(|out| out.write_all(bytes))
}

/// Write `args` and a newline to standard output. `println!` panics when stdout
/// fails (`> /dev/full`); this returns the error instead. A closed pipe stays quiet:
/// the binary restores SIGPIPE's default action, and a caller that ignores SIGPIPE
/// gets `Ok` so that `| head` is never an error.
pub fn out_line(args: std::fmt::Arguments) -> super::Result<()> {
    write_out(|out| out.write_fmt(args).and_then(|_| out.write_all(b"\n")))
}

fn write_out(
    write: impl FnOnce(&mut std::io::StdoutLock<'static>) -> std::io::Result<()>,
) -> super::Result<()> {
    let mut out = std::io::stdout().lock();
    match write(&mut out).and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(stdout_error(e)),
        _ => Ok(()),
    }
}

/// The error of a failed write to standard output.
pub fn stdout_error(e: std::io::Error) -> super::Error {
    super::Error::Request(format!("writing to standard output: {e}"))
}

/// `println!` that returns the error of a failed standard output from the enclosing
/// function (see [`out_line`]).
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::paths::out_line(format_args!($($arg)*))?
    };
}
pub(crate) use outln;
