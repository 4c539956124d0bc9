//! The visible sweep: `∫ m(θ) dθ` exactly, paying for what can be seen (docs/design.md §2.3).
//!
//! The plain kinetic sweep (`kinetic`) keeps every piece end in one ρ-order and follows
//! every adjacent swap. A swap at a ρ strictly inside an opaque piece cannot change
//! `m(θ)`, and in a long thin beam almost every swap is such a one (a line through two
//! ends that crosses hundreds of occluders is blocked whatever their order). This sweep
//! takes ends strictly inside an opaque piece out of the list (`burial`) and follows
//! only the swaps of the ends left, plus the few events where a hidden end comes out.
//!
//! Where little is hidden the bookkeeping costs more than the swaps it saves (band
//! clouds: about a third of the swaps are free and the burial sweep was 15–20% slower),
//! so only long thin beams use it ([`LONG_BEAM`]); other requests take the plain sweep
//! on every stretch, as before. A stretch whose burial breaks an invariant (it should
//! not; rounding at exact ties is the imaginable cause) is integrated again plainly, so
//! the answer never rests on a broken state.

use super::burial::{obj, Burial, Kind, St, VisibleStats, ADJ, EXIT, NIL};
use super::kinetic::{range_over, KineticStats, RECOMPUTE_EVERY};
use super::local_frame::{key_integral, KeyDir, LocalFrame};
use super::pieces::RequestPieces;
use crate::geometry::{u, v, DVec2};
use std::collections::BinaryHeap;
use std::f64::consts::PI;

/// Stretches each beam panel is cut into (as the plain sweep).
const STRETCHES: usize = 16;

/// The beam's aspect (its longer segment over the distance between the segments'
/// midpoints) from which the burial sweep is used. Measured (docs/design.md §2.3): band clouds
/// (aspect 0.7) hide about 2/3 of the swaps and burial was 15-20% slower there; the
/// long strip (aspect 1000) hides 97% of them. The share of ends hidden at a stretch's
/// start does not tell the two apart (band: 0.56-0.70; strip: mostly 0.05-0.4, since
/// the swaps crowd where lines run along the strip), so the choice is the beam's shape.
pub(super) const LONG_BEAM: f64 = 8.0;

/// Events of one stretch beyond which the burial is not trusted (a bound far above
/// what the plain sweep would do: every pair of ends swaps at most once per stretch).
fn event_budget(n: usize) -> usize {
    4 * n * n + 1_000_000
}

/// A float ordered totally, for the heap of open pieces.
#[derive(Clone, Copy, PartialEq)]
struct TotalOrderF64(f64);
impl Eq for TotalOrderF64 {}
impl PartialOrd for TotalOrderF64 {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for TotalOrderF64 {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

impl Burial {
    /// Move the ends into the local frame of [a, b) (`local_frame`), sort them at `a`,
    /// bury those strictly inside an opaque piece and schedule the first events;
    /// returns the number buried.
    fn start(&mut self, a: f64, b: f64) -> usize {
        let n = self.pts.len();
        let frame = LocalFrame::at(a);
        self.frame = frame;
        let key: Vec<(f64, f64)> = self
            .pts
            .iter()
            .map(|p| {
                let q = frame.local(*p);
                (q.x, q.y)
            })
            .collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        // By ρ at a, ties by how fast ρ grows there (the plain sweep's order).
        order.sort_unstable_by(|&i, &j| {
            let (x, y) = (key[i as usize], key[j as usize]);
            let (pi, pj) = (self.pts[i as usize], self.pts[j as usize]);
            x.0.total_cmp(&y.0)
                .then(x.1.total_cmp(&y.1))
                .then(pi.x.total_cmp(&pj.x))
                .then(pi.y.total_cmp(&pj.y))
                .then(obj(i).cmp(&obj(j)))
        });
        self.lower = vec![false; n];
        let mut seen = vec![false; n / 2];
        for &e in &order {
            let o = obj(e) as usize;
            self.lower[e as usize] = !seen[o];
            seen[o] = true;
        }
        self.own = (0..n as u32).map(|e| self.own_of(e)).collect();
        self.head = n as u32;
        self.tail = n as u32 + 1;
        let m = n + 2;
        self.prev = vec![NIL; m];
        self.next = vec![NIL; m];
        self.st = vec![St::default(); m];
        self.live = vec![true; m];
        self.host = vec![NIL; m];
        self.burier = vec![NIL; m];
        self.astamp = vec![0; m];
        self.cstamp = vec![0; m];
        self.heap.reset(m);
        self.now = 0.0;
        self.end = (b - a).tan();
        self.at = KeyDir::new(0.0);
        self.broken = false;
        let bury = self.initial_burials(&order, &key);
        for &(e, c) in &bury {
            self.live[e as usize] = false;
            self.burier[e as usize] = c;
        }
        for &(e, c) in &bury {
            self.host[e as usize] = self.outward(e, c);
        }
        self.agg = self.own.clone();
        for &(e, _) in &bury {
            let d = self.own[e as usize];
            let mut z = self.host[e as usize];
            let mut steps = 0;
            loop {
                self.agg[z as usize] = self.agg[z as usize].add(d);
                if self.live[z as usize] {
                    break;
                }
                z = self.host[z as usize];
                steps += 1;
                if steps > n {
                    self.broken = true;
                    return bury.len();
                }
            }
        }
        let mut last = self.head;
        for &e in &order {
            if self.live[e as usize] {
                self.next[last as usize] = e;
                self.prev[e as usize] = last;
                last = e;
            }
        }
        self.next[last as usize] = self.tail;
        self.prev[self.tail as usize] = last;
        self.recompute();
        let mut z = self.next[self.head as usize];
        while z != self.tail {
            self.schedule_adj(z);
            z = self.next[z as usize];
        }
        for &(e, _) in &bury {
            self.schedule_cert(e);
        }
        bury.len()
    }

    /// The ends strictly inside an opaque piece at the start (S1's and S2's excepted),
    /// each with its burier: of the pieces open there, the one reaching farthest.
    fn initial_burials(&self, order: &[u32], key: &[(f64, f64)]) -> Vec<(u32, u32)> {
        let mut open: BinaryHeap<(TotalOrderF64, u32)> = BinaryHeap::new();
        let mut closed = vec![false; self.pts.len() / 2];
        let mut bury: Vec<(u32, u32)> = Vec::new();
        for &e in order {
            let o = obj(e);
            let k = self.kind[o as usize];
            let r = key[e as usize].0;
            if !self.lower[e as usize] {
                closed[o as usize] = true;
            }
            if !matches!(k, Kind::S1 | Kind::S2) {
                while let Some(&(_, c)) = open.peek() {
                    if closed[c as usize] {
                        open.pop();
                    } else {
                        break;
                    }
                }
                if let Some(&(TotalOrderF64(hi), c)) = open.peek() {
                    let (lo, _) = self.ends_of(c);
                    if key[lo as usize].0 < r && r < hi && self.may_bury(e, c) {
                        bury.push((e, c));
                    }
                }
            }
            if self.lower[e as usize] && k == Kind::Opaque {
                open.push((TotalOrderF64(key[(e ^ 1) as usize].0), o));
            }
        }
        bury
    }

    /// `∫_a^b m dθ` after [`Burial::start`], or `None` if an invariant broke.
    fn sweep(&mut self, stats: &mut VisibleStats) -> Option<f64> {
        let budget = event_budget(self.pts.len());
        let recompute_every = RECOMPUTE_EVERY.max(self.pts.len() as u32);
        let mut total = 0.0;
        let mut since = 0u32;
        let mut events = 0usize;
        while let Some(ev) = self.pop_event() {
            let x = ev.id as usize;
            let valid = if ev.kind == ADJ {
                self.live[x] && ev.stamp == self.astamp[x]
            } else {
                !self.live[x] && ev.stamp == self.cstamp[x]
            };
            if !valid {
                continue;
            }
            let next = KeyDir::new(ev.theta);
            total += key_integral(self.frame.local(self.ab), &self.at, &next);
            self.at = next;
            self.now = ev.theta;
            match ev.kind {
                ADJ => self.swap(ev.id, stats),
                EXIT => self.on_exit(ev.id, ev.aux, stats),
                _ => self.on_flip(ev.id, stats),
            }
            events += 1;
            since += 1;
            if self.broken || events > budget {
                return None;
            }
            // Summed afresh after as many events as there are ends (at least
            // RECOMPUTE_EVERY): O(1) an event, where every 512 was 9% of the strip's.
            if since >= recompute_every {
                self.recompute();
                since = 0;
            }
        }
        Some(total + key_integral(self.frame.local(self.ab), &self.at, &KeyDir::new(self.end)))
    }
}

impl RequestPieces {
    /// `∫ m(θ) dθ` over [0, π] for all pieces, exactly: the same integral as
    /// [`RequestPieces::integrate_kinetic`]`(None, &[])`, each stretch by the burial
    /// sweep where enough is hidden at its start and by the plain sweep elsewhere.
    pub(crate) fn integrate_visible(&self) -> (f64, VisibleStats) {
        // Burial on every stretch of a long thin beam, none elsewhere.
        let share = if self.is_long_beam() {
            0.0
        } else {
            f64::INFINITY
        };
        self.integrate_visible_with(share)
    }

    /// Is the beam long and thin enough ([`LONG_BEAM`]) for the exact path to bury
    /// hidden ends? (The target query's cost model prices the exact path by it.)
    pub(crate) fn is_long_beam(&self) -> bool {
        let p = &self.points;
        let len = (p[1] - p[0]).length().max((p[3] - p[2]).length());
        let sep = (0.5 * (p[0] + p[1]) - 0.5 * (p[2] + p[3])).length();
        len > LONG_BEAM * sep
    }

    /// [`RequestPieces::integrate_visible`] with burial on the stretches where at least
    /// `share` of the ends are hidden at the start (0: every stretch, as the tests use
    /// it; above 1: none, the plain sweep).
    pub(super) fn integrate_visible_with(&self, share: f64) -> (f64, VisibleStats) {
        let mut stats = VisibleStats::default();
        let beam: [DVec2; 4] = [
            self.points[0],
            self.points[1],
            self.points[2],
            self.points[3],
        ];
        let mut sw = Burial::default();
        let mut ids: Vec<u32> = Vec::new();
        let mut total = 0.0;
        for (pa, pb) in self.beam_panels() {
            let mut edges = vec![pa, pb];
            if 0.5 * PI > pa && 0.5 * PI < pb {
                edges.push(0.5 * PI);
            }
            for k in 1..STRETCHES {
                edges.push(pa + (pb - pa) * k as f64 / STRETCHES as f64);
            }
            edges.sort_by(|x, y| x.total_cmp(y));
            for w in edges.windows(2) {
                let (a, b) = (w[0], w[1]);
                if !(b > a) {
                    continue;
                }
                self.fill_stretch(&mut sw, &mut ids, &beam, a, b);
                total += self.integrate_stretch_visible(&mut sw, &ids, (a, b), share, &mut stats);
            }
        }
        (total, stats)
    }

    /// The ends of S1', S2' and of the pieces whose ρ-range over [a, b] can meet the
    /// beam's widest extent there (the plain sweep's culling), into `sw`; their
    /// indices into `ids`.
    fn fill_stretch(&self, sw: &mut Burial, ids: &mut Vec<u32>, beam: &[DVec2; 4], a: f64, b: f64) {
        let (ua, ub, va, vb) = (u(a), u(b), v(a), v(b));
        let r = |q: DVec2| range_over(q, ua, ub, va, vb);
        let (r0, r1, r2, r3) = (r(beam[0]), r(beam[1]), r(beam[2]), r(beam[3]));
        let outer_lo = r0.0.min(r1.0).max(r2.0.min(r3.0));
        let outer_hi = r0.1.max(r1.1).min(r2.1.max(r3.1));
        sw.pts.clear();
        sw.kind.clear();
        ids.clear();
        sw.pts.extend_from_slice(beam);
        sw.kind.push(Kind::S1);
        sw.kind.push(Kind::S2);
        for (i, pc) in self.pieces.iter().enumerate() {
            let (p, q) = (self.points[pc.start as usize], self.points[pc.end as usize]);
            let (x, y) = (r(p), r(q));
            if x.0.min(y.0) <= outer_hi && x.1.max(y.1) >= outer_lo {
                sw.pts.push(p);
                sw.pts.push(q);
                sw.kind.push(if pc.density == f64::INFINITY {
                    Kind::Opaque
                } else {
                    Kind::Density(pc.density)
                });
                ids.push(i as u32);
            }
        }
    }

    /// One stretch: burial where enough is hidden, else (or if the burial broke) plain.
    fn integrate_stretch_visible(
        &self,
        sw: &mut Burial,
        ids: &[u32],
        (a, b): (f64, f64),
        share: f64,
        stats: &mut VisibleStats,
    ) -> f64 {
        stats.panels += 1;
        let n = sw.pts.len();
        stats.ends += n;
        let plain = |stats: &mut VisibleStats| {
            let mut ks = KineticStats::default();
            let v = self.kinetic_stretch(ids, a, b, &mut ks);
            stats.plain_stretches += 1;
            stats.plain_swaps += ks.swaps;
            stats.free_swaps += ks.free_swaps;
            stats.plain_resums += ks.resums;
            v
        };
        if share > 1.0 {
            return plain(stats);
        }
        let buried = sw.start(a, b);
        if sw.broken || (buried as f64) < share * n as f64 {
            return plain(stats);
        }
        let mut local = VisibleStats {
            buried,
            ..VisibleStats::default()
        };
        match sw.sweep(&mut local) {
            Some(v) => {
                stats.swaps += local.swaps;
                stats.free_swaps += local.free_swaps;
                stats.buried += local.buried;
                stats.emerged += local.emerged;
                stats.reburied += local.reburied;
                stats.flips += local.flips;
                v
            }
            None => {
                stats.fallbacks += 1;
                plain(stats)
            }
        }
    }
}
