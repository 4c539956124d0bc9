//! Argument parsing and printing only: each subcommand lives in its own file and calls
//! the library.

use clap::{CommandFactory, Parser, Subcommand};
use penumbra::Segment;

mod bake;
mod ff;
mod heat;
mod import;
mod info;
mod matrix;
mod paths;
mod progress;
mod pv;
mod query;
mod render;
mod scene;
mod solve;
mod sweep;
mod verify;

#[derive(Parser)]
#[command(
    name = "penumbra",
    version,
    about = "Radiosity visibility in 2D: bake a scene of segments into multi-scale visibility \
             tables, then answer form factors between any two segments at any error threshold.",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Subcommands whose Args carry `about` and `long_about` have no doc comment here: a
// variant's doc comment replaces them and hides the long help from `--help`.
#[derive(Subcommand)]
enum Command {
    Ff(ff::Args),
    /// Generate a random scene (deterministic from its seed).
    Scene(scene::Args),
    /// Draw a scene and its cluster hierarchy as SVG (the paper's Fig. 5).
    Render(render::Args),
    Bake(bake::Args),
    Query(query::Args),
    Sweep(sweep::Args),
    Verify(verify::Args),
    Import(import::Args),
    Info(info::Args),
    Matrix(matrix::Args),
    Solve(solve::Args),
    Heat(heat::Args),
    Pv(pv::Args),
}

/// Exit status for a bad input, bad file or failed I/O (clap uses 2 for bad usage).
pub const EXIT_ERROR: i32 = 1;

/// What a subcommand can fail with. Refusals that only the command line can make live
/// here, not in the library's error: a library caller never passes flags.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The library refused the input or failed; its message says where and how to fix it.
    #[error(transparent)]
    Lib(Box<penumbra::Error>),
    /// The arguments ask for something that cannot be answered as given (a missing
    /// flag, a bad ε, a malformed batch file, ...); the message names the flag or the
    /// place in the file and what to pass instead.
    #[error("{0}")]
    Request(String),
}

/// Every error the library's umbrella error takes converts into a subcommand's error
/// through it, so that `?` works on any library call and the list of the library's
/// stages is kept in one place (`penumbra::Error`).
impl<E: Into<penumbra::Error>> From<E> for Error {
    fn from(e: E) -> Self {
        Error::Lib(Box::new(e.into()))
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A number for a summary line: the shortest text that reads back as the same f64,
/// in scientific notation outside [1e-5, 1e16) (`1e308`, not the 309 digits `{}`
/// spells it with), so that a line stays a line for any input.
pub fn number(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&magnitude) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Lower-case hexadecimal, as `info` and `verify` print hashes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// `--criterion`: the library's [`penumbra::Criterion`], with the command line's help for
/// each value (shorter than the library's documentation).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum CriterionArg {
    /// The paper's Γ = 2 δθ √δρ / rmin · T(α, β, θ12) · (R1 + R2)
    Paper,
    /// The line-space bound δθ √δρ (R1 + R2) / |S1|
    Bound,
}

impl From<CriterionArg> for penumbra::Criterion {
    fn from(c: CriterionArg) -> Self {
        match c {
            CriterionArg::Paper => penumbra::Criterion::Paper,
            CriterionArg::Bound => penumbra::Criterion::Bound,
        }
    }
}

/// Whether the process started with its standard output closed (`>&-`): Rust's runtime
/// then puts /dev/null on it before `main`, and everything printed would be lost with
/// exit status 0. Only a function run before the runtime can tell, so it is recorded
/// by [`note_closed_stdout`] from `.init_array`.
#[cfg(target_os = "linux")]
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

#[cfg(target_os = "linux")]
extern "C" fn note_closed_stdout() {
    // SAFETY: F_GETFD on a descriptor number only queries its flags.
    if unsafe { libc::fcntl(1, libc::F_GETFD) } == -1 {
        STDOUT_CLOSED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

#[cfg(target_os = "linux")]
#[used]
#[link_section = ".init_array"]
static NOTE_CLOSED_STDOUT: extern "C" fn() = note_closed_stdout;

fn stdout_closed() -> bool {
    #[cfg(target_os = "linux")]
    {
        STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed)
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

pub fn main() -> i32 {
    if stdout_closed() {
        eprintln!(
            "error: standard output is closed (>&-): what penumbra prints would be lost; \
             redirect it to /dev/null to discard it"
        );
        return EXIT_ERROR;
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    2
                } else {
                    0
                };
            }
            eprintln!("{}", one_line_usage_error(&e.render().to_string()));
            return 2;
        }
    };
    let result = match cli.command {
        Command::Ff(a) => ff::run(a),
        Command::Scene(a) => scene::run(a),
        Command::Render(a) => render::run(a),
        Command::Bake(a) => bake::run(a),
        Command::Query(a) => query::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Verify(a) => verify::run(a),
        Command::Import(a) => import::run(a),
        Command::Info(a) => info::run(a),
        Command::Matrix(a) => matrix::run(a),
        Command::Solve(a) => solve::run(a),
        Command::Heat(a) => heat::run(a),
        Command::Pv(a) => pv::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            // One line, always: a message with a newline would break scripts that read
            // the first line of stderr.
            let msg = e.to_string().replace('\n', " ");
            eprintln!("error: {msg}");
            EXIT_ERROR
        }
    }
}

/// clap's usage error on one line (scripts read the first line of stderr) that keeps
/// what clap says: the missing arguments, the valid values, its tip. The usage and
/// "for more information" lines that follow are replaced by a pointer to `--help`.
fn one_line_usage_error(rendered: &str) -> String {
    let mut parts: Vec<&str> = Vec::new();
    for line in rendered.lines() {
        let line = line.trim();
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        if !line.is_empty() {
            parts.push(line);
        }
    }
    let mut text = String::new();
    for p in parts {
        if !text.is_empty() {
            text.push_str(if text.ends_with(':') { " " } else { "; " });
        }
        text.push_str(p);
    }
    let text = text.strip_prefix("error: ").unwrap_or(&text);
    let text = if text.is_empty() {
        "bad arguments"
    } else {
        text
    };
    // Point at the subcommand's own help when the command line names one.
    let sub = std::env::args()
        .nth(1)
        .filter(|a| Cli::command().find_subcommand(a).is_some());
    match sub {
        Some(sub) => format!("error: {text} (see `penumbra {sub} --help`)"),
        None => format!("error: {text} (see `penumbra --help`)"),
    }
}

/// `X0,Y0,X1,Y1` as a segment: four finite numbers, distinct ends.
pub fn parse_segment(s: &str) -> Result<Segment, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(format!(
            "expected X0,Y0,X1,Y1 (4 numbers), got {} field(s) in {s:?}",
            parts.len()
        ));
    }
    let mut v = [0.0f64; 4];
    for (i, p) in parts.iter().enumerate() {
        let x: f64 = p
            .parse()
            .map_err(|_| format!("field {} ({p:?}) is not a number", i + 1))?;
        if !x.is_finite() {
            return Err(format!("field {} ({p:?}) is not a finite number", i + 1));
        }
        if x.abs() > penumbra::scene::MAX_ABS_COORDINATE {
            return Err(format!(
                "field {} ({p:?}) exceeds {:e} in magnitude (the scene format's cap)",
                i + 1,
                penumbra::scene::MAX_ABS_COORDINATE
            ));
        }
        v[i] = x;
    }
    let seg = Segment::from_coords(v[0], v[1], v[2], v[3]);
    if seg.a == seg.b {
        return Err(format!("segment {s:?} has zero length"));
    }
    Ok(seg)
}
