//! `penumbra render`: argument parsing only; the drawing is `penumbra::figures::render`.

use super::paths::{commit_all, open_outputs};
use penumbra::bake::BakeParams;
use penumbra::bake::{Hierarchy, HierarchyParams};
use penumbra::figures::render::{self, RenderOptions};
use penumbra::{Aabb, Segment};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    // A negative --leaf-size is a bad value (refused with the allowed range), not an
    // unknown option.
    allow_negative_numbers = true,
    after_help = "Legend (no text is drawn): cluster boxes coloured by depth (root grey, then blue, \
green, red, purple, brown, pink, olive, cycling); opaque segments black, semi-transparent ones \
lighter grey as t grows; S1 thick orange and S2 thick blue, each with a tick on its front side.

Examples:
  penumbra render scenes/validation.scene --s1 0.0,0.5,0.0,-0.5 --s2 3.0,-0.5,3.0,0.5
  penumbra render scenes/validation.scene --view 0.9,-0.6,2.1,0.6 -o zoom.svg"
)]
pub struct Args {
    /// The scene file to draw.
    scene: PathBuf,
    /// Where to write the SVG [default: the scene's path with the extension .svg].
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: Option<PathBuf>,
    /// Hierarchy: a node with at most this many segments is a leaf.
    #[arg(long, value_name = "N", default_value_t = HierarchyParams::default().leaf_size as i64)]
    leaf_size: i64,
    /// Hierarchy: nodes at this depth (root = 0) are leaves whatever their size.
    #[arg(long, value_name = "D", default_value_t = HierarchyParams::default().max_depth as i64)]
    max_depth: i64,
    /// Highlight S1 (X0,Y0,X1,Y1).
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = super::parse_segment, allow_hyphen_values = true)]
    s1: Option<Segment>,
    /// Highlight S2 (X0,Y0,X1,Y1).
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = super::parse_segment, allow_hyphen_values = true)]
    s2: Option<Segment>,
    /// Show only this box of the plane (two opposite corners), to zoom in [default: everything].
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = super::parse_segment, allow_hyphen_values = true)]
    view: Option<Segment>,
    /// Width of the picture in pixels (the height follows the view).
    #[arg(long, value_name = "PX", default_value_t = RenderOptions::default().width)]
    width: u32,
    /// Draw the boxes of nodes down to this depth only [default: all].
    #[arg(long, value_name = "D")]
    box_depth: Option<usize>,
}

pub fn run(args: Args) -> super::Result<()> {
    // The same hierarchy rules as `bake`: a picture of a hierarchy that cannot be
    // baked would mislead.
    let d = BakeParams::default();
    let params = super::bake::validated(
        [
            args.leaf_size,
            args.max_depth,
            d.n_theta.into(),
            d.n_r.into(),
            d.k.into(),
            d.r1_scales.into(),
        ],
        d.density_cap,
    )?
    .hierarchy_params();
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| args.scene.with_extension("svg"));
    // `render x.svg` would otherwise draw over its own input.
    let pending = open_outputs(&[&out], &[&args.scene])?;
    let scene = penumbra::Scene::load(&args.scene)?;
    let h = Hierarchy::build(&scene.segments, &params);
    let opts = RenderOptions {
        width: args.width,
        s1: args.s1,
        s2: args.s2,
        view: args.view.map(|v| Aabb::from_segment(&v)),
        max_box_depth: args.box_depth,
    };
    let svg = render::svg(&h, &opts).map_err(|e| super::Error::Request(format!("render: {e}")))?;
    commit_all(pending.into_iter().map(|p| (p, svg.as_bytes())).collect())?;
    eprintln!(
        "wrote {} ({} segments, {} levels, {} nodes)",
        out.display(),
        h.segments.len(),
        h.levels(),
        h.nodes.len()
    );
    Ok(())
}
