//! The rows of one step: each face cut into its cells and, on the lit face, where the
//! beam changes; the plate the two faces share; and the carriers the sweeps run along.

use super::{merge_cuts, FacePiece, Interval, StepScene, Surface, SurfaceKind};
use crate::geometry::{perp, DVec2};
use crate::pv::model::{PvArray, Side};
use crate::pv::sweep::{Carrier, Piece};

/// The pieces of a face of `cells` cells, cut where the beam changes when the face is lit
/// (`beam`), each with its cell and its fraction of the beam.
fn face_pieces(cells: u32, beam: Option<&[Interval]>) -> Vec<FacePiece> {
    let mut cuts: Vec<f64> = (0..=cells).map(|i| i as f64 / cells as f64).collect();
    if let Some(beam) = beam {
        for &(l, h, _) in beam {
            cuts.push(l);
            cuts.push(h);
        }
    }
    merge_cuts(&mut cuts, |_| 1.0);
    // Snap the ends.
    if let Some(f) = cuts.first_mut() {
        *f = 0.0;
    }
    if let Some(l) = cuts.last_mut() {
        *l = 1.0;
    }
    cuts.windows(2)
        .map(|p| {
            let mid = 0.5 * (p[0] + p[1]);
            let cell = ((mid * cells as f64) as u32).min(cells - 1);
            let lit = beam.map_or(0.0, |b| {
                b.iter()
                    .find(|&&(l, h, _)| l <= mid && mid <= h)
                    .map_or(1.0, |x| x.2)
            });
            (p[0], p[1], cell, lit)
        })
        .collect()
}

impl StepScene {
    /// Row `k`'s two faces (cut into cells and, on the lit face, where the beam
    /// changes), its plate and the carriers of its two faces.
    pub(super) fn add_row(
        &mut self,
        array: &PvArray,
        k: usize,
        front_lit: Option<bool>,
        beam: &[Interval],
    ) {
        let row = &array.rows[k];
        let mut faces: [Vec<FacePiece>; 2] = [Vec::new(), Vec::new()];
        for (fi, side) in [Side::Front, Side::Back].into_iter().enumerate() {
            let cells = match side {
                Side::Front => row.cells_front,
                Side::Back => row.cells_back,
            };
            let lit_here = front_lit.is_some_and(|front| front == (side == Side::Front));
            faces[fi] = face_pieces(cells.max(1), if lit_here { Some(beam) } else { None });
        }
        let ids = self.push_faces(array, k, &faces);
        self.push_plate(array, k, &faces, &ids);
        self.push_carriers(array, k, &faces, &ids);
    }

    /// The surfaces of row `k`'s faces; their ids, face by face.
    fn push_faces(
        &mut self,
        array: &PvArray,
        k: usize,
        faces: &[Vec<FacePiece>; 2],
    ) -> [Vec<u32>; 2] {
        let r = self.rows[k];
        let w = (r[1] - r[0]).length();
        let nf = perp(r[1] - r[0]) / w;
        let at = |s: f64| r[0] + s * (r[1] - r[0]);
        let mut ids: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
        for (fi, side) in [Side::Front, Side::Back].into_iter().enumerate() {
            let (rho, normal) = match side {
                Side::Front => (array.modules.reflectance_front, nf),
                Side::Back => (array.modules.reflectance_back, -nf),
            };
            for &(s0, s1, cell, beam) in &faces[fi] {
                ids[fi].push(self.surfaces.len() as u32);
                self.surfaces.push(Surface {
                    kind: SurfaceKind::Row {
                        row: k as u32,
                        side,
                        cell,
                    },
                    a: at(s0),
                    b: at(s1),
                    infinite: false,
                    length: (s1 - s0) * w,
                    normal,
                    beam,
                    reflectance: rho,
                    transmittance: array.modules.transmittance,
                });
            }
        }
        ids
    }

    /// Row `k`'s plate: every cut of either face, each stretch with its two faces.
    fn push_plate(
        &mut self,
        array: &PvArray,
        k: usize,
        faces: &[Vec<FacePiece>; 2],
        ids: &[Vec<u32>; 2],
    ) {
        let r = self.rows[k];
        let nf = perp(r[1] - r[0]) / (r[1] - r[0]).length();
        let at = |s: f64| r[0] + s * (r[1] - r[0]);
        let mut cuts: Vec<f64> = faces
            .iter()
            .flat_map(|f| f.iter().flat_map(|p| [p.0, p.1]))
            .collect();
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut prev = self.points.push(at(cuts[0]), false);
        let face_at = |fi: usize, mid: f64| -> u32 {
            let i = faces[fi]
                .iter()
                .position(|p| p.0 <= mid && mid <= p.1)
                .unwrap_or(0);
            ids[fi][i]
        };
        for p in cuts.windows(2) {
            let next = self.points.push(at(p[1]), false);
            let mid = 0.5 * (p[0] + p[1]);
            self.pieces.push(Piece {
                a: prev,
                b: next,
                t: array.modules.transmittance,
                front: face_at(0, mid),
                back: face_at(1, mid),
                line: k as u32,
                normal: nf,
            });
            prev = next;
        }
    }

    /// The carriers of row `k`'s front (from `b1`) and back (from `b2`), with the
    /// neighbouring rows that may hide parts of the scene from them (opaque modules only).
    fn push_carriers(
        &mut self,
        array: &PvArray,
        k: usize,
        faces: &[Vec<FacePiece>; 2],
        ids: &[Vec<u32>; 2],
    ) {
        let r = self.rows[k];
        let w = (r[1] - r[0]).length();
        let dir = (r[1] - r[0]) / w;
        let blockers: Vec<([DVec2; 2], u32)> = if array.modules.transmittance == 0.0 {
            [k.wrapping_sub(1), k + 1]
                .into_iter()
                .filter_map(|j| self.rows.get(j).map(|r| (*r, j as u32)))
                .collect()
        } else {
            Vec::new()
        };
        self.carriers.push(Carrier {
            origin: r[0],
            dir,
            length: w,
            line: k as u32,
            pieces: faces[0]
                .iter()
                .zip(&ids[0])
                .map(|(p, &id)| (p.1 * w, id))
                .collect(),
            blockers: blockers.clone(),
        });
        self.carriers.push(Carrier {
            origin: r[1],
            dir: -dir,
            length: w,
            line: k as u32,
            pieces: faces[1]
                .iter()
                .zip(&ids[1])
                .rev()
                .map(|(p, &id)| ((1.0 - p.0) * w, id))
                .collect(),
            blockers,
        });
    }
}
