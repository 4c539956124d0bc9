//! The kinetic sweeps' pending events, one slot each (issue 13).
//!
//! In the plain sweep a slot is a position k (the swap of ends k and k+1); in the
//! visible sweep it is an end, which has at most one event that can still happen: the
//! swap with its successor while it is live, its certificate (leaving its burier, or an
//! edge-on turn) while it is buried. A plain binary heap kept every event ever scheduled
//! and skipped the stale ones as they came up; on the 4000-occluder strip it grew to
//! millions of entries and its `pop` took 42% of the visible sweep, on band 4000 38% of
//! the plain one. Here a new event of a slot replaces its old one, so the queue never
//! holds more than one entry per slot.

use std::cmp::Ordering;

const NONE: u32 = u32::MAX;

/// Children per node: a shallower heap, and the four children of a node share a cache
/// line or two.
const ARITY: usize = 4;

/// An indexed 4-ary min-heap of events keyed by a slot `id` (one event per slot),
/// ordered by θ, then by a tie-break the caller gives (which must settle every tie,
/// for determinism), each with a payload `T`.
#[derive(Default)]
pub(super) struct EventQueue<T> {
    /// (θ, tie, id): what ordering needs.
    heap: Vec<(f64, u64, u32)>,
    /// Where slot `id`'s event is in `heap`, or [`NONE`].
    pos: Vec<u32>,
    payload: Vec<T>,
}

fn earlier(a: &(f64, u64, u32), b: &(f64, u64, u32)) -> bool {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)) == Ordering::Less
}

impl<T: Copy + Default> EventQueue<T> {
    /// Empty, for slots `0..n`.
    pub(super) fn reset(&mut self, n: usize) {
        self.heap.clear();
        self.pos.clear();
        self.pos.resize(n, NONE);
        self.payload.clear();
        self.payload.resize(n, T::default());
    }

    /// Schedule an event of slot `id` at `theta`, replacing the slot's old one.
    pub(super) fn push(&mut self, id: u32, theta: f64, tie: u64, payload: T) {
        let i = id as usize;
        if i >= self.pos.len() {
            self.pos.resize(i + 1, NONE);
            self.payload.resize(i + 1, T::default());
        }
        self.payload[i] = payload;
        let key = (theta, tie, id);
        match self.pos[i] {
            NONE => {
                self.heap.push(key);
                let k = self.heap.len() - 1;
                self.pos[i] = k as u32;
                self.up(k);
            }
            k => {
                let k = k as usize;
                self.heap[k] = key;
                self.up(k);
                self.down(self.pos[i] as usize);
            }
        }
    }

    /// Drop slot `id`'s event, if any.
    pub(super) fn remove(&mut self, id: u32) {
        let Some(&k) = self.pos.get(id as usize) else {
            return;
        };
        if k == NONE {
            return;
        }
        let k = k as usize;
        self.pos[id as usize] = NONE;
        let last = self.heap.pop().expect("a slot points into the heap");
        if k < self.heap.len() {
            self.heap[k] = last;
            self.pos[last.2 as usize] = k as u32;
            self.up(k);
            self.down(self.pos[last.2 as usize] as usize);
        }
    }

    /// The earliest event (θ, slot, payload), taken out.
    pub(super) fn pop(&mut self) -> Option<(f64, u32, T)> {
        let (theta, _, id) = *self.heap.first()?;
        let payload = self.payload[id as usize];
        self.remove(id);
        Some((theta, id, payload))
    }

    fn up(&mut self, mut i: usize) {
        while i > 0 {
            let p = (i - 1) / ARITY;
            if !earlier(&self.heap[i], &self.heap[p]) {
                break;
            }
            self.swap(i, p);
            i = p;
        }
    }

    fn down(&mut self, mut i: usize) {
        let n = self.heap.len();
        loop {
            let first = ARITY * i + 1;
            let mut m = i;
            for c in first..(first + ARITY).min(n) {
                if earlier(&self.heap[c], &self.heap[m]) {
                    m = c;
                }
            }
            if m == i {
                break;
            }
            self.swap(i, m);
            i = m;
        }
    }

    fn swap(&mut self, i: usize, j: usize) {
        self.heap.swap(i, j);
        self.pos[self.heap[i].2 as usize] = i as u32;
        self.pos[self.heap[j].2 as usize] = j as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_come_out_in_order_and_a_new_event_replaces_the_old_one() {
        let mut q = EventQueue::<u32>::default();
        q.reset(64);
        let mut rng = crate::rng::Rng::new(5);
        let mut want = vec![f64::NAN; 64];
        for _ in 0..2000 {
            let id = rng.below(64) as u32;
            if rng.f64() < 0.2 {
                q.remove(id);
                want[id as usize] = f64::NAN;
            } else {
                let t = rng.f64();
                q.push(id, t, u64::from(id), 7 * id);
                want[id as usize] = t;
            }
        }
        let mut expected: Vec<(f64, u32)> = want
            .iter()
            .enumerate()
            .filter(|(_, t)| !t.is_nan())
            .map(|(i, &t)| (t, i as u32))
            .collect();
        expected.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut got = Vec::new();
        while let Some((t, id, payload)) = q.pop() {
            assert_eq!(payload, 7 * id);
            got.push((t, id));
        }
        assert_eq!(got, expected);
    }
}
