//! The plain kinetic form-factor sweep's pending swaps (keys tan(θ − a), `plain.rs`),
//! in a calendar of their keys, one per position. The line-space matrix sweep keeps
//! the eager calendar (`calendar.rs`): this one made its 40 × 1000 sweep 1.2 times
//! slower, its keys spreading differently over its one year.
//!
//! Why a calendar queue (Brown 1988) serves the sweep, monotone keys in [0, κ_end)
//! cut into equal buckets, each sorted once when the sweep reaches it, and what it
//! replaced, is in `calendar.rs`; this one differs in how it drops replaced swaps and
//! lays out its buckets.
//!
//! A position k (the swap of the ends at k and k + 1) has at most one pending swap: a
//! swap of its neighbours replaces it. The replaced entry is not looked for: each slot
//! keeps the key of its pending swap, and an entry whose key is not its slot's any more
//! is dropped when its bucket is reached (or when it comes up, in the bucket being
//! swept). Unlinking it from a doubly linked bucket list instead touched two more
//! slots' links at every push and remove. A bucket is one cache line holding
//! [`BUCKET_ENTRIES`] entries, with a list of the rest for crowded ones, so an append
//! touches one line; the occupied buckets are marked in a bitmap, so the sweep steps
//! over the empty ones a word at a time. An entry that comes back to its slot's key
//! (the slot replaced twice, the last swap at the same key as the first) is popped
//! once: a pop clears the slot.
//!
//! The buckets are a year of a calendar (Brown's own design): bucket widths are set
//! by the caller's expected gap between swaps, and the bucket of κ is its width count
//! modulo their number, so that a few buckets a slot serve swaps spread over the
//! whole stretch. A swap is queued about as many gaps ahead as there are slots (each
//! slot has one pending, and one is popped a gap), so a year of two gaps a slot holds
//! nearly all of them, one or two a bucket; the rest wait in their bucket for their
//! year. Buckets over the whole stretch at one gap each made band 16000's buckets
//! 12 MB, at one slot each they held 13 swaps of band 4000 and sorting them was a
//! tenth of the sweep.
//!
//! Among equal keys the last queued comes first: the order of the operations is
//! deterministic, so the sweep is too.

use super::calendar::sort_decreasing_stable;

/// No entry: the end of a spill list.
const NONE: u32 = u32::MAX;
/// A slot with nothing pending.
const NO_KEY: u64 = u64::MAX;

/// Slots a bucket holds in its 16 bytes; more go to its spill list.
const BUCKET_ENTRIES: usize = 3;

/// Most buckets of a queue (16 MiB).
const MAX_BUCKETS: usize = 1 << 20;

/// A bucket's first slots, in the order queued. Only the slot is kept: its key is
/// the slot's pending one (an entry whose slot's pending key lies in another bucket
/// is a replaced one), so four buckets share a cache line.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct Bucket {
    slots: [u32; BUCKET_ENTRIES],
    len: u32,
}

const EMPTY: Bucket = Bucket {
    slots: [0; BUCKET_ENTRIES],
    len: 0,
};

/// Indexed monotone priority queue on κ ∈ [0, κ_end), one entry per slot.
#[derive(Default)]
pub(crate) struct LazyCalendar {
    /// Bucket widths per unit of κ, and the most widths a κ is counted (so that the
    /// count fits the low 32 bits of the rounding trick).
    scale: f64,
    last: f64,
    /// Buckets − 1 (a power of two less one).
    mask: usize,
    /// The width count the sweep is in, and its entries (κ's bits, slot) sorted by
    /// decreasing κ (ties: the last queued at the end), popped from the end.
    current: usize,
    now: Vec<(u64, u32)>,
    buckets: Vec<Bucket>,
    /// One bit a bucket: it may hold entries.
    occupied: Vec<u64>,
    /// Each bucket's slots beyond its line: a list through `spilled` (newest first).
    spill_head: Vec<u32>,
    spilled: Vec<(u32, u32)>,
    /// The key of each slot's pending swap, [`NO_KEY`] if none, and how many slots
    /// have one.
    pending: Vec<u64>,
    live: usize,
}

impl LazyCalendar {
    /// A queue for κ in [0, `kappa_end`) in one year of `buckets` buckets, for slots
    /// `0..slots`.
    #[cfg(test)]
    fn new(kappa_end: f64, buckets: usize, slots: usize) -> Self {
        let mut q = LazyCalendar::default();
        q.reset_year(kappa_end / buckets as f64, buckets, slots);
        q
    }

    /// Empty, with buckets `width` wide in κ, `buckets` of them (to a power of two)
    /// making a year, for slots `0..slots`.
    pub(crate) fn reset_year(&mut self, width: f64, buckets: usize, slots: usize) {
        let buckets = buckets.clamp(64, MAX_BUCKETS).next_power_of_two();
        self.scale = if width > 0.0 && width.is_finite() {
            1.0 / width
        } else {
            0.0
        };
        self.last = f64::from(u32::MAX - 1);
        self.mask = buckets - 1;
        self.current = 0;
        self.now.clear();
        // Only the buckets marked occupied can hold anything: clearing every line for
        // every stretch was a stream of writes as long as the sweep's own.
        for (w, &bits) in self.occupied.iter().enumerate() {
            let mut bits = bits;
            while bits != 0 {
                let b = 64 * w + bits.trailing_zeros() as usize;
                self.buckets[b].len = 0;
                self.spill_head[b] = NONE;
                bits &= bits - 1;
            }
        }
        self.buckets.resize(buckets, EMPTY);
        self.spill_head.resize(buckets, NONE);
        self.occupied.clear();
        self.occupied.resize(buckets.div_ceil(64), 0);
        self.spilled.clear();
        self.pending.clear();
        self.pending.resize(slots, NO_KEY);
        self.live = 0;
    }

    /// The width count of κ (its bits): `κ · scale` rounded. κ ≥ 0, so adding 2^52
    /// to the product (held below 2^32) puts the rounded integer in the low bits of
    /// the sum's mantissa: two instructions where `as usize` saturated in a dozen;
    /// rounding instead of flooring is still monotone in κ, which is all the order
    /// needs (a NaN κ goes to the last count).
    #[inline(always)]
    fn count(&self, key: u64) -> usize {
        const SHIFT: f64 = (1u64 << 52) as f64;
        let x = f64::from_bits(key) * self.scale;
        let x = if x < self.last { x } else { self.last } + SHIFT;
        (x.to_bits() as u32) as usize
    }

    /// Queue the swap of `slot` at κ (its bits), replacing the slot's old one; κ must
    /// not be below the last one popped.
    #[inline(always)]
    pub(crate) fn push(&mut self, slot: u32, key: u64) {
        let p = &mut self.pending[slot as usize];
        self.live += usize::from(*p == NO_KEY);
        *p = key;
        let c = self.count(key);
        if c <= self.current {
            // Before the entries of larger κ, after those of equal κ queued before it.
            let at = self.now.partition_point(|y| y.0 >= key);
            self.now.insert(at, (key, slot));
            return;
        }
        let b = c & self.mask;
        self.occupied[b >> 6] |= 1 << (b & 63);
        let bk = &mut self.buckets[b];
        let len = bk.len as usize;
        if len < BUCKET_ENTRIES {
            bk.slots[len] = slot;
            bk.len += 1;
        } else {
            self.spilled.push((slot, self.spill_head[b]));
            self.spill_head[b] = (self.spilled.len() - 1) as u32;
        }
    }

    /// Drop the slot's swap, if any.
    #[inline(always)]
    pub(crate) fn remove(&mut self, slot: u32) {
        let p = &mut self.pending[slot as usize];
        self.live -= usize::from(*p != NO_KEY);
        *p = NO_KEY;
    }

    /// The entry of least key (among equal keys, the last queued): κ's bits and slot.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(u64, u32)> {
        loop {
            while let Some(x) = self.now.pop() {
                let p = &mut self.pending[x.1 as usize];
                if *p == x.0 {
                    *p = NO_KEY;
                    self.live -= 1;
                    return Some(x);
                }
            }
            if self.live == 0 {
                return None;
            }
            self.advance();
        }
    }

    /// On to the next occupied bucket (cyclically: the next width count whose bucket
    /// is marked), and its entries of this year into `now`.
    fn advance(&mut self) {
        let n = self.buckets.len();
        let from = (self.current + 1) & self.mask;
        // The first marked bucket at or after `from`, wrapping once.
        let mut w = from >> 6;
        let mut bits = self.occupied[w] & (u64::MAX << (from & 63));
        let mut steps = 0;
        while bits == 0 {
            w += 1;
            steps += 1;
            if 64 * w >= n {
                w = 0;
            }
            bits = self.occupied[w];
            if steps > n / 64 + 1 {
                // Nothing marked (only stale entries were left, and they are gone):
                // cannot happen while `live` > 0, but never loop for it.
                self.live = 0;
                return;
            }
        }
        let b = 64 * w + bits.trailing_zeros() as usize;
        let ahead = (b + n - from) & self.mask;
        self.current += 1 + ahead;
        self.draw(b);
    }

    /// Bucket `b`'s live entries of the current width count into `now` (empty),
    /// sorted; its later ones stay, its replaced ones go. A slot listed twice here
    /// (replaced, then queued again in the same bucket) is taken twice with its one
    /// pending key, the copy from the later queuing popped first (ties are popped last
    /// queued first) and the other then dropped as stale by `pop`: the order of the
    /// live swaps is the same as if the first copy had been removed.
    fn draw(&mut self, b: usize) {
        let current = self.current;
        let bk = self.buckets[b];
        let mut line = EMPTY;
        let mut kept = 0usize;
        let mut later: Vec<u32> = Vec::new();
        let mut take = |slot: u32, q: &mut Self, kept: &mut usize, later: &mut Vec<u32>| {
            let key = q.pending[slot as usize];
            if key == NO_KEY {
                return;
            }
            let c = q.count(key);
            if c == current {
                q.now.push((key, slot));
            } else if c > current && (c & q.mask) == b {
                if *kept < BUCKET_ENTRIES {
                    line.slots[*kept] = slot;
                    *kept += 1;
                } else {
                    later.push(slot);
                }
            }
        };
        for i in 0..bk.len as usize {
            take(bk.slots[i], self, &mut kept, &mut later);
        }
        let mut n = std::mem::replace(&mut self.spill_head[b], NONE);
        if n != NONE {
            // The list is newest first: its entries in the order queued, after the
            // line's.
            let mut listed: Vec<u32> = Vec::new();
            while n != NONE {
                let (slot, next) = self.spilled[n as usize];
                listed.push(slot);
                n = next;
            }
            for &slot in listed.iter().rev() {
                take(slot, self, &mut kept, &mut later);
            }
            for &slot in &later {
                self.spilled.push((slot, self.spill_head[b]));
                self.spill_head[b] = (self.spilled.len() - 1) as u32;
            }
        }
        line.len = kept as u32;
        self.buckets[b] = line;
        if kept == 0 && self.spill_head[b] == NONE {
            self.occupied[b >> 6] &= !(1 << (b & 63));
        }
        sort_decreasing_stable(&mut self.now);
    }
}

#[cfg(test)]
mod tests {
    use super::super::queue_check::pops_in_order;
    use super::*;

    /// Entries pushed (some replacing a slot's entry, some removed) while popping,
    /// each at or after the last popped, come out in increasing κ, equal κ the last
    /// queued first, as a sorted reference says.
    /// In one year over the whole range and in years far shorter than it (every
    /// bucket then holding swaps of several years).
    #[test]
    fn lazy_calendar_pops_in_kappa_order_last_queued_first_among_equal() {
        let end = 0.05;
        let slots = 97;
        pops_in_order(LazyCalendar::new(end, 64, slots), end, slots);
        pops_in_order(LazyCalendar::new(end, 1 << 12, slots), end, slots);
        let mut q = LazyCalendar::default();
        q.reset_year(end / 4000.0, 64, slots);
        pops_in_order(q, end, slots);
    }
}
