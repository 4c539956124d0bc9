//! The state of the visible sweep (see `visible`): ends strictly inside an opaque piece
//! are *buried* (out of the kinetic list), their share of the prefix state carried by a
//! *host* end of their burier, and the events that keep that true.
//!
//! **Why it is exact.** Moving an end's delta from its real ρ to its host's ρ changes
//! the prefix state only on the ρ between the two, which the burier covers (and, down a
//! chain of hosts, the next buriers). So on every uncovered ρ the state is the true one.
//! Hosts are outward (the burier's lower end for a lower end, its upper end for an upper
//! end), so every piece's proxied interval contains its real one and opaque counts never
//! drop below the true count: a covered ρ stays covered. Ends on the boundary of the
//! union of opaque pieces are never buried, so every gap between two adjacent live ends
//! is wholly covered or wholly uncovered, and `m(θ) = Σ V (q_{k+1} − q_k)·u(θ)` over live
//! gaps is exact.
//!
//! **Events.** (1) Adjacent swaps of live ends, as in the plain sweep; after one, an end
//! that entered an opaque piece is buried. (2) A buried end's certificate: the first
//! time it meets one of its burier's two ends, or the edge-on turn of its own piece.
//! Meeting a live end of the burier, it *emerges* next to it; meeting a buried end, it is
//! re-buried in that end's burier, which covers the meeting point. An edge-on turn swaps
//! the piece's two deltas and re-hosts both outward.
//!
//! Nothing here panics on input: a state that breaks an invariant (a host chain that
//! loops, a node not found, too many events) sets [`Burial::broken`], and the caller
//! integrates that stretch with the plain kinetic sweep instead.

use super::queue::EventQueue;
use crate::geometry::DVec2;
use crate::visibility::coverage::{Coverage, EndOwner};
use crate::visibility::kinetic::{next_swap_key, KeyDir, LocalFrame, SweepStats};

/// Relative sine below which an end counts as on a piece's line ([`Burial::may_bury`]).
const COLLINEAR_SLACK: f64 = 1e-9;

/// No node.
pub(super) const NIL: u32 = u32::MAX;

/// What a pending event is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub(super) enum BurialEventKind {
    /// A swap of live end `id` and the one after it.
    #[default]
    Swap = 0,
    /// Buried end `id` meets end `aux` of its burier.
    Exit = 1,
    /// The piece of buried end `id` turns edge-on.
    Flip = 2,
}

/// A pending event (`stamp` marks it stale when its end changed since).
#[derive(Clone, Copy, Debug)]
pub(super) struct BurialEvent {
    /// When, as a key of the stretch's frame (`local_frame`).
    pub(super) theta: f64,
    pub(super) kind: BurialEventKind,
    pub(super) id: u32,
    pub(super) aux: u32,
    pub(super) stamp: u32,
}
/// The live list, the buried ends and their certificates of one stretch.
#[derive(Default)]
pub(in crate::visibility) struct Burial {
    pub(super) pts: Vec<DVec2>,
    pub(super) kind: Vec<EndOwner>,
    pub(super) lower: Vec<bool>,
    pub(super) own: Vec<Coverage>,
    pub(super) agg: Vec<Coverage>,
    pub(super) st: Vec<Coverage>,
    pub(super) prev: Vec<u32>,
    pub(super) next: Vec<u32>,
    pub(super) live: Vec<bool>,
    pub(super) host: Vec<u32>,
    pub(super) burier: Vec<u32>,
    pub(super) astamp: Vec<u32>,
    pub(super) cstamp: Vec<u32>,
    pub(super) heap: EventQueue<(BurialEventKind, u32, u32)>,
    pub(super) ab: DVec2,
    pub(super) head: u32,
    pub(super) tail: u32,
    /// The sweep's direction as a key of the stretch's frame (`local_frame`), and as
    /// a direction.
    pub(super) now: f64,
    pub(super) at: KeyDir,
    pub(super) frame: LocalFrame,
    pub(super) end: f64,
    /// An invariant broke (see the module note): the stretch is not trusted.
    pub(super) broken: bool,
}

/// The owner (S1', S2' or a piece) of end `e`: ends 2c and 2c + 1 belong to owner c.
#[inline]
pub(super) fn owner_of(e: u32) -> u32 {
    e >> 1
}

impl Burial {
    pub(super) fn own_of(&self, e: u32) -> Coverage {
        Coverage::delta(self.kind[owner_of(e) as usize], self.lower[e as usize])
    }

    #[inline]
    pub(super) fn piece(&self, x: u32) -> DVec2 {
        if x == self.head {
            return DVec2::ZERO;
        }
        let y = self.next[x as usize];
        if y == self.tail {
            return DVec2::ZERO;
        }
        let w = self.st[x as usize].transmittance();
        if w == 0.0 {
            DVec2::ZERO
        } else {
            (self.pts[y as usize] - self.pts[x as usize]) * w
        }
    }

    /// Into the queue, in the order the sweep has always taken events: θ, then kind,
    /// then end (one event per end settles every tie).
    fn push_event(&mut self, ev: BurialEvent) {
        let tie = ((ev.kind as u64) << 32) | u64::from(ev.id);
        self.heap
            .push(ev.id, ev.theta, tie, (ev.kind, ev.aux, ev.stamp));
    }

    /// The next event, if any.
    pub(super) fn pop_event(&mut self) -> Option<BurialEvent> {
        let (theta, id, (kind, aux, stamp)) = self.heap.pop()?;
        Some(BurialEvent {
            theta,
            kind,
            id,
            aux,
            stamp,
        })
    }

    pub(super) fn schedule_adj(&mut self, x: u32) {
        if x == self.head || x == self.tail {
            return;
        }
        self.astamp[x as usize] = self.astamp[x as usize].wrapping_add(1);
        let y = self.next[x as usize];
        let t = if y == self.tail {
            None
        } else {
            next_swap_key(
                self.frame
                    .local(self.pts[y as usize] - self.pts[x as usize]),
                self.now,
                self.end,
            )
        };
        match t {
            Some(t) => self.push_event(BurialEvent {
                theta: t,
                kind: BurialEventKind::Swap,
                id: x,
                aux: 0,
                stamp: self.astamp[x as usize],
            }),
            // Its old event is stale: out of the queue rather than popped and skipped.
            None => self.heap.remove(x),
        }
    }

    pub(super) fn ends_of(&self, c: u32) -> (u32, u32) {
        let (a, b) = (2 * c, 2 * c + 1);
        if self.lower[a as usize] {
            (a, b)
        } else {
            (b, a)
        }
    }

    pub(super) fn schedule_cert(&mut self, x: u32) {
        let xi = x as usize;
        self.cstamp[xi] = self.cstamp[xi].wrapping_add(1);
        let (lo, hi) = self.ends_of(self.burier[xi]);
        let px = self.pts[xi];
        let mut best: Option<(f64, BurialEventKind, u32)> = None;
        let mut consider = |t: Option<f64>, kind: BurialEventKind, aux: u32| {
            if let Some(t) = t {
                if best.is_none_or(|b| t < b.0) {
                    best = Some((t, kind, aux));
                }
            }
        };
        consider(
            next_swap_key(
                self.frame.local(px - self.pts[lo as usize]),
                self.now,
                self.end,
            ),
            BurialEventKind::Exit,
            lo,
        );
        consider(
            next_swap_key(
                self.frame.local(self.pts[hi as usize] - px),
                self.now,
                self.end,
            ),
            BurialEventKind::Exit,
            hi,
        );
        let y = x ^ 1;
        {
            // The edge-on turn of x's own piece, even with its partner live (a live end
            // may sit inside a cover when the invariant is not kept, e.g. after ties).
            let d = if self.lower[xi] {
                self.pts[y as usize] - px
            } else {
                px - self.pts[y as usize]
            };
            consider(
                next_swap_key(self.frame.local(d), self.now, self.end),
                BurialEventKind::Flip,
                y,
            );
        }
        match best {
            Some((t, kind, aux)) => self.push_event(BurialEvent {
                theta: t,
                kind,
                id: x,
                aux,
                stamp: self.cstamp[xi],
            }),
            None => self.heap.remove(x),
        }
    }

    /// Add `d` to the buried nodes of the chain from `h`; return its live root.
    pub(super) fn chain(&mut self, h: u32, d: Coverage, add: bool) -> u32 {
        let mut n = h;
        let mut steps = 0usize;
        while !self.live[n as usize] {
            steps += 1;
            if steps > self.pts.len() + 2 {
                self.broken = true; // a cycle: the invariant broke
                return h;
            }
            let a = &mut self.agg[n as usize];
            *a = if add { a.add(d) } else { a.sub(d) };
            n = self.host[n as usize];
            if n == NIL {
                self.broken = true; // a buried end without a host
                return h;
            }
        }
        n
    }

    /// The prefix states as if `d` moved from live node `a` to live node `b` (aggregates
    /// are the caller's business).
    pub(super) fn transfer(&mut self, d: Coverage, a: u32, b: u32) {
        if a == b {
            return;
        }
        // Find b from a, both ways at once (the two are close: only ends strictly
        // inside covered ρ lie between, and those are buried unless they are S1's or
        // S2's).
        let (mut f, mut r) = (a, a);
        let forward = loop {
            if f == NIL || r == NIL {
                self.broken = true; // a node out of the list
                return;
            }
            if f != self.tail {
                f = self.next[f as usize];
                if f == b {
                    break true;
                }
            }
            if r != self.head {
                r = self.prev[r as usize];
                if r == b {
                    break false;
                }
            }
            if f == self.tail && r == self.head {
                self.broken = true; // b is not in the list
                return;
            }
        };
        if forward {
            // Nodes [a, b): lose d.
            let mut z = a;
            while z != b {
                self.ab -= self.piece(z);
                let s = self.st[z as usize].sub(d);
                self.st[z as usize] = s;
                self.ab += self.piece(z);
                z = self.next[z as usize];
            }
        } else {
            // Nodes [b, a): gain d.
            let mut z = b;
            while z != a {
                self.ab -= self.piece(z);
                let s = self.st[z as usize].add(d);
                self.st[z as usize] = s;
                self.ab += self.piece(z);
                z = self.next[z as usize];
            }
        }
    }

    /// May end `x` be buried in piece `c`? Not when it lies (nearly) on `c`'s line: a
    /// T-junction or a collinear end meets both of `c`'s ends at `c`'s edge-on turn, at
    /// one θ with its own exit, an order rounding cannot settle. Left live it costs its
    /// swaps, never exactness (a live end inside a cover is harmless).
    pub(super) fn may_bury(&self, x: u32, c: u32) -> bool {
        let (a, b) = (self.pts[2 * c as usize], self.pts[2 * c as usize + 1]);
        let (d, w) = (b - a, self.pts[x as usize] - a);
        let cross = d.x * w.y - d.y * w.x;
        cross.abs() > COLLINEAR_SLACK * d.length() * w.length()
    }

    pub(super) fn outward(&self, x: u32, c: u32) -> u32 {
        let (lo, hi) = self.ends_of(c);
        if self.lower[x as usize] {
            lo
        } else {
            hi
        }
    }

    pub(super) fn bury(&mut self, x: u32, c: u32, stats: &mut SweepStats) {
        stats.buried += 1;
        let xi = x as usize;
        let h = self.outward(x, c);
        let d = self.agg[xi];
        let r = self.chain(h, d, true);
        self.transfer(d, x, r);
        self.agg[r as usize] = self.agg[r as usize].add(d);
        let (p, nx) = (self.prev[xi], self.next[xi]);
        self.ab -= self.piece(p) + self.piece(x);
        self.next[p as usize] = nx;
        self.prev[nx as usize] = p;
        self.ab += self.piece(p);
        self.live[xi] = false;
        self.host[xi] = h;
        self.burier[xi] = c;
        self.astamp[xi] = self.astamp[xi].wrapping_add(1);
        self.schedule_adj(p);
        self.schedule_cert(x);
        let y = x ^ 1;
        if !self.live[y as usize] {
            self.schedule_cert(y); // its certificate now includes the edge-on turn
        }
    }

    pub(super) fn insert_after(&mut self, p: u32, x: u32) {
        let nx = self.next[p as usize];
        self.ab -= self.piece(p);
        self.st[x as usize] = self.st[p as usize];
        self.next[p as usize] = x;
        self.prev[x as usize] = p;
        self.next[x as usize] = nx;
        self.prev[nx as usize] = x;
        self.ab += self.piece(p) + self.piece(x);
    }

    pub(super) fn recompute(&mut self) {
        let mut s = Coverage::OUTSIDE;
        let mut z = self.next[self.head as usize];
        let mut ab = DVec2::ZERO;
        while z != self.tail {
            s = s.add(self.agg[z as usize]);
            self.st[z as usize] = s;
            z = self.next[z as usize];
        }
        let mut z = self.next[self.head as usize];
        while z != self.tail {
            ab += self.piece(z);
            z = self.next[z as usize];
        }
        self.ab = ab;
    }
}
