//! Bases and their subsurfaces (View2D's `bas`): a base is split around its
//! subsurfaces, so that no two segments of the scene overlap.

use super::error::ImportError;
use super::model::{Vs2, Vs2Surface};
use crate::geometry::DVec2;
use crate::scene::Location;

/// A base's pieces, each from one end to the other along it.
pub(crate) type Pieces = Vec<(DVec2, DVec2)>;

/// The pieces of every base surface that its subsurfaces leave: for each `S` surface,
/// its segments in order along it (one when it has no subsurface).
pub(crate) fn split_bases(vs2: &Vs2, file: &str) -> Result<Vec<Pieces>, ImportError> {
    let mut pieces = Vec::new();
    // Subsurfaces by base, in one pass: scanning all surfaces for each base would be
    // quadratic (6 minutes for 200 000 surfaces).
    let mut subs_of: Vec<Vec<&Vs2Surface>> = vec![Vec::new(); vs2.surfaces.len() + 1];
    for t in vs2.surfaces.iter().filter(|t| t.base != 0) {
        if let Some(v) = subs_of.get_mut(t.base) {
            v.push(t);
        }
    }
    for s in vs2.surfaces.iter().filter(|s| !s.obstruction) {
        let subs = subs_of.get(s.number).cloned().unwrap_or_default();
        let at = |t: &Vs2Surface| Location::new(file, t.line, t.column);
        let d = s.v2 - s.v1;
        let len2 = d.length_squared();
        // Tolerances relative to the base: View2D's files give coordinates to a few
        // decimals, so a subsurface is "on" its base up to rounding, not exactly.
        let tol = 1e-9;
        let mut spans: Vec<(f64, f64, &Vs2Surface)> = Vec::new();
        for t in &subs {
            let err = |why| ImportError::Subsurface {
                at: at(t),
                n: t.number,
                base: s.number,
                why,
            };
            let off = |p: DVec2| crate::geometry::cross(d, p - s.v1).abs() / len2;
            if off(t.v1) > tol || off(t.v2) > tol {
                return Err(err("it does not lie on the line of its base"));
            }
            let (a, b) = ((t.v1 - s.v1).dot(d) / len2, (t.v2 - s.v1).dot(d) / len2);
            if b <= a {
                return Err(err(
                    "it runs the other way from its base (its front faces the base's back)",
                ));
            }
            if a < -tol || b > 1.0 + tol {
                return Err(err("it reaches beyond the ends of its base"));
            }
            spans.push((a, b, t));
        }
        spans.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut out = Vec::new();
        let (mut from, mut from_t) = (s.v1, 0.0f64);
        for (a, b, t) in &spans {
            if *a < from_t - tol {
                return Err(ImportError::Subsurface {
                    at: at(t),
                    n: t.number,
                    base: s.number,
                    why: "it overlaps another subsurface of the same base",
                });
            }
            if a - from_t > tol {
                out.push((from, t.v1));
            }
            from = t.v2;
            from_t = *b;
        }
        if 1.0 - from_t > tol {
            out.push((from, s.v2));
        }
        if out.is_empty() {
            if let Some((_, _, t)) = spans.last() {
                return Err(ImportError::Subsurface {
                    at: at(t),
                    n: t.number,
                    base: s.number,
                    why: "the subsurfaces cover their base entirely (nothing of the base is left)",
                });
            }
        }
        pieces.push(out);
    }
    Ok(pieces)
}
