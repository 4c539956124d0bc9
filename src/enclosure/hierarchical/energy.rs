//! Where the light that leaves each element ends up, accounted for independently of
//! the links: absorbed by an occluder, taken by the back of a surface, out of the
//! scene, or received twice (by surfaces lying on one another facing the same way).
//! The rest reaches the fronts of surfaces, which is what the links deliver: the
//! energy balance compares the two accounts (docs/design.md §11).
//!
//! Where the scene is small enough ([`exact_fates`]), the account is exact: the form
//! factor (§2.3, with every other segment as a possible blocker, found by shaft
//! culling) from each element to each side of each absorbing occluder, to the back of
//! each surface, to the four sides of a box around the scene (what escapes), and to
//! the common stretch of each stack of surfaces facing the same way. These form
//! factors and the surfaces' fronts together take every line leaving the element, so
//! the balance closes to rounding when the links are exact.
//!
//! Elsewhere ([`fates`]) it is sampled: from every element, [`RAYS`] rays leave in the
//! diffuse (cosine) distribution of flatland: the angle φ from the normal has density
//! `cos φ / 2`, so `sin φ` is uniform in (−1, 1), stratified here, from points along
//! the element at the van der Corput sequence (together a Hammersley point set, of low
//! discrepancy in both). A ray is followed through every crossing in order: an
//! occluder of transmittance t absorbs `1 − t` of what reaches it, a surface takes all
//! that is left, and what is left past the scene's box has escaped; the sample variance
//! goes into the balance's allowance.

use super::rays::Rays;
use super::shaft;
use super::tree::Tree;
use crate::geometry::{Aabb, Segment};
use glam::DVec2;
use rayon::prelude::*;

/// The exact account costs one form factor per element and target (occluder side,
/// surface back, box side): it is taken up to this many of them.
pub(crate) const EXACT_PAIRS: usize = 1 << 18;

/// Whether [`exact_fates`] is affordable for the scene of `t` (`absorbing`: the
/// occluders with transmittance below 1).
pub(crate) fn exact_is_affordable(t: &Tree, absorbing: usize) -> bool {
    let n = t.elements();
    n.saturating_mul(2 * absorbing + n + 4) <= EXACT_PAIRS
}

/// Per element: its [`Fate`], exactly (module docs); variance 0.
pub(crate) fn exact_fates(t: &Tree, rays: &Rays, bbox: &Aabb) -> Vec<Fate> {
    let h = &rays.baked.hierarchy;
    let co = &t.coincide;
    // Per hierarchy segment: the surfaces it lies on (S-ONSURFACE: it takes nothing
    // there from either side; what reaches it from behind the surface the back takes).
    let mut lies_on: Vec<Vec<u32>> = vec![Vec::new(); h.segments.len()];
    for s in 0..t.elements() {
        for &j in co.on(s) {
            lies_on[j as usize].push(s as u32);
        }
    }
    // The box: its sides face inward, far enough out that nothing touches them.
    let margin = 0.25 * bbox.size().max_element() + 1.0;
    let (lo, hi) = (
        bbox.min - DVec2::splat(margin),
        bbox.max + DVec2::splat(margin),
    );
    let corners = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    let sides: Vec<Segment> = (0..4)
        .map(|k| Segment::new(corners[k], corners[(k + 1) % 4]))
        .collect();
    // Targets shared by every element: (segment, hierarchy index it stands for or
    // u32::MAX, what reaching it takes (per kind)).
    let mut occluders: Vec<(Segment, u32, f64)> = Vec::new();
    for (j, sg) in h.segments.iter().enumerate() {
        if t.surface_of[j].is_some() || sg.t >= 1.0 {
            continue;
        }
        let covers: Vec<Segment> = lies_on[j].iter().map(|&s| t.seg[s as usize]).collect();
        for piece in uncovered(&sg.seg, &covers) {
            occluders.push((piece, j as u32, 1.0 - sg.t));
            occluders.push((piece.reversed(), j as u32, 1.0 - sg.t));
        }
    }
    let mut backs: Vec<(Segment, u32)> = Vec::new();
    let mut twice: Vec<(Segment, u32)> = Vec::new();
    for s in 0..t.elements() {
        let sg = t.seg[s];
        let j = t.hseg_of[s];
        let (mut turned, mut same) = (Vec::new(), Vec::new());
        for &k in co.on(s) {
            if let Some(o) = t.surface_of[k as usize] {
                let other = t.seg[o as usize];
                if other.normal().dot(sg.normal()) < 0.0 {
                    turned.push(other.reversed());
                } else if (o as usize) > s {
                    same.push(other);
                }
            }
        }
        // The back of a plate's face is its other face's front, which the links serve.
        for piece in uncovered(&sg, &turned) {
            backs.push((piece.reversed(), j));
        }
        for other in same {
            if let Some(common) = common_stretch(&sg, &other) {
                twice.push((common, j));
            }
        }
    }
    (0..t.elements())
        .into_par_iter()
        .map(|i| {
            let si = t.seg[i];
            let own = t.hseg_of[i];
            let ff = |target: &Segment, j: u32| -> f64 {
                if j != u32::MAX && (j == own || t.passes(j as usize, [own, own])) {
                    return 0.0; // the element itself or what lies on it
                }
                let ends = [own, if j == u32::MAX { own } else { j }];
                match shaft::blockers(rays, &si, target, ends) {
                    Some(b) => crate::visibility::form_factor(&si, target, &b).unwrap_or(0.0),
                    None => 0.0,
                }
            };
            let mut fate = Fate::default();
            for &(seg, j, takes) in &occluders {
                fate.occluders += takes * ff(&seg, j);
            }
            for &(seg, j) in &backs {
                fate.backs += ff(&seg, j);
            }
            for side in &sides {
                fate.escaped += ff(side, u32::MAX);
            }
            for &(seg, j) in &twice {
                fate.twice += ff(&seg, j);
            }
            fate
        })
        .collect()
}

/// The parts of `s` that none of `covers` (segments on its line) covers, oriented like
/// `s`.
fn uncovered(s: &Segment, covers: &[Segment]) -> Vec<Segment> {
    if covers.is_empty() {
        return vec![*s];
    }
    let len = s.length();
    let d = (s.b - s.a) / len;
    let mut spans: Vec<(f64, f64)> = covers
        .iter()
        .map(|c| {
            let (p, q) = ((c.a - s.a).dot(d), (c.b - s.a).dot(d));
            (p.min(q), p.max(q))
        })
        .collect();
    spans.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out = Vec::new();
    let mut at = 0.0;
    for (p, q) in spans {
        if p > at {
            out.push((at, p.min(len)));
        }
        at = at.max(q);
        if at >= len {
            break;
        }
    }
    if at < len {
        out.push((at, len));
    }
    out.into_iter()
        .filter(|(p, q)| q > p)
        .map(|(p, q)| Segment::new(s.a + d * p, s.a + d * q))
        .collect()
}

/// The stretch `s` and `o` (on one line, facing the same way) share, oriented like `s`.
fn common_stretch(s: &Segment, o: &Segment) -> Option<Segment> {
    let len = s.length();
    let d = (s.b - s.a) / len;
    let (p, q) = ((o.a - s.a).dot(d), (o.b - s.a).dot(d));
    let (lo, hi) = (p.min(q).max(0.0), p.max(q).min(len));
    (hi > lo).then(|| Segment::new(s.a + d * lo, s.a + d * hi))
}

/// Rays per element.
pub(crate) const RAYS: usize = 32;

/// Where one element's leaving flux goes, from its rays: the fractions absorbed by
/// occluders, reaching the back of a surface (which takes it: surfaces are one-sided
/// and opaque), escaping, and received a second time (by surfaces lying on one another
/// facing the same way, S-OVERLAP, which the links count once each); and the variance
/// of the mean of the rays' net lost fraction, for the balance's allowance.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Fate {
    pub occluders: f64,
    pub backs: f64,
    pub escaped: f64,
    pub twice: f64,
    pub variance: f64,
}

/// Per element: its [`Fate`].
pub(crate) fn fates(t: &Tree, rays: &Rays, reach: f64) -> Vec<Fate> {
    (0..t.elements())
        .into_par_iter()
        .map(|s| {
            let sg = t.seg[s];
            let n = t.normal[s];
            let tan = (sg.b - sg.a) / sg.length();
            let mut fate = Fate::default();
            let mut lost_sq = 0.0;
            for i in 0..RAYS {
                let sin = 2.0 * (i as f64 + 0.5) / RAYS as f64 - 1.0;
                let cos = (1.0 - sin * sin).sqrt();
                let f = van_der_corput(i as u32);
                let a = sg.a + (sg.b - sg.a) * f;
                let dir: DVec2 = n * cos + tan * sin;
                let b = a + dir * reach;
                let w = follow(t, rays, a, b, dir, t.hseg_of[s]);
                fate.occluders += w.occ;
                fate.backs += w.back;
                fate.escaped += w.escaped;
                fate.twice += w.twice;
                let net = w.occ + w.back + w.escaped - w.twice;
                lost_sq += net * net;
            }
            let k = RAYS as f64;
            fate.occluders /= k;
            fate.backs /= k;
            fate.escaped /= k;
            fate.twice /= k;
            let mean = fate.occluders + fate.backs + fate.escaped - fate.twice;
            // The sample variance of the mean, and at least what one ray more or less
            // would change (all rays agreeing say little about a small feature).
            fate.variance = ((lost_sq / k - mean * mean).max(0.0) / (k - 1.0)).max(0.25 / (k * k));
            fate
        })
        .collect()
}

/// One ray from `a` toward `b` (direction `dir`), leaving the surface of hierarchy
/// segment `from`: the fractions of it that occluders absorb, that reach the back of a
/// surface, and that escape. A ray that meets a stack of segments lying on one
/// another (formats/scene.md §10) ends on the surface of the stack facing it, if any
/// (a plate shows the ray its face), and an occluder lying on a surface the ray meets
/// takes nothing (S-ONSURFACE).
fn follow(t: &Tree, rays: &Rays, a: DVec2, b: DVec2, dir: DVec2, from: u32) -> Way {
    let hits = rays.hits(a, b, from);
    let h = &rays.baked.hierarchy;
    let co = &t.coincide;
    let faces = |s: u32| t.normal[s as usize].dot(dir) < 0.0;
    let (mut left, mut occ) = (1.0, 0.0);
    for &(_, j) in &hits {
        if let Some(s) = t.surface_of[j as usize] {
            // The faces of the stack turned toward the ray: each receives it in the
            // links' account (S-OVERLAP), the one beyond the first counted twice.
            let turned = usize::from(faces(s))
                + co.on(s as usize)
                    .iter()
                    .filter(|&&k| {
                        t.surface_of[k as usize].is_some_and(faces)
                            && hits.iter().any(|&(_, x)| x == k)
                    })
                    .count();
            return match turned {
                0 => Way {
                    occ,
                    back: left,
                    ..Way::default()
                },
                n => Way {
                    occ,
                    twice: left * (n - 1) as f64,
                    ..Way::default()
                },
            };
        }
        if co.lies_on_surface[j as usize]
            && hits.iter().any(|&(_, x)| {
                t.surface_of[x as usize].is_some_and(|s| co.on(s as usize).contains(&j))
            })
        {
            continue;
        }
        let tr = h.segments[j as usize].t;
        occ += left * (1.0 - tr);
        left *= tr;
        if left == 0.0 {
            return Way {
                occ,
                ..Way::default()
            };
        }
    }
    Way {
        occ,
        escaped: left,
        ..Way::default()
    }
}

/// Where one ray went, as fractions of it.
#[derive(Default)]
struct Way {
    occ: f64,
    back: f64,
    escaped: f64,
    /// Received again by a second face of a stack facing the same way.
    twice: f64,
}

/// The base-2 radical inverse of `i`, in [0, 1).
fn van_der_corput(i: u32) -> f64 {
    (i.reverse_bits() as f64 + 0.5) / 4294967296.0
}
