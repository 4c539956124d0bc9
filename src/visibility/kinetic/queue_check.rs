//! The one check both calendars of pending swaps pass (`calendar.rs`, `lazy_calendar.rs`):
//! entries pushed (some replacing a slot's entry, some removed) while popping, each at
//! or after the last popped, come out in increasing κ, equal κ the last queued first,
//! as a sorted reference says.

use super::calendar::CalendarQueue;
use super::lazy_calendar::LazyCalendar;

/// A monotone priority queue of one pending swap a slot, keyed by κ's bits.
pub(super) trait SlotQueue {
    fn push(&mut self, slot: u32, key: u64);
    fn remove(&mut self, slot: u32);
    fn pop(&mut self) -> Option<(u64, u32)>;
}

impl SlotQueue for CalendarQueue {
    fn push(&mut self, slot: u32, key: u64) {
        CalendarQueue::push(self, slot, key)
    }
    fn remove(&mut self, slot: u32) {
        CalendarQueue::remove(self, slot)
    }
    fn pop(&mut self) -> Option<(u64, u32)> {
        CalendarQueue::pop(self)
    }
}

impl SlotQueue for LazyCalendar {
    fn push(&mut self, slot: u32, key: u64) {
        LazyCalendar::push(self, slot, key)
    }
    fn remove(&mut self, slot: u32) {
        LazyCalendar::remove(self, slot)
    }
    fn pop(&mut self) -> Option<(u64, u32)> {
        LazyCalendar::pop(self)
    }
}

/// Random pushes (κ on a coarse grid in [now, `end`), so that ties happen, a quarter
/// exactly at now) and removes over `slots` slots, two after each of the first 400
/// pops, every pop checked against the reference: per slot (κ's bits, −sequence),
/// the least is the next pop.
pub(super) fn pops_in_order(mut q: impl SlotQueue, end: f64, slots: usize) {
    let mut seed = 12345u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut live: Vec<Option<(u64, i64)>> = vec![None; slots];
    let mut seq = 0i64;
    let mut now = 0.0f64;
    let mut step = |q: &mut dyn SlotQueue, live: &mut Vec<Option<(u64, i64)>>, now: f64| {
        let slot = (rnd() * slots as f64) as usize;
        if rnd() < 0.15 {
            q.remove(slot as u32);
            live[slot] = None;
            return;
        }
        let k = if rnd() < 0.25 {
            now
        } else {
            now + (rnd() * (end - now) * 1600.0).floor() / 1600.0
        };
        q.push(slot as u32, k.to_bits());
        live[slot] = Some((k.to_bits(), -seq));
        seq += 1;
    };
    for _ in 0..200 {
        step(&mut q, &mut live, now);
    }
    let mut popped = 0;
    while let Some((bits, s)) = q.pop() {
        let want = live
            .iter()
            .enumerate()
            .filter_map(|(i, x)| x.map(|x| (x, i)))
            .min()
            .expect("the reference has entries too");
        assert_eq!((bits, s as usize), (want.0 .0, want.1));
        live[s as usize] = None;
        now = f64::from_bits(bits);
        popped += 1;
        if popped < 400 {
            for _ in 0..2 {
                step(&mut q, &mut live, now);
            }
        }
    }
    assert!(live.iter().all(Option::is_none));
    assert!(popped > 100);
}
