//! Files: the crate's one way to write a file atomically, and whether two paths name
//! one file ([`same_file`], what every writer that must not overwrite its own input
//! asks).
//!
//! An atomic write (formats/cache.md C-WRITE-ATOMIC, C-WRITE-TARGET, C-WRITE-TEMP) is a
//! temporary file next to the target, written, flushed to disk, renamed over the
//! target, and the folder flushed so that the rename itself survives a crash. Every
//! output of the command line and both cache writers go through `AtomicFile`.
//!
//! The temporary files live in this process are registered so that SIGINT or SIGTERM
//! does not leave them behind (a cache's temporary file is as large as the cache, and
//! nothing else would ever remove it). The registry is a fixed array of pointers to C
//! strings prepared before the file is created, so that the signal handler only loads
//! atomics and calls `unlink` and `_exit`, all async-signal-safe. A string is never freed
//! once registered: the handler may be reading it on another thread at the moment the
//! write ends, and a few dozen bytes per file written is the price of never racing it.

use std::ffi::CString;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, AtomicU64, Ordering};

/// Why a file could not be written (or checked before writing it). Each message names
/// the path the caller gave, never a temporary file it has not heard of.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading, writing or renaming the file failed. Check that its folder exists and
    /// is writable, and that the disk is not full.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },

    /// The output path names a device, FIFO, socket, directory, or a symbolic link to
    /// one or to nothing: an atomic replace would replace that node itself, so it is
    /// refused before anything is written. Pass the path of a regular file, or of one
    /// that does not exist yet.
    #[error("{}: is {what}, not a regular file; refusing to replace it (write to a regular file's path instead)", path.display())]
    NotRegularFile {
        /// The output path.
        path: PathBuf,
        /// What it names instead (a device, a FIFO, ...).
        what: String,
    },

    /// The output path ends in a separator (`out/`) or in `.`/`..`: it names a folder,
    /// whether or not one exists there, never a file, so nothing could be written at
    /// it. Name the file to write inside the folder (`out/matrix.mtx`).
    #[error("{}: names a folder (it ends in '{}'), not a file; give the path of the file to write in it, such as {}", path.display(), folder_ending(path).unwrap_or("/"), path.join("out").display())]
    FolderPath {
        /// The output path.
        path: PathBuf,
    },
}

impl Error {
    /// An [`Error::Io`] naming `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Replace `path` with `bytes` atomically. Temp file in the target's folder (a rename is
/// atomic only within one file system),
/// write, fsync, rename over the target, fsync the folder (so the rename itself
/// survives a crash).
///
/// The target must be a regular file or not exist: a device (`/dev/null`), FIFO,
/// socket or directory is refused with [`Error::NotRegularFile`] before anything
/// is written, since the rename would replace the node itself. A symbolic link to a
/// regular file is followed: the file it points to is replaced (its temporary file sits
/// next to it) and the link is kept; a link to anything else, or to nothing, is
/// refused. Stale temporary files of this target left by dead processes are removed
/// first ([`remove_stale_temps`]), and the temporary file is registered for removal on
/// SIGINT and SIGTERM ([`install_signal_cleanup`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let temp = AtomicFile::create(path)?;
    let tmp = temp.temp_path().to_path_buf();
    let mut f = temp.file();
    f.write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
    temp.commit()
}

/// A file to be replaced atomically whose temporary file is created now, before the
/// work that produces its bytes: a target that cannot be written (a directory, a
/// device, a folder that cannot hold it) fails at once instead of after the work, and
/// several outputs are committed together by [`commit_all`]. Dropped without being
/// committed, it leaves nothing behind (nor on SIGINT, SIGTERM or SIGHUP once
/// [`install_signal_cleanup`] is installed).
pub struct PendingWrite {
    file: AtomicFile,
}

impl PendingWrite {
    /// Check `path` and create its temporary file (the rules of [`write_atomic`]).
    pub fn create(path: &Path) -> Result<PendingWrite, Error> {
        Ok(PendingWrite {
            file: AtomicFile::create(path)?,
        })
    }

    /// The file that committing replaces (a symbolic link resolved).
    pub fn target(&self) -> &Path {
        &self.file.target
    }
}

/// Write every pending file's bytes and flush them to disk, and only once all of them
/// are written rename each over its target: a write that fails (a full disk) leaves
/// every target as it was. Only a failing rename, after every byte is on disk, could
/// leave some targets replaced and others not.
pub fn commit_all(writes: Vec<(PendingWrite, &[u8])>) -> Result<(), Error> {
    let mut ready = Vec::with_capacity(writes.len());
    for (w, bytes) in writes {
        let tmp = w.file.temp_path().to_path_buf();
        let mut f = w.file.file();
        f.write_all(bytes)
            .and_then(|_| f.sync_all())
            .map_err(|e| Error::io(&tmp, e))?;
        ready.push(w.file);
    }
    for file in ready {
        file.commit()?;
    }
    Ok(())
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary file next to a target, renamed over it by [`AtomicFile::commit`] and
/// removed if dropped before.
pub(crate) struct AtomicFile {
    target: PathBuf,
    dir: PathBuf,
    tmp: PathBuf,
    file: Option<fs::File>,
    // Dropped after the file is removed (field order), so a signal in between finds
    // the path still registered at worst, and unlinking it twice is harmless.
    _registered: Registered,
}

impl AtomicFile {
    pub(crate) fn create(path: &Path) -> Result<AtomicFile, Error> {
        let target = resolve_target(path)?;
        let dir: PathBuf = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = target.file_name().ok_or_else(|| {
            Error::io(
                path,
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "the output path has no file name",
                ),
            )
        })?;
        // Errors name the caller's path, never the temporary file they have not heard
        // of (`-o` into a folder where it cannot be created).
        fs::create_dir_all(&dir).map_err(|e| Error::io(path, e))?;
        // Best effort: a stale file that cannot be removed must not stop this write.
        let _ = remove_stale_temps(&target);
        let tmp = dir.join(temp_name(
            name,
            std::process::id(),
            TEMP_COUNTER.fetch_add(1, Ordering::Relaxed),
        ));
        // Registered before it exists: a signal between the two finds nothing to unlink.
        let registered = register(&tmp);
        let file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| {
                Error::io(
                    path,
                    std::io::Error::new(
                        e.kind(),
                        format!("cannot create a temporary file next to it to write it: {e}"),
                    ),
                )
            })?;
        Ok(AtomicFile {
            target,
            dir,
            tmp,
            file: Some(file),
            _registered: registered,
        })
    }

    pub(crate) fn temp_path(&self) -> &Path {
        &self.tmp
    }

    pub(crate) fn file(&self) -> &fs::File {
        // Some until commit or drop, which consume the value.
        self.file.as_ref().expect("the temporary file is open")
    }

    pub(crate) fn commit(mut self) -> Result<(), Error> {
        if let Some(f) = self.file.take() {
            f.sync_all().map_err(|e| Error::io(&self.tmp, e))?;
        }
        fs::rename(&self.tmp, &self.target).map_err(|e| Error::io(&self.target, e))?;
        // Renamed: nothing left to remove on drop.
        self.tmp = PathBuf::new();
        sync_dir(&self.dir)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        self.file = None;
        if !self.tmp.as_os_str().is_empty() {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// `.NAME.tmp-PID-N`: hidden, next to the target, and naming the process that owns it
/// so that a later write can tell a stale one from a live one.
fn temp_name(name: &std::ffi::OsStr, pid: u32, n: u64) -> String {
    format!(".{}.tmp-{pid}-{n}", name.to_string_lossy())
}

/// The file that replacing `path` must replace: `path` itself if it is a regular file
/// or does not exist, the file a symbolic link points to if it is a regular file; any
/// other kind of node is refused.
fn resolve_target(path: &Path) -> Result<PathBuf, Error> {
    // Before the file system is asked: `out/` with no folder `out` is not found, so it
    // would be taken for a new file and fail only at the rename, in the system's words
    // ("Not a directory"), after the whole output was written.
    if folder_ending(path).is_some() {
        return Err(Error::FolderPath {
            path: path.to_path_buf(),
        });
    }
    let refuse = |what: String| Error::NotRegularFile {
        path: path.to_path_buf(),
        what,
    };
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(path.to_path_buf()),
        Err(e) => Err(Error::io(path, e)),
        Ok(m) if m.file_type().is_symlink() => match fs::metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                Err(refuse("a symbolic link to a missing file".into()))
            }
            Err(e) => Err(Error::io(path, e)),
            Ok(m) if m.is_file() => fs::canonicalize(path).map_err(|e| Error::io(path, e)),
            Ok(m) => Err(refuse(format!(
                "a symbolic link to {}",
                kind_name(&m.file_type())
            ))),
        },
        Ok(m) if m.is_file() => Ok(path.to_path_buf()),
        Ok(m) => Err(refuse(kind_name(&m.file_type()).into())),
    }
}

/// How `path` ends if it can only name a folder: a trailing separator, `.` or `..`
/// (read from the text: `Path::components` drops a trailing `.`).
fn folder_ending(path: &Path) -> Option<&'static str> {
    let text = path.as_os_str().to_string_lossy();
    if text.ends_with('/') {
        return Some("/");
    }
    if text.ends_with(std::path::is_separator) {
        return Some("\\");
    }
    match text.rsplit(std::path::is_separator).next() {
        Some(".") => Some("."),
        Some("..") => Some(".."),
        _ => None,
    }
}

fn kind_name(t: &fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// Remove the temporary files `.NAME.tmp-PID-N` of `target` (NAME its file name) that
/// processes which no longer exist left next to it (killed, or crashed, during a
/// write); returns the paths removed. Files of live processes (this one included) are
/// kept, as is anything that is not a regular file. A PID reused by an unrelated live
/// process keeps its file until that process is gone too: the safe side.
pub fn remove_stale_temps(target: &Path) -> std::io::Result<Vec<PathBuf>> {
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Some(name) = target.file_name() else {
        return Ok(Vec::new());
    };
    let prefix = format!(".{}.tmp-", name.to_string_lossy());
    let mut removed = Vec::new();
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|s| s.strip_prefix(&prefix)) else {
            continue;
        };
        let Some((pid, n)) = rest.split_once('-') else {
            continue;
        };
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        if !(digits(pid) && digits(n)) {
            continue;
        }
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || process_alive(pid) {
            continue;
        }
        if entry.file_type().map(|t| t.is_file()).unwrap_or(false) {
            let p = entry.path();
            if fs::remove_file(&p).is_ok() {
                removed.push(p);
            }
        }
    }
    Ok(removed)
}

#[cfg(unix)]
fn sync_dir(dir: &Path) -> Result<(), Error> {
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| Error::io(dir, e))
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> Result<(), Error> {
    // Folders cannot be opened as files here; the rename is as durable as the OS makes it.
    Ok(())
}

/// More simultaneous atomic writes than this go unregistered (still removed on error,
/// just not on a signal); penumbra has at most one or two at a time.
const SLOTS: usize = 64;

static LIVE: [AtomicPtr<libc::c_char>; SLOTS] =
    [const { AtomicPtr::new(std::ptr::null_mut()) }; SLOTS];

/// A registered temporary path; dropping it unregisters the path.
struct Registered {
    slot: Option<usize>,
}

/// Register `path` for removal by the signal handler.
fn register(path: &Path) -> Registered {
    #[cfg(unix)]
    let bytes = {
        use std::os::unix::ffi::OsStrExt;
        path.as_os_str().as_bytes().to_vec()
    };
    #[cfg(not(unix))]
    let bytes = path.to_string_lossy().into_owned().into_bytes();
    let Ok(c) = CString::new(bytes) else {
        return Registered { slot: None };
    };
    let ptr = c.into_raw();
    for (i, slot) in LIVE.iter().enumerate() {
        if slot
            .compare_exchange(
                std::ptr::null_mut(),
                ptr,
                Ordering::SeqCst,
                Ordering::SeqCst,
            )
            .is_ok()
        {
            return Registered { slot: Some(i) };
        }
    }
    // SAFETY: `ptr` came from `into_raw` just above and was never published.
    drop(unsafe { CString::from_raw(ptr) });
    Registered { slot: None }
}

impl Drop for Registered {
    fn drop(&mut self) {
        if let Some(i) = self.slot {
            // Leaked on purpose (module docs).
            LIVE[i].store(std::ptr::null_mut(), Ordering::SeqCst);
        }
    }
}

/// Unlink every registered temporary file. Async-signal-safe.
fn remove_live_temps() {
    for slot in &LIVE {
        let p = slot.load(Ordering::SeqCst);
        if !p.is_null() {
            #[cfg(unix)]
            // SAFETY: a registered pointer is a NUL-terminated string that is never freed.
            unsafe {
                libc::unlink(p);
            }
        }
    }
}

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    remove_live_temps();
    // SAFETY: _exit is async-signal-safe; 128 + signal is the shell's convention.
    unsafe { libc::_exit(128 + sig) }
}

/// Install handlers for SIGINT, SIGTERM and SIGHUP (a closed terminal) that remove the
/// live temporary files and exit with status 128 + the signal (130, 143, 129). For binaries: a library must not take
/// over a process's signals, so nothing calls this implicitly.
#[cfg(unix)]
pub fn install_signal_cleanup() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction is valid (no flags, empty mask once set below);
        // the handler is an `extern "C" fn(c_int)` that only does async-signal-safe work.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            if libc::sigaction(sig, &sa, std::ptr::null_mut()) != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
    }
    Ok(())
}

#[cfg(not(unix))]
pub fn install_signal_cleanup() -> std::io::Result<()> {
    Ok(())
}

/// Whether process `pid` exists (a PID we may not signal still exists).
#[cfg(unix)]
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    if pid <= 0 {
        // 0 and negative values name process groups, not a process.
        return true;
    }
    // SAFETY: signal 0 only checks for existence and permission.
    if unsafe { libc::kill(pid, 0) } == 0 {
        return true;
    }
    std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH)
}

#[cfg(not(unix))]
fn process_alive(_pid: u32) -> bool {
    // Unknown: keep the file.
    true
}

/// Whether `a` and `b` name the same file. Existing files are compared by device and
/// inode, which sees through symlinks, hard links and `./` spellings; a missing file is
/// compared by canonical folder and file name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    let meta = |p: &Path| std::fs::metadata(p).ok();
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let id = |m: std::fs::Metadata| (m.dev(), m.ino());
        if let (Some(x), Some(y)) = (meta(a), meta(b)) {
            return id(x) == id(y);
        }
    }
    match (canonical(a), canonical(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// The canonical path of `p`, or of its folder joined with its name when `p` does not
/// exist yet.
fn canonical(p: &Path) -> Option<PathBuf> {
    if let Ok(c) = p.canonicalize() {
        return Some(c);
    }
    let name = p.file_name()?;
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Some(dir.canonicalize().ok()?.join(name))
}
