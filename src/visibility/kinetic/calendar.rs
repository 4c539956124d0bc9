//! The pending swaps of a stretch, in a calendar of their keys, one per position: the
//! plain kinetic form-factor sweep (keys tan(θ − a), `kinetic.rs`) and the line-space
//! matrix sweep (keys κ, `enclosure::matrix::line_space`).
//!
//! The sweep pops them in increasing key, every new swap comes at or after the last
//! popped one (it is queued no earlier than now), and all lie in [0, κ_end). So the
//! keys cut into equal buckets serve them (a calendar queue, Brown 1988): a push to a
//! later bucket is a prepend to its list, and a bucket is sorted once, when the sweep
//! reaches it (a few entries). The indexed radix heap (`event_queue.rs`, which the
//! visible sweep still uses for its certificates) moved every entry through several
//! buckets and scanned for the next non-empty one at each refill: measured 15% slower
//! in the matrix sweep, and in the plain form-factor sweep, with the integral taken
//! only where (A, B) changes, band 4000 went from 73–104 ms to 62 ms and band 16000
//! from 1.22–1.30 s to 1.02–1.04 s (min of 5, one thread, alternating runs).
//!
//! A position k (the swap of the ends at k and k + 1) has at most one pending swap: a
//! swap of its neighbours replaces it, and the old one is unlinked from its bucket's
//! (doubly linked) list. Left in place as a stale entry, it was 29% of the pops, and
//! sorted with its bucket. Among equal keys the last queued comes first: the order
//! of the operations is deterministic, so the sweep is too.

/// No entry: the end of a bucket's list.
const NONE: u32 = u32::MAX;

/// Where a slot's swap is.
const IDLE: u8 = 0;
const LISTED: u8 = 1;
const NOW: u8 = 2;

/// One slot's entry: κ's bits (κ ≥ 0: they order as κ does) and its bucket list links.
#[derive(Clone, Copy, Debug)]
struct Node {
    key: u64,
    prev: u32,
    next: u32,
    state: u8,
}

/// Indexed monotone priority queue on κ ∈ [0, κ_end), one entry per slot.
#[derive(Default)]
pub(crate) struct CalendarQueue {
    /// Buckets per unit of κ.
    scale: f64,
    /// The bucket the sweep is in, and its entries (κ's bits, slot) sorted by
    /// decreasing κ (ties: the last queued at the end), popped from the end.
    current: usize,
    now: Vec<(u64, u32)>,
    /// Each later bucket is a list through `nodes` (newest first), its head in `head`.
    head: Vec<u32>,
    nodes: Vec<Node>,
}

impl CalendarQueue {
    /// A queue for κ in [0, `kappa_end`), with about `expected` entries at a time,
    /// for slots `0..slots`.
    pub(crate) fn new(kappa_end: f64, expected: usize, slots: usize) -> Self {
        let buckets = (expected / 8).clamp(16, 1 << 16);
        let scale = if kappa_end > 0.0 {
            buckets as f64 / kappa_end
        } else {
            0.0
        };
        let idle = Node {
            key: 0,
            prev: NONE,
            next: NONE,
            state: IDLE,
        };
        CalendarQueue {
            scale,
            current: 0,
            now: Vec::new(),
            head: vec![NONE; buckets],
            nodes: vec![idle; slots],
        }
    }

    #[inline]
    fn bucket(&self, key: u64) -> usize {
        // `as` saturates: NaN goes to 0, beyond the end to the last bucket.
        ((f64::from_bits(key) * self.scale) as usize).min(self.head.len() - 1)
    }

    /// Queue the swap of `slot` at κ (its bits), replacing the slot's old one; κ must
    /// not be below the last one popped.
    #[inline]
    pub(crate) fn push(&mut self, slot: u32, key: u64) {
        self.remove(slot);
        let b = self.bucket(key);
        let s = slot as usize;
        if b <= self.current {
            // Before the entries of larger κ, after those of equal κ queued before it.
            let at = self.now.partition_point(|y| y.0 >= key);
            self.now.insert(at, (key, slot));
            self.nodes[s].state = NOW;
            return;
        }
        let next = self.head[b];
        if next != NONE {
            self.nodes[next as usize].prev = slot;
        }
        self.nodes[s] = Node {
            key,
            prev: NONE,
            next,
            state: LISTED,
        };
        self.head[b] = slot;
    }

    /// Drop the slot's swap, if any.
    #[inline]
    pub(crate) fn remove(&mut self, slot: u32) {
        let s = slot as usize;
        match self.nodes[s].state {
            IDLE => return,
            NOW => {
                if let Some(i) = self.now.iter().rposition(|y| y.1 == slot) {
                    self.now.remove(i);
                }
            }
            _ => {
                let Node {
                    key, prev, next, ..
                } = self.nodes[s];
                if prev == NONE {
                    let b = self.bucket(key);
                    self.head[b] = next;
                } else {
                    self.nodes[prev as usize].next = next;
                }
                if next != NONE {
                    self.nodes[next as usize].prev = prev;
                }
            }
        }
        self.nodes[s].state = IDLE;
    }

    /// The entry of least key (among equal keys, the last queued): κ's bits and slot.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(u64, u32)> {
        while self.now.is_empty() {
            self.current += 1;
            if self.current >= self.head.len() {
                return None;
            }
            let mut n = std::mem::replace(&mut self.head[self.current], NONE);
            while n != NONE {
                let node = &mut self.nodes[n as usize];
                node.state = NOW;
                self.now.push((node.key, n));
                n = node.next;
            }
            // The list is newest first; stable on the queued order, equal keys keep it.
            self.now.reverse();
            sort_decreasing_stable(&mut self.now);
        }
        let x = self.now.pop()?;
        self.nodes[x.1 as usize].state = IDLE;
        Some(x)
    }
}

/// Sort by decreasing key, equal keys in their order: an insertion sort for the few
/// entries a bucket holds, where the library's stable sort and its
/// scratch buffer were a seventh of the plain exact sweep; larger buckets (swaps
/// crowding at one κ) take the library's.
pub(super) fn sort_decreasing_stable(v: &mut [(u64, u32)]) {
    if v.len() == 2 {
        // The usual bucket: one comparison, as a select.
        let (a, b) = (v[0], v[1]);
        let swap = a.0 < b.0;
        v[0] = if swap { b } else { a };
        v[1] = if swap { a } else { b };
        return;
    }
    if v.len() > 32 {
        v.sort_by_key(|a| std::cmp::Reverse(a.0));
        return;
    }
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1].0 < x.0 {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

#[cfg(test)]
mod tests {
    use super::super::queue_check::pops_in_order;
    use super::*;

    /// Entries pushed (some replacing a slot's entry, some removed) while popping,
    /// each at or after the last popped, come out in increasing κ, equal κ the last
    /// queued first, as a sorted reference says.
    #[test]
    fn calendar_pops_in_kappa_order_last_queued_first_among_equal() {
        let end = 0.05;
        let slots = 97;
        pops_in_order(CalendarQueue::new(end, 64, slots), end, slots);
    }

    /// The bucket sort is the library's stable sort by decreasing key, short and long.
    #[test]
    fn bucket_sort_is_stable_by_decreasing_key() {
        let mut seed = 99u64;
        for len in [0usize, 1, 2, 7, 8, 31, 32, 33, 200] {
            let v: Vec<(u64, u32)> = (0..len as u32)
                .map(|i| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                    ((seed >> 60) % 5, i)
                })
                .collect();
            let mut want = v.clone();
            want.sort_by_key(|a| std::cmp::Reverse(a.0));
            let mut got = v;
            sort_decreasing_stable(&mut got);
            assert_eq!(got, want, "length {len}");
        }
    }
}
