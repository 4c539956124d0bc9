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

/// What [`svg`] draws.
#[derive(Clone, Debug, PartialEq)]
pub struct PictureOptions {
    /// Width in pixels.
    pub width: u32,
    /// The row whose back irradiance is drawn.
    pub observed_row: usize,
    /// Metres of bar per W/m².
    pub bar_scale: f64,
}

/// Draw `s` (see the module doc).
pub fn svg(s: &StepSolution, opts: &PictureOptions) -> Result<String, String> {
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
    let w = opts.width.clamp(64, 16384);
    let scale = w as f64 / (hi.x - lo.x);
    let h = ((hi.y - lo.y) * scale).round().clamp(32.0, 16384.0) as u32;
    let px = |p: DVec2| -> (i32, i32) {
        let x = (p.x - lo.x) * scale;
        let y = (p.y - lo.y) * scale;
        (x.round() as i32, h as i32 - y.round() as i32)
    };
    let clip_x = |p: DVec2, q: DVec2| -> Option<(DVec2, DVec2)> {
        // Clip the segment to the picture's x-range.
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
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        let e = |x: DrawingAreaErrorKind<_>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let line = |c: RGBColor, width: u32| ShapeStyle {
            color: c.to_rgba(),
            filled: false,
            stroke_width: width,
        };
        if let Some(sun) = s.sun {
            for r in &s.rows {
                for p in r {
                    let far = *p + sun * (hi.y - p.y + pad) / sun.y.max(1e-6);
                    let near = *p - sun * (p.y - ground_lo).max(0.0) / sun.y.max(1e-6);
                    if let Some((a, b)) = clip_x(far, near) {
                        root.draw(&PathElement::new(
                            vec![px(a), px(b)],
                            line(RGBColor(245, 225, 140), 1),
                        ))
                        .map_err(e)?;
                    }
                }
            }
        }
        for g in s.surfaces.iter().filter(|x| x.kind == SurfaceKind::Ground) {
            let b = if g.infinite {
                g.a + g.b * (hi.x - lo.x) * 2.0
            } else {
                g.b
            };
            let Some((p, q)) = clip_x(g.a, b) else {
                continue;
            };
            let c = if g.beam >= 1.0 {
                RGBColor(235, 150, 30)
            } else if g.beam > 0.0 {
                RGBColor(170, 140, 100)
            } else {
                RGBColor(90, 90, 90)
            };
            root.draw(&PathElement::new(vec![px(p), px(q)], line(c, 4)))
                .map_err(e)?;
        }
        for t in &s.tubes {
            let mut pts: Vec<(i32, i32)> = t.iter().map(|p| px(*p)).collect();
            pts.push(px(t[0]));
            root.draw(&Polygon::new(pts.clone(), BLACK.filled()))
                .map_err(e)?;
        }
        for r in &s.rows {
            root.draw(&PathElement::new(
                vec![px(r[0]), px(r[1])],
                line(RGBColor(31, 90, 180), 4),
            ))
            .map_err(e)?;
            let m = 0.5 * (r[0] + r[1]);
            let d = r[1] - r[0];
            let n = DVec2::new(-d.y, d.x).normalize();
            root.draw(&PathElement::new(
                vec![px(m), px(m + 0.08 * d.length() * n)],
                line(RGBColor(31, 90, 180), 2),
            ))
            .map_err(e)?;
        }
        for (srf, irr) in s.surfaces.iter().zip(&s.irradiance) {
            if let SurfaceKind::Row {
                row,
                side: Side::Back,
                ..
            } = srf.kind
            {
                if row as usize != opts.observed_row {
                    continue;
                }
                let m = srf.centroid();
                let tip = m + srf.normal * irr.incident * opts.bar_scale;
                let half = 0.5 * (srf.b - srf.a);
                let quad = vec![
                    px(m - half * 0.9),
                    px(m + half * 0.9),
                    px(tip + half * 0.9),
                    px(tip - half * 0.9),
                ];
                root.draw(&Polygon::new(quad, RGBColor(200, 40, 40).filled()))
                    .map_err(e)?;
            }
        }
        root.present().map_err(e)?;
    }
    Ok(out)
}
