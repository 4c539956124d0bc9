//! The temporary files of atomic writes that are live in this process, so that SIGINT
//! or SIGTERM does not leave them behind (a cache's temporary file is as large as the
//! cache, and nothing else would ever remove it).
//!
//! The registry is a fixed array of pointers to C strings prepared before the file is
//! created, so that the signal handler only loads atomics and calls `unlink` and
//! `_exit`, all async-signal-safe. A string is never freed once registered: the handler
//! may be reading it on another thread at the moment the write ends, and a few dozen
//! bytes per file written is the price of never racing it.

use std::ffi::CString;
use std::path::Path;
use std::sync::atomic::{AtomicPtr, Ordering};

/// More simultaneous atomic writes than this go unregistered (still removed on error,
/// just not on a signal); penumbra has at most one or two at a time.
const SLOTS: usize = 64;

static LIVE: [AtomicPtr<libc::c_char>; SLOTS] =
    [const { AtomicPtr::new(std::ptr::null_mut()) }; SLOTS];

/// A registered temporary path; dropping it unregisters the path.
pub(crate) struct Registered {
    slot: Option<usize>,
}

/// Register `path` for removal by the signal handler.
pub(crate) fn register(path: &Path) -> Registered {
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
pub fn remove_live_temps() {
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

/// Install handlers for SIGINT and SIGTERM that remove the live temporary files and
/// exit with status 128 + the signal (130, 143). For binaries: a library must not take
/// over a process's signals, so nothing calls this implicitly.
#[cfg(unix)]
pub fn install_signal_cleanup() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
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
pub(crate) fn process_alive(pid: u32) -> bool {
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
pub(crate) fn process_alive(_pid: u32) -> bool {
    // Unknown: keep the file.
    true
}
