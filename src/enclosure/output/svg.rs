//! SVG: a picture of the radiosity on a scene's surfaces.

use super::{Format, HierarchicalReport, SolutionReport};
use crate::enclosure::matrix::surface_groups;
use crate::enclosure::radiosity::Solution;
use crate::geometry::{Aabb, DVec2, Segment};
use crate::scene::Scene;
use std::fmt::Write as _;

/// Scalable vector graphics, drawn with plain `<line>`, `<rect>` and `<text>`
/// elements.
#[derive(Clone, Copy, Debug, Default)]
pub struct Svg;

impl Format<SolutionReport<'_>> for Svg {
    /// Occluders in grey (lighter as t grows), surfaces as thick lines coloured by
    /// radiosity from 0 to the largest B of a surface that does not emit (emitters
    /// above it take the top colour), with a tick on each surface's front, and the
    /// colour scale with its two end values at the bottom.
    fn render(&self, r: &SolutionReport) -> Vec<u8> {
        picture(r.scene, &radiosity_shading(r.solution)).into_bytes()
    }
}

impl Format<HierarchicalReport<'_>> for Svg {
    /// As for a dense solution.
    fn render(&self, r: &HierarchicalReport) -> Vec<u8> {
        picture(r.scene, &radiosity_shading(&r.result.solution)).into_bytes()
    }
}

/// Colour of `x` in [0, 1] on a dark-blue → orange → light-yellow ramp (readable on
/// white, monotone in lightness so that it survives grey printing).
fn colour(x: f64) -> (u8, u8, u8) {
    const STOPS: [(f64, [f64; 3]); 4] = [
        (0.0, [20.0, 30.0, 110.0]),
        (0.4, [150.0, 40.0, 120.0]),
        (0.75, [240.0, 120.0, 30.0]),
        (1.0, [250.0, 230.0, 120.0]),
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut w = 1;
    while w < STOPS.len() - 1 && x > STOPS[w].0 {
        w += 1;
    }
    let (x0, c0) = STOPS[w - 1];
    let (x1, c1) = STOPS[w];
    let t = (x - x0) / (x1 - x0);
    let ch = |i: usize| (c0[i] + (c1[i] - c0[i]) * t).round() as u8;
    (ch(0), ch(1), ch(2))
}

/// Width of the picture in pixels.
const WIDTH: f64 = 800.0;
/// Blank border around the drawing, in pixels.
const MARGIN: f64 = 20.0;
/// Height of the colour scale under the drawing, with its labels.
const SCALE_HEIGHT: f64 = 50.0;
/// Boxes of the colour scale.
const SCALE_STEPS: usize = 64;

/// The radiosity drawn at the top of the ramp, and the largest of all. A lamp is often
/// 100x brighter than what it lights: the colours go up to the brightest surface that
/// does not emit, and emitters above it are drawn at the top.
fn top_of_ramp(sol: &Solution) -> (f64, f64) {
    let reflected = sol
        .radiosity
        .iter()
        .zip(&sol.emission)
        .filter(|(_, &e)| e == 0.0)
        .map(|(&b, _)| b)
        .fold(0.0, f64::max);
    let all = sol.radiosity.iter().cloned().fold(0.0, f64::max);
    let bmax = if reflected > 0.0 { reflected } else { all };
    (bmax, all)
}

/// What the surfaces are coloured by: each (combined) surface's place on the ramp, in
/// [0, 1], and the labels of the scale's two ends.
pub(super) struct Shading {
    /// Per surface of the solution (combined surfaces once), in [0, 1].
    pub(super) position: Vec<f64>,
    /// The label under the scale's left end.
    pub(super) low: String,
    /// The label under the scale's right end.
    pub(super) high: String,
}

/// Radiosity from 0 to the largest B of a surface that does not emit (emitters above it
/// take the top colour, and the scale's label says so).
fn radiosity_shading(sol: &Solution) -> Shading {
    let (bmax, all) = top_of_ramp(sol);
    let note = if bmax < all {
        format!(" (emitters, up to {all:.6e}, drawn at the top)")
    } else {
        String::new()
    };
    Shading {
        position: sol
            .radiosity
            .iter()
            .map(|&b| if bmax > 0.0 { (b / bmax).min(1.0) } else { 0.0 })
            .collect(),
        low: "B = 0".to_string(),
        high: format!("B = {bmax:.6e}{note}"),
    }
}

/// The colour scale at height `y0`, with its two labels.
fn colour_scale(o: &mut String, y0: f64, shading: &Shading) {
    let (width, margin) = (WIDTH, MARGIN);
    let steps = SCALE_STEPS;
    let bw = (width - 2.0 * margin) / steps as f64;
    for s in 0..steps {
        let c = colour((s as f64 + 0.5) / steps as f64);
        let _ = writeln!(
            o,
            "<rect x=\"{:.2}\" y=\"{y0:.2}\" width=\"{:.2}\" height=\"16\" fill=\"rgb({},{},{})\"/>",
            margin + s as f64 * bw,
            bw + 0.5,
            c.0,
            c.1,
            c.2
        );
    }
    let _ = writeln!(
        o,
        "<text x=\"{margin:.0}\" y=\"{:.2}\" font-size=\"12\" font-family=\"sans-serif\">{}</text>",
        y0 + 32.0,
        shading.low
    );
    let _ = writeln!(
        o,
        "<text x=\"{:.0}\" y=\"{:.2}\" font-size=\"12\" font-family=\"sans-serif\" \
         text-anchor=\"end\">{}</text>",
        width - margin,
        y0 + 32.0,
        shading.high
    );
}

/// An SVG picture: occluders in grey (lighter as t grows), surfaces as thick lines
/// coloured on [`colour`]'s ramp as `shading` says, with a tick on each surface's
/// front, and the colour scale with its two end labels at the bottom. Deterministic:
/// same inputs, same bytes.
pub(super) fn picture(scene: &Scene, shading: &Shading) -> String {
    let groups = surface_groups(scene);
    let mut bb = Aabb::EMPTY;
    for s in &scene.segments {
        bb = bb.grow_point(s.seg.a).grow_point(s.seg.b);
    }
    let size = bb.size();
    let span = size.x.max(size.y).max(f64::MIN_POSITIVE);
    let (width, margin) = (WIDTH, MARGIN);
    let scale = (width - 2.0 * margin) / span;
    let draw_h = size.y * scale;
    let height = draw_h + 2.0 * margin + SCALE_HEIGHT;
    let px = |p: DVec2| {
        (
            margin + (p.x - bb.min.x) * scale,
            margin + (bb.max.y - p.y) * scale,
        )
    };
    let mut o = String::new();
    let _ = writeln!(
        o,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
         viewBox=\"0 0 {width:.0} {height:.0}\">"
    );
    let _ = writeln!(o, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let mut is_surface = vec![None; scene.segments.len()];
    for (i, s) in scene.surfaces.iter().enumerate() {
        if let Some(x) = is_surface.get_mut(s.segment) {
            *x = groups.get(i).copied();
        }
    }
    let line = |o: &mut String, s: &Segment, colour: (u8, u8, u8), w: f64| {
        let (x0, y0) = px(s.a);
        let (x1, y1) = px(s.b);
        let _ = writeln!(
            o,
            "<line x1=\"{x0:.2}\" y1=\"{y0:.2}\" x2=\"{x1:.2}\" y2=\"{y1:.2}\" \
             stroke=\"rgb({},{},{})\" stroke-width=\"{w}\" stroke-linecap=\"round\"/>",
            colour.0, colour.1, colour.2
        );
    };
    for (i, s) in scene.segments.iter().enumerate() {
        if is_surface[i].is_none() {
            let g = (80.0 + 150.0 * s.t.clamp(0.0, 1.0)).round() as u8;
            line(&mut o, &s.seg, (g, g, g), 1.0);
        }
    }
    for (i, s) in scene.segments.iter().enumerate() {
        let Some(g) = is_surface[i] else { continue };
        let c = colour(shading.position.get(g).copied().unwrap_or(0.0));
        line(&mut o, &s.seg, c, 5.0);
        // A short tick on the front side, in pixels (the y axis is flipped).
        let mid = s.seg.midpoint();
        let (mx, my) = px(mid);
        let n = s.seg.normal();
        let _ = writeln!(
            o,
            "<line x1=\"{mx:.2}\" y1=\"{my:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"rgb({},{},{})\" \
             stroke-width=\"2\"/>",
            mx + 8.0 * n.x,
            my - 8.0 * n.y,
            c.0,
            c.1,
            c.2
        );
    }
    colour_scale(&mut o, draw_h + 2.0 * margin, shading);
    o.push_str("</svg>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::colour;

    #[test]
    fn ramp_ends_at_its_stops_and_clamps() {
        assert_eq!(colour(0.0), (20, 30, 110));
        assert_eq!(colour(1.0), (250, 230, 120));
        assert_eq!(colour(2.0), colour(1.0));
        assert_eq!(colour(f64::NAN), colour(0.0));
    }
}
