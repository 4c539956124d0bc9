//! A picture of one time step, as SVG. No text is drawn (no fonts are bundled), so the
//! legend is fixed and written here:
//! - the ground: lit stretches in orange, shaded ones in dark grey (a stretch that gets a
//!   part of the beam through semi-transparent modules in between);
//! - the rows in blue, their fronts marked by a short tick; the torque tubes in black;
//! - thin pale yellow rays along the sun's direction, through the rows' ends: the edges
//!   of the shadows;
//! - under the observed row's back, bars along its normal, one per surface of the back
//!   (its cells, cut at the shadow's edge), as long as the irradiance they receive
//!   (`bar_scale` metres per W/m²), in red.

use super::model::Side;
use super::scene::SurfaceKind;
use super::step::StepSolution;
use crate::geometry::DVec2;
use plotters::prelude::*;

/// What [`StepSolution::svg`] draws.
#[derive(Clone, Debug, PartialEq)]
pub struct PictureOptions {
    /// Width in pixels.
    pub width: u32,
    /// The row whose back irradiance is drawn.
    pub observed_row: usize,
    /// Metres of bar per W/m².
    pub bar_scale: f64,
}

/// The picture's frame: the scene's box and its pixels.
struct Frame {
    lo: DVec2,
    hi: DVec2,
    pad: f64,
    ground_lo: f64,
    scale: f64,
    w: u32,
    h: u32,
}

impl Frame {
    fn of(s: &StepSolution, width: u32) -> Frame {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for r in &s.rows {
            for p in r {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        let pad = 0.15 * (hi.x - lo.x).max(1.0);
        let ground_lo = s
            .surfaces
            .iter()
            .filter(|x| x.kind == SurfaceKind::Ground && !x.infinite)
            .fold(f64::INFINITY, |m, x| m.min(x.a.y).min(x.b.y));
        lo = DVec2::new(lo.x - pad, ground_lo.min(lo.y) - 0.3 * pad);
        hi = DVec2::new(hi.x + pad, hi.y + 0.3 * pad);
        let w = width.clamp(64, 16384);
        let scale = w as f64 / (hi.x - lo.x);
        let h = ((hi.y - lo.y) * scale).round().clamp(32.0, 16384.0) as u32;
        Frame {
            lo,
            hi,
            pad,
            ground_lo,
            scale,
            w,
            h,
        }
    }

    fn px(&self, p: DVec2) -> (i32, i32) {
        let x = (p.x - self.lo.x) * self.scale;
        let y = (p.y - self.lo.y) * self.scale;
        (x.round() as i32, self.h as i32 - y.round() as i32)
    }

    /// The segment clipped to the picture's x-range.
    fn clip_x(&self, p: DVec2, q: DVec2) -> Option<(DVec2, DVec2)> {
        let (lo, hi) = (self.lo, self.hi);
        let (mut a, mut b) = (p, q);
        if a.x > b.x {
            std::mem::swap(&mut a, &mut b);
        }
        if b.x < lo.x || a.x > hi.x {
            return None;
        }
        let at = |x: f64| a + (b - a) * ((x - a.x) / (b.x - a.x));
        let a2 = if a.x < lo.x { at(lo.x) } else { a };
        let b2 = if b.x > hi.x { at(hi.x) } else { b };
        Some((a2, b2))
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn line(c: RGBColor, width: u32) -> ShapeStyle {
    ShapeStyle {
        color: c.to_rgba(),
        filled: false,
        stroke_width: width,
    }
}

fn e<E: std::error::Error + Send + Sync>(x: DrawingAreaErrorKind<E>) -> String {
    x.to_string()
}

/// Draw `s` (see the module doc).
pub(crate) fn svg(s: &StepSolution, opts: &PictureOptions) -> Result<String, String> {
    let f = Frame::of(s, opts.width);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (f.w, f.h)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        draw_rays(&root, &f, s)?;
        draw_ground(&root, &f, s)?;
        draw_rows(&root, &f, s)?;
        draw_bars(&root, &f, s, opts)?;
        root.present().map_err(e)?;
    }
    Ok(out)
}

/// The sun's rays through the rows' ends.
fn draw_rays(root: &Area, f: &Frame, s: &StepSolution) -> Result<(), String> {
    let Some(sun) = s.sun else {
        return Ok(());
    };
    for r in &s.rows {
        for p in r {
            let far = *p + sun * (f.hi.y - p.y + f.pad) / sun.y.max(1e-6);
            let near = *p - sun * (p.y - f.ground_lo).max(0.0) / sun.y.max(1e-6);
            if let Some((a, b)) = f.clip_x(far, near) {
                root.draw(&PathElement::new(
                    vec![f.px(a), f.px(b)],
                    line(RGBColor(245, 225, 140), 1),
                ))
                .map_err(e)?;
            }
        }
    }
    Ok(())
}

/// The ground, coloured by the beam it gets.
fn draw_ground(root: &Area, f: &Frame, s: &StepSolution) -> Result<(), String> {
    for g in s.surfaces.iter().filter(|x| x.kind == SurfaceKind::Ground) {
        let b = if g.infinite {
            g.a + g.b * (f.hi.x - f.lo.x) * 2.0
        } else {
            g.b
        };
        let Some((p, q)) = f.clip_x(g.a, b) else {
            continue;
        };
        let c = if g.beam >= 1.0 {
            RGBColor(235, 150, 30)
        } else if g.beam > 0.0 {
            RGBColor(170, 140, 100)
        } else {
            RGBColor(90, 90, 90)
        };
        root.draw(&PathElement::new(vec![f.px(p), f.px(q)], line(c, 4)))
            .map_err(e)?;
    }
    Ok(())
}

/// The tubes, and the rows with a tick on their fronts.
fn draw_rows(root: &Area, f: &Frame, s: &StepSolution) -> Result<(), String> {
    for t in &s.tubes {
        let mut pts: Vec<(i32, i32)> = t.iter().map(|p| f.px(*p)).collect();
        pts.push(f.px(t[0]));
        root.draw(&Polygon::new(pts, BLACK.filled())).map_err(e)?;
    }
    for r in &s.rows {
        root.draw(&PathElement::new(
            vec![f.px(r[0]), f.px(r[1])],
            line(RGBColor(31, 90, 180), 4),
        ))
        .map_err(e)?;
        let m = 0.5 * (r[0] + r[1]);
        let d = r[1] - r[0];
        let n = DVec2::new(-d.y, d.x).normalize();
        root.draw(&PathElement::new(
            vec![f.px(m), f.px(m + 0.08 * d.length() * n)],
            line(RGBColor(31, 90, 180), 2),
        ))
        .map_err(e)?;
    }
    Ok(())
}

/// The bars of the observed row's back irradiance.
fn draw_bars(
    root: &Area,
    f: &Frame,
    s: &StepSolution,
    opts: &PictureOptions,
) -> Result<(), String> {
    for (srf, irr) in s.surfaces.iter().zip(&s.irradiance) {
        let SurfaceKind::Row {
            row,
            side: Side::Back,
            ..
        } = srf.kind
        else {
            continue;
        };
        if row as usize != opts.observed_row {
            continue;
        }
        let m = srf.centroid();
        let tip = m + srf.normal * irr.incident * opts.bar_scale;
        let half = 0.5 * (srf.b - srf.a);
        let quad = vec![
            f.px(m - half * 0.9),
            f.px(m + half * 0.9),
            f.px(tip + half * 0.9),
            f.px(tip - half * 0.9),
        ];
        root.draw(&Polygon::new(quad, RGBColor(200, 40, 40).filled()))
            .map_err(e)?;
    }
    Ok(())
}
