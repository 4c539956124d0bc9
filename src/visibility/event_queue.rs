//! The visible sweep's pending events, one slot per end (issue 13).
//!
//! An end has at most one event that can still happen: the swap with its successor
//! while it is live, its certificate (leaving its burier, or an edge-on turn) while it
//! is buried. A plain binary heap kept every event ever scheduled and skipped the stale
//! ones as they came up; on the 4000-occluder strip it grew to millions of entries and
//! its `pop` took 42% of the sweep. Here a new event of an end replaces its old one, so
//! the queue never holds more than one entry per end.

use super::burial::BurialEvent;
use std::cmp::Ordering;

const NONE: u32 = u32::MAX;

/// Children per node: a shallower heap, and the four children of a node share a cache
/// line or two.
const ARITY: usize = 4;

/// An indexed 4-ary min-heap of [`BurialEvent`]s, keyed by `id`, ordered by θ, then
/// kind and id (the order the sweep has always processed events in; with one event
/// per end, `id` settles every tie).
#[derive(Default)]
pub(super) struct EventQueue {
    /// (θ, kind << 32 | id): what ordering needs, 16 bytes.
    heap: Vec<(f64, u64)>,
    /// Where end `id`'s event is in `heap`, or [`NONE`].
    pos: Vec<u32>,
    /// The rest of end `id`'s event: (kind, aux, stamp).
    rest: Vec<(u8, u32, u32)>,
}

fn earlier(a: &(f64, u64), b: &(f64, u64)) -> bool {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)) == Ordering::Less
}

impl EventQueue {
    /// Empty, for ends `0..n`.
    pub(super) fn reset(&mut self, n: usize) {
        self.heap.clear();
        self.pos.clear();
        self.pos.resize(n, NONE);
        self.rest.clear();
        self.rest.resize(n, (0, 0, 0));
    }

    /// Schedule `ev`, replacing any event of the same end.
    pub(super) fn push(&mut self, ev: BurialEvent) {
        let id = ev.id as usize;
        if id >= self.pos.len() {
            self.pos.resize(id + 1, NONE);
            self.rest.resize(id + 1, (0, 0, 0));
        }
        self.rest[id] = (ev.kind, ev.aux, ev.stamp);
        let key = (ev.theta, (u64::from(ev.kind) << 32) | u64::from(ev.id));
        match self.pos[id] {
            NONE => {
                self.heap.push(key);
                let i = self.heap.len() - 1;
                self.pos[id] = i as u32;
                self.up(i);
            }
            i => {
                let i = i as usize;
                self.heap[i] = key;
                self.up(i);
                self.down(self.pos[id] as usize);
            }
        }
    }

    /// Drop end `id`'s event, if any.
    pub(super) fn remove(&mut self, id: u32) {
        let Some(&i) = self.pos.get(id as usize) else {
            return;
        };
        if i == NONE {
            return;
        }
        let i = i as usize;
        self.pos[id as usize] = NONE;
        let last = self.heap.pop().expect("a slot points into the heap");
        if i < self.heap.len() {
            self.heap[i] = last;
            let lid = (last.1 & 0xffff_ffff) as usize;
            self.pos[lid] = i as u32;
            self.up(i);
            self.down(self.pos[lid] as usize);
        }
    }

    /// The earliest event, taken out.
    pub(super) fn pop(&mut self) -> Option<BurialEvent> {
        let (theta, key) = *self.heap.first()?;
        let id = (key & 0xffff_ffff) as u32;
        let (kind, aux, stamp) = self.rest[id as usize];
        self.remove(id);
        Some(BurialEvent {
            theta,
            kind,
            id,
            aux,
            stamp,
        })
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
        self.pos[(self.heap[i].1 & 0xffff_ffff) as usize] = i as u32;
        self.pos[(self.heap[j].1 & 0xffff_ffff) as usize] = j as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(theta: f64, id: u32) -> BurialEvent {
        BurialEvent {
            theta,
            kind: 0,
            id,
            aux: 0,
            stamp: 0,
        }
    }

    #[test]
    fn events_come_out_in_order_and_a_new_event_replaces_the_old_one() {
        let mut q = EventQueue::default();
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
                q.push(ev(t, id));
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
        while let Some(e) = q.pop() {
            got.push((e.theta, e.id));
        }
        assert_eq!(got, expected);
    }
}
