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
        if penumbra::fs::same_file(output, input) {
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

/// Check every output of one command before its work, and open their temporary files:
/// an output that is one of `inputs`, two outputs on one path (`-o X --npy X`, where
/// the second would silently replace the first), or a path that cannot be written (a
/// directory) fails now, not after the computation. The results are written with
/// [`commit_all`]: every byte of every output on disk before any is renamed over its
/// target, so that a failure leaves all of them as they were.
pub fn open_outputs(
    outputs: &[&Path],
    inputs: &[&Path],
) -> super::Result<Vec<penumbra::fs::PendingWrite>> {
    let mut pending: Vec<penumbra::fs::PendingWrite> = Vec::with_capacity(outputs.len());
    for (i, out) in outputs.iter().enumerate() {
        refuse_same_file(out, inputs)?;
        // After the earlier outputs are opened: their folders exist, so a missing
        // file in a new folder compares by canonical folder too.
        if let Some(other) = outputs[..i]
            .iter()
            .find(|o| penumbra::fs::same_file(out, o))
        {
            return Err(super::Error::Request(format!(
                "{} and {} are the same file: two outputs on one path would lose one; \
                 give each output its own path",
                other.display(),
                out.display()
            )));
        }
        pending.push(penumbra::fs::PendingWrite::create(out)?);
    }
    Ok(pending)
}

/// Write the outputs opened by [`open_outputs`], each with its bytes (see there).
pub fn commit_all(writes: Vec<(penumbra::fs::PendingWrite, &[u8])>) -> super::Result<()> {
    Ok(penumbra::fs::commit_all(writes)?)
}

/// Check that `path` can be written, before the work that produces it, leaving nothing
/// behind (for writers that stream, such as the cache writer, which opens its own).
pub fn check_output(path: &Path, inputs: &[&Path]) -> super::Result<()> {
    open_outputs(&[path], inputs).map(drop)
}

/// Replace `path` with `bytes` atomically (temp file + rename, as the cache writer
/// does): a full disk or a crash leaves the old file whole, never a truncated one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> super::Result<()> {
    Ok(penumbra::fs::write_atomic(path, bytes)?)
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
