//! What a step's geometry must satisfy to be modelled: rows above the ground (and the
//! terrain's corners) and not meeting one another.

use super::ground::BaseGround;
use crate::geometry::{cross, DVec2};
use crate::pv::model::PvArray;

/// A geometry that cannot be modelled: the rows or tubes overlap or touch, or something
/// is at or below the ground.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// Two rows cross or touch.
    #[error("rows {a} and {b} overlap (with rotation {rotation_deg:.6}° they cross or touch); increase the pitch or lower the rotation")]
    RowsOverlap {
        /// First row (0-based).
        a: usize,
        /// Second row.
        b: usize,
        /// The rotation of the step, degrees.
        rotation_deg: f64,
    },
    /// A row reaches the ground.
    #[error("row {row} reaches the ground (its lowest edge at y = {y:.6} m is not above the ground's {ground:.6} m); raise it or lower the rotation")]
    RowBelowGround {
        /// The row.
        row: usize,
        /// Height of its lowest point found at or under the ground.
        y: f64,
        /// The ground's height there.
        ground: f64,
    },
    /// A torque tube meets a row or the ground.
    #[error("the torque tube of row {row} meets {what}; make the tube smaller or move it")]
    TubeOverlap {
        /// The row whose tube it is.
        row: usize,
        /// What it meets.
        what: String,
    },
}

/// Checks of a step's geometry (see [`GeometryError`]).
pub(super) fn check_geometry(
    array: &PvArray,
    rows: &[[DVec2; 2]],
    rotation: &[f64],
    base: &BaseGround,
) -> Result<(), GeometryError> {
    for (k, r) in rows.iter().enumerate() {
        for p in r {
            let g = array.ground_y(p.x);
            if !(p.y > g) {
                return Err(GeometryError::RowBelowGround {
                    row: k,
                    y: p.y,
                    ground: g,
                });
            }
        }
        let (lo, hi) = (r[0].x.min(r[1].x), r[0].x.max(r[1].x));
        for c in &base.corners {
            if c.x > lo && c.x < hi {
                let y = r[0].y + (c.x - r[0].x) * (r[1].y - r[0].y) / (r[1].x - r[0].x);
                if !(y > c.y) {
                    return Err(GeometryError::RowBelowGround {
                        row: k,
                        y,
                        ground: c.y,
                    });
                }
            }
        }
    }
    // Rows sorted by their left ends: each against those whose x-extents overlap.
    let mut by_left: Vec<usize> = (0..rows.len()).collect();
    let lo = |k: usize| rows[k][0].x.min(rows[k][1].x);
    let hi = |k: usize| rows[k][0].x.max(rows[k][1].x);
    by_left.sort_by(|&a, &b| lo(a).total_cmp(&lo(b)));
    for (i, &a) in by_left.iter().enumerate() {
        for &b in &by_left[i + 1..] {
            if lo(b) > hi(a) {
                break;
            }
            if segments_meet(rows[a], rows[b]) {
                let (a, b) = (a.min(b), a.max(b));
                return Err(GeometryError::RowsOverlap {
                    a,
                    b,
                    rotation_deg: rotation[a].to_degrees(),
                });
            }
        }
    }
    Ok(())
}

/// Whether two segments cross or touch.
fn segments_meet(p: [DVec2; 2], q: [DVec2; 2]) -> bool {
    let d1 = cross(p[1] - p[0], q[0] - p[0]);
    let d2 = cross(p[1] - p[0], q[1] - p[0]);
    let d3 = cross(q[1] - q[0], p[0] - q[0]);
    let d4 = cross(q[1] - q[0], p[1] - q[0]);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: DVec2, b: DVec2, c: DVec2, d: f64| {
        d == 0.0
            && c.x >= a.x.min(b.x)
            && c.x <= a.x.max(b.x)
            && c.y >= a.y.min(b.y)
            && c.y <= a.y.max(b.y)
    };
    on(p[0], p[1], q[0], d1)
        || on(p[0], p[1], q[1], d2)
        || on(q[0], q[1], p[0], d3)
        || on(q[0], q[1], p[1], d4)
}

pub(super) fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
    (a + t * d - p).length()
}
