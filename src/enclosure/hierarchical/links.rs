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
use crate::scene::SceneSegment;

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
    /// The inward clusters, for pairs proved clear.
    pub convex: &'a super::convex::Convex,
    /// Per cluster: directional mean radiosity `B̃[k]` (`bt[cluster * K + k]`).
    pub bt: &'a [f64],
    /// Per surface: its radiosity.
    pub b: &'a [f64],
    /// Per node: the error share of one link at that end (the least of its
    /// elements' shares: a link's error reaches every element below its end).
    pub tau: &'a [f64],
}

/// What a link's rays cross.
#[derive(Clone, Copy)]
enum Through<'a> {
    /// The hierarchy, with the clusters that `Some(beam)` allows read as their τ̄.
    Tree(Option<&'a Beam>),
    /// Exactly these segments (a shaft's blockers: the only ones the rays can meet).
    List(&'a [SceneSegment]),
}

/// A far pair's kernel: its ends, their directions' bins and half-width `m`, the
/// coupling's bounds over the two ends, and their size over their distance.
struct Far {
    p: u32,
    q: u32,
    kp: usize,
    kq: usize,
    m: usize,
    g_hi: f64,
    g_lo: f64,
    s_over_r: f64,
}

impl Far {
    /// The centroid kernel's own error at visibility `v`: the bounds' spread, first
    /// order, times s / r.
    fn spread(&self, v: f64) -> f64 {
        0.5 * (self.g_hi - self.g_lo) * v * self.s_over_r
    }

    /// The coupling's error at visibility `v` known to `dv`.
    fn kernel(&self, v: f64, dv: f64) -> f64 {
        self.spread(v) + self.g_hi * dv
    }

    /// [`Oracle::over`] of a coupling error `dg` on this pair.
    fn over(&self, o: &Oracle, dg: f64) -> f64 {
        o.over(self.p, self.q, self.kp, self.kq, self.m, dg)
    }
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

    /// (P at the centre direction `d`, min and max over the directions within
    /// `alpha` of it). Where every surface of the node faces every such direction,
    /// P is the component of `Σ A n` along it, exactly; elsewhere the bins' values
    /// over ±m bins.
    fn p_cone(&self, n: u32, d: DVec2, k: usize, m: usize, cone: (DVec2, f64)) -> (f64, f64, f64) {
        let t = self.tree;
        let nd = &t.nodes[n as usize];
        let (dc, alpha) = cone;
        if let Some((start, width)) = nd.narc {
            let pi = std::f64::consts::PI;
            let wrap = |x: f64| (x + pi).rem_euclid(std::f64::consts::TAU) - pi;
            let phi = super::tree::angle(dc);
            if wrap(phi - start - 0.5 * width).abs() + alpha + 0.5 * width < 0.5 * pi {
                let len = nd.nsum.length();
                let off = wrap(phi - super::tree::angle(nd.nsum)).abs();
                let hi = if off <= alpha {
                    1.0
                } else {
                    (off - alpha).cos()
                };
                let lo = (off + alpha).cos();
                return (nd.nsum.dot(d), len * lo, len * hi);
            }
        }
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

    /// Kernel-weighted visibility between p and q from `n` rays through `through`:
    /// (V, ΔV, whether a table was used).
    fn visibility(&self, p: u32, q: u32, n: usize, through: Through) -> (f64, Dv, bool) {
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
            let (tr, e, u) = match through {
                Through::Tree(beam) => self.rays.transmittance(a, b, [ja, jb], beam),
                Through::List(list) => (super::rays::through_list(a, b, list), 0.0, false),
            };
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

    /// The error in the two ends' radiosities of a coupling error `dg`, as the larger
    /// of their ratios to the ends' shares: above 1, the link errs too much.
    fn over(&self, p: u32, q: u32, kp: usize, kq: usize, m: usize, dg: f64) -> f64 {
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
        (ep / self.tau[p as usize]).max(eq / self.tau[q as usize])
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

    /// Where the two nodes' hulls are apart: the cone of directions from points of
    /// `p` to points of `q` (its centre as a rotation `(cos, sin)` from `u`, the
    /// direction between the centroids, and its half-width) and the least and
    /// largest distance between them. Directions between two convex sets apart take
    /// their extremes at pairs of corners, and so does the largest distance; the
    /// least is at least the distance of the boxes. `None` where the boxes touch or
    /// the cone is not narrower than a quarter-turn each side.
    fn spread(&self, p: u32, q: u32, u: DVec2) -> Option<((DVec2, f64), (f64, f64))> {
        let (np, nq) = (&self.tree.nodes[p as usize], &self.tree.nodes[q as usize]);
        let (bp, bq) = (&np.bbox, &nq.bbox);
        let gap = DVec2::new(
            (bp.min.x - bq.max.x).max(bq.min.x - bp.max.x).max(0.0),
            (bp.min.y - bq.max.y).max(bq.min.y - bp.max.y).max(0.0),
        );
        let r_lo = gap.length();
        if !(r_lo > 0.0) {
            return None;
        }
        let (hp, n_p) = self.hull_points(p);
        let (hq, n_q) = self.hull_points(q);
        let (mut lo, mut hi, mut r_hi) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for x in &hp[..n_p] {
            for y in &hq[..n_q] {
                let v = *y - *x;
                let a = u.perp_dot(v).atan2(u.dot(v));
                lo = lo.min(a);
                hi = hi.max(a);
                r_hi = r_hi.max(v.length());
            }
        }
        let half = 0.5 * (hi - lo);
        if !(half < 0.5 * std::f64::consts::PI) {
            return None;
        }
        let c = 0.5 * (hi + lo);
        Some(((DVec2::new(c.cos(), c.sin()), half), (r_lo, r_hi)))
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
        match (np.surface, nq.surface) {
            (Some(sp), Some(sq)) => self.judge_elements(p, q, sp as usize, sq as usize, d, r),
            _ => {
                let larger = if np.surface.is_some() {
                    q
                } else if nq.surface.is_some() || np.radius >= nq.radius {
                    p
                } else {
                    q
                };
                self.judge_far(p, q, d, r, larger)
            }
        }
    }

    /// A pair with a cluster end (centres `d` apart, `r = |d|`): the far-field kernel,
    /// unless they are too close for it; `larger` is the end to split.
    fn judge_far(&self, p: u32, q: u32, d: DVec2, r: f64, larger: u32) -> Verdict {
        let t = self.tree;
        let (np, nq) = (&t.nodes[p as usize], &t.nodes[q as usize]);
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
        // The directions and distances between the two nodes: from the corners
        // of their hulls where those are apart (the extremes of both are at
        // corners), else from the bounding circles.
        let ((cone, half), (r_lo, r_hi)) =
            self.spread(p, q, u).unwrap_or(((u, alpha), (r - s, r + s)));
        let rot = |v: DVec2| DVec2::new(v.x * cone.x - v.y * cone.y, v.x * cone.y + v.y * cone.x);
        let dc = rot(u);
        let (pp, pp_lo, pp_hi) = self.p_cone(p, u, kp, m, (dc, half));
        let (pq, pq_lo, pq_hi) = self.p_cone(q, -u, kq, m, (-dc, half));
        let g_hi = pp_hi * pq_hi / (2.0 * r_lo);
        if g_hi == 0.0 {
            return Verdict::Drop;
        }
        if self.certainly_blocked(p, q) {
            return Verdict::Drop;
        }
        let g0 = pp * pq / (2.0 * r);
        let g_lo = pp_lo * pq_lo / (2.0 * r_hi);
        let far = Far {
            p,
            q,
            kp,
            kq,
            m,
            g_hi,
            g_lo,
            s_over_r: s / r,
        };
        // The kernel's own error at full visibility above the share: split without
        // casting rays. Rays could only save the pair by finding it (partly)
        // hidden; a pair proved hidden was dropped above, and splitting one the
        // rays would have found all blocked costs links, not accuracy (3x3
        // building: rays 4.4M -> 2.6M, links 169k -> 168k).
        if far.over(self, far.spread(1.0)) > 1.0 {
            return Verdict::Split(larger);
        }
        let clear = match (np.flat, nq.flat) {
            (Some(a), Some(b)) => super::shaft::clear(self.rays, &a, &b),
            _ => self.convex.clear(t, self.rays, p, q),
        };
        let (v, dv, used) = if clear {
            (1.0, Dv::ZERO, false)
        } else {
            match self.far_visibility(&far) {
                Some(seen) => seen,
                None => return Verdict::Split(larger),
            }
        };
        // The centroid kernel errs to second order in s / r (the first-order terms
        // of the offsets cancel about the length-weighted centroids): the bounds'
        // spread, first order, times s / r.
        let dg = 0.5 * (g_hi - g_lo) * v * (s / r) + g_hi * dv.tables;
        let dr = g_hi * dv.random;
        let over = far.over(self, dg + dr);
        if over > 1.0 {
            return Verdict::Split(larger);
        }
        let g = g0 * v;
        if g == 0.0 && over < 1.0 / 16.0 {
            return Verdict::Drop;
        }
        Verdict::Accept(Link {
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
        })
    }

    /// The visibility of a far pair that is not clear, from rays through the tree
    /// (reading tables where they are fine enough), crossing exactly where the tables
    /// err too much and casting more rays where sampling does: `None` where the pair
    /// must be split whatever the rays would find.
    fn far_visibility(&self, far: &Far) -> Option<(f64, Dv, bool)> {
        let (p, q) = (far.p, far.q);
        // Rays never say less than `1 / (n + 1)` of the coupling: if even that
        // floor at the most rays cast errs above the share, the pair is split
        // whatever they find (the same links, without the rays).
        let floor = far.g_hi / (RAYS_CLUSTER_MORE as f64 + 1.0);
        if far.over(self, floor) > 1.0 {
            return None;
        }
        let beam = self.beam(p, q);
        let (mut v, mut dv, mut used) =
            self.visibility(p, q, RAYS_CLUSTER, Through::Tree(Some(&beam)));
        if far.over(self, far.kernel(v, dv.total())) > 1.0 && used {
            // The tables erred too much for this link's share: cross exactly.
            (v, dv, used) = self.visibility(p, q, RAYS_CLUSTER, Through::Tree(None));
        }
        let over = far.over(self, far.kernel(v, dv.total()));
        if over > 1.0 && far.g_hi * dv.random > far.spread(v) {
            // Sampling is what errs: more rays before splitting (a wall with a
            // door between two clusters is mostly a question of rays, not of
            // kernel), unless the spread the first rays found, at the more
            // rays' count, would still err too much.
            let (n0, n1) = (RAYS_CLUSTER as f64, RAYS_CLUSTER_MORE as f64);
            let spread = if dv.random > 1.0 / (n0 + 1.0) {
                dv.random * (n0 / n1).sqrt()
            } else {
                0.0
            };
            let predicted = spread.max(1.0 / (n1 + 1.0));
            if far.over(self, far.kernel(v, dv.tables + predicted)) > 1.0 {
                return None;
            }
            (v, dv, used) = self.visibility(p, q, RAYS_CLUSTER_MORE, Through::Tree(Some(&beam)));
        }
        Some((v, dv, used))
    }

    /// Two elements: exact unoccluded coupling, visibility from rays or exact.
    fn judge_elements(&self, p: u32, q: u32, sp: usize, sq: usize, d: DVec2, r: f64) -> Verdict {
        let t = self.tree;
        let np = &t.nodes[p as usize];
        if t.lie_on_one_another(sp, sq) {
            return Verdict::Drop;
        }
        let f = crate::visibility::crossed_strings(&t.seg[sp], &t.seg[sq]);
        if !(f > 0.0) {
            return Verdict::Drop;
        }
        if self.certainly_blocked(p, q) {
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
            // Few blockers: exact, by intervals of line space.
            v = self.exact_visibility(sp, sq, &blockers, f);
            vis = VIS_EXACT;
        } else if !blockers.is_empty() {
            // Rays never say less than `1 / (n + 1)` of the coupling: where that floor
            // errs above the share, the exact answer is needed whatever they find.
            let floor = g0 / (RAYS_ELEMENT as f64 + 1.0);
            let mut exact = self.over(p, q, kp, kq, 0, floor) > 1.0;
            if !exact {
                // The rays can meet only the shaft's blockers: crossed exactly.
                (v, dv, _) = self.visibility(p, q, RAYS_ELEMENT, Through::List(&blockers));
                vis = VIS_RAYS;
                exact = self.over(p, q, kp, kq, 0, g0 * dv.total()) > 1.0;
            }
            if exact {
                v = self.exact_visibility(sp, sq, &blockers, f);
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

    /// The exact visibility between elements `sp` and `sq` (unoccluded view factor
    /// `f`) through `blockers`: by intervals of line space ([`super::pair_exact`],
    /// `O(n³)` in the end points) up to [`EXACT_BLOCKERS`] of them, by the kinetic
    /// sweep (§2.3) above.
    fn exact_visibility(&self, sp: usize, sq: usize, blockers: &[SceneSegment], f: f64) -> f64 {
        let (s1, s2) = (&self.tree.seg[sp], &self.tree.seg[sq]);
        if let (true, Some(a), Some(b)) = (
            blockers.len() <= EXACT_BLOCKERS,
            s1.clip_front(s2),
            s2.clip_front(s1),
        ) {
            if let Some(v) = super::pair_exact::visible_fraction(&a, &b, blockers) {
                return v;
            }
        }
        let fe = crate::visibility::form_factor(s1, s2, blockers).unwrap_or(0.0);
        (fe / f).clamp(0.0, 1.0)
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

    /// The link's current error at its two ends (after B̃ changed), as a ratio to
    /// their shares ([`Oracle::over`]): above 1, the link is refined again.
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
        self.over(
            l.p,
            l.q,
            l.kp as usize,
            l.kq as usize,
            m,
            (l.dg + l.dr) as f64,
        )
    }
}
