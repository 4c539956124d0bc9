//! Links and the refinement oracle.
//!
//! A link joins two nodes p and q (cluster–cluster, cluster–element, element–element)
//! with one symmetric coupling `G = A_p F_pq = A_q F_qp`: the flux that p receives from
//! q is `G B̃_q` and the flux q receives from p is `G B̃_p`, so reciprocity holds by
//! construction. Between two elements `G` is their exact unoccluded coupling (crossed
//! strings) times the link's visibility; otherwise it is the far-field kernel
//! `P_p(d) P_q(−d) / (2r)` (projected lengths toward each other over twice the
//! distance of the centroids, the 2D point-to-point form factor) times the visibility.
//!
//! The oracle (Hanrahan–Salzman–Aupperle's BF refinement, with Smits–Arvo–Greenberg's
//! clusters) bounds what the link may get wrong: the kernel between the
//! bounds of `P` over the cone the two nodes subtend and of the distance
//! (`r ± (R_p + R_q)`), in the way of Holzschuch and Sillion's bounds, plus the
//! visibility's own uncertainty. The error it can cause in the receiver's radiosity is
//! `ρ ΔG B̃_source / P_receiver`; a link whose error exceeds its share `τ` of the
//! budget is split at its larger end (a self-link of a cluster becomes the links
//! among its children). An element–element link cannot be split: if its visibility is
//! what errs, it is computed exactly (the kinetic sweep, `visibility::form_factor`).

use super::blocked::Walls;
use super::rays::{Beam, Rays};
use super::tree::{bin_dir, bin_of, Tree, K};
use crate::geometry::DVec2;

/// One link: the nodes, the symmetric coupling and its error, the bins of the
/// direction each end sees the other in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Link {
    pub p: u32,
    pub q: u32,
    pub g: f64,
    /// Systematic error of `g` (the kernel's, and the tables'): adds up over links.
    pub dg: f32,
    /// Random error of `g` (the sampled visibility's): adds up in quadrature.
    pub dr: f32,
    pub kp: u8,
    pub kq: u8,
    /// How the visibility was found ([`VIS_TABLE`], ...).
    pub vis: u8,
}

/// Visibility from rays that used τ̄ tables.
pub(crate) const VIS_TABLE: u8 = 1;
/// Visibility from rays crossed exactly.
pub(crate) const VIS_RAYS: u8 = 2;
/// Visibility from the exact form factor.
pub(crate) const VIS_EXACT: u8 = 3;
/// Nothing in the shaft between two elements: visible, exactly.
pub(crate) const VIS_CLEAR: u8 = 4;

/// The uncertainty of a visibility: from the tables (systematic) and from sampling.
#[derive(Clone, Copy, Debug)]
struct Dv {
    tables: f64,
    random: f64,
}

impl Dv {
    const ZERO: Dv = Dv {
        tables: 0.0,
        random: 0.0,
    };
    fn total(&self) -> f64 {
        self.tables + self.random
    }
}

/// Up to this many blockers in its shaft, an element pair's visibility is exact.
const EXACT_BLOCKERS: usize = 12;

/// Rays per link between two elements, and with a cluster end.
const RAYS_ELEMENT: usize = 16;
const RAYS_CLUSTER: usize = 8;
const RAYS_CLUSTER_MORE: usize = 48;

/// What refinement reads: the tree, the rays, the current radiosity estimate.
pub(crate) struct Oracle<'a> {
    pub tree: &'a Tree,
    pub rays: &'a Rays<'a>,
    /// The opaque wall lines, for pairs proved blocked.
    pub walls: &'a Walls,
    /// Per cluster: directional mean radiosity `B̃[k]` (`bt[cluster * K + k]`).
    pub bt: &'a [f64],
    /// Per surface: its radiosity.
    pub b: &'a [f64],
    /// Error share of one link.
    pub tau: f64,
}

/// The outcome of looking at one pair.
enum Verdict {
    /// Keep this link (its G may be 0 if it is kept only to be revisited).
    Accept(Link),
    /// Nothing passes between them, or less than the budget cares about.
    Drop,
    /// Split the pair at node `n` (one of its ends).
    Split(u32),
}

impl Oracle<'_> {
    fn bt_max(&self, n: u32, k: usize, m: usize) -> f64 {
        let nd = &self.tree.nodes[n as usize];
        if let Some(s) = nd.surface {
            return self.b[s as usize];
        }
        let mut b = 0.0f64;
        for j in 0..=2 * m {
            let kk = (k + K + j - m) % K;
            b = b.max(self.bt[nd.cluster as usize * K + kk]);
        }
        b
    }

    /// (P at the centre direction, min and max over the cone of ±m bins).
    fn p_cone(&self, n: u32, d: glam::DVec2, k: usize, m: usize) -> (f64, f64, f64) {
        let t = self.tree;
        let nd = &t.nodes[n as usize];
        let centre = match nd.surface {
            Some(s) => nd.length * t.normal[s as usize].dot(d).max(0.0),
            None => t.pp_of(n, k),
        };
        let (mut lo, mut hi) = (centre, centre);
        for j in 0..=2 * m {
            let kk = (k + K + j - m) % K;
            let v = t.pp_of(n, kk);
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if let Some(s) = nd.surface {
            // The element's own P is a cosine: over the cone its max is at the cone's
            // end or at the normal.
            let nrm = t.normal[s as usize];
            let half = (m as f64 + 0.5) * std::f64::consts::TAU / K as f64;
            if nrm.dot(d) >= half.cos() {
                hi = hi.max(nd.length);
            }
        }
        (centre, lo, hi)
    }

    /// Kernel-weighted visibility between p and q from `n` rays, with `beam` (τ̄
    /// allowed) or exact: (V, ΔV, whether a table was used).
    fn visibility(&self, p: u32, q: u32, n: usize, beam: Option<&Beam>) -> (f64, Dv, bool) {
        let (mut sw, mut swt, mut swtt, mut se) = (0.0, 0.0, 0.0, 0.0);
        let (mut any_open, mut any_shut, mut used) = (false, false, false);
        for i in 0..n {
            let fa = (i as f64 + 0.5) / n as f64;
            // A fixed permutation pairs the two ends' strata (Latin hypercube).
            let fb = (((i * 5 + 3) % n) as f64 + 0.5) / n as f64;
            let (a, ja, na) = self.tree.sample(p, fa);
            let (b, jb, nb) = self.tree.sample(q, fb);
            let d = b - a;
            let r = d.length();
            if r == 0.0 {
                continue;
            }
            let w = (na.dot(d) / r).max(0.0) * (-nb.dot(d) / r).max(0.0) / r;
            if w == 0.0 {
                continue;
            }
            let (tr, e, u) = self.rays.transmittance(a, b, [ja, jb], beam);
            used |= u;
            sw += w;
            swt += w * tr;
            swtt += w * tr * tr;
            se += w * e;
            any_open |= tr > 0.0;
            any_shut |= tr < 1.0;
        }
        if sw == 0.0 {
            return (
                0.0,
                Dv {
                    tables: 0.0,
                    random: 1.0,
                },
                used,
            );
        }
        let v = swt / sw;
        // The standard error of the mean of n rays; when they all agree, what a
        // feature narrower than the rays' spacing could still change.
        let unanimous = 1.0 / (n as f64 + 1.0);
        let random = if any_open && any_shut {
            let var = (swtt / sw - v * v).max(0.0);
            (var / n as f64).sqrt().max(unanimous)
        } else {
            unanimous
        };
        (
            v,
            Dv {
                tables: (se / sw).min(1.0),
                random: random.min(1.0),
            },
            used,
        )
    }

    fn beam(&self, p: u32, q: u32) -> Beam {
        let (np, nq) = (&self.tree.nodes[p as usize], &self.tree.nodes[q as usize]);
        Beam {
            width_a: 2.0 * np.radius,
            width_b: 2.0 * nq.radius,
            box_a: np.bbox,
            box_b: nq.bbox,
        }
    }

    /// The error in the two ends' radiosities of a coupling error `dg`.
    fn errors(&self, p: u32, q: u32, kp: usize, kq: usize, m: usize, dg: f64) -> (f64, f64) {
        let t = self.tree;
        let (np, nq) = (&t.nodes[p as usize], &t.nodes[q as usize]);
        let per = |n: u32, k: usize| {
            let nd = &t.nodes[n as usize];
            match nd.surface {
                Some(_) => nd.length,
                None => t.pp_of(n, k).max(1e-300),
            }
        };
        let ep = np.rho_max * dg * self.bt_max(q, kq, m) / per(p, kp);
        let eq = nq.rho_max * dg * self.bt_max(p, kp, m) / per(q, kq);
        (ep, eq)
    }

    /// The points whose convex hull holds node `n`'s surfaces.
    fn hull_points(&self, n: u32) -> ([DVec2; 4], usize) {
        let nd = &self.tree.nodes[n as usize];
        match nd.surface {
            Some(s) => {
                let sg = &self.tree.seg[s as usize];
                ([sg.a, sg.b, sg.a, sg.b], 2)
            }
            None => (nd.bbox.corners(), 4),
        }
    }

    /// Proved: no line joins p and q (an opaque wall line crosses their shaft).
    fn certainly_blocked(&self, p: u32, q: u32) -> bool {
        let (pp, np) = self.hull_points(p);
        let (pq, nq) = self.hull_points(q);
        let t = self.tree;
        self.walls.blocked(
            &pp[..np],
            &pq[..nq],
            t.nodes[p as usize].centre,
            t.nodes[q as usize].centre,
        )
    }

    fn judge(&self, p: u32, q: u32) -> Verdict {
        let t = self.tree;
        let (np, nq) = (&t.nodes[p as usize], &t.nodes[q as usize]);
        // A pair proved blocked (visibility 0 with no uncertainty) carries nothing at
        // any level and is dropped. The proof costs more than the cheap verdicts
        // that would drop the pair anyway (they do not face each other), so it comes
        // after them; the links are the same either way.
        let d = nq.centre - np.centre;
        let r = d.length();
        let larger = if np.surface.is_some() {
            q
        } else if nq.surface.is_some() || np.radius >= nq.radius {
            p
        } else {
            q
        };
        let (Some(sp), Some(sq)) = (np.surface, nq.surface) else {
            // A cluster end: the far-field kernel, unless they are too close for it.
            let s = np.radius + nq.radius;
            if r <= 1.5 * s {
                if self.certainly_blocked(p, q) {
                    return Verdict::Drop;
                }
                return Verdict::Split(larger);
            }
            let u = d / r;
            let (kp, kq) = (bin_of(u), bin_of(-u));
            let alpha = (s / r).asin();
            let m = (alpha / (std::f64::consts::TAU / K as f64)).ceil() as usize + 1;
            let m = m.min(K / 2 - 1);
            let (pp, pp_lo, pp_hi) = self.p_cone(p, u, kp, m);
            let (pq, pq_lo, pq_hi) = self.p_cone(q, -u, kq, m);
            let g_hi = pp_hi * pq_hi / (2.0 * (r - s));
            if g_hi == 0.0 || self.certainly_blocked(p, q) {
                return Verdict::Drop;
            }
            let g0 = pp * pq / (2.0 * r);
            let g_lo = pp_lo * pq_lo / (2.0 * (r + s));
            // The kernel's own error at full visibility above the share: split without
            // casting rays. Rays could only save the pair by finding it (partly)
            // hidden; a pair proved hidden was dropped above, and splitting one the
            // rays would have found all blocked costs links, not accuracy (3x3
            // building: rays 4.4M -> 2.6M, links 169k -> 168k).
            let (ep, eq) = self.errors(p, q, kp, kq, m, 0.5 * (g_hi - g_lo) * (s / r));
            if ep.max(eq) > self.tau {
                return Verdict::Split(larger);
            }
            let clear = match (np.flat, nq.flat) {
                (Some(a), Some(b)) => super::shaft::clear(self.rays, &a, &b),
                _ => false,
            };
            let (mut v, mut dv, mut used) = (1.0, Dv::ZERO, false);
            if !clear {
                let beam = self.beam(p, q);
                (v, dv, used) = self.visibility(p, q, RAYS_CLUSTER, Some(&beam));
                let kernel = |v: f64, dv: f64| 0.5 * (g_hi - g_lo) * v * (s / r) + g_hi * dv;
                let (ep, eq) = self.errors(p, q, kp, kq, m, kernel(v, dv.total()));
                if ep.max(eq) > self.tau && used {
                    // The tables erred too much for this link's share: cross exactly.
                    (v, dv, used) = self.visibility(p, q, RAYS_CLUSTER, None);
                }
                let (ep, eq) = self.errors(p, q, kp, kq, m, kernel(v, dv.total()));
                if ep.max(eq) > self.tau && g_hi * dv.random > 0.5 * (g_hi - g_lo) * v * (s / r) {
                    // Sampling is what errs: more rays before splitting (a wall with a
                    // door between two clusters is mostly a question of rays, not of
                    // kernel).
                    (v, dv, used) = self.visibility(p, q, RAYS_CLUSTER_MORE, Some(&beam));
                }
            }
            // The centroid kernel errs to second order in s / r (the first-order terms
            // of the offsets cancel about the length-weighted centroids): the bounds'
            // spread, first order, times s / r.
            let dg = 0.5 * (g_hi - g_lo) * v * (s / r) + g_hi * dv.tables;
            let dr = g_hi * dv.random;
            let (ep, eq) = self.errors(p, q, kp, kq, m, dg + dr);
            if ep.max(eq) > self.tau {
                return Verdict::Split(larger);
            }
            let g = g0 * v;
            if g == 0.0 && ep.max(eq) < self.tau / 16.0 {
                return Verdict::Drop;
            }
            return Verdict::Accept(Link {
                p,
                q,
                g,
                dg: dg as f32,
                dr: dr as f32,
                kp: kp as u8,
                kq: kq as u8,
                vis: if clear {
                    VIS_CLEAR
                } else if used {
                    VIS_TABLE
                } else {
                    VIS_RAYS
                },
            });
        };
        // Two elements: exact unoccluded coupling, visibility from rays or exact.
        let (sp, sq) = (sp as usize, sq as usize);
        if t.lie_on_one_another(sp, sq) {
            return Verdict::Drop;
        }
        let f = crate::visibility::crossed_strings(&t.seg[sp], &t.seg[sq]);
        if !(f > 0.0) || self.certainly_blocked(p, q) {
            return Verdict::Drop;
        }
        let g0 = np.length * f;
        let u = if r > 0.0 { d / r } else { bin_dir(0) };
        let (kp, kq) = (bin_of(u), bin_of(-u));
        let skip = [t.hseg_of[sp], t.hseg_of[sq]];
        let Some(blockers) = super::shaft::blockers(self.rays, &t.seg[sp], &t.seg[sq], skip) else {
            return Verdict::Drop;
        };
        let (mut v, mut dv, mut vis) = (1.0, Dv::ZERO, VIS_CLEAR);
        if blockers.len() <= EXACT_BLOCKERS && !blockers.is_empty() {
            // Few blockers: the kinetic sweep is cheap, and exact.
            let fe =
                crate::visibility::form_factor(&t.seg[sp], &t.seg[sq], &blockers).unwrap_or(0.0);
            v = (fe / f).clamp(0.0, 1.0);
            vis = VIS_EXACT;
        } else if !blockers.is_empty() {
            let beam = self.beam(p, q);
            let used;
            (v, dv, used) = self.visibility(p, q, RAYS_ELEMENT, Some(&beam));
            vis = if used { VIS_TABLE } else { VIS_RAYS };
            let (ep, eq) = self.errors(p, q, kp, kq, 0, g0 * dv.total());
            if ep.max(eq) > self.tau && used {
                (v, dv, _) = self.visibility(p, q, RAYS_ELEMENT, None);
                vis = VIS_RAYS;
            }
            let (ep, eq) = self.errors(p, q, kp, kq, 0, g0 * dv.total());
            if ep.max(eq) > self.tau {
                // The exact form factor with the blockers of the shaft.
                let fe = crate::visibility::form_factor(&t.seg[sp], &t.seg[sq], &blockers)
                    .unwrap_or(f * v);
                v = (fe / f).clamp(0.0, 1.0);
                dv = Dv::ZERO;
                vis = VIS_EXACT;
            }
        }
        let g = g0 * v;
        if g == 0.0 && dv.total() == 0.0 {
            return Verdict::Drop;
        }
        Verdict::Accept(Link {
            p,
            q,
            g,
            dg: (g0 * dv.tables) as f32,
            dr: (g0 * dv.random) as f32,
            kp: kp as u8,
            kq: kq as u8,
            vis,
        })
    }

    /// Refine the pair (p, q) (`p == q`: the self-link of a cluster) into links,
    /// appended to `out` in a deterministic order. Stops with `false` when `out`
    /// would exceed `cap` links.
    pub fn refine(&self, p: u32, q: u32, out: &mut Vec<Link>, cap: usize) -> bool {
        let mut stack = vec![(p, q)];
        while let Some((p, q)) = stack.pop() {
            if p == q {
                if self.tree.nodes[p as usize].surface.is_some() {
                    continue; // a flat element does not see itself
                }
                let kids = self.tree.children(p);
                for (i, &a) in kids.iter().enumerate().rev() {
                    for &b in kids[i + 1..].iter().rev() {
                        stack.push((a, b));
                    }
                    stack.push((a, a));
                }
                continue;
            }
            match self.judge(p, q) {
                Verdict::Drop => {}
                Verdict::Accept(l) => {
                    if out.len() >= cap {
                        return false;
                    }
                    out.push(l);
                }
                Verdict::Split(n) => {
                    let other = if n == p { q } else { p };
                    for &c in self.tree.children(n).iter().rev() {
                        stack.push((c, other));
                    }
                }
            }
        }
        true
    }

    /// The link's current errors at its two ends (after B̃ changed).
    pub fn link_error(&self, l: &Link) -> f64 {
        let t = self.tree;
        let (np, nq) = (&t.nodes[l.p as usize], &t.nodes[l.q as usize]);
        let m = if np.surface.is_some() && nq.surface.is_some() {
            0
        } else {
            let r = (nq.centre - np.centre).length();
            let alpha = ((np.radius + nq.radius) / r).min(1.0).asin();
            ((alpha / (std::f64::consts::TAU / K as f64)).ceil() as usize + 1).min(K / 2 - 1)
        };
        let (ep, eq) = self.errors(
            l.p,
            l.q,
            l.kp as usize,
            l.kq as usize,
            m,
            (l.dg + l.dr) as f64,
        );
        ep.max(eq)
    }
}
