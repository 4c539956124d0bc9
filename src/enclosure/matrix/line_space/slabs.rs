//! One ρ-slab: the pieces its lines cross, the integral of its width over its life,
//! and what that integral gives the facing pairs along its lines.
//!
//! A slab is the gap between two ends adjacent in the ρ-order. Its set of pieces
//! changes only when those two ends swap; the ends that bound it change when a
//! neighbour swaps, which only starts a new *period* of its width
//! `w(θ) = (q − p)·u(θ)`. The width's integral is summed period by period, and the
//! pieces' order along the lines is found once per life, on the line through the
//! middle of its widest period (the pieces never cross inside the slab, so any line
//! of its life gives the same order).

use super::super::pieces::OCCLUDER;
use super::content::Pieces;
use super::points::{Crossed, Geometry, ALONE};
use crate::geometry::{perp, DVec2};
use crate::visibility::kinetic::{key_integral, KeyDir, LocalFrame};

/// One slab between the ends at positions k and k + 1.
#[derive(Clone, Debug, Default)]
pub(super) struct Slab {
    /// The pieces its lines cross (ordered along the lines as of the last flush).
    pub(super) content: Pieces,
    /// Start of the current period (its κ, and `u` in the stretch's frame).
    since: KeyDir,
    /// `∫ w dθ` over the life so far.
    w: f64,
    /// The widest period so far: its integral, middle direction (`u(a) + u(b)` in the
    /// stretch's frame, a multiple of `u` at its middle, which orders the pieces as
    /// well) and bounding ends.
    best_w: f64,
    best_u: DVec2,
    best_lo: u32,
    best_hi: u32,
    /// What is known of the current life giving nothing ([`Verdict`]); 0: nothing.
    pub(super) dead: Verdict,
}

/// Why a slab's life gives nothing, in a form the next life can check without
/// ordering its pieces: 0, not known; [`FEW_SURFACES`], it crosses fewer than two
/// surfaces; `w + 2`, it crosses two surfaces, all alone, with the opaque occluder w,
/// alone, strictly between them along its lines.
///
/// A swap of two ends p and q keeps, in the slab between them, every piece that ends at
/// neither, in the same order along the lines (pieces do not cross inside a slab). So
/// when neither p nor q is an end of a surface and w does not end at either, the new
/// life crosses the same surfaces with w still between them, and gives nothing too:
/// the flush is skipped, with the same sums (docs/design.md §5.3).
pub(super) type Verdict = u32;

/// [`Verdict`]: fewer than two surfaces.
pub(super) const FEW_SURFACES: Verdict = 1;

/// The verdict of the life after a swap of `p` and `q`, from that of the life before.
#[inline]
pub(super) fn carry(g: &Geometry, dead: Verdict, p: u32, q: u32) -> Verdict {
    if dead == 0 || g.surface_end[p as usize] || g.surface_end[q as usize] {
        return 0;
    }
    if dead == FEW_SURFACES {
        return dead;
    }
    let e = g.ends[(dead - 2) as usize];
    if e.contains(&p) || e.contains(&q) {
        0
    } else {
        dead
    }
}

impl Slab {
    /// A new life starting at `theta`.
    pub(super) fn start(&mut self, theta: KeyDir) {
        self.since = theta;
        self.w = 0.0;
        self.best_w = 0.0;
    }

    /// End the current period at `theta`, bounded by points `lo` and `hi`, `d` their
    /// difference `hi − lo` in the stretch's frame.
    ///
    /// The width `d·u(θ)` integrates in closed form from the two κ (the form-factor
    /// sweep's [`key_integral`]: one division, no root, nothing cancels but the κ's
    /// difference), relative accuracy a few ulps; an error in a κ moves a swap, which
    /// a width continuous through its swaps does not feel to first order.
    #[inline]
    pub(super) fn close_period(&mut self, theta: KeyDir, d: DVec2, lo: u32, hi: u32) {
        if theta.tau > self.since.tau {
            let x = key_integral(d, &self.since, &theta);
            self.w += x;
            if x > self.best_w {
                self.best_w = x;
                self.best_u = self.since.e + theta.e;
                self.best_lo = lo;
                self.best_hi = hi;
            }
        }
        self.since = theta;
    }
}

/// A piece on the line of a flush: its position along the line, then the rank that
/// orders coincident pieces, then its number.
#[derive(Clone, Copy, Debug)]
struct Crossing {
    pos: f64,
    rank: u8,
    id: u32,
    faces_up: bool,
}

/// Reused buffer of the flushes.
#[derive(Default)]
pub(super) struct FlushScratch {
    line: Vec<Crossing>,
    stacks: Vec<(usize, usize)>,
    surfaces: Vec<f64>,
}

/// The line of a flush: direction `vv` (normal `uu`) through the point `lo + half` (the
/// middle of the slab's two ends, `half` half their difference).
#[derive(Clone, Copy)]
struct Line {
    uu: DVec2,
    vv: DVec2,
    lo: DVec2,
    half: DVec2,
}

/// Where `line` meets piece `x`, along it from its middle point. The piece crosses
/// every line of the slab, so `du` is not 0 there (the guard only keeps rounding from
/// dividing by it).
///
/// Taken from the piece's end nearer that point, as differences of nearby points: two
/// pieces meeting at an end of the slab (a sliver next to its neighbour, at any
/// coordinates) are then told apart by their slopes, with nothing rounded at the
/// coordinates' scale.
#[inline]
fn meet(x: &Crossed, line: &Line) -> f64 {
    let ra = (x.a - line.lo) - line.half;
    let rb = (x.b - line.lo) - line.half;
    let r = if ra.length_squared() <= rb.length_squared() {
        ra
    } else {
        rb
    };
    let du = x.d.dot(line.uu);
    if du != 0.0 {
        r.dot(line.vv) - r.dot(line.uu) / du * x.d.dot(line.vv)
    } else {
        0.0
    }
}

/// Whether the slab gives nothing (and its [`Verdict`]), told without ordering it: along its line an opaque
/// occluder alone on its line lies strictly between every two consecutive surfaces
/// (all alone, at distinct places), or it crosses fewer than two surfaces. Then every
/// pair [`give_to_pairs`] would look at is blocked: the sorted line has that occluder
/// between them, a stack of its own that blocks. Most slabs of an enclosure full of
/// opaque occluders are such, and this costs the surfaces' places and those of the
/// occluders up to the last gap closed.
fn gives_nothing(
    g: &Geometry,
    content: &[u32],
    line: &Line,
    surfaces: &mut Vec<f64>,
) -> Option<Verdict> {
    surfaces.clear();
    for &c in content {
        let x = &g.crossed[c as usize];
        if x.owner != OCCLUDER {
            if x.class != ALONE {
                return None;
            }
            surfaces.push(meet(x, line));
        }
    }
    let m = surfaces.len();
    if m < 2 {
        return Some(FEW_SURFACES);
    }
    if m > 64 {
        return None;
    }
    surfaces.sort_unstable_by(f64::total_cmp);
    // Gap i lies between surfaces i and i + 1; a gap of zero width is never closed.
    let all: u64 = (1u64 << (m - 1)) - 1;
    let mut closed = 0u64;
    for &c in content {
        let x = &g.crossed[c as usize];
        if x.owner != OCCLUDER || x.t > 0.0 || x.class != ALONE {
            continue;
        }
        let p = meet(x, line);
        if !(p > surfaces[0] && p < surfaces[m - 1]) {
            continue;
        }
        let i = surfaces[1..].partition_point(|&s| s <= p);
        if surfaces[i] < p && p < surfaces[i + 1] {
            closed |= 1 << i;
            if closed == all {
                // One gap: its witness is what the next life checks.
                return Some(if m == 2 { c + 2 } else { 0 });
            }
        }
    }
    None
}

/// Give the slab's life to its facing pairs: `sums[pair] += V · ∫ w dθ`, with V the
/// product of the transmittances of the occluders between. `pair` indexes the upper
/// triangle (see [`pair_index`]). Returns the life's [`Verdict`].
pub(super) fn flush(
    g: &Geometry,
    frame: &LocalFrame,
    slab: &mut Slab,
    sc: &mut FlushScratch,
    sums: &mut [f64],
) -> Verdict {
    if slab.content.len() < 2 {
        return FEW_SURFACES;
    }
    if slab.best_w <= 0.0 {
        return 0;
    }
    let uu = frame.global(slab.best_u);
    let vv = perp(uu);
    let lo = g.points[slab.best_lo as usize];
    let line = Line {
        uu,
        vv,
        lo,
        half: 0.5 * (g.points[slab.best_hi as usize] - lo),
    };
    if let Some(verdict) = gives_nothing(g, slab.content.as_slice(), &line, &mut sc.surfaces) {
        return verdict;
    }
    sc.line.clear();
    let mut classes = false;
    let mut surfaces = 0;
    for &c in slab.content.as_slice() {
        let x = &g.crossed[c as usize];
        let pos = meet(x, &line);
        let faces_up = perp(x.d).dot(vv) > 0.0;
        // From each side the face turned to it comes first: down-facing surfaces, then
        // occluders, then up-facing surfaces (docs/design.md §5.3, zero thickness).
        let rank = if x.owner == OCCLUDER {
            1
        } else if faces_up {
            2
        } else {
            0
        };
        surfaces += (x.owner != OCCLUDER) as usize;
        classes |= x.class != ALONE;
        sc.line.push(Crossing {
            pos,
            rank,
            id: c,
            faces_up,
        });
    }
    if surfaces < 2 {
        return FEW_SURFACES;
    }
    if classes {
        // Pieces lying on one another meet the line at one point: give them one
        // position (the smallest piece's), so that the rank alone orders them.
        for i in 0..sc.line.len() {
            let ci = g.class[sc.line[i].id as usize];
            if ci == ALONE {
                continue;
            }
            let lead = sc
                .line
                .iter()
                .filter(|x| g.class[x.id as usize] == ci)
                .min_by_key(|x| x.id)
                .map(|x| x.pos);
            if let Some(p) = lead {
                sc.line[i].pos = p;
            }
        }
    }
    // Stable and adaptive: the stored order is that of the last life, mostly sorted.
    sc.line.sort_by(|x, y| {
        x.pos
            .total_cmp(&y.pos)
            .then(x.rank.cmp(&y.rank))
            .then(x.id.cmp(&y.id))
    });
    for (slot, x) in slab.content.as_mut_slice().iter_mut().zip(&sc.line) {
        *slot = x.id;
    }
    give_to_pairs(g, &sc.line, &mut sc.stacks, slab.w, sums);
    0
}

/// `sums[pair] += V · w` for every facing pair along `line` (sorted along it).
///
/// Pieces lying on one another (one coincidence class, consecutive in `line`) meet the
/// line at one point and act as one stack (formats/scene.md §10): its members never
/// see or block each other, every up-facing surface in it looks forward and every
/// down-facing one in the stack it reaches receives, and a stack blocks what lies
/// beyond when it holds a surface or an opaque occluder (its occluders' transmittances
/// multiply otherwise).
fn give_to_pairs(
    g: &Geometry,
    line: &[Crossing],
    stacks: &mut Vec<(usize, usize)>,
    w: f64,
    sums: &mut [f64],
) {
    let k = g.k;
    // The stacks: ranges of `line` (a piece alone is a stack of one).
    stacks.clear();
    let mut i = 0;
    while i < line.len() {
        let c = g.class[line[i].id as usize];
        let mut j = i + 1;
        if c != ALONE {
            while j < line.len() && g.class[line[j].id as usize] == c {
                j += 1;
            }
        }
        stacks.push((i, j));
        i = j;
    }
    for (si, &(a, b)) in stacks.iter().enumerate() {
        for x in &line[a..b] {
            let px = &g.crossed[x.id as usize];
            if px.owner == OCCLUDER || !x.faces_up {
                continue;
            }
            let mut vis = 1.0;
            for &(c, d) in &stacks[si + 1..] {
                let mut blocks = false;
                let mut t = 1.0;
                for y in &line[c..d] {
                    let py = &g.crossed[y.id as usize];
                    if py.owner != OCCLUDER {
                        blocks = true;
                        if !y.faces_up && py.owner != px.owner {
                            let (i, j) = (px.owner.min(py.owner), px.owner.max(py.owner));
                            sums[pair_index(k, i as usize, j as usize)] += vis * w;
                        }
                    } else if py.t <= 0.0 {
                        blocks = true;
                    } else {
                        t *= py.t;
                    }
                }
                if blocks {
                    break;
                }
                vis *= t;
            }
        }
    }
}

/// Index of the pair (i, j), i < j, in the upper triangle of a K × K matrix by rows.
#[inline]
pub(super) fn pair_index(k: usize, i: usize, j: usize) -> usize {
    i * (2 * k - i - 1) / 2 + (j - i - 1)
}
