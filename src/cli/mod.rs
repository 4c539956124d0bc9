//! Argument parsing and printing only: each subcommand lives in its own file and calls
//! the library.

use clap::{Parser, Subcommand};
use penumbra::Segment;

mod bake;
mod ff;
mod info;
mod matrix;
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

#[derive(Subcommand)]
enum Command {
    /// Exact form factor between two segments, with the scene's segments as occluders.
    Ff(ff::Args),
    /// Generate a random scene (deterministic from its seed).
    Scene(scene::Args),
    /// Draw a scene and its cluster hierarchy as SVG (the paper's Fig. 5).
    Render(render::Args),
    /// Bake a scene into a cache of multi-scale visibility tables.
    Bake(bake::Args),
    /// Form factor from a baked cache at error threshold ε (or a batch of them).
    Query(query::Args),
    /// The paper's experiment: one request over a grid of ε, as a CSV and two SVG plots.
    Sweep(sweep::Args),
    /// Check a cache's full content hash.
    Verify(verify::Args),
    /// Print a cache's version, parameters, scene hash, counts and sizes.
    Info(info::Args),
    /// Every view factor F_ij between the scene's surfaces.
    Matrix(matrix::Args),
    /// Diffuse radiosity on the scene's surfaces.
    Solve(solve::Args),
}

/// Exit status for a bad input, bad file or failed I/O (clap uses 2 for bad usage).
pub const EXIT_ERROR: i32 = 1;

pub fn main() -> i32 {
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
            // clap's usage errors span several lines (tip, usage); scripts read one.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad arguments").trim();
            let first = first.strip_prefix("error: ").unwrap_or(first);
            eprintln!("error: {first} (see `penumbra --help`)");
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
        Command::Info(a) => info::run(a),
        Command::Matrix(a) => matrix::run(a),
        Command::Solve(a) => solve::run(a),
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
                "field {} ({p:?}) exceeds 1e150 in magnitude (the scene format's cap)",
                i + 1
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
