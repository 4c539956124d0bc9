//! An SVG picture of a scene and its cluster hierarchy (the paper's Fig. 5): every
//! segment, every cluster box coloured by depth, and the query segments S1 and S2.
//!
//! No text is drawn (no fonts are bundled), so the legend is fixed and documented here:
//! - boxes: one colour per depth, cycling through eight colours (root = the first);
//!   deeper boxes are drawn over shallower ones;
//! - segments: black when opaque, lighter grey as the transmittance `t` grows;
//! - S1 in thick orange, S2 in thick blue, each with a short tick on its front side
//!   (docs/design.md §1), so that one can see that they face each other.
//!
//! Pixel coordinates are integers (the backend's), so the picture is exact to a pixel;
//! a segment shorter than a pixel is drawn as a dot. Output is deterministic.

use crate::bake::hierarchy::Hierarchy;
use crate::geometry::{Aabb, DVec2, Segment};
use plotters::prelude::*;

/// Colours of the boxes by depth (a qualitative palette that stays readable on white).
const DEPTH_COLOURS: [(u8, u8, u8); 8] = [
    (120, 120, 120),
    (31, 119, 180),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
];

const S1_COLOUR: RGBColor = RGBColor(230, 85, 13);
const S2_COLOUR: RGBColor = RGBColor(49, 130, 189);

/// What [`svg`] draws, and how large.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Width of the picture in pixels; the height follows the view's aspect ratio.
    pub width: u32,
    /// The emitter S1, highlighted with its front normal.
    pub s1: Option<Segment>,
    /// The receiver S2, highlighted with its front normal.
    pub s2: Option<Segment>,
    /// The region of the plane to show; `None`: the whole scene with S1 and S2 and a
    /// small margin. A smaller view zooms in (the right half of the paper's Fig. 5).
    pub view: Option<Aabb>,
    /// Draw the boxes of nodes down to this depth only (`None`: all).
    pub max_box_depth: Option<usize>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 1200,
            s1: None,
            s2: None,
            view: None,
            max_box_depth: None,
        }
    }
}

/// Largest accepted width (and height): beyond it an SVG viewer struggles anyway.
const MAX_PIXELS: u32 = 16384;

/// Why a picture cannot be drawn; each variant says what to give instead.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    /// The width is below 16 or above 16384: give a width between 16 and 16384.
    #[error("width {0} is out of range: give a width between 16 and {MAX_PIXELS} pixels")]
    Width(u32),
    /// The view box is empty, inverted or not finite: give X0,Y0,X1,Y1 with X0 < X1 and
    /// Y0 < Y1, all finite.
    #[error("view {0} is not a box: give X0,Y0,X1,Y1 with X0 < X1 and Y0 < Y1, all finite")]
    View(String),
    /// The plotting backend failed (it only writes to memory, so this is a bug).
    #[error("drawing failed: {0}")]
    Backend(String),
}

/// World-to-pixel map with a uniform scale. Works on half-coordinates so that extents
/// near `f64::MAX` do not overflow.
struct Frame {
    min: DVec2,
    /// Pixels per half world unit.
    scale: f64,
    height: u32,
    view: Aabb,
}

impl Frame {
    fn px(&self, p: DVec2) -> (i32, i32) {
        let x = (p.x * 0.5 - self.min.x * 0.5) * self.scale;
        let y = (p.y * 0.5 - self.min.y * 0.5) * self.scale;
        // `as` saturates (and maps NaN to 0): nothing here can overflow or panic.
        (x.round() as i32, self.height as i32 - y.round() as i32)
    }

    /// The part of `s` inside the view, `None` if it misses it.
    fn clip(&self, s: &Segment) -> Option<Segment> {
        let (t0, t1) = self.view.clip_segment(s)?;
        let d = s.b - s.a;
        Some(Segment::new(s.a + d * t0, s.a + d * t1))
    }
}

/// The default view: everything drawn, plus 4% of the larger side on each side.
fn default_view(h: &Hierarchy, opts: &RenderOptions) -> Aabb {
    let mut b = h.nodes.first().map_or(Aabb::EMPTY, |n| n.bbox);
    for s in [opts.s1, opts.s2].into_iter().flatten() {
        b = b.union(&Aabb::from_segment(&s));
    }
    if b.is_empty() {
        b = Aabb {
            min: DVec2::ZERO,
            max: DVec2::ZERO,
        };
    }
    let half = (b.max * 0.5 - b.min * 0.5).max_element();
    let c = b.min * 0.5 + b.max * 0.5;
    let pad = if half > 0.0 {
        0.08 * half
    } else if c.abs().max_element() > 0.0 {
        1e-3 * c.abs().max_element()
    } else {
        1.0
    };
    Aabb {
        min: b.min - DVec2::splat(pad),
        max: b.max + DVec2::splat(pad),
    }
}

fn frame(h: &Hierarchy, opts: &RenderOptions) -> Result<Frame, RenderError> {
    if !(16..=MAX_PIXELS).contains(&opts.width) {
        return Err(RenderError::Width(opts.width));
    }
    let view = match opts.view {
        Some(v) => {
            let ok =
                v.min.is_finite() && v.max.is_finite() && v.min.x < v.max.x && v.min.y < v.max.y;
            if !ok {
                return Err(RenderError::View(format!(
                    "{:?},{:?},{:?},{:?}",
                    v.min.x, v.min.y, v.max.x, v.max.y
                )));
            }
            v
        }
        None => default_view(h, opts),
    };
    let hw = view.max.x * 0.5 - view.min.x * 0.5;
    let hh = view.max.y * 0.5 - view.min.y * 0.5;
    let w = opts.width as f64;
    // Height from the aspect ratio, kept between a strip and a tall page; the scale is
    // the one that fits both, so the picture is never distorted.
    let height = (w * hh / hw)
        .round()
        .clamp(16.0, 4.0 * w)
        .min(MAX_PIXELS as f64);
    let scale = (w / hw).min(height / hh);
    if !(scale.is_finite() && scale > 0.0) {
        return Err(RenderError::View(format!("{:?}", view)));
    }
    Ok(Frame {
        min: view.min,
        scale,
        height: height as u32,
        view,
    })
}

fn backend_err<E: std::fmt::Display>(e: E) -> RenderError {
    RenderError::Backend(e.to_string())
}

/// The SVG text of the picture described in the module docs.
pub fn svg(h: &Hierarchy, opts: &RenderOptions) -> Result<String, RenderError> {
    let f = frame(h, opts)?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (opts.width, f.height)).into_drawing_area();
        root.fill(&WHITE).map_err(backend_err)?;
        let max_depth = opts.max_box_depth.unwrap_or(usize::MAX);
        for nd in &h.nodes {
            let d = nd.depth as usize;
            if d > max_depth || nd.bbox.is_empty() || !nd.bbox.intersects_box(&f.view) {
                continue;
            }
            let b = Aabb {
                min: nd.bbox.min.max(f.view.min),
                max: nd.bbox.max.min(f.view.max),
            };
            let (r, g, bl) = DEPTH_COLOURS[d % DEPTH_COLOURS.len()];
            let style = ShapeStyle {
                color: RGBColor(r, g, bl).to_rgba(),
                filled: false,
                stroke_width: 1,
            };
            root.draw(&Rectangle::new([f.px(b.min), f.px(b.max)], style))
                .map_err(backend_err)?;
        }
        for s in &h.segments {
            let Some(c) = f.clip(&s.seg) else { continue };
            let grey = (s.t.clamp(0.0, 1.0) * 200.0).round() as u8;
            let style = ShapeStyle {
                color: RGBColor(grey, grey, grey).to_rgba(),
                filled: false,
                stroke_width: 1,
            };
            root.draw(&PathElement::new(vec![f.px(c.a), f.px(c.b)], style))
                .map_err(backend_err)?;
        }
        for (q, colour) in [(opts.s1, S1_COLOUR), (opts.s2, S2_COLOUR)] {
            let Some(q) = q else { continue };
            let style = ShapeStyle {
                color: colour.to_rgba(),
                filled: false,
                stroke_width: 3,
            };
            if let Some(c) = f.clip(&q) {
                root.draw(&PathElement::new(vec![f.px(c.a), f.px(c.b)], style))
                    .map_err(backend_err)?;
            }
            // The front tick: from the midpoint along the left normal, 12 pixels long.
            let m = q.midpoint();
            if f.view.contains_point(m) && q.a != q.b {
                let (x, y) = f.px(m);
                let n = crate::geometry::perp(q.b - q.a).normalize();
                let tip = (
                    x + (12.0 * n.x).round() as i32,
                    y - (12.0 * n.y).round() as i32,
                );
                root.draw(&PathElement::new(vec![(x, y), tip], style))
                    .map_err(backend_err)?;
            }
        }
        root.present().map_err(backend_err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::hierarchy::HierarchyParams;
    use crate::scene::generate;

    fn count(svg: &str, what: &str) -> usize {
        svg.matches(what).count()
    }

    #[test]
    fn validation_picture_has_every_box_and_segment() {
        let scene = generate::validation_scene();
        let h = Hierarchy::build(&scene, &HierarchyParams::default());
        let opts = RenderOptions {
            s1: Some(generate::VALIDATION_S1),
            s2: Some(generate::VALIDATION_S2),
            ..RenderOptions::default()
        };
        let s = svg(&h, &opts).unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        // One rectangle per node plus the white background.
        assert_eq!(count(&s, "<rect"), h.nodes.len() + 1);
        // One path per segment, plus S1 and S2 with their ticks.
        assert_eq!(count(&s, "<polyline"), scene.len() + 4);
        // Every depth colour in use appears.
        for d in 0..h.levels() {
            let (r, g, b) = DEPTH_COLOURS[d % DEPTH_COLOURS.len()];
            assert!(
                s.contains(&format!("#{r:02X}{g:02X}{b:02X}")),
                "depth {d} colour missing"
            );
        }
        assert_eq!(s, svg(&h, &opts).unwrap(), "deterministic");
    }

    #[test]
    fn zoom_and_depth_limit_drop_what_is_outside() {
        let scene = generate::validation_scene();
        let h = Hierarchy::build(&scene, &HierarchyParams::default());
        let full = svg(&h, &RenderOptions::default()).unwrap();
        let view = Aabb {
            min: DVec2::new(1.4, -0.1),
            max: DVec2::new(1.6, 0.1),
        };
        let zoom = svg(
            &h,
            &RenderOptions {
                view: Some(view),
                max_box_depth: Some(3),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(count(&zoom, "<rect") < count(&full, "<rect"));
        assert!(count(&zoom, "<polyline") < count(&full, "<polyline"));
        assert!(count(&zoom, "<polyline") > 0);
    }

    #[test]
    fn degenerate_scenes_and_bad_options_do_not_panic() {
        let p = HierarchyParams::default();
        let one = [crate::scene::SceneSegment::opaque(Segment::from_coords(
            1e300, 0.0, -1e300, 1e-300,
        ))];
        let point_like = [crate::scene::SceneSegment::opaque(Segment::from_coords(
            0.0, 0.0, 0.0, 1e-300,
        ))];
        for scene in [&one[..], &point_like[..], &[]] {
            let h = Hierarchy::build(scene, &p);
            assert!(svg(&h, &RenderOptions::default())
                .unwrap()
                .contains("</svg>"));
        }
        let h = Hierarchy::build(&one, &p);
        assert_eq!(
            svg(
                &h,
                &RenderOptions {
                    width: 0,
                    ..Default::default()
                }
            ),
            Err(RenderError::Width(0))
        );
        let bad = Aabb {
            min: DVec2::new(1.0, 0.0),
            max: DVec2::new(0.0, 1.0),
        };
        assert!(matches!(
            svg(
                &h,
                &RenderOptions {
                    view: Some(bad),
                    ..Default::default()
                }
            ),
            Err(RenderError::View(_))
        ));
    }
}
