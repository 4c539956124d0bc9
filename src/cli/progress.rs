//! The one progress bar of the command line, drawn from the library's progress
//! callbacks (`done, total`): on stderr when it is a terminal, and only once the work
//! has run for a second (a short run would only flash it).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Seconds of work before the bar appears.
const SHOW_AFTER_S: f64 = 1.0;

pub struct Bar {
    pb: Option<indicatif::ProgressBar>,
    start: Instant,
    shown: AtomicBool,
}

impl Bar {
    /// A bar drawn with indicatif's `template` (e.g. `"baking {bar:40} {percent:>3}%"`).
    pub fn new(template: &str) -> Bar {
        let pb = std::io::stderr().is_terminal().then(|| {
            let pb = indicatif::ProgressBar::with_draw_target(
                Some(1),
                indicatif::ProgressDrawTarget::hidden(),
            );
            if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
                pb.set_style(style);
            }
            pb
        });
        Bar {
            pb,
            start: Instant::now(),
            shown: AtomicBool::new(false),
        }
    }

    /// The callback's body: `done` of `total`.
    pub fn set(&self, done: u64, total: u64) {
        let Some(pb) = &self.pb else { return };
        pb.set_length(total);
        pb.set_position(done);
        if self.start.elapsed().as_secs_f64() >= SHOW_AFTER_S
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            pb.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
    }

    pub fn finish(&self) {
        if let Some(pb) = &self.pb {
            pb.finish_and_clear();
        }
    }
}
