//! Exhaustive damage: truncation at every offset, every byte flip (rehashed or not), and a bounded proptest fuzz over mutated bytes.

use super::*;
use proptest::prelude::*;

// ---- exhaustive damage ----

/// Truncation at every byte offset: open refuses, whether the prefix still declares the
/// old length or was fixed up to the new one (and rehashed).
#[test]
fn truncation_at_every_offset() {
    for b in [small(), medium()] {
        let (p, _) = header_of(&b);
        let header_end = 56 + p.header_len as usize;
        let step = |len: usize| if len <= header_end + 64 { 1 } else { 7 };
        let mut len = 0;
        while len < b.len() {
            let t = AlignedBytes::from_slice(&b[..len]);
            assert!(Cache::from_bytes(&t).is_err(), "truncated at {len} opened");
            if len >= 56 {
                let mut v = b[..len].to_vec();
                v[16..24].copy_from_slice(&(len as u64).to_le_bytes());
                format::rehash(&mut v);
                let t = AlignedBytes::from_slice(&v);
                assert!(
                    Cache::from_bytes(&t).is_err(),
                    "truncated at {len} with a fixed-up length opened"
                );
            }
            len += step(len);
        }
    }
}

/// A flipped byte anywhere in a small cache: open may pass, verify never does, and
/// nothing panics.
#[test]
fn every_single_byte_flip_is_caught() {
    let b = small();
    assert!(exercise(&b));
    for at in 0..b.len() {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut v = b.to_vec();
            v[at] ^= mask;
            assert!(
                !exercise(&AlignedBytes::from_slice(&v)),
                "flip {mask:#x} at byte {at} passed verify"
            );
        }
    }
}

/// The same flips, rehashed: what is left is the structural walk alone. Most flips
/// break a rule; those that pass must still give a canonical file (checked by
/// `exercise`) and never a panic.
#[test]
fn every_rehashed_byte_flip_is_safe() {
    let b = medium();
    let mut accepted = 0;
    for at in 0..b.len() {
        for mask in [0x01u8, 0x80] {
            if (24..56).contains(&at) {
                continue;
            }
            let mut v = b.to_vec();
            v[at] ^= mask;
            format::rehash(&mut v);
            accepted += exercise(&AlignedBytes::from_slice(&v)) as usize;
        }
    }
    // Flips of coordinates and table values stay valid data; the structure does not.
    assert!(accepted > 0 && accepted < b.len() * 2);
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip {
        at: usize,
        mask: u8,
    },
    Set {
        at: usize,
        value: u8,
    },
    Truncate {
        len: usize,
    },
    /// Copy `len` bytes from `from` over `to` (a splice of the file into itself).
    Splice {
        from: usize,
        to: usize,
        len: usize,
    },
    Insert {
        at: usize,
        bytes: Vec<u8>,
    },
    Remove {
        at: usize,
        len: usize,
    },
    /// Overwrite a little-endian u64 with an interesting value (counts, offsets).
    Word {
        at: usize,
        value: u64,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let interesting = prop_oneof![
        Just(0u64),
        Just(1),
        Just(56),
        Just(64),
        Just(u32::MAX as u64),
        Just(u32::MAX as u64 + 1),
        Just(u64::MAX),
        Just(1 << 40),
        any::<u64>()
    ];
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(at, mask)| Mutation::Flip { at, mask }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Set { at, value }),
        any::<usize>().prop_map(|len| Mutation::Truncate { len }),
        (any::<usize>(), any::<usize>(), 1usize..200)
            .prop_map(|(from, to, len)| Mutation::Splice { from, to, len }),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..70)
        )
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (any::<usize>(), 1usize..100).prop_map(|(at, len)| Mutation::Remove { at, len }),
        (any::<usize>(), interesting).prop_map(|(at, value)| Mutation::Word { at, value }),
    ]
}

fn apply(v: &mut Vec<u8>, m: &Mutation) {
    let n = v.len().max(1);
    match m {
        Mutation::Flip { at, mask } => {
            if let Some(b) = v.get_mut(at % n) {
                *b ^= mask;
            }
        }
        Mutation::Set { at, value } => {
            if let Some(b) = v.get_mut(at % n) {
                *b = *value;
            }
        }
        Mutation::Truncate { len } => v.truncate(len % n),
        Mutation::Splice { from, to, len } => {
            let (from, to) = (from % n, to % n);
            let len = (*len).min(v.len() - from.max(to));
            let chunk = v[from..from + len].to_vec();
            v[to..to + len].copy_from_slice(&chunk);
        }
        Mutation::Insert { at, bytes } => {
            let at = at % (v.len() + 1);
            v.splice(at..at, bytes.iter().copied());
        }
        Mutation::Remove { at, len } => {
            let at = at % n;
            let end = (at + len).min(v.len());
            v.drain(at.min(end)..end);
        }
        Mutation::Word { at, value } => {
            // Aligned to 4 bytes: where the prefix, header and record fields are.
            let at = at % n / 4 * 4;
            let end = (at + 8).min(v.len());
            v[at..end].copy_from_slice(&value.to_le_bytes()[..end - at]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, max_shrink_iters: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    /// Random damage, as it comes (the hash is stale): never a panic, never a pass.
    #[test]
    fn fuzz_mutated_bytes(ms in proptest::collection::vec(mutation(), 1..6), big in any::<bool>()) {
        let b = if big { medium() } else { small() };
        let mut v = b.to_vec();
        for m in &ms {
            apply(&mut v, m);
        }
        let ok = exercise(&AlignedBytes::from_slice(&v));
        prop_assert!(!ok || v == b.to_vec(), "damaged bytes passed verify");
    }

    /// Random damage with the hash recomputed and, half the time, the declared length
    /// fixed up: this reaches the structural checks. Never a panic; a file that passes
    /// is canonical (checked inside `exercise`).
    #[test]
    fn fuzz_mutated_bytes_rehashed(ms in proptest::collection::vec(mutation(), 1..6), big in any::<bool>(), fix_len in any::<bool>()) {
        let b = if big { medium() } else { small() };
        let mut v = b.to_vec();
        for m in &ms {
            apply(&mut v, m);
        }
        if fix_len && v.len() >= 24 {
            let len = v.len() as u64;
            v[16..24].copy_from_slice(&len.to_le_bytes());
        }
        format::rehash(&mut v);
        exercise(&AlignedBytes::from_slice(&v));
    }

    /// Arbitrary bytes behind a valid prefix: the header decoder and section checks.
    #[test]
    fn fuzz_random_after_prefix(tail in proptest::collection::vec(any::<u8>(), 0..600), header_len in 0u32..400) {
        let mut v = small()[..56].to_vec();
        v.extend_from_slice(&tail);
        v[12..16].copy_from_slice(&header_len.to_le_bytes());
        let len = v.len() as u64;
        v[16..24].copy_from_slice(&len.to_le_bytes());
        format::rehash(&mut v);
        prop_assert!(!exercise(&AlignedBytes::from_slice(&v)), "random bytes passed verify");
    }
}
