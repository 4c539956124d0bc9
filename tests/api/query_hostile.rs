//! A damaged cache may make a query fail, never panic (docs/design.md §8): random byte
//! changes anywhere in a small cache, checked by `open` only (not `verify`), then
//! queried at several ε.

use crate::support;

use penumbra::bake::BakeParams;
use penumbra::cache::{AlignedBytes, Cache};
use penumbra::geometry::Segment;
use penumbra::query::{Criterion, QueryOptions};
use penumbra::scene::Scene;
use proptest::prelude::*;

fn bytes() -> Vec<u8> {
    let scene = Scene::from_segments(support::random_occluders(60, 41, true));
    let p = BakeParams {
        n_theta: 16,
        r1_scales: 4,
        ..BakeParams::default()
    };
    scene.bake(&p).unwrap().to_aligned_bytes().as_ref().to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    #[test]
    fn mutated_caches_never_panic_a_query(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..12)) {
        let mut b = bytes();
        let len = b.len();
        for (i, v) in &flips {
            b[i.index(len)] = *v;
        }
        if let Ok(cache) = Cache::from_bytes(AlignedBytes::from_slice(&b)) {
            let (s1, s2) = (Segment::from_coords(0.0, 0.0, 1.0, 0.0), Segment::from_coords(1.3, 2.0, -0.2, 2.2));
            for eps in [0.0, 0.01, 1.0] {
                for criterion in [Criterion::Paper, Criterion::Bound] {
                    if let Ok(a) = cache.query(&s1, &s2, &QueryOptions { eps, criterion, target: None }) {
                        prop_assert!((0.0..=1.0).contains(&a.form_factor));
                    }
                }
            }
            let _ = cache.query_exact(&s1, &s2);
        }
    }
}

fn open_bytes(b: &[u8]) -> Cache<AlignedBytes> {
    Cache::from_bytes(AlignedBytes::from_slice(b)).expect("open checks structure only")
}

/// The byte offset of section `name` of `cache`.
fn section(cache: &Cache<AlignedBytes>, name: &str) -> usize {
    let s = cache
        .sections()
        .into_iter()
        .find(|s| s.name == name)
        .unwrap();
    s.offset as usize
}

/// A request whose hull covers every occluder of `bytes()`.
fn covering() -> (Segment, Segment) {
    (
        Segment::from_coords(-1.0, 0.0, 2.0, 0.0),
        Segment::from_coords(2.0, 2.0, -1.0, 2.0),
    )
}

/// Regression (review): child ranges that overlap made the walk follow every path of a
/// DAG (exponentially many on a chain) and count shared segments twice.
#[test]
fn a_node_reached_twice_is_a_damaged_tree_not_a_hang() {
    let mut b = bytes();
    let cache = open_bytes(&b);
    // Two internal nodes at the same depth: give the second the first one's children.
    let internal: Vec<usize> = (0..cache.node_count() as usize)
        .filter(|&i| !cache.cluster(i).unwrap().is_leaf())
        .collect();
    let depth = |i: usize| cache.cluster(i).unwrap().depth();
    let (a, z) = internal
        .iter()
        .flat_map(|&a| internal.iter().map(move |&z| (a, z)))
        .find(|&(a, z)| a < z && depth(a) == depth(z))
        .expect("two internal nodes at one depth");
    let children = cache.cluster(a).unwrap().children();
    let (fa, ca) = (children.start as u32, children.len() as u32);
    // formats/cache.md: node records of 56 bytes, first_child and child_count at 32.
    let at = section(&cache, "nodes") + z * 56 + 32;
    drop(cache);
    b[at..at + 4].copy_from_slice(&fa.to_le_bytes());
    b[at + 4..at + 8].copy_from_slice(&ca.to_le_bytes());
    let cache = open_bytes(&b);
    let (s1, s2) = covering();
    let e = cache.query(&s1, &s2, &QueryOptions::default()).unwrap_err();
    assert!(e.to_string().contains("reached twice"), "{e}");
}

/// Regression (review): a NaN transmittance in a stored segment silently made it
/// transparent; it must be refused as damage.
#[test]
fn a_damaged_segment_record_is_refused() {
    let mut b = bytes();
    let cache = open_bytes(&b);
    // formats/cache.md: segment records of 48 bytes, t after a and b (4 × f64).
    let at = section(&cache, "segments") + 3 * 48 + 32;
    drop(cache);
    b[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    let cache = open_bytes(&b);
    let (s1, s2) = covering();
    assert!(cache
        .query_exact(&s1, &s2)
        .unwrap_err()
        .to_string()
        .contains("segment 3"));
    assert!(cache.query(&s1, &s2, &QueryOptions::default()).is_err());
}

/// Regression (review): request coordinates near f64::MAX overflowed the midpoint to
/// inf and gave F = 0 with success; they are refused like scene coordinates over 1e150.
#[test]
fn huge_request_coordinates_are_refused() {
    let cache = open_bytes(&bytes());
    let (x, l) = (1e308, 1e300);
    let s1 = Segment::from_coords(x, 0.0, x, l);
    let s2 = Segment::from_coords(x - l, l, x - l, 0.0);
    assert!(cache.query(&s1, &s2, &QueryOptions::default()).is_err());
    assert!(cache.query_exact(&s1, &s2).is_err());
    // At the cap itself the request is still answered (translation keeps it exact).
    let (x, l) = (1e150, 1.0);
    let s1 = Segment::from_coords(x, 0.0, x, -l);
    let s2 = Segment::from_coords(x - l, -l, x - l, 0.0);
    let f = cache
        .query(&s1, &s2, &QueryOptions::default())
        .unwrap()
        .form_factor;
    assert!(f.is_finite() && (0.0..=1.0).contains(&f));
}

/// A 10th field was reported at column 1, not at that field.
#[test]
fn batch_tenth_field_is_reported_at_column_1() {
    let e = penumbra::query::parse_batch(b"0 0 1 0 1 1 0 1 0 extra\n", "b").unwrap_err();
    assert_eq!((e.line, e.column), (1, 19), "{e}");
    assert!(
        e.to_string().starts_with("b:1:19: expected 9 fields"),
        "{e}"
    );
    // Too few fields: the line's start.
    let e = penumbra::query::parse_batch(b"  0 0 1 0\n", "b").unwrap_err();
    assert_eq!((e.line, e.column), (1, 1), "{e}");
}

/// `eps=0.1` was refused with a message that listed `eps` among the
/// expected keys.
#[test]
fn batch_eps_key_refused_with_a_message_that_lists_eps_as_expected() {
    let e = penumbra::query::parse_batch(b"0 0 1 0 1 1 0 1 eps=0.1\n", "b").unwrap_err();
    assert_eq!((e.line, e.column), (1, 17));
    let msg = e.to_string();
    assert!(msg.contains("bare number (0.1), not eps=0.1"), "{msg}");
    let e = penumbra::query::parse_batch(b"0 0 1 0 1 1 0 1 tol=0.1\n", "b").unwrap_err();
    assert!(!e.to_string().contains("expected eps"), "{e}");
}

/// The batch reads its lines through the scene format's line layer: a bad byte is
/// reported at its own line and column, with its value; a lone CR keeps its message.
#[test]
fn batch_lines_through_the_shared_line_layer() {
    let e = penumbra::query::parse_batch(b"0 0 1 0 1 1 0 1 0\n0 0 \xff\n", "b").unwrap_err();
    assert_eq!(
        e.to_string(),
        "b:2:5: invalid UTF-8 at byte offset 22 (byte 0xff)"
    );
    let e = penumbra::query::parse_batch(b"0 0 1\r0 1 1 0 1 0\n", "b").unwrap_err();
    assert_eq!(
        e.to_string(),
        "b:1:6: carriage return not followed by a line feed (use LF or CRLF line endings)"
    );
    // A last line ending in a bare CR is a line.
    assert_eq!(
        penumbra::query::parse_batch(b"0 0 1 0 1 1 0 1 0\r", "b")
            .unwrap()
            .len(),
        1
    );
}

/// The batch's progress callback counts every answer once.
#[test]
fn batch_progress_callback_counts_every_answer() {
    let cache = open_bytes(&bytes());
    let (s1, s2) = covering();
    let reqs: Vec<penumbra::query::Request> = (0..50)
        .map(|i| penumbra::query::Request {
            s1,
            s2,
            eps: 0.0,
            target: None,
            line: i + 1,
        })
        .collect();
    let seen = std::sync::Mutex::new(Vec::new());
    let answers = cache.query_batch(
        &reqs,
        &penumbra::query::BatchOptions {
            criterion: Criterion::Paper,
            method: penumbra::query::BatchMethod::Tables,
            progress: penumbra::Progress::new(&|d, t| seen.lock().unwrap().push((d, t))),
        },
    );
    assert_eq!(answers.len(), 50);
    let mut seen = seen.into_inner().unwrap();
    seen.sort();
    assert_eq!(seen.len(), 51);
    assert!(seen
        .iter()
        .enumerate()
        .all(|(i, &(d, t))| d == i as u64 && t == 50));
}
