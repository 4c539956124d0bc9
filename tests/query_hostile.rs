//! A damaged cache may make a query fail, never panic (DESIGN.md §8): random byte
//! changes anywhere in a small cache, checked by `open` only (not `verify`), then
//! queried at several ε.

mod support;

use penumbra::bake::{bake, BakeParams};
use penumbra::cache::{to_aligned_bytes, AlignedBytes, Cache};
use penumbra::geometry::Segment;
use penumbra::query::{query, query_exact, Criterion, QueryOptions};
use penumbra::scene::Scene;
use proptest::prelude::*;

fn bytes() -> Vec<u8> {
    let scene = Scene::from_segments(support::random_occluders(60, 41, true));
    let p = BakeParams {
        n_theta: 16,
        r1_scales: 4,
        ..BakeParams::default()
    };
    to_aligned_bytes(&bake(&scene, &p).unwrap())
        .as_ref()
        .to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn mutated_caches_never_panic_a_query(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..12)) {
        let mut b = bytes();
        let len = b.len();
        for (i, v) in &flips {
            b[i.index(len)] = *v;
        }
        if let Ok(cache) = Cache::open(AlignedBytes::from_slice(&b)) {
            let (s1, s2) = (Segment::from_coords(0.0, 0.0, 1.0, 0.0), Segment::from_coords(1.3, 2.0, -0.2, 2.2));
            for eps in [0.0, 0.01, 1.0] {
                for criterion in [Criterion::Paper, Criterion::Bound] {
                    if let Ok(a) = query(&cache, &s1, &s2, &QueryOptions { eps, criterion }) {
                        prop_assert!((0.0..=1.0).contains(&a.form_factor));
                    }
                }
            }
            let _ = query_exact(&cache, &s1, &s2);
        }
    }
}
