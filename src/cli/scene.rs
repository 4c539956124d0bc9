//! `penumbra scene`: write a generated scene (deterministic) as scene text.

use penumbra::generate::{self, Bundled};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    after_help = "Writes scene text (x0 y0 x1 y1 [t] a line, DESIGN.md §8) after a # comment \
header that says how it was made and, for the bundled scenes, which S1 and S2 go with them \
(as --s1/--s2 arguments to paste); those scenes put S1 and S2 first, as segments 0 and 1. \
Same arguments, same bytes, on every platform.

Examples:
  penumbra scene cloud --n 10000 --seed 7 -o cloud.scene
  penumbra scene validation -o scenes/validation.scene"
)]
pub struct Args {
    #[command(subcommand)]
    kind: Kind,
    /// Write to FILE instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE", global = true)]
    output: Option<PathBuf>,
}

#[derive(clap::Subcommand)]
enum Kind {
    /// N small opaque segments, midpoints uniform in the unit square, random directions,
    /// mean length min(0.05, 4/N) so that a line through the square meets about 2.
    Cloud {
        /// Number of segments.
        #[arg(long, value_name = "N")]
        n: usize,
        /// Seed of the generator: the same seed gives the same scene on every platform.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
    },
    /// The paper's experiment (its Fig. 5): a light S1 and a screen S2 facing each other
    /// with a central cluster of 1100 small occluders between them (7 levels with the
    /// default hierarchy).
    Validation,
    /// A room in section: walls, a window with a glass pane (t 0.9) and a curtain (t 0.5),
    /// a table, a bookcase, a sofa and a ceiling lamp (S1) over the floor (S2).
    Room,
    /// Venetian blinds: slanted slats behind a window between the sky (S1) and the floor (S2).
    Blinds,
}

pub fn run(args: Args) -> penumbra::Result<()> {
    let (bundled, mut command): (Bundled, String) = match args.kind {
        Kind::Cloud { n, seed } => (
            generate::cloud_bundled(n, seed),
            format!("penumbra scene cloud --n {n} --seed {seed}"),
        ),
        Kind::Validation => (
            generate::validation_bundled(),
            "penumbra scene validation".into(),
        ),
        Kind::Room => (generate::room_bundled(), "penumbra scene room".into()),
        Kind::Blinds => (generate::blinds_bundled(), "penumbra scene blinds".into()),
    };
    if let Some(path) = &args.output {
        command.push_str(&format!(" -o {}", path.display()));
    }
    let text = bundled.to_file_text(&command);
    match &args.output {
        Some(path) => std::fs::write(path, text).map_err(|e| penumbra::Error::io(path, e)),
        None => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error of ours worth a message.
            match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    Err(penumbra::Error::io("<stdout>", e))
                }
                _ => Ok(()),
            }
        }
    }
}
