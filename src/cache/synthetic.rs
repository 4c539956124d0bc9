//! Deterministic synthetic [`Baked`] values of any size, for the cache's tests
//! (test-only: the bench `cache` bakes generated scenes instead). Not a bake: the tables are arbitrary numbers in [0, 1], but the
//! structure (breadth-first quadtree, tiling segment ranges, rows in node order) is
//! exactly what the format requires, so the result passes `Cache::verify`.
//!
//! Every coordinate and table value is a dyadic rational built from integers, so the
//! bytes are the same on every platform.

use crate::bake::hierarchy::{Hierarchy, Node};
use crate::bake::table::NO_ROW;
use crate::bake::{BakeParams, Baked};
use crate::geometry::{Aabb, DVec2, Segment};
use crate::rng::Rng;
use crate::scene::SceneSegment;

/// The shape of a synthetic cache: a full quadtree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SyntheticSpec {
    /// Levels of the full quadtree (1: the root is the only node, a leaf).
    pub(crate) levels: u32,
    /// Segments in every leaf.
    pub(crate) segs_per_leaf: u32,
    /// θ samples per table.
    pub(crate) n_theta: u32,
    /// R1 scales (table kinds = 3 + this).
    pub(crate) r1_scales: u32,
    /// Seed of the arbitrary coordinates and table values.
    pub(crate) seed: u64,
}

impl SyntheticSpec {
    /// The bake parameters recorded in the header (valid ones, as a bake would have).
    pub(crate) fn params(&self) -> BakeParams {
        BakeParams {
            leaf_size: self.segs_per_leaf,
            max_depth: self.levels.saturating_sub(1),
            n_theta: self.n_theta,
            n_r: 16,
            k: 2,
            density_cap: 8.0,
            r1_scales: self.r1_scales,
        }
    }
}

/// A dyadic fraction in [0, 1) with 10 bits.
fn frac(rng: &mut Rng) -> f64 {
    (rng.next_u64() >> 54) as f64 / 1024.0
}

/// The `Baked` of `spec`: same spec, same value, on every platform.
pub(crate) fn synthetic(spec: &SyntheticSpec) -> Baked {
    let levels = spec.levels.max(1);
    let params = spec.params();
    let mut rng = Rng::new(spec.seed);
    let side = (1u64 << (levels - 1)) as f64;

    // Boxes level by level, children of local node j at local 4j..4j+4 (quadrants
    // SW, SE, NW, NE), which is breadth-first order.
    let mut nodes = Vec::new();
    let mut level_boxes = vec![Aabb {
        min: DVec2::ZERO,
        max: DVec2::splat(side),
    }];
    for depth in 0..levels {
        let leaf_level = depth + 1 == levels;
        let next_first = nodes.len() as u64 + level_boxes.len() as u64;
        let leaves_below = 4u64.pow(levels - 1 - depth);
        let mut next = Vec::new();
        for (j, b) in level_boxes.iter().enumerate() {
            let j = j as u64;
            let seg_count = leaves_below * spec.segs_per_leaf as u64;
            nodes.push(Node {
                bbox: *b,
                first_child: if leaf_level {
                    0
                } else {
                    (next_first + 4 * j) as u32
                },
                child_count: if leaf_level { 0 } else { 4 },
                seg_start: (j * seg_count) as u32,
                seg_count: seg_count as u32,
                depth,
            });
            if !leaf_level {
                let c = (b.min + b.max) * 0.5;
                for (lo, hi) in [
                    (b.min, c),
                    (DVec2::new(c.x, b.min.y), DVec2::new(b.max.x, c.y)),
                    (DVec2::new(b.min.x, c.y), DVec2::new(c.x, b.max.y)),
                    (c, b.max),
                ] {
                    next.push(Aabb { min: lo, max: hi });
                }
            }
        }
        level_boxes = next;
    }

    let mut segments = Vec::new();
    for n in nodes.iter().filter(|n| n.is_leaf()) {
        let size = n.bbox.max - n.bbox.min;
        for _ in 0..spec.segs_per_leaf {
            let a = n.bbox.min + DVec2::new(frac(&mut rng), frac(&mut rng)) * size;
            let mut b = n.bbox.min + DVec2::new(frac(&mut rng), frac(&mut rng)) * size;
            if a == b {
                b = n.bbox.max;
            }
            let t = (rng.next_u64() >> 61) as f64 / 7.0;
            segments.push(SceneSegment {
                seg: Segment::new(a, b),
                t,
            });
        }
    }
    let mut order: Vec<u32> = (0..segments.len() as u32).collect();
    for i in (1..order.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }

    let mut row = 0u32;
    let table_row = nodes
        .iter()
        .map(|n| {
            if n.is_leaf() {
                NO_ROW
            } else {
                row += 1;
                row - 1
            }
        })
        .collect();
    let n_values = row as usize * params.table_kinds() * spec.n_theta as usize;
    let tables = (0..n_values)
        .map(|_| (rng.next_u64() >> 40) as f32 / (1u32 << 24) as f32)
        .collect();

    let name = format!("synthetic {spec:?}");
    Baked {
        params,
        scene_hash: *blake3::hash(name.as_bytes()).as_bytes(),
        hierarchy: Hierarchy {
            nodes,
            segments,
            order,
        },
        table_row,
        tables,
    }
}
