//! Sorting the ends of a direction or of a stretch's start in linear time
//! (docs/design.md §5.1): integer keys that order as `f64::total_cmp` does, bucketed
//! over the ρ-range they spread on, each bucket sorted on the whole key, so that the
//! order is the comparison sort's bit for bit.

/// Fewer keys than this are sorted by `sort_unstable`: the buckets' passes cost more.
const BUCKET_SORT_MIN: usize = 256;

/// Sort `keys` (from [`sort_key`]; `rho(i)` the ρ of the key at i, all in
/// `[lo, hi]`) into the order `sort_unstable` gives. The ends of a direction spread
/// over the beam's ρ-range, so cutting that range into one bucket per key leaves about
/// one key in each: a counting pass, a scatter and a sort of each small bucket put
/// them in order in linear time, where the comparison sort was a third of an ε
/// answer's estimate. ρ maps to its bucket monotonically (`(ρ − lo) · scale`, rounded
/// down), so the buckets are in ρ-order and each is sorted on the whole key: the order
/// is the comparison sort's, bit for bit, whatever the spread (a crowded bucket only
/// costs its own sort).
pub(super) fn sort_in_range(
    keys: &mut Vec<u128>,
    rho: impl Fn(usize) -> f64,
    (lo, hi): (f64, f64),
    spread: &mut Vec<u128>,
    bucket: &mut Vec<u32>,
    starts: &mut Vec<u32>,
) {
    let n = keys.len();
    if n < BUCKET_SORT_MIN || !(hi > lo) || !(hi - lo).is_finite() || n >= u32::MAX as usize {
        keys.sort_unstable();
        return;
    }
    let buckets = n;
    let scale = buckets as f64 / (hi - lo);
    bucket.clear();
    starts.clear();
    starts.resize(buckets + 1, 0);
    for i in 0..n {
        let r = rho(i);
        if r.is_nan() {
            keys.sort_unstable();
            return;
        }
        // Below lo (it is not) would saturate to 0, above hi clamps: still monotone.
        let b = (((r - lo) * scale) as usize).min(buckets - 1);
        bucket.push(b as u32);
        starts[b + 1] += 1;
    }
    // Running sum in a register: `starts[b + 1] += starts[b]` waited on its own store.
    let mut sum = 0u32;
    for s in starts.iter_mut() {
        sum += *s;
        *s = sum;
    }
    spread.clear();
    spread.resize(n, 0);
    // `starts[b]` runs forward as bucket b fills; afterwards it is bucket b + 1's start.
    for (&k, &b) in keys.iter().zip(bucket.iter()) {
        let at = &mut starts[b as usize];
        spread[*at as usize] = k;
        *at += 1;
    }
    let mut begin = 0usize;
    for &end in &starts[..buckets] {
        let end = end as usize;
        let run = &mut spread[begin..end];
        if run.len() > 1 {
            if run.len() <= 16 {
                insertion_sort(run);
            } else {
                run.sort_unstable();
            }
        }
        begin = end;
    }
    std::mem::swap(keys, spread);
}

fn insertion_sort(run: &mut [u128]) {
    for i in 1..run.len() {
        let k = run[i];
        let mut j = i;
        while j > 0 && run[j - 1] > k {
            run[j] = run[j - 1];
            j -= 1;
        }
        run[j] = k;
    }
}

/// A key whose integer order is the order of `(ρ, point)` (`f64::total_cmp`, then the
/// point), with `index` in the low bits: sorting plain integers is about twice as fast
/// as sorting the 24-byte ends with a comparator, and the sort is a third of an ε
/// answer's estimate.
pub(super) fn sort_key(rho: f64, point: u32, index: usize) -> u128 {
    let bits = rho.to_bits();
    // total_cmp's order as an unsigned integer: negative values reversed below positive.
    let mono = if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    };
    ((mono as u128) << 64) | ((point as u128) << 32) | (index as u128 & 0xffff_ffff)
}

#[cfg(test)]
mod tests {
    use super::{sort_in_range, sort_key, BUCKET_SORT_MIN};
    use proptest::prelude::*;

    /// `sort_in_range` on keys of `rhos` (point `i % 7`, so that ties in ρ are broken
    /// by the point and then the index) against `sort_unstable`.
    fn agrees_with_sort_unstable(rhos: &[f64], range: (f64, f64)) {
        let mut keys: Vec<u128> = rhos
            .iter()
            .enumerate()
            .map(|(i, &r)| sort_key(r, (i % 7) as u32, i))
            .collect();
        let mut want = keys.clone();
        want.sort_unstable();
        let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
        sort_in_range(&mut keys, |i| rhos[i], range, &mut a, &mut b, &mut c);
        assert_eq!(keys, want);
    }

    /// Clustered, tied, at the range's ends, NaN, infinite, an empty range, short
    /// lists: every case gives the comparison sort's order.
    #[test]
    fn bucket_sort_gives_the_comparison_sort_s_order_on_awkward_spreads() {
        let n = 4 * BUCKET_SORT_MIN;
        let spread: Vec<f64> = (0..n).map(|i| ((i * 7919) % n) as f64 / n as f64).collect();
        agrees_with_sort_unstable(&spread, (0.0, 1.0));
        let crowded: Vec<f64> = (0..n).map(|i| if i % 3 == 0 { 0.0 } else { 1.0 }).collect();
        agrees_with_sort_unstable(&crowded, (0.0, 1.0));
        let one_bucket: Vec<f64> = (0..n).map(|i| 0.5 + 1e-12 * (i % 13) as f64).collect();
        agrees_with_sort_unstable(&one_bucket, (0.0, 1.0));
        let mut wild = spread.clone();
        wild[3] = f64::INFINITY;
        wild[5] = f64::NEG_INFINITY;
        wild[8] = -0.0;
        wild[9] = 0.0;
        wild[10] = 5.0;
        wild[11] = -5.0;
        agrees_with_sort_unstable(&wild, (0.0, 1.0));
        let mut nan = spread.clone();
        nan[17] = f64::NAN;
        agrees_with_sort_unstable(&nan, (0.0, 1.0));
        agrees_with_sort_unstable(&spread, (0.5, 0.5));
        agrees_with_sort_unstable(&spread, (1.0, 0.0));
        agrees_with_sort_unstable(&spread, (f64::NEG_INFINITY, 1.0));
        agrees_with_sort_unstable(&spread[..10], (0.0, 1.0));
        let huge: Vec<f64> = spread.iter().map(|x| 1e300 * x - 5e299).collect();
        agrees_with_sort_unstable(&huge, (-5e299, 5e299));
    }

    proptest! {
        #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::with_cases(200) })]

        /// Random ρ in random ranges (values may fall outside them), with ties.
        #[test]
        fn bucket_sort_gives_the_comparison_sort_s_order(
            rhos in proptest::collection::vec(prop_oneof![-2.0f64..3.0, Just(0.0), Just(1.0)], 0..2000),
            lo in -1.0f64..0.5,
            width in 0.0f64..2.0,
        ) {
            agrees_with_sort_unstable(&rhos, (lo, lo + width));
        }
    }

    /// The integer keys sort as `(f64::total_cmp, point)` does, through zero, the two
    /// zeros, subnormals, infinities and ties broken by the point.
    #[test]
    fn sort_keys_order_as_total_cmp_then_point() {
        let rhos = [
            f64::NEG_INFINITY,
            -1e300,
            -2.5,
            -1.0,
            -5e-324,
            -0.0,
            0.0,
            5e-324,
            1e-300,
            1.0,
            1.0,
            2.5,
            1e300,
            f64::INFINITY,
        ];
        let mut items: Vec<(f64, u32)> = Vec::new();
        for (k, &r) in rhos.iter().enumerate() {
            items.push((r, (7 * k as u32) % 5));
            items.push((r, 9));
        }
        let mut by_cmp = items.clone();
        by_cmp.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut keys: Vec<u128> = items
            .iter()
            .enumerate()
            .map(|(i, &(r, p))| sort_key(r, p, i))
            .collect();
        keys.sort_unstable();
        let by_key: Vec<(f64, u32)> = keys
            .iter()
            .map(|&k| items[(k & 0xffff_ffff) as usize])
            .collect();
        assert_eq!(by_key.len(), by_cmp.len());
        for (a, b) in by_key.iter().zip(&by_cmp) {
            assert_eq!(a.0.to_bits(), b.0.to_bits());
            assert_eq!(a.1, b.1);
        }
    }
}
