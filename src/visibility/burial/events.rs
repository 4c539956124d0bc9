//! The events of the visible sweep (see `burial`): a buried end leaving its burier,
//! an edge-on turn of a piece with both ends buried, a swap of two live ends.

use super::state::{owner_of, Burial, NIL};
use crate::visibility::coverage::{Coverage, EndOwner};
use crate::visibility::kinetic::SweepStats;

impl Burial {
    pub(super) fn on_exit(&mut self, x: u32, e: u32, stats: &mut SweepStats) {
        let xi = x as usize;
        let d = self.agg[xi];
        if self.live[e as usize] {
            stats.emerged += 1;
            // Outside the burier, next to e.
            let p = if self.lower[e as usize] {
                self.prev[e as usize]
            } else {
                e
            };
            self.insert_after(p, x);
            let r = self.chain(self.host[xi], d, false);
            self.live[xi] = true;
            self.host[xi] = NIL;
            self.burier[xi] = NIL;
            self.agg[r as usize] = self.agg[r as usize].sub(d);
            self.transfer(d, r, x);
            self.cstamp[xi] = self.cstamp[xi].wrapping_add(1);
            let p = self.prev[xi];
            self.schedule_adj(p);
            self.schedule_adj(x);
        } else {
            stats.reburied += 1;
            let c = self.burier[e as usize];
            if c == owner_of(x) || !self.may_bury(x, c) {
                // e is buried in x's own piece: the two meet at x's own end (they
                // swap back). Put x in the list at its place; e follows by its own
                // certificate.
                stats.reburied -= 1;
                stats.emerged += 1;
                self.emerge_in_place(x);
                return;
            }
            let h = self.outward(x, c);
            let r = self.chain(self.host[xi], d, false);
            let r2 = self.chain(h, d, true);
            self.agg[r as usize] = self.agg[r as usize].sub(d);
            self.agg[r2 as usize] = self.agg[r2 as usize].add(d);
            self.transfer(d, r, r2);
            self.host[xi] = h;
            self.burier[xi] = c;
            self.schedule_cert(x);
        }
    }

    pub(super) fn emerge_in_place(&mut self, x: u32) {
        let xi = x as usize;
        let d = self.agg[xi];
        let r = self.chain(self.host[xi], d, false);
        self.agg[r as usize] = self.agg[r as usize].sub(d);
        let (uu, vv) = (self.at.e, self.at.perp());
        let key = |z: u32| {
            let p = self.frame.local(self.pts[z as usize]);
            (p.dot(uu), p.dot(vv))
        };
        let kx = key(x);
        let less = |a: (f64, f64), b: (f64, f64)| a.0 < b.0 || (a.0 == b.0 && a.1 < b.1);
        let p = if less(key(r), kx) {
            let mut p = r;
            loop {
                let n = self.next[p as usize];
                if n == self.tail || !less(key(n), kx) {
                    break p;
                }
                p = n;
            }
        } else {
            let mut p = self.prev[r as usize];
            while p != self.head && less(kx, key(p)) {
                p = self.prev[p as usize];
            }
            p
        };
        self.insert_after(p, x);
        self.live[xi] = true;
        self.host[xi] = NIL;
        self.burier[xi] = NIL;
        self.transfer(d, r, x);
        self.cstamp[xi] = self.cstamp[xi].wrapping_add(1);
        // Placed by position at an edge-on turn, x may already be past its live partner:
        // the roles follow the list order.
        let y = x ^ 1;
        if self.live[y as usize] {
            let (first, second) = if self.next[xi] == y {
                (x, y)
            } else if self.prev[xi] == y {
                (y, x)
            } else {
                (NIL, NIL)
            };
            if first != NIL && !self.lower[first as usize] {
                self.lower[first as usize] = true;
                self.lower[second as usize] = false;
                for z in [first, second] {
                    let zi = z as usize;
                    let o = self.own[zi];
                    let n = self.own_of(z);
                    self.own[zi] = n;
                    self.agg[zi] = self.agg[zi].sub(o).add(n);
                }
                let p = self.prev[first as usize];
                self.ab -= self.piece(first) + self.piece(second);
                self.st[first as usize] = self.st[p as usize].add(self.agg[first as usize]);
                self.st[second as usize] = self.st[first as usize].add(self.agg[second as usize]);
                self.ab += self.piece(first) + self.piece(second);
            }
        }
        let p = self.prev[xi];
        self.schedule_adj(p);
        self.schedule_adj(x);
        let n = self.next[xi];
        self.schedule_adj(n);
    }

    pub(super) fn on_flip(&mut self, x: u32, stats: &mut SweepStats) {
        let y = x ^ 1;
        if self.live[x as usize] {
            return;
        }
        if self.live[y as usize] {
            // The partner is live: put x back in the list; the two then swap as
            // adjacent live ends, which flips the roles.
            stats.emerged += 1;
            self.emerge_in_place(x);
            return;
        }
        stats.flips += 1;
        let mut roots = [[0u32; 2]; 2];
        let mut delta = Coverage::ZERO;
        for (i, z) in [x, y].into_iter().enumerate() {
            let zi = z as usize;
            let old = self.agg[zi];
            let r = self.chain(self.host[zi], old, false);
            self.agg[r as usize] = self.agg[r as usize].sub(old);
            roots[i][0] = r;
            if i == 0 {
                delta = old;
            }
        }
        self.lower[x as usize] = !self.lower[x as usize];
        self.lower[y as usize] = !self.lower[y as usize];
        for (i, z) in [x, y].into_iter().enumerate() {
            let zi = z as usize;
            let old_own = self.own[zi];
            let new_own = self.own_of(z);
            self.own[zi] = new_own;
            self.agg[zi] = self.agg[zi].sub(old_own).add(new_own);
            let h = self.outward(z, self.burier[zi]);
            self.host[zi] = h;
            let d = self.agg[zi];
            let r = self.chain(h, d, true);
            self.agg[r as usize] = self.agg[r as usize].add(d);
            roots[i][1] = r;
        }
        // Root changes: −δ at Rx, −δ at R'x (x's new delta is −δ), +δ at Ry, +δ at R'y.
        self.transfer(delta, roots[0][0], roots[1][0]);
        self.transfer(delta, roots[0][1], roots[1][1]);
        self.schedule_cert(x);
        self.schedule_cert(y);
    }

    /// Is the line through live ends x and y = next(x), about to swap, free: inside
    /// the beam and crossing no opaque piece but theirs? (On uncovered ρ the prefix
    /// state is the true one; on covered ρ its opaque count stays positive.)
    fn is_free(&self, x: u32, y: u32) -> bool {
        self.st[x as usize].is_free_between(self.own[x as usize], self.own[y as usize])
    }

    pub(super) fn swap(&mut self, x: u32, stats: &mut SweepStats) {
        stats.swaps += 1;
        let y = self.next[x as usize];
        if self.is_free(x, y) {
            stats.free_swaps += 1;
        }
        let p = self.prev[x as usize];
        let nx = self.next[y as usize];
        self.ab -= self.piece(p) + self.piece(x) + self.piece(y);
        self.next[p as usize] = y;
        self.prev[y as usize] = p;
        self.next[y as usize] = x;
        self.prev[x as usize] = y;
        self.next[x as usize] = nx;
        self.prev[nx as usize] = x;
        let same = owner_of(x) == owner_of(y);
        if same {
            self.lower[x as usize] = false;
            self.lower[y as usize] = true;
            for z in [x, y] {
                let zi = z as usize;
                let o = self.own[zi];
                let n = self.own_of(z);
                self.own[zi] = n;
                self.agg[zi] = self.agg[zi].sub(o).add(n);
            }
        }
        self.st[y as usize] = self.st[p as usize].add(self.agg[y as usize]);
        self.st[x as usize] = self.st[y as usize].add(self.agg[x as usize]);
        self.ab += self.piece(p) + self.piece(y) + self.piece(x);
        self.astamp[y as usize] = self.astamp[y as usize].wrapping_add(1);
        self.schedule_adj(p);
        self.schedule_adj(x);
        if same {
            return;
        }
        let (ky, kx) = (
            self.kind[owner_of(y) as usize],
            self.kind[owner_of(x) as usize],
        );
        // y now below x: x entered y's piece if y opens it; y entered x's if x closes it.
        let x_in = ky == EndOwner::Opaque && self.lower[y as usize] && !kx.is_beam();
        let y_in = kx == EndOwner::Opaque && !self.lower[x as usize] && !ky.is_beam();
        if x_in && self.may_bury(x, owner_of(y)) {
            self.bury(x, owner_of(y), stats);
        }
        if y_in && self.may_bury(y, owner_of(x)) {
            self.bury(y, owner_of(x), stats);
        }
    }
}
