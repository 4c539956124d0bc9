//! `penumbra import`: a View2D `.vs2` file as penumbra scene text.

use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(
    about = "Convert a View2D (.vs2) 2D input file into a penumbra scene",
    long_about = "Convert a View2D 2D input file (records T, C, G, V, S, O, End of data) into \
penumbra scene text (formats/scene.md, version 2): S records become named surfaces with their \
emissivities, O records opaque occluders, cmb combined surfaces, a base with subsurfaces (bas) \
is split around them, and encl = 1 becomes the enclosure directive. The conversion is \
deterministic (same .vs2 bytes, same scene bytes) and explained in the scene's header \
comments. Refuses 3D geometry (G 3), X transformations and bad references with \
FILE:LINE:COLUMN.",
    after_help = "Examples:
  penumbra import box.vs2 -o box.scene
  penumbra import box.vs2 | less"
)]
pub struct Args {
    /// The View2D input file.
    pub input: PathBuf,
    /// Write the scene to FILE (atomically) instead of standard output; FILE may not be
    /// the input file.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> super::Result<()> {
    match &args.output {
        Some(out) => {
            let scene = import_to(&args.input, out)?;
            eprintln!(
                "wrote {}: {} segments, {} surfaces{}",
                out.display(),
                scene.segments.len(),
                scene.surfaces.len(),
                if scene.enclosure { ", enclosure" } else { "" }
            );
            Ok(())
        }
        None => {
            let (text, _) = penumbra::scene::vs2::convert_file(&args.input)?;
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error of ours worth a message.
            match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                    Err(super::paths::stdout_error(e))
                }
                _ => Ok(()),
            }
        }
    }
}

/// Convert the View2D file `input` and write the scene text to `output`, atomically
/// (a reader of `output` sees the old file or the new one, never a part). Refuses an
/// `output` that is the input file itself. Returns the scene.
fn import_to(input: &Path, output: &Path) -> super::Result<penumbra::Scene> {
    // A missing input is left to the read, which names the I/O error.
    if input.exists() && penumbra::fs::same_file(input, output) {
        return Err(penumbra::scene::vs2::ImportError::OutputIsInput(output.to_path_buf()).into());
    }
    let (text, scene) = penumbra::scene::vs2::convert_file(input)?;
    penumbra::fs::write_atomic(output, text.as_bytes())?;
    Ok(scene)
}
