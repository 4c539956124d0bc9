//! `penumbra ff`: the exact form factor, computed from the scene file directly.

use super::paths::outln;
use penumbra::Segment;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
#[command(
    about = "Exact form factor F(S1 → S2), with every scene segment as an occluder",
    long_about = "Exact form factor F(S1 → S2) in flatland (docs/design.md §2): the fraction of the \
light leaving the front of S1 that reaches the front of S2, with the scene's segments as \
occluders (their transmittance t from the scene file; 0 is opaque). The front of a segment \
X0,Y0 → X1,Y1 is the side of its left normal. Scene segments equal to S1 or S2 are not \
occluders of the request. Computed exactly (closed form between critical directions), \
without any cache; see `penumbra query` for the fast, approximate path."
)]
pub struct Args {
    /// Scene file (formats/scene.md).
    pub scene: PathBuf,
    /// The emitter S1 as X0,Y0,X1,Y1.
    #[arg(long, value_parser = super::parse_segment, allow_hyphen_values = true)]
    pub s1: Segment,
    /// The receiver S2 as X0,Y0,X1,Y1.
    #[arg(long, value_parser = super::parse_segment, allow_hyphen_values = true)]
    pub s2: Segment,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> super::Result<()> {
    penumbra::visibility::check_request(&args.s1, &args.s2)?;
    let scene = penumbra::Scene::load(&args.scene)?;
    let start = Instant::now();
    let (f, stats) =
        penumbra::visibility::form_factor_with_stats(&args.s1, &args.s2, &scene.segments)?;
    let secs = start.elapsed().as_secs_f64();
    if args.json {
        let v = serde_json::json!({
            "form_factor": f,
            "exact": true,
            "s1": seg_json(&args.s1),
            "s2": seg_json(&args.s2),
            "scene_segments": scene.segments.len(),
            "occluders_considered": stats.occluders,
            "panels": stats.stretches,
            "swaps": stats.swaps,
            "time_s": secs,
        });
        outln!("{v}");
    } else {
        outln!("form_factor {f:.15}");
        outln!(
            "exact; {} of {} scene segments in the way; {} panels, {} swaps; {:.3} ms",
            stats.occluders,
            scene.segments.len(),
            stats.stretches,
            stats.swaps,
            secs * 1e3
        );
    }
    Ok(())
}

pub fn seg_json(s: &Segment) -> serde_json::Value {
    serde_json::json!([s.a.x, s.a.y, s.b.x, s.b.y])
}
