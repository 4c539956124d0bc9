//! The line-space sweep at one direction θ: the lines `L(ρ, θ)` swept in ρ, with the
//! pieces they cut kept sorted along the line, give for every pair of surfaces that
//! see each other the sinusoid of the measure of the lines between them.

use super::pieces::{Piece, OCCLUDER};
use crate::geometry::{perp, u, v, DVec2};

/// Swaps per endpoint of the last insertion sort past which a full sort is cheaper.
const SHIFTS_PER_ENDPOINT: usize = 4;

/// Per-piece data at one direction, filled when the piece enters the sweep.
#[derive(Clone, Copy, Debug, Default)]
struct ActivePiece {
    /// The piece, its surface (or `OCCLUDER`) and transmittance, copied here so that the
    /// sweep reads only the small active list, not the scattered pieces.
    id: u32,
    owner: u32,
    t: f64,
    rho_lo: f64,
    /// Position along the line at ρ: `position_lo + slope · (ρ − rho_lo)`.
    position_lo: f64,
    slope: f64,
    /// The front faces +v (towards larger positions along the line).
    faces_up: bool,
    /// Pieces lying on one another share it (`Piece::stack`); they are kept together.
    stack: u32,
}

impl ActivePiece {
    #[inline]
    fn position_at(&self, rho: f64) -> f64 {
        self.position_lo + self.slope * (rho - self.rho_lo)
    }
}

/// One endpoint of a piece in the ρ-order.
#[derive(Clone, Copy, Debug)]
struct Endpoint {
    /// The endpoint itself: the update pass then reads memory in order.
    point: DVec2,
    /// The piece's other endpoint (read when the piece enters, without a cache miss).
    other: DVec2,
    rho: f64,
    /// `2 · piece + (0 for a, 1 for b)`.
    code: u32,
    /// The piece starts here (its lower-ρ end); ends sort first at equal ρ.
    start: bool,
}

impl Endpoint {
    /// The order of [`Endpoint::before`] as one integer: ρ's bits made monotone, then start,
    /// then code.
    #[inline]
    fn key(&self) -> u128 {
        let b = self.rho.to_bits();
        let m = if b >> 63 == 1 { !b } else { b | (1 << 63) };
        ((m as u128) << 33) | ((self.start as u128) << 32) | self.code as u128
    }

    #[inline]
    fn before(&self, o: &Endpoint) -> bool {
        match self.rho.total_cmp(&o.rho) {
            std::cmp::Ordering::Less => true,
            std::cmp::Ordering::Greater => false,
            std::cmp::Ordering::Equal => (self.start, self.code) < (o.start, o.code),
        }
    }
}

/// The pieces of a scene and the sweep over them.
pub(super) struct Sweeper<'a> {
    pub(super) pieces: &'a [Piece],
    /// Number of surfaces K.
    pub(super) k: usize,
    /// Positions along a line closer than this count as equal (shared endpoints,
    /// T-junctions); the order is then the one just after, by slope.
    pub(super) tol: f64,
    /// The largest coordinate magnitude of the pieces: their projections round at
    /// `ε reach` (`integrate::rounding`).
    pub(super) reach: f64,
}

/// Reused buffers of one worker. `events` keeps the ρ-order of the previous direction:
/// consecutive directions of a chunk differ by few swaps, so an insertion sort from it
/// costs little more than a pass.
pub(super) struct Scratch {
    events: Vec<Endpoint>,
    /// ρ of every endpoint by code, to tell starts from ends.
    rho: Vec<f64>,
    /// Swaps of the last insertion sort.
    last_shifts: usize,
    /// Sort keys of the full sort.
    keys: Vec<u128>,
    active: Vec<ActivePiece>,
    dense: Vec<DVec2>,
    /// `mark[key] == stamp`: the pair is already in `touched` for this sweep.
    mark: Vec<u32>,
    stamp: u32,
    touched: Vec<u32>,
}

/// `(pair key i*K + j with i < j, (A, B))`, sorted by key.
pub(super) type Sinusoids = Vec<(u32, DVec2)>;

impl Sweeper<'_> {
    pub(super) fn scratch(&self) -> Scratch {
        Scratch {
            events: Vec::with_capacity(2 * self.pieces.len()),
            rho: vec![0.0; 2 * self.pieces.len()],
            last_shifts: 0,
            keys: Vec::new(),
            active: Vec::new(),
            dense: vec![DVec2::ZERO; self.k * self.k],
            mark: vec![u32::MAX; self.k * self.k],
            stamp: 0,
            touched: Vec::new(),
        }
    }

    /// The ρ-order of every endpoint at θ, from the order left by the last call.
    fn order_events(&self, uu: DVec2, sc: &mut Scratch) {
        let fresh = sc.events.len() != 2 * self.pieces.len();
        if fresh {
            sc.events.clear();
            for (i, p) in self.pieces.iter().enumerate() {
                for (c, pt, q) in [(2 * i as u32, p.a, p.b), (2 * i as u32 + 1, p.b, p.a)] {
                    sc.events.push(Endpoint {
                        point: pt,
                        other: q,
                        rho: 0.0,
                        code: c,
                        start: false,
                    });
                }
            }
        }
        for e in sc.events.iter_mut() {
            e.rho = e.point.dot(uu);
            sc.rho[e.code as usize] = e.rho;
        }
        // A piece parallel to the lines (equal ρ at both ends) has two ends and no
        // start: it meets a null set of lines and never enters.
        for e in sc.events.iter_mut() {
            e.start = e.rho < sc.rho[(e.code ^ 1) as usize];
        }
        let ev = &mut sc.events;
        // Insertion sort pays per swap since the last direction; past a few swaps per
        // element a full sort is cheaper, so the last count picks the method.
        let budget = SHIFTS_PER_ENDPOINT * ev.len();
        if fresh || sc.last_shifts > budget {
            // Sorting bare 16-byte keys and rebuilding the events moves far less
            // memory than sorting the 48-byte events themselves.
            sc.keys.clear();
            sc.keys.extend(ev.iter().map(Endpoint::key));
            sc.keys.sort_unstable();
            for (slot, &key) in ev.iter_mut().zip(&sc.keys) {
                let code = key as u32;
                let p = &self.pieces[(code >> 1) as usize];
                let (a, b) = if code & 1 == 0 {
                    (p.a, p.b)
                } else {
                    (p.b, p.a)
                };
                *slot = Endpoint {
                    point: a,
                    other: b,
                    rho: sc.rho[code as usize],
                    code,
                    start: (key >> 32) & 1 == 1,
                };
            }
            sc.last_shifts = 0;
            return;
        }
        let mut shifts = 0;
        for i in 1..ev.len() {
            let x = ev[i];
            let mut j = i;
            while j > 0 && x.before(&ev[j - 1]) {
                ev[j] = ev[j - 1];
                j -= 1;
            }
            shifts += i - j;
            ev[j] = x;
        }
        sc.last_shifts = shifts;
    }

    /// The sinusoid `(A, B)` of `m_ij` at θ for every pair that sees each other there.
    pub(super) fn sweep(&self, theta: f64, sc: &mut Scratch, out: &mut Sinusoids) {
        let (uu, vv) = (u(theta), v(theta));
        self.order_events(uu, sc);
        sc.active.clear();
        sc.touched.clear();
        sc.stamp = sc.stamp.wrapping_add(1);
        let mut prev: Option<DVec2> = None;
        let mut e = 0;
        let n = sc.events.len();
        while e < n {
            let rho = sc.events[e].rho;
            let point = sc.events[e].point;
            if let Some(pp) = prev {
                if sc.active.len() >= 2 {
                    self.emit(sc, point - pp);
                }
            }
            while e < n && sc.events[e].rho == rho {
                let Endpoint {
                    code,
                    start,
                    point: lo,
                    other: hi,
                    ..
                } = sc.events[e];
                let id = code >> 1;
                if !start {
                    if let Some(pos) = sc.active.iter().position(|x| x.id == id) {
                        sc.active.remove(pos);
                    }
                } else {
                    let d = if code & 1 == 0 { hi - lo } else { lo - hi };
                    let (s_lo, s_hi) = (lo.dot(vv), hi.dot(vv));
                    let piece = &self.pieces[id as usize];
                    let q = ActivePiece {
                        id,
                        owner: piece.owner,
                        t: piece.t,
                        rho_lo: rho,
                        position_lo: s_lo,
                        slope: (s_hi - s_lo) / (hi.dot(uu) - rho),
                        faces_up: perp(d).dot(vv) > 0.0,
                        stack: piece.stack,
                    };
                    let tol = self.tol;
                    let pos = sc.active.partition_point(|a| {
                        let sx = a.position_at(rho);
                        if (sx - s_lo).abs() > tol {
                            sx < s_lo
                        } else {
                            // Members of one stack have the same ends, so the
                            // same slope: they stay together, by id.
                            a.slope < q.slope
                                || (a.slope == q.slope && (a.stack, a.id) < (q.stack, id))
                        }
                    });
                    sc.active.insert(pos, q);
                }
                e += 1;
            }
            prev = Some(point);
        }
        out.clear();
        sc.touched.sort_unstable();
        out.extend(sc.touched.iter().map(|&kk| (kk, sc.dense[kk as usize])));
    }

    /// Add `V · dp` for every pair that sees each other across the current ρ-interval.
    ///
    /// A stack of pieces lying on one another is met as one point of the line: its own
    /// members never block or see each other (a plate's two faces), every surface of a
    /// stack that faces the light receives it whatever else lies on that stack (an
    /// occluder lying on a surface does not hide it), and the stack blocks what lies
    /// beyond if it holds a surface or an opaque occluder (formats/scene.md, S-COINCIDE).
    fn emit(&self, sc: &mut Scratch, dp: DVec2) {
        let k = self.k as u32;
        let act = &sc.active;
        for (idx, px) in act.iter().enumerate() {
            if px.owner == OCCLUDER || !px.faces_up {
                continue;
            }
            let mut j = idx + 1;
            while j < act.len() && act[j].stack == px.stack {
                j += 1;
            }
            let mut vis = 1.0;
            while j < act.len() {
                let stack = act[j].stack;
                let (mut opaque, mut t) = (false, 1.0);
                while j < act.len() && act[j].stack == stack {
                    let py = &act[j];
                    j += 1;
                    if py.owner == OCCLUDER {
                        t *= py.t;
                        continue;
                    }
                    opaque = true;
                    // Two members of one union (`groups::Accumulated`) see each other
                    // under the key (i, i); one segment's pieces never do.
                    if py.faces_up {
                        continue;
                    }
                    let (a, b) = if px.owner < py.owner {
                        (px.owner, py.owner)
                    } else {
                        (py.owner, px.owner)
                    };
                    let key = (a * k + b) as usize;
                    if sc.mark[key] != sc.stamp {
                        sc.mark[key] = sc.stamp;
                        sc.dense[key] = DVec2::ZERO;
                        sc.touched.push(key as u32);
                    }
                    sc.dense[key] += dp * vis;
                }
                if opaque || t <= 0.0 {
                    break;
                }
                vis *= t;
            }
        }
    }
}
