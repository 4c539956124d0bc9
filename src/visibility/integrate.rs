//! `∫ m(θ) dθ` over [0, π] exactly: the one entry point, [`RequestPieces::integrate`],
//! for a cut of a request (docs/design.md §2.3, §5).
//!
//! θ is cut into stretches where the beam exists ([`STRETCHES_PER_PANEL`] a beam
//! panel, and at π/2, at the τ̄ cells of the boxes, at the edges of the windows asked
//! for). Each stretch starts from a fresh sort of the ends that can meet the beam in
//! it and is swept by the plain kinetic sweep (`kinetic`) or, on long thin beams, by
//! the sweep that hides the ends inside opaque pieces (`burial`). The stretches'
//! integrals are summed in θ-order.

use super::burial::{Burial, LONG_BEAM};
use super::coverage::EndOwner;
use super::kinetic::{range_over, KineticEnd, KineticList, SweepStats, STRETCHES_PER_PANEL};
use super::pieces::{CutBox, RequestPieces};
use crate::geometry::{u, v, DVec2};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Pieces from which a cut's stretches are swept on all threads (measured: below a few
/// hundred a stretch takes microseconds, about what handing it to another thread
/// costs).
const PARALLEL_PIECES: usize = 256;

/// Local updates of `(A, B)` may move pieces of this many beam widths before it is summed
/// afresh (see [`RequestPieces::drift_cap`]): a relative error of about 1e-13.
const DRIFT_BEAMS: f64 = 1024.0;

/// What a sweep integrates: a cut of the request, its exact pieces (every piece when
/// `pieces` is `None`) and its approximated boxes (τ̄ of the nearest table sample, as
/// [`CutBox::nearest`] says; boxes must lie in front of both S1's and S2's lines).
#[derive(Clone, Copy, Default)]
pub(crate) struct CutRef<'a> {
    pub(crate) pieces: Option<&'a [u32]>,
    pub(crate) boxes: &'a [CutBox<'a>],
}

impl<'a> CutRef<'a> {
    /// Every piece, nothing approximated: the exact form factor's integrand.
    pub(crate) const EXACT: CutRef<'static> = CutRef {
        pieces: None,
        boxes: &[],
    };

    /// The pieces `pieces` and the boxes `boxes`.
    pub(crate) fn new(pieces: &'a [u32], boxes: &'a [CutBox<'a>]) -> CutRef<'a> {
        CutRef {
            pieces: Some(pieces),
            boxes,
        }
    }
}

/// Which sweep follows the swaps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sweep {
    /// The exact path's choice: ends hidden on long thin beams ([`LONG_BEAM`]) when
    /// nothing is approximated, the plain sweep otherwise.
    Auto,
    /// The plain kinetic sweep, every swap followed.
    Plain,
    /// Ends inside opaque pieces hidden on every stretch (a stretch whose hiding breaks
    /// an invariant is swept plainly); with boxes, the plain sweep. For the tests, which
    /// compare it with the plain sweep on every kind of beam.
    #[cfg(test)]
    Burial,
}

impl RequestPieces {
    /// `∫ m(θ) dθ` over [0, π] of `cut`, exactly, by the sweep `sweep`; over the
    /// θ-windows `windows` only (sorted, disjoint) when given: their edges cut the
    /// stretches, and a stretch is swept when its middle lies in a window.
    pub(crate) fn integrate(
        &self,
        cut: CutRef,
        sweep: Sweep,
        windows: Option<&[(f64, f64)]>,
    ) -> (f64, SweepStats) {
        let burial = cut.boxes.is_empty()
            && match sweep {
                Sweep::Auto => cut.pieces.is_none() && self.is_long_beam(),
                Sweep::Plain => false,
                #[cfg(test)]
                Sweep::Burial => true,
            };
        let selected: Vec<u32> = match cut.pieces {
            Some(p) => p.to_vec(),
            None => (0..self.pieces.len() as u32).collect(),
        };
        let cap = self.drift_cap();
        let stretches = self.sweep_stretches(cut.boxes, windows);
        let one = |work: &mut StretchWork, s: (f64, f64)| {
            let mut st = SweepStats::default();
            let v = if burial {
                self.hiding_stretch(work, &selected, s, &mut st)
            } else {
                self.plain_stretch(work, &selected, cut.boxes, s, &mut st)
            };
            (v, st)
        };
        // Each stretch starts from its own sort, so they are independent: both cores
        // take stretches, and their integrals are added in θ-order afterwards, the
        // same additions as one thread makes (the bits do not depend on the thread
        // count). Small requests stay on the caller's thread, where splitting would
        // cost more than it saves (and callers such as the hierarchical solve are
        // parallel already).
        let parts: Vec<(f64, SweepStats)> = if selected.len() >= PARALLEL_PIECES {
            stretches
                .par_iter()
                .map_init(|| StretchWork::new(cap), |w, &s| one(w, s))
                .collect()
        } else {
            let mut work = StretchWork::new(cap);
            stretches.iter().map(|&s| one(&mut work, s)).collect()
        };
        let mut stats = SweepStats::default();
        let mut total = 0.0;
        for (v, st) in &parts {
            total += v;
            stats.add(st);
        }
        (total, stats)
    }

    /// The stretches of θ the sweeps start afresh at, in order (see the module note).
    fn sweep_stretches(&self, boxes: &[CutBox], windows: Option<&[(f64, f64)]>) -> Vec<(f64, f64)> {
        let cuts = box_cuts(boxes);
        let mut out = Vec::new();
        for (pa, pb) in self.beam_panels() {
            let mut edges: Vec<f64> = (0..=STRETCHES_PER_PANEL)
                .map(|k| split(pa, pb, k, STRETCHES_PER_PANEL))
                .collect();
            edges.extend(cuts.iter().copied().filter(|&c| c > pa && c < pb));
            for &(wa, wb) in windows.unwrap_or(&[]) {
                edges.extend([wa, wb].into_iter().filter(|&c| c > pa && c < pb));
            }
            edges.sort_by(|x, y| x.total_cmp(y));
            edges.dedup();
            for w in edges.windows(2) {
                let (a, b) = (w[0], w[1]);
                if b > a && windows.is_none_or(|ws| in_windows(ws, 0.5 * (a + b))) {
                    out.push((a, b));
                }
            }
        }
        out
    }

    /// The pieces of `selected` whose ρ-range over [a, b] can meet the beam's widest
    /// extent there, into `out`.
    fn pieces_near_beam(&self, selected: &[u32], (a, b): (f64, f64), out: &mut Vec<u32>) {
        let (ua, ub, va, vb) = (u(a), u(b), v(a), v(b));
        let r = |q: DVec2| range_over(q, ua, ub, va, vb);
        let p = &self.points;
        let (r0, r1, r2, r3) = (r(p[0]), r(p[1]), r(p[2]), r(p[3]));
        let outer_lo = r0.0.min(r1.0).max(r2.0.min(r3.0));
        let outer_hi = r0.1.max(r1.1).min(r2.1.max(r3.1));
        out.clear();
        for &i in selected {
            let pc = self.pieces[i as usize];
            let (x, y) = (r(p[pc.start as usize]), r(p[pc.end as usize]));
            if x.0.min(y.0) <= outer_hi && x.1.max(y.1) >= outer_lo {
                out.push(i);
            }
        }
    }

    /// One stretch by the plain kinetic sweep: S1', S2', the pieces near the beam and
    /// the boxes (each as its two extreme corners, with the density of its τ̄ cell).
    fn plain_stretch(
        &self,
        work: &mut StretchWork,
        selected: &[u32],
        boxes: &[CutBox],
        (a, b): (f64, f64),
        stats: &mut SweepStats,
    ) -> f64 {
        self.pieces_near_beam(selected, (a, b), &mut work.near);
        self.plain_of_near(work, boxes, (a, b), stats)
    }

    /// [`RequestPieces::plain_stretch`] of the pieces in `work.near`.
    fn plain_of_near(
        &self,
        work: &mut StretchWork,
        boxes: &[CutBox],
        (a, b): (f64, f64),
        stats: &mut SweepStats,
    ) -> f64 {
        let list = &mut work.list;
        list.owners.clear();
        list.ends.clear();
        list.owners.extend([EndOwner::S1, EndOwner::S2]);
        for (i, o) in [(0usize, 0usize), (1, 0), (2, 1), (3, 1)] {
            list.ends.push(KineticEnd::new(self.points[i], o));
        }
        for &k in &work.near {
            let p = self.pieces[k as usize];
            let o = list.owners.len();
            list.owners.push(EndOwner::of_density(p.density));
            list.ends
                .push(KineticEnd::new(self.points[p.start as usize], o));
            list.ends
                .push(KineticEnd::new(self.points[p.end as usize], o));
        }
        let mid = 0.5 * (a + b);
        let umid = u(mid);
        for bx in boxes {
            let t = bx.tau_at(mid);
            let density = if t >= 1.0 {
                0.0
            } else if t > 0.0 {
                -t.ln()
            } else {
                f64::INFINITY
            };
            let o = list.owners.len();
            list.owners.push(EndOwner::of_density(density));
            let (lc, hc) = bx.extreme_corners(umid);
            list.ends.push(KineticEnd::new(lc, o));
            list.ends.push(KineticEnd::new(hc, o));
        }
        stats.ends += list.ends.len();
        list.integrate_stretch(a, b, stats)
    }

    /// One stretch with the ends inside opaque pieces hidden, or plainly if its hiding
    /// broke an invariant (counted in `fallbacks`).
    fn hiding_stretch(
        &self,
        work: &mut StretchWork,
        selected: &[u32],
        (a, b): (f64, f64),
        stats: &mut SweepStats,
    ) -> f64 {
        self.pieces_near_beam(selected, (a, b), &mut work.near);
        let beam = self.request_ends();
        work.burial.clear_with_beam(&beam);
        for &k in &work.near {
            let pc = self.pieces[k as usize];
            let (p, q) = (self.points[pc.start as usize], self.points[pc.end as usize]);
            work.burial.push_piece(p, q, pc.density);
        }
        match work.burial.integrate((a, b), 0.0, stats) {
            Some(v) => v,
            None => {
                stats.fallbacks += 1;
                self.plain_of_near(work, &[], (a, b), stats)
            }
        }
    }

    /// How far (L1, scene units) the pieces moved in and out of `(A, B)` may add up
    /// before it is summed afresh. The beam is at most as wide as the shorter of S1'
    /// and S2': DRIFT_BEAMS times that keeps the rounding below DRIFT_BEAMS ε of the
    /// beam. Every kinetic list of a request must use it (a zero cap re-sums after
    /// every swap: exact, but O(n) a swap).
    fn drift_cap(&self) -> f64 {
        let p = &self.points;
        let beam = (p[1] - p[0]).length().min((p[3] - p[2]).length());
        DRIFT_BEAMS * beam
    }

    /// Is the beam long and thin enough ([`LONG_BEAM`]) for the exact path to hide
    /// ends? (The target query's cost model prices the exact path by it.)
    pub(crate) fn is_long_beam(&self) -> bool {
        let p = &self.points;
        let len = (p[1] - p[0]).length().max((p[3] - p[2]).length());
        let sep = (0.5 * (p[0] + p[1]) - 0.5 * (p[2] + p[3])).length();
        len > LONG_BEAM * sep
    }

    /// The stretches of the sweeps over the beam's panels, each cut into `parts`
    /// windows (see [`stretches_of`]): the θ-windows an error can be measured on
    /// exactly, one at a time.
    pub(crate) fn stretches(&self, parts: usize) -> Vec<(f64, f64)> {
        stretches_of(&self.beam_panels(), parts)
    }
}

/// The buffers of one stretch's sweep, reused from stretch to stretch.
struct StretchWork {
    near: Vec<u32>,
    list: KineticList,
    burial: Burial,
}

impl StretchWork {
    fn new(drift_cap: f64) -> StretchWork {
        StretchWork {
            near: Vec::new(),
            list: KineticList::new(drift_cap),
            burial: Burial::default(),
        }
    }
}

/// Where stretches are cut besides the beam panels: π/2 (where a box's extreme corners
/// change) and, with boxes, the edges of the τ̄ cells of the nearest-sample convention.
fn box_cuts(boxes: &[CutBox]) -> Vec<f64> {
    let mut cuts: Vec<f64> = vec![0.5 * PI];
    let mut ns: Vec<usize> = boxes.iter().map(|b| b.tau_bar.len()).collect();
    ns.sort_unstable();
    ns.dedup();
    for n in ns {
        for i in 0..n {
            cuts.push((i as f64 + 0.5) * PI / n as f64);
        }
    }
    cuts
}

/// Does θ lie in one of the sorted, disjoint `windows`?
fn in_windows(windows: &[(f64, f64)], theta: f64) -> bool {
    let j = windows.partition_point(|w| w.1 <= theta);
    windows.get(j).is_some_and(|w| w.0 <= theta)
}

/// The stretches of the sweeps, each cut into `parts` equal windows: each beam panel
/// cut into [`STRETCHES_PER_PANEL`] × `parts` (the stretch edges as the sweeps compute
/// them, so that a window made of whole stretches holds whole stretches of every
/// sweep).
pub(crate) fn stretches_of(panels: &[(f64, f64)], parts: usize) -> Vec<(f64, f64)> {
    let parts = parts.max(1);
    let n = STRETCHES_PER_PANEL;
    let mut out = Vec::with_capacity(panels.len() * n * parts);
    for &(pa, pb) in panels {
        for k in 0..n {
            let (a, b) = (split(pa, pb, k, n), split(pa, pb, k + 1, n));
            for j in 0..parts {
                out.push((split(a, b, j, parts), split(a, b, j + 1, parts)));
            }
        }
    }
    out
}

/// The `k`-th of the `n + 1` edges that cut [a, b] into `n` equal parts, the ends
/// exactly `a` and `b`: the one rule for the stretch edges of a panel, so that the
/// sweeps' stretches and the windows made of them meet bit for bit.
fn split(a: f64, b: f64, k: usize, n: usize) -> f64 {
    match k {
        0 => a,
        k if k == n => b,
        k => a + (b - a) * k as f64 / n as f64,
    }
}
