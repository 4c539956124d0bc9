//! The pending swaps of a stretch, in a radix heap: the sweep pops them in increasing
//! κ and every new swap comes at or after the last popped one (it is queued no
//! earlier than now), so a monotone queue keyed by κ's bits (κ ≥ 0: they order as κ
//! does) serves them at a small constant cost per entry, where a binary heap paid a
//! full sift for each of the three entries a swap makes stale.

/// A pending swap: κ's bits, the position k, and the stamp that marks it stale.
pub(super) type Pending = (u64, u32, u32);

/// Monotone priority queue on `u64` keys (Ahuja, Mehlhorn, Orlin and Tarjan 1990).
pub(super) struct RadixQueue {
    last: u64,
    buckets: Vec<Vec<Pending>>,
}

impl RadixQueue {
    pub(super) fn new(start: u64) -> Self {
        RadixQueue {
            last: start,
            buckets: vec![Vec::new(); 65],
        }
    }

    #[inline]
    fn bucket(&self, key: u64) -> usize {
        (64 - (key ^ self.last).leading_zeros()) as usize
    }

    /// Queue an entry; its key must not be below the last one popped.
    #[inline]
    pub(super) fn push(&mut self, x: Pending) {
        debug_assert!(x.0 >= self.last);
        let b = self.bucket(x.0.max(self.last));
        self.buckets[b].push(x);
    }

    /// The entry of least key (among equal keys, the last queued).
    pub(super) fn pop(&mut self) -> Option<Pending> {
        if self.buckets[0].is_empty() {
            let i = (1..65).find(|&i| !self.buckets[i].is_empty())?;
            let items = std::mem::take(&mut self.buckets[i]);
            self.last = items.iter().map(|x| x.0).min().unwrap_or(self.last);
            for &x in &items {
                let b = self.bucket(x.0);
                self.buckets[b].push(x);
            }
            // Hand the emptied vector back to keep its allocation.
            let mut items = items;
            items.clear();
            if self.buckets[i].is_empty() {
                self.buckets[i] = items;
            }
        }
        self.buckets[0].pop()
    }
}
