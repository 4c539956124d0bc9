//! The visible sweep of one stretch: `∫_a^b m(θ) dθ` exactly, paying for what can be
//! seen (docs/design.md §2.3).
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
//! on every stretch. A stretch whose burial breaks an invariant (it should not;
//! rounding at exact ties is the imaginable cause) is integrated again plainly by the
//! caller, so the answer never rests on a broken state.
//!
//! Where is what: `state` (the live list, the hidden ends, their hosts and
//! certificates), `events` (what each event does), `queue` (the pending events, one a
//! slot).

mod events;
mod queue;
mod state;

use crate::geometry::DVec2;
use crate::visibility::coverage::{Coverage, EndOwner};
use crate::visibility::kinetic::{key_integral, KeyDir, LocalFrame, SweepStats, RECOMPUTE_EVERY};
use state::{owner_of, BurialEventKind, NIL};
use std::collections::BinaryHeap;

pub(in crate::visibility) use state::Burial;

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
                .then(owner_of(i).cmp(&owner_of(j)))
        });
        self.lower = vec![false; n];
        let mut seen = vec![false; n / 2];
        for &e in &order {
            let o = owner_of(e) as usize;
            self.lower[e as usize] = !seen[o];
            seen[o] = true;
        }
        self.own = (0..n as u32).map(|e| self.own_of(e)).collect();
        self.head = n as u32;
        self.tail = n as u32 + 1;
        let m = n + 2;
        self.prev = vec![NIL; m];
        self.next = vec![NIL; m];
        self.st = vec![Coverage::OUTSIDE; m];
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
            let o = owner_of(e);
            let k = self.kind[o as usize];
            let r = key[e as usize].0;
            if !self.lower[e as usize] {
                closed[o as usize] = true;
            }
            if !k.is_beam() {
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
            if self.lower[e as usize] && k == EndOwner::Opaque {
                open.push((TotalOrderF64(key[(e ^ 1) as usize].0), o));
            }
        }
        bury
    }

    /// The ends of S1' and S2' (`beam`), and nothing else yet.
    pub(in crate::visibility) fn clear_with_beam(&mut self, beam: &[DVec2; 4]) {
        self.pts.clear();
        self.kind.clear();
        self.pts.extend_from_slice(beam);
        self.kind.push(EndOwner::S1);
        self.kind.push(EndOwner::S2);
    }

    /// Add a piece from `p` to `q` of transmittance `exp(−density)` (∞: opaque).
    pub(in crate::visibility) fn push_piece(&mut self, p: DVec2, q: DVec2, density: f64) {
        self.pts.push(p);
        self.pts.push(q);
        self.kind.push(EndOwner::of_density(density));
    }

    /// `∫_a^b m dθ` of the ends given, with the ends strictly inside an opaque piece
    /// hidden; `None` (the stretch to be swept plainly) if fewer than `share` of them are
    /// hidden at the start or an invariant broke. The counters go into `stats` only
    /// when the stretch is kept.
    pub(in crate::visibility) fn integrate(
        &mut self,
        (a, b): (f64, f64),
        share: f64,
        stats: &mut SweepStats,
    ) -> Option<f64> {
        let n = self.pts.len();
        let buried = self.start(a, b);
        if self.broken || (buried as f64) < share * n as f64 {
            return None;
        }
        let mut local = SweepStats {
            buried,
            ..SweepStats::default()
        };
        let v = self.sweep(&mut local);
        if v.is_some() {
            local.stretches = 1;
            local.hiding_stretches = 1;
            local.ends = n;
            stats.add(&local);
        }
        v
    }

    /// `∫_a^b m dθ` after [`Burial::start`], or `None` if an invariant broke.
    fn sweep(&mut self, stats: &mut SweepStats) -> Option<f64> {
        let budget = event_budget(self.pts.len());
        let recompute_every = RECOMPUTE_EVERY.max(self.pts.len() as u32);
        let mut total = 0.0;
        let mut since = 0u32;
        let mut events = 0usize;
        while let Some(ev) = self.pop_event() {
            let x = ev.id as usize;
            let valid = if ev.kind == BurialEventKind::Swap {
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
                BurialEventKind::Swap => self.swap(ev.id, stats),
                BurialEventKind::Exit => self.on_exit(ev.id, ev.aux, stats),
                BurialEventKind::Flip => self.on_flip(ev.id, stats),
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
