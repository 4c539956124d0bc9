//! The `penumbra` command: a thin layer over the library; see `penumbra --help`.

mod cli;

fn main() {
    // Rust ignores SIGPIPE, so a closed pipe (`penumbra ... | head`) turns every later
    // println! into a panic. The default action ends the process quietly instead.
    #[cfg(unix)]
    // SAFETY: called first thing, before any thread exists; SIG_DFL is always valid.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    #[cfg(unix)]
    install_sigbus_handler();
    // A signal during a write would otherwise leave its temporary file (as large as the
    // cache) behind for good. Without the handler a signal still ends the process, so a
    // failure to install it is not worth refusing to run.
    let _ = penumbra::fs::install_signal_cleanup();
    std::process::exit(cli::main());
}

/// The one line a SIGBUS prints: the only file the binary maps is a cache, and a mapped
/// file raises SIGBUS when a page past its end is read, which happens when another
/// program truncates or rewrites the file in place (`cp other.pbc c.pbc`) while it is
/// mapped.
#[cfg(unix)]
const SIGBUS_MESSAGE: &[u8] = b"error: the cache file was truncated or replaced while in use \
(SIGBUS); bake writes atomically, do not copy over a cache in use\n";

#[cfg(unix)]
extern "C" fn on_sigbus(_signal: libc::c_int) {
    // Only async-signal-safe calls: write(2) of a static buffer, then _exit.
    // SAFETY: the buffer is static and its length is right; _exit never returns.
    unsafe {
        libc::write(2, SIGBUS_MESSAGE.as_ptr().cast(), SIGBUS_MESSAGE.len());
        libc::_exit(1);
    }
}

/// Without a handler a replaced cache kills the process with no message at all.
#[cfg(unix)]
fn install_sigbus_handler() {
    // SAFETY: called before any thread exists; the action is fully initialised (zeroed,
    // empty mask) and the handler only makes async-signal-safe calls.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigbus as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::sigemptyset(&mut action.sa_mask);
        action.sa_flags = 0;
        libc::sigaction(libc::SIGBUS, &action, std::ptr::null_mut());
    }
}
