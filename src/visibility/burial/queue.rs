//! The visible sweep's pending events, one slot each (docs/design.md §2.3); the plain sweep's
//! swaps are in a calendar (`kinetic::CalendarQueue`), faster where every event is a swap.
//!
//! In the visible sweep a slot is an end, which has at most one event that can still happen: the
//! swap with its successor while it is live, its certificate (leaving its burier, or an
//! edge-on turn) while it is buried. A plain binary heap kept every event ever scheduled
//! and skipped the stale ones as they came up; on the 4000-occluder strip it grew to
//! millions of entries and its `pop` took 42% of the visible sweep, on band 4000 38% of
//! the plain one. Here a new event of a slot replaces its old one, so the queue never
//! holds more than one entry per slot; and since no event comes before the last one
//! taken, it is a radix heap rather than a comparison heap.

const NONE: u32 = u32::MAX;

/// Buckets of the radix heap: θ equal to the last one taken (0), then by the highest
/// bit in which θ differs from it (1..=64).
const BUCKETS: usize = 65;

/// An indexed monotone priority queue of events keyed by a slot `id` (one event per
/// slot), ordered by θ, then by a tie-break the caller gives (which must settle every
/// tie, for determinism), each with a payload `T`.
///
/// A radix heap (Ahuja, Mehlhorn, Orlin and Tarjan, J. ACM 37(2), 1990): the sweeps'
/// events never come before the last one taken, so an event is kept in the bucket of
/// the highest bit in which its θ (non-negative, so ordered as its bit pattern)
/// differs from the last θ taken; events at that θ itself wait in bucket 0, taken by
/// their tie. Putting in and taking out are O(1); taking the earliest scans the lowest
/// non-empty bucket and spreads it over lower ones, and since an event only ever moves
/// down, that is O(1) amortised per bucket it crosses. The indexed 4-ary heap before
/// it sifted every event through about six levels of four comparisons and was 40–45%
/// of band 4000's profile.
#[derive(Default)]
pub(super) struct EventQueue<T> {
    /// (θ's bits, slot).
    buckets: Vec<Vec<(u64, u32)>>,
    /// Non-empty buckets 1..=64 (bit i − 1 for bucket i).
    occupied: u64,
    /// The bits of the last θ taken.
    last: u64,
    /// Where slot `id`'s event is: bucket and index, or [`NONE`] as the index.
    bucket_of: Vec<u8>,
    index: Vec<u32>,
    tie: Vec<u64>,
    payload: Vec<T>,
}

#[inline]
fn bucket(key: u64, last: u64) -> usize {
    (64 - (key ^ last).leading_zeros()) as usize
}

impl<T: Copy + Default> EventQueue<T> {
    /// Empty, for slots `0..n`.
    pub(super) fn reset(&mut self, n: usize) {
        self.buckets.resize_with(BUCKETS, Vec::new);
        for b in self.buckets.iter_mut() {
            b.clear();
        }
        self.occupied = 0;
        self.last = 0;
        self.bucket_of.clear();
        self.bucket_of.resize(n, 0);
        self.index.clear();
        self.index.resize(n, NONE);
        self.tie.clear();
        self.tie.resize(n, 0);
        self.payload.clear();
        self.payload.resize(n, T::default());
    }

    /// Schedule an event of slot `id` at `theta` (≥ 0; one before the last event
    /// taken counts as at it, "now"), replacing the slot's old one.
    pub(super) fn push(&mut self, id: u32, theta: f64, tie: u64, payload: T) {
        debug_assert!(theta >= 0.0, "a sweep's keys are never negative");
        let i = id as usize;
        if i >= self.index.len() {
            self.index.resize(i + 1, NONE);
            self.bucket_of.resize(i + 1, 0);
            self.tie.resize(i + 1, 0);
            self.payload.resize(i + 1, T::default());
        }
        self.payload[i] = payload;
        self.tie[i] = tie;
        // θ = −0 counts as 0 (the + 0.0).
        let key = (theta + 0.0).to_bits().max(self.last);
        let k = self.index[i];
        if k != NONE && usize::from(self.bucket_of[i]) == bucket(key, self.last) {
            // The old event's bucket: replaced where it stands.
            self.buckets[usize::from(self.bucket_of[i])][k as usize].0 = key;
            return;
        }
        self.remove(id);
        self.put(key, id);
    }

    #[inline]
    fn put(&mut self, key: u64, id: u32) {
        let b = bucket(key, self.last);
        let v = &mut self.buckets[b];
        self.index[id as usize] = v.len() as u32;
        self.bucket_of[id as usize] = b as u8;
        v.push((key, id));
        if b > 0 {
            self.occupied |= 1u64 << (b - 1);
        }
    }

    /// Drop slot `id`'s event, if any.
    pub(super) fn remove(&mut self, id: u32) {
        let Some(&k) = self.index.get(id as usize) else {
            return;
        };
        if k == NONE {
            return;
        }
        self.index[id as usize] = NONE;
        let b = self.bucket_of[id as usize] as usize;
        let v = &mut self.buckets[b];
        v.swap_remove(k as usize);
        if let Some(&(_, moved)) = v.get(k as usize) {
            self.index[moved as usize] = k;
        }
        if v.is_empty() && b > 0 {
            self.occupied &= !(1u64 << (b - 1));
        }
    }

    /// The earliest event (θ, slot, payload), taken out.
    pub(super) fn pop(&mut self) -> Option<(f64, u32, T)> {
        if self.buckets[0].is_empty() {
            if self.occupied == 0 {
                return None;
            }
            let b = self.occupied.trailing_zeros() as usize + 1;
            self.occupied &= !(1u64 << (b - 1));
            let mut v = std::mem::take(&mut self.buckets[b]);
            self.last = v.iter().map(|e| e.0).min().expect("an occupied bucket");
            // Every θ of bucket b shares its bits above b − 1 with the new last and
            // differs from it below: each moves to a lower bucket.
            for &(key, id) in &v {
                self.put(key, id);
            }
            v.clear();
            self.buckets[b] = v;
        }
        // Usually one event at the last θ; of several, the smallest tie.
        let zero = &self.buckets[0];
        let mut best = *zero.first()?;
        for &(key, id) in &zero[1..] {
            if self.tie[id as usize] < self.tie[best.1 as usize] {
                best = (key, id);
            }
        }
        let (key, id) = best;
        let payload = self.payload[id as usize];
        self.remove(id);
        Some((f64::from_bits(key), id, payload))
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

    #[test]
    fn interleaved_pushes_and_pops_come_out_as_a_sorted_reference_says() {
        // Monotone use as the sweeps make it: every push at or after the last event
        // taken, some "now", ties by slot; a plain sorted list is the reference.
        let mut q = EventQueue::<()>::default();
        q.reset(100);
        let mut rng = crate::rng::Rng::new(9);
        let mut reference: Vec<Option<(f64, u64)>> = vec![None; 100];
        let mut now = 0.0f64;
        for step in 0..20_000 {
            if rng.f64() < 0.55 || step < 100 {
                let id = rng.below(100) as u32;
                let t = match rng.below(4) {
                    0 => now,
                    1 => now + 1e-300,
                    _ => now + rng.f64() * 0.2 * rng.f64().powi(6),
                };
                q.push(id, t, u64::from(id), ());
                reference[id as usize] = Some((t, u64::from(id)));
            } else if rng.f64() < 0.1 {
                let id = rng.below(100) as u32;
                q.remove(id);
                reference[id as usize] = None;
            } else {
                let want = reference
                    .iter()
                    .enumerate()
                    .filter_map(|(i, r)| r.map(|(t, tie)| (t, tie, i)))
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let got = q.pop();
                match (want, got) {
                    (None, None) => {}
                    (Some((t, _, i)), Some((gt, gid, ()))) => {
                        assert_eq!((t, i as u32), (gt, gid), "step {step}");
                        reference[i] = None;
                        now = t;
                    }
                    (w, g) => panic!("step {step}: want {w:?}, got {g:?}"),
                }
            }
        }
    }
}
