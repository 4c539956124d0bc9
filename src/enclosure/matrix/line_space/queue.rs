//! The pending swaps of a stretch, in a calendar of κ: the sweep pops them in
//! increasing κ, every new swap comes at or after the last popped one (it is queued no
//! earlier than now), and all lie in [0, κ_end). So κ cut into equal buckets serves
//! them (a calendar queue, Brown 1988): a push to a later bucket is a prepend to its
//! list, and a bucket is sorted once, when the sweep reaches it (a few entries).
//! The radix heap it replaces moved every entry
//! through several buckets and scanned for the next non-empty one at each refill.

/// A pending swap: κ's bits (κ ≥ 0: they order as κ does), the position k, and the
/// stamp that marks it stale.
pub(super) type Pending = (u64, u32, u32);

/// No entry: the end of a bucket's list.
const NONE: u32 = u32::MAX;

/// Monotone priority queue on κ ∈ [0, κ_end).
pub(super) struct CalendarQueue {
    /// Buckets per unit of κ.
    scale: f64,
    /// The bucket the sweep is in, and its entries sorted by decreasing κ (ties: the
    /// last queued at the end), popped from the end.
    current: usize,
    now: Vec<Pending>,
    /// Each later bucket is a list through `nodes` (newest first), its head in `head`;
    /// freed nodes are reused: no allocation per bucket, and the heads fit in cache.
    head: Vec<u32>,
    nodes: Vec<(Pending, u32)>,
    free: u32,
}

impl CalendarQueue {
    /// A queue for κ in [0, `kappa_end`), with about `expected` entries.
    pub(super) fn new(kappa_end: f64, expected: usize) -> Self {
        let buckets = (expected / 8).clamp(16, 1 << 16);
        let scale = if kappa_end > 0.0 {
            buckets as f64 / kappa_end
        } else {
            0.0
        };
        CalendarQueue {
            scale,
            current: 0,
            now: Vec::new(),
            head: vec![NONE; buckets],
            nodes: Vec::new(),
            free: NONE,
        }
    }

    #[inline]
    fn bucket(&self, kappa: f64) -> usize {
        // `as` saturates: NaN goes to 0, beyond the end to the last bucket.
        ((kappa * self.scale) as usize).min(self.head.len() - 1)
    }

    /// Queue an entry; its κ must not be below the last one popped.
    #[inline]
    pub(super) fn push(&mut self, x: Pending) {
        let b = self.bucket(f64::from_bits(x.0));
        if b <= self.current {
            // Before the entries of larger κ, after those of equal κ queued before it.
            let at = self.now.partition_point(|y| y.0 >= x.0);
            self.now.insert(at, x);
            return;
        }
        let next = self.head[b];
        let n = if self.free != NONE {
            let n = self.free;
            self.free = self.nodes[n as usize].1;
            self.nodes[n as usize] = (x, next);
            n
        } else {
            self.nodes.push((x, next));
            (self.nodes.len() - 1) as u32
        };
        self.head[b] = n;
    }

    /// The entry of least key (among equal keys, the last queued).
    #[inline]
    pub(super) fn pop(&mut self) -> Option<Pending> {
        while self.now.is_empty() {
            self.current += 1;
            if self.current >= self.head.len() {
                return None;
            }
            let mut n = std::mem::replace(&mut self.head[self.current], NONE);
            while n != NONE {
                let (x, next) = self.nodes[n as usize];
                self.now.push(x);
                self.nodes[n as usize].1 = self.free;
                self.free = n;
                n = next;
            }
            // The list is newest first; stable on the queued order, equal keys keep it.
            self.now.reverse();
            self.now.sort_by_key(|a| std::cmp::Reverse(a.0));
        }
        self.now.pop()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Entries pushed while popping, each at or after the last popped, come out in
    /// increasing κ, equal κ the last queued first, as a sorted reference says.
    #[test]
    fn calendar_pops_in_kappa_order_last_queued_first_among_equal() {
        let end = 0.05;
        let mut q = CalendarQueue::new(end, 64);
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        // Reference: (κ, −sequence) ascending is the pop order.
        let mut live: Vec<(u64, i64)> = Vec::new();
        let mut seq = 0i64;
        let mut now = 0.0f64;
        for _ in 0..200 {
            // Coarse κ so that ties happen; some exactly at now.
            let k = if rnd() < 0.2 {
                now
            } else {
                now + (rnd() * (end - now) * 16.0).floor() / 16.0
            };
            q.push((k.to_bits(), seq as u32, 0));
            live.push((k.to_bits(), -seq));
            seq += 1;
        }
        let mut popped = 0;
        while let Some((bits, s, _)) = q.pop() {
            live.sort();
            let want = live.remove(0);
            assert_eq!((bits, -(s as i64)), want);
            now = f64::from_bits(bits);
            popped += 1;
            if popped % 3 == 0 && popped < 400 {
                let k = if rnd() < 0.3 {
                    now
                } else {
                    now + rnd() * (end - now)
                };
                q.push((k.to_bits(), seq as u32, 0));
                live.push((k.to_bits(), -seq));
                seq += 1;
            }
        }
        assert!(live.is_empty());
        assert!(popped > 200);
    }
}
