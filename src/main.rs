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
    // A signal during a write would otherwise leave its temporary file (as large as the
    // cache) behind for good. Without the handler a signal still ends the process, so a
    // failure to install it is not worth refusing to run.
    let _ = penumbra::cache::temp::install_signal_cleanup();
    std::process::exit(cli::main());
}
