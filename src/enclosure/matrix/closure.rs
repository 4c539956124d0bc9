//! Does a matrix close? The rows of a closed enclosure's matrix sum to 1 when nothing
//! but its surfaces absorbs (formats/scene.md, S-CLOSED); a row further from 1 than its
//! error estimate allows says the geometry does not do what its `enclosure=1` claims
//! (a gap, a surface facing out), and closure must not paper over it.

use super::Matrix;

/// Absolute slack on a row sum beyond its error estimate: the rounding of K additions
/// and of the estimates themselves, far below any real gap.
pub const ROW_SUM_SLACK: f64 = 1e-9;

/// A row that does not sum to 1 within what its estimate allows.
#[derive(Clone, Debug, PartialEq)]
pub struct RowDefect {
    /// The row (surface) index.
    pub row: usize,
    /// The surface's name.
    pub name: String,
    /// `Σ_j F_ij`.
    pub sum: f64,
    /// How far from 1 it may be: `Σ_j` of the row's error estimates plus [`ROW_SUM_SLACK`].
    pub allowed: f64,
}

impl Matrix {
    /// The error a row's sum may carry: the sum of its entries' estimates, plus
    /// [`ROW_SUM_SLACK`].
    pub fn row_allowance(&self, i: usize) -> f64 {
        let k = self.k();
        self.error_estimate[i * k..(i + 1) * k].iter().sum::<f64>() + ROW_SUM_SLACK
    }

    /// The rows of a matrix claimed closed that contradict the claim: any row above 1
    /// by more than [`Matrix::row_allowance`] (no scene sends more than all of its
    /// light), and, when `only_surfaces_absorb` (no occluder with `t < 1`), any row
    /// below 1 by more than that. An empty list when the claim holds.
    pub fn closure_defects(&self, only_surfaces_absorb: bool) -> Vec<RowDefect> {
        (0..self.k())
            .filter_map(|i| {
                let (sum, allowed) = (self.row_sum(i), self.row_allowance(i));
                let far = sum - 1.0 > allowed || (only_surfaces_absorb && 1.0 - sum > allowed);
                far.then(|| RowDefect {
                    row: i,
                    name: self.names[i].clone(),
                    sum,
                    allowed,
                })
            })
            .collect()
    }
}

/// The rows of `scene`'s matrix `m` (as [`super::compute_scene`] reports it) that
/// contradict the scene's `enclosure=1` claim ([`Matrix::closure_defects`], rows below
/// 1 counted only when no occluder absorbs); empty for a scene without the claim. The
/// command line prints each as a `warning:` line.
pub fn enclosure_defects(scene: &crate::scene::Scene, m: &Matrix) -> Vec<RowDefect> {
    if !scene.enclosure {
        return Vec::new();
    }
    let mut is_surface = vec![false; scene.segments.len()];
    for s in &scene.surfaces {
        if let Some(x) = is_surface.get_mut(s.segment) {
            *x = true;
        }
    }
    let occluders_absorb = scene
        .segments
        .iter()
        .zip(&is_surface)
        .any(|(g, &s)| !s && g.t < 1.0);
    m.closure_defects(!occluders_absorb)
}
