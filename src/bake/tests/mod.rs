//! Tests of the bake's internals (its public surface is tested in tests/api/bake.rs,
//! tests/api/bake_stream.rs and tests/api/hierarchy.rs).

mod bake;
mod density;
mod hierarchy;
mod measure;
mod stream;

use super::params::{BakeError, BakeParams};
use super::plan::BakePlan;
use super::tables::RowPath;
use super::{Baked, Hierarchy};
use crate::scene::generate::{random_cloud, Rng};
use crate::scene::SceneSegment;

/// The bake of an already built hierarchy, with a chosen row path. `scene_hash` is
/// stored as is.
fn bake_hierarchy(
    hierarchy: Hierarchy,
    scene_hash: [u8; 32],
    params: &BakeParams,
    path: RowPath,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Baked, BakeError> {
    BakePlan::from_hierarchy(hierarchy, scene_hash, params, path)?.bake_in_memory(progress)
}

/// A cloud with semi-transparent segments: t uniform in (0, 1), some opaque, some
/// nearly clear and a few nearly black.
fn translucent_cloud(n: usize, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    random_cloud(n, seed)
        .into_iter()
        .map(|s| {
            let t = match rng.below(6) {
                0 => 0.0,
                1 => 1e-6,
                2 => 0.97,
                _ => rng.f64(),
            };
            SceneSegment { t, ..s }
        })
        .collect()
}
