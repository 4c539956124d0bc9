//! The torque tubes of one step: one polygon under each row, refused where it meets
//! the ground, a row or another tube, and its edges as absorbing pieces.

use super::checks::point_segment_distance;
use super::{GeometryError, StepScene, TUBE_LINE_BASE};
use crate::geometry::{perp, DVec2};
use crate::pv::model::{PvArray, TorqueTube};
use crate::pv::sweep::{Piece, NONE};

impl StepScene {
    /// Each row's torque tube as a polygon, refused where it meets the ground, a row or
    /// another tube.
    pub(super) fn place_tubes(
        &mut self,
        array: &PvArray,
        tube: &TorqueTube,
        rotation: &[f64],
    ) -> Result<(), GeometryError> {
        for (k, r) in self.rows.iter().enumerate() {
            let phi = rotation[k];
            let front = DVec2::new(-phi.sin(), phi.cos());
            let centre = 0.5 * (r[0] + r[1]) - tube.offset * front;
            let n = tube.sides as usize;
            let corners: Vec<DVec2> = (0..n)
                .map(|j| {
                    let a = phi + std::f64::consts::TAU * j as f64 / n as f64;
                    centre + tube.radius * DVec2::new(a.cos(), a.sin())
                })
                .collect();
            for v in &corners {
                let g = array.ground_y(v.x);
                if !(v.y > g) {
                    return Err(GeometryError::TubeOverlap {
                        row: k,
                        what: "the ground".into(),
                    });
                }
            }
            for (j, o) in self.rows.iter().enumerate() {
                if point_segment_distance(centre, o[0], o[1]) <= tube.radius {
                    return Err(GeometryError::TubeOverlap {
                        row: k,
                        what: if j == k {
                            "its own row (offset ≤ radius)".into()
                        } else {
                            format!("row {j}")
                        },
                    });
                }
            }
            self.tubes.push(corners);
        }
        let centre = |t: &[DVec2]| t.iter().copied().sum::<DVec2>() / t.len() as f64;
        for a in 0..self.tubes.len() {
            for b in a + 1..self.tubes.len() {
                if (centre(&self.tubes[a]) - centre(&self.tubes[b])).length() <= 2.0 * tube.radius {
                    return Err(GeometryError::TubeOverlap {
                        row: a,
                        what: format!("the tube of row {b}"),
                    });
                }
            }
        }
        Ok(())
    }

    /// The tubes' edges: absorbing pieces, each on a line of its own.
    pub(super) fn add_tube_pieces(&mut self) {
        for k in 0..self.tubes.len() {
            let first = self.points.p.len() as u32;
            for j in 0..self.tubes[k].len() {
                let v = self.tubes[k][j];
                self.points.push(v, false);
            }
            let t = &self.tubes[k];
            let n = t.len() as u32;
            for j in 0..n {
                let (a, b) = (first + j, first + (j + 1) % n);
                let d = t[((j + 1) % n) as usize] - t[j as usize];
                self.pieces.push(Piece {
                    a,
                    b,
                    t: 0.0,
                    front: NONE,
                    back: NONE,
                    line: TUBE_LINE_BASE + (k as u32) * n + j,
                    normal: perp(d).normalize(),
                });
            }
        }
    }
}
