//! Moved from tests/api/bake.rs: the two row paths against each other, and the layout
//! check of a hierarchy given to the bake as built.

use super::{bake_hierarchy, translucent_cloud};
use crate::bake::tables::RowPath;
use crate::bake::{BakeError, BakeParams, Hierarchy};
use crate::scene::generate::random_cloud;
use crate::scene::Scene;

fn scene(segs: Vec<crate::scene::SceneSegment>) -> Scene {
    Scene::from_segments(segs)
}

/// The wavelet path (n_r cells, Haar forward, filter, inverse) and the direct block
/// integration agree at every k: the transform drops exactly the levels >= k.
#[test]
fn wavelet_filter_agrees_with_block_averages_at_every_k() {
    let segs = translucent_cloud(1500, 9);
    let sc = scene(segs);
    let h = Hierarchy::build(&sc.segments, &BakeParams::default().hierarchy_params());
    h.assert_well_formed();
    let mut worst: f64 = 0.0;
    let (mut differ, mut total) = (0usize, 0usize);
    for k in 0..=6 {
        let p = BakeParams {
            k,
            ..BakeParams::default()
        };
        let wave = bake_hierarchy(h.clone(), sc.hash, &p, RowPath::Wavelet, &|_, _| {}).unwrap();
        let direct = bake_hierarchy(h.clone(), sc.hash, &p, RowPath::Direct, &|_, _| {}).unwrap();
        for (a, b) in wave.tables.iter().zip(&direct.tables) {
            worst = worst.max((a - b).abs() as f64 / (1.0 + b.abs() as f64));
            differ += (a.to_bits() != b.to_bits()) as usize;
            total += 1;
        }
    }
    println!(
        "wavelet vs direct block averages, k = 0..6: max relative difference {worst:.2e}, \
         {differ} of {total} table values not bit-identical"
    );
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn a_hierarchy_out_of_breadth_first_order_is_refused() {
    let sc = scene(random_cloud(200, 6));
    let p = BakeParams::default();
    let good = Hierarchy::build(&sc.segments, &p.hierarchy_params());
    good.assert_well_formed();
    assert!(bake_hierarchy(good.clone(), sc.hash, &p, RowPath::Wavelet, &|_, _| {}).is_ok());
    let mut bad = good.clone();
    let k = bad
        .nodes
        .iter()
        .position(|nd| !nd.is_leaf() && nd.first_child > 1)
        .unwrap();
    bad.nodes[k].first_child -= 1;
    match bake_hierarchy(bad, sc.hash, &p, RowPath::Wavelet, &|_, _| {}) {
        Err(e @ BakeError::Hierarchy(_)) => {
            assert!(e.to_string().contains(&format!("node {k}")), "{e}")
        }
        other => panic!("expected a hierarchy error, got {other:?}"),
    }
    let mut shallow = good;
    let last = shallow.nodes.len() - 1;
    shallow.nodes[last].depth = 0;
    assert!(matches!(
        bake_hierarchy(shallow, sc.hash, &p, RowPath::Wavelet, &|_, _| {}),
        Err(BakeError::Hierarchy(_))
    ));
}
