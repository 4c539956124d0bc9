//! `penumbra scene`: write a generated scene (deterministic) as scene text.

use penumbra::query::Request;
use penumbra::scene::generate::{self, Bundled};
use penumbra::scene::SceneSegment;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(
    after_help = "Writes scene text (x0 y0 x1 y1 [t] a line, formats/scene.md) after a # comment \
header that says how it was made and, for the bundled scenes, which S1 and S2 go with them \
(as --s1/--s2 arguments to paste); those scenes put S1 and S2 first, as segments 0 and 1. \
Same arguments, same bytes, on every platform.

Examples:
  penumbra scene cloud --n 10000 --seed 7 -o cloud.scene
  penumbra scene band --n 1000 --seed 1 -o band1000.scene
  penumbra scene strip --n 8000 -o strip.scene
  penumbra scene louvres --n 1000 -o louvres.scene
  penumbra scene lattice --rows 20 --cols 200 -o lattice.scene
  penumbra scene grating --n 600 -o grating.scene
  penumbra scene fences --rows 3 --n 300 -o fences.scene
  penumbra scene pinholes --n 200 -o pinholes.scene
  penumbra scene rings --rings 4 --n 60 -o rings.scene
  penumbra scene enclosure --walls 40 --n 1000 -o box.scene --batch box.batch
  penumbra scene validation -o scenes/validation.scene
  penumbra scene building --rooms 3,3 --piece 0.1 -o building.scene"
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
    /// The benchmark cloud: S1 = (0,0)-(1,0) facing up and S2 = (1.2,2)-(-0.2,2) facing
    /// down (segments 0 and 1) and between them N opaque occluders, centres uniform in
    /// the band [-1, 2] x [0.6, 1.4], random directions, lengths uniform in
    /// [0.5, 1.5] x 4.8/N (optical depth about 1; capped at 0.05 below N = 96).
    Band {
        /// Number of occluders, at least 1.
        #[arg(long, value_name = "N")]
        n: usize,
        /// Seed of the generator: the same seed gives the same scene on every platform.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
    },
    /// The long strip: S1 = (0,0)-(1000,0) facing up and S2 = (1000,1)-(0,1) facing down
    /// (segments 0 and 1), and between them N opaque occluders of length 0.01, centres
    /// uniform in [0, 1000] x [0.1, 0.9], random directions (optical depth about 0.05 at
    /// N = 8000).
    Strip {
        /// Number of occluders, at least 1.
        #[arg(long, value_name = "N", default_value_t = 8000)]
        n: usize,
        /// Seed of the generator: the same seed gives the same scene on every platform.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
    },
    /// A regular grating between the band's plates (S1 = (0,0)-(1,0) facing up,
    /// S2 = (1.2,2)-(-0.2,2) facing down): N equal opaque slats tilted 45 degrees, centres
    /// evenly spaced on y = 1 over x in [-1, 2], each covering 90% of its spacing seen
    /// straight up.
    Louvres {
        /// Number of slats, at least 1.
        #[arg(long, value_name = "N", default_value_t = 1000)]
        n: usize,
    },
    /// A regular lattice between the band's plates: ROWS x COLS equal opaque slats
    /// tilted 45 degrees, centres on a grid over [-1, 2] x [0.6, 1.4], each of length
    /// 4.8 / (ROWS x COLS) (optical depth about 1, as the band). Lines along the
    /// lattice's rational directions run down empty channels: a regular structure whose
    /// exact answer is not cheap.
    Lattice {
        /// Rows of slats, at least 1.
        #[arg(long, value_name = "ROWS", default_value_t = 20)]
        rows: usize,
        /// Slats per row, at least 1.
        #[arg(long, value_name = "COLS", default_value_t = 200)]
        cols: usize,
    },
    /// A grating between the band's plates: N equal opaque vertical slats, every
    /// d = 3/N over x in [-1, 2], each from y = 1 - d to 1 + d (lines within about 27
    /// degrees of the vertical pass between two slats).
    Grating {
        /// Number of slats, at least 1.
        #[arg(long, value_name = "N", default_value_t = 600)]
        n: usize,
    },
    /// Picket fences between the band's plates: ROWS rows across [0.6, 1.4], each of N
    /// horizontal pickets half a period long (period 3/N over x in [-1, 2]), row i
    /// shifted by i/ROWS of a period.
    Fences {
        /// Rows of pickets, at least 1.
        #[arg(long, value_name = "ROWS", default_value_t = 3)]
        rows: usize,
        /// Pickets per row, at least 1.
        #[arg(long, value_name = "N", default_value_t = 300)]
        n: usize,
    },
    /// An opaque wall on y = 1 over x in [-1, 2] between the band's plates, pierced by
    /// N pinholes of width 3/(20 N), evenly spaced: light reaches S2 through the holes only.
    Pinholes {
        /// Number of pinholes, at least 1.
        #[arg(long, value_name = "N", default_value_t = 200)]
        n: usize,
    },
    /// Concentric rings around (0.5, 1) between the band's plates, radii
    /// 0.15 + 0.5 (j + 1)/RINGS, each of N equal opaque chords with 10% gaps.
    Rings {
        /// Number of rings, at least 1.
        #[arg(long, value_name = "RINGS", default_value_t = 4)]
        rings: usize,
        /// Chords per ring, at least 3.
        #[arg(long, value_name = "N", default_value_t = 60)]
        n: usize,
    },
    /// A closed box [-1.2, 2.2] x [0, 2] cut into K walls (segments 0 to K-1,
    /// counter-clockwise, fronts inward) around the band cloud of N occluders, and
    /// optionally a batch file of all K(K-1) ordered wall pairs for `penumbra query`.
    Enclosure {
        /// Number of wall pieces (4 to 4096), shared over the four sides in proportion
        /// to their lengths, at least one each.
        #[arg(long, value_name = "K")]
        walls: usize,
        /// Number of occluders, at least 1.
        #[arg(long, value_name = "N")]
        n: usize,
        /// Seed of the generator: the same seed gives the same scene on every platform.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
        /// Also write the batch of every ordered wall pair (S1 = wall i, S2 = wall j,
        /// i != j, i-major) to FILE.
        #[arg(long, value_name = "FILE")]
        batch: Option<PathBuf>,
        /// The ε of every request of the batch file (0: exact).
        #[arg(
            long,
            value_name = "EPS",
            default_value_t = 0.0,
            allow_hyphen_values = true
        )]
        batch_eps: f64,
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
    /// A floor plan of R x C square rooms between thick walls, a door (with its jambs)
    /// through every inner wall, a lamp per room, furniture boxes and plants of small
    /// leaves; every surface cut into pieces of at most H (for `solve --hierarchical`).
    Building {
        /// Rooms as ROWS,COLS.
        #[arg(long, value_name = "R,C", value_parser = parse_rooms, default_value = "3,3")]
        rooms: (usize, usize),
        /// Longest surface piece.
        #[arg(
            long,
            value_name = "H",
            default_value_t = 0.1,
            allow_hyphen_values = true
        )]
        piece: f64,
        /// Side of a room.
        #[arg(
            long,
            value_name = "L",
            default_value_t = 5.0,
            allow_hyphen_values = true
        )]
        room: f64,
        /// Furniture boxes per room.
        #[arg(long, value_name = "N", default_value_t = 3)]
        furniture: usize,
        /// Plants per room.
        #[arg(long, value_name = "N", default_value_t = 2)]
        plants: usize,
        /// Leaves per plant.
        #[arg(long, value_name = "N", default_value_t = 60)]
        leaves: usize,
        /// The furnace variant: no plants, every surface emits 1 and reflects 0.5.
        #[arg(long)]
        furnace: bool,
        /// Seed of the placement: the same seed gives the same scene on every platform.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
    },
}

/// `R,C` as two room counts.
fn parse_rooms(s: &str) -> Result<(usize, usize), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [r, c] = parts[..] else {
        return Err(format!("expected ROWS,COLS (two counts), got {s:?}"));
    };
    let count = |x: &str| {
        x.parse::<usize>()
            .map_err(|_| format!("{x:?} in {s:?} is not a count of rooms"))
    };
    Ok((count(r)?, count(c)?))
}

/// Most walls: all `K(K - 1)` ordered pairs must fit in one batch file
/// ([`penumbra::query::MAX_BATCH`]).
const MAX_WALLS: usize = {
    let mut k = 4;
    while (k + 1) * k <= penumbra::query::MAX_BATCH {
        k += 1;
    }
    k
};

/// `--walls`: the scene would hold any count, but the ordered wall pairs of `--batch`
/// must fit in one batch file, and the command refuses the same counts with or without
/// `--batch`.
fn check_walls(walls: usize) -> super::Result<()> {
    if walls > MAX_WALLS {
        return Err(generate::GenerateError::TooMany {
            param: "walls",
            value: walls,
            max: MAX_WALLS,
            why: format!(
                "the {} ordered wall pairs would not fit in one batch file (at most {} requests)",
                walls as u128 * (walls as u128 - 1),
                penumbra::query::MAX_BATCH
            ),
        }
        .into());
    }
    Ok(())
}

/// A batch file of every ordered pair of distinct walls, `S1 = walls[i]`, `S2 =
/// walls[j]`, `i`-major, at ε = `eps`, after a `#` header quoting `command`.
fn wall_pair_batch(walls: &[SceneSegment], eps: f64, command: &str) -> super::Result<String> {
    if !(eps.is_finite() && eps >= 0.0) {
        return Err(super::Error::Request(format!(
            "--batch-eps {eps}: eps must be a finite number >= 0"
        )));
    }
    let k = walls.len();
    let mut requests = Vec::with_capacity(k * k.saturating_sub(1));
    for (i, a) in walls.iter().enumerate() {
        for (j, b) in walls.iter().enumerate() {
            if i != j {
                requests.push(Request {
                    s1: a.seg,
                    s2: b.seg,
                    eps,
                    target: None,
                    line: 0,
                });
            }
        }
    }
    let mut s = String::new();
    s.push_str(&format!("# made by: {command}\n"));
    s.push_str(&format!(
        "# {} requests: S1 = wall i, S2 = wall j (scene segments), every i != j, i-major\n",
        requests.len()
    ));
    s.push_str("# s1.x0 s1.y0 s1.x1 s1.y1 s2.x0 s2.y0 s2.x1 s2.y1 eps\n");
    s.push_str(&penumbra::query::to_batch_text(&requests));
    Ok(s)
}

/// The validation scene, with the figures of its hierarchy at the default parameters
/// in its header (what `penumbra render` draws and the paper's Fig. 5 counts).
fn validation() -> Bundled {
    let mut bundled = generate::Bundled::validation();
    let params = penumbra::bake::HierarchyParams::default();
    let h = penumbra::bake::Hierarchy::build(&bundled.segments, &params);
    let central = h.count_nodes_within(|i| i >= 2);
    bundled.notes.push(format!(
        "Hierarchy (leaf_size {}, max_depth {}): {} levels, {} nodes ({} internal, {} leaves);",
        params.leaf_size,
        params.max_depth,
        h.levels(),
        h.nodes.len(),
        h.internal_count(),
        h.leaf_count()
    ));
    bundled.notes.push(format!(
        "{central} of them hold only central-cluster segments (its sub-clusters)."
    ));
    bundled
}

pub fn run(args: Args) -> super::Result<()> {
    let (bundled, mut command, batch) = generate_scene(args.kind, args.output.as_deref())?;
    if let Some(path) = &args.output {
        command.push_str(&format!(" -o {}", path.display()));
    }
    let text = bundled.to_file_text(&command);
    match &args.output {
        // Atomic: a full disk must not leave half a scene in place of the old file.
        // (The generators read no file, so there is no input to refuse as the output.)
        Some(path) => super::paths::write_atomic(path, text.as_bytes())?,
        None => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error of ours worth a message.
            match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    return Err(super::paths::stdout_error(e));
                }
                _ => {}
            }
        }
    }
    if let Some((path, text)) = batch {
        super::paths::write_atomic(&path, text.as_bytes())?;
    }
    Ok(())
}

/// A generated scene, the command line that makes it again, and the batch file to write
/// after it (path, text), if any.
type Generated = (Bundled, String, Option<(PathBuf, String)>);

/// The scene of `kind`, its command line, and its batch file (`enclosure --batch`).
fn generate_scene(kind: Kind, output: Option<&Path>) -> super::Result<Generated> {
    let (bundled, command) = match kind {
        Kind::Cloud { n, seed } => (
            generate::Bundled::cloud(n, seed)?,
            format!("penumbra scene cloud --n {n} --seed {seed}"),
        ),
        Kind::Band { n, seed } => (
            generate::Bundled::band(n, seed)?,
            format!("penumbra scene band --n {n} --seed {seed}"),
        ),
        Kind::Strip { n, seed } => (
            generate::Bundled::strip(n, seed)?,
            format!("penumbra scene strip --n {n} --seed {seed}"),
        ),
        Kind::Louvres { n } => (
            generate::Bundled::louvres(n)?,
            format!("penumbra scene louvres --n {n}"),
        ),
        Kind::Lattice { rows, cols } => (
            generate::Bundled::lattice(rows, cols)?,
            format!("penumbra scene lattice --rows {rows} --cols {cols}"),
        ),
        Kind::Grating { n } => (
            generate::Bundled::grating(n)?,
            format!("penumbra scene grating --n {n}"),
        ),
        Kind::Fences { rows, n } => (
            generate::Bundled::fences(rows, n)?,
            format!("penumbra scene fences --rows {rows} --n {n}"),
        ),
        Kind::Pinholes { n } => (
            generate::Bundled::pinholes(n)?,
            format!("penumbra scene pinholes --n {n}"),
        ),
        Kind::Rings { rings, n } => (
            generate::Bundled::rings(rings, n)?,
            format!("penumbra scene rings --rings {rings} --n {n}"),
        ),
        Kind::Validation => (validation(), "penumbra scene validation".into()),
        Kind::Room => (generate::Bundled::room(), "penumbra scene room".into()),
        Kind::Blinds => (generate::Bundled::blinds(), "penumbra scene blinds".into()),
        Kind::Enclosure {
            walls,
            n,
            seed,
            batch,
            batch_eps,
        } => return enclosure_scene(walls, n, seed, batch, batch_eps, output),
        Kind::Building {
            rooms,
            piece,
            room,
            furniture,
            plants,
            leaves,
            furnace,
            seed,
        } => building_scene(generate::BuildingParams {
            rows: rooms.0,
            cols: rooms.1,
            piece,
            room,
            furniture,
            plants,
            leaves,
            furnace,
            wall_reflectance: if furnace { 0.5 } else { 0.6 },
            seed,
            ..Default::default()
        })?,
    };
    Ok((bundled, command, None))
}

/// `penumbra scene enclosure`: the scene, its command line, and the batch of every
/// ordered wall pair when `--batch` asks for it (refused if it is also the scene's `-o`).
fn enclosure_scene(
    walls: usize,
    n: usize,
    seed: u64,
    batch_path: Option<PathBuf>,
    batch_eps: f64,
    output: Option<&Path>,
) -> super::Result<Generated> {
    check_walls(walls)?;
    let bundled = generate::Bundled::enclosure(walls, n, seed)?;
    let mut command = format!("penumbra scene enclosure --walls {walls} --n {n} --seed {seed}");
    if let Some(path) = batch_path {
        // The same rule as every output (symlinks, `./` spellings): the shared
        // check, plus plain equality for paths whose folder does not exist yet.
        if output.is_some_and(|o| o == path || penumbra::fs::same_file(o, &path)) {
            return Err(super::Error::Request(format!(
                "--batch {} is also the scene's -o FILE: give two different files",
                path.display()
            )));
        }
        command.push_str(&format!(
            " --batch {} --batch-eps {batch_eps:?}",
            path.display()
        ));
        let text = wall_pair_batch(&bundled.segments[..walls], batch_eps, &command)?;
        return Ok((bundled, command, Some((path, text))));
    }
    Ok((bundled, command, None))
}

/// `penumbra scene building`: the scene and its command line.
fn building_scene(p: generate::BuildingParams) -> super::Result<(Bundled, String)> {
    let mut command = format!(
        "penumbra scene building --rooms {},{} --piece {:?} --room {:?} \
         --furniture {} --plants {} --leaves {} --seed {}",
        p.rows, p.cols, p.piece, p.room, p.furniture, p.plants, p.leaves, p.seed
    );
    if p.furnace {
        command.push_str(" --furnace");
    }
    Ok((generate::Bundled::building(&p)?, command))
}
