//! The hierarchy walk under the hull of S1' and S2' (clusters whose box misses it are
//! culled) and the cut through it (leaves kept exact, clusters approximated by τ̄).

use super::request::RequestGeometry;
use super::QueryError;
use crate::cache::{Cache, Cluster};
use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{DVec2, Segment};
use crate::visibility::{Blocker, CutBox, Prepared, RequestPieces};

fn box_meets_segment(min: DVec2, max: DVec2, s: &Segment) -> bool {
    crate::geometry::Aabb { min, max }.intersects_segment(s)
}

/// What the query found under the hull of S1' and S2': every cluster whose box
/// touches it, and the exact occluders of its leaves.
pub(super) struct Walk<'a, D: AsRef<[u8]>> {
    pub(super) nodes: Vec<WalkNode<'a, D>>,
    pub(super) blockers: Vec<Blocker>,
}

/// A cluster the walk reached, its box in the request's frame.
pub(super) struct WalkNode<'a, D: AsRef<[u8]>> {
    pub(super) cluster: Cluster<'a, D>,
    pub(super) min: DVec2,
    pub(super) max: DVec2,
    /// Leaf: its blockers. Internal: the walk indices of its children in the hull.
    leaf: Option<std::ops::Range<usize>>,
    pub(super) children: Vec<usize>,
    /// The box meets S1' or S2': never approximated.
    meets_ends: bool,
}

impl<'a, D: AsRef<[u8]>> Walk<'a, D> {
    pub(super) fn new(cache: &'a Cache<D>, prep: &Prepared) -> Result<Self, QueryError> {
        let mut nodes: Vec<WalkNode<'a, D>> = Vec::new();
        let mut blockers = Vec::new();
        // (cache node, parent's walk index)
        let mut stack: Vec<(usize, Option<usize>)> = vec![(0, None)];
        // `open` checks each record only as it is followed; a damaged child range could
        // reach a node twice (or exponentially often), so remember where we have been.
        let mut seen = vec![0u64; (cache.node_count() as usize).div_ceil(64)];
        while let Some((i, parent)) = stack.pop() {
            let cluster = cache.cluster(i)?;
            let (w, bit) = (i / 64, 1u64 << (i % 64));
            match seen.get_mut(w) {
                Some(word) if *word & bit == 0 => *word |= bit,
                _ => return Err(QueryError::DamagedTree { index: i }),
            }
            let (bmin, bmax) = {
                let (min, max) = cluster.bounds();
                (min - prep.origin, max - prep.origin)
            };
            if !prep.hull_touches_box(bmin, bmax) {
                continue;
            }
            let me = nodes.len();
            if let Some(p) = parent {
                nodes[p].children.push(me);
            }
            if cluster.is_leaf() {
                let first = blockers.len();
                for rec in cluster.segments()? {
                    let rec = rec?;
                    if let Some(b) = Blocker::new(prep, &rec) {
                        blockers.push(b);
                    }
                }
                nodes.push(WalkNode {
                    cluster,
                    min: bmin,
                    max: bmax,
                    leaf: Some(first..blockers.len()),
                    children: Vec::new(),
                    meets_ends: true,
                });
                continue;
            }
            // Grown a little: the clipped ends are rounded, and refining is always safe.
            let extent = (bmax - bmin)
                .abs()
                .max_element()
                .max(bmin.abs().max_element())
                .max(bmax.abs().max_element());
            let grow = DVec2::splat(REL_SLACK * extent);
            let (gmin, gmax) = (bmin - grow, bmax + grow);
            // A box that reaches behind the line of S1 or S2 lies between the two hits
            // on some lines of a direction and not on others, so one τ̄ for the
            // direction would be wrong: such boxes are opened, like those meeting S1'
            // or S2' (measured: approximating them made the estimate miss on rooms).
            let corners = [
                gmin,
                DVec2::new(gmax.x, gmin.y),
                gmax,
                DVec2::new(gmin.x, gmax.y),
            ];
            let in_front = corners
                .iter()
                .all(|&c| prep.s1.side(c) > 0.0 && prep.s2.side(c) > 0.0);
            let meets_ends = !in_front
                || box_meets_segment(gmin, gmax, &prep.s1)
                || box_meets_segment(gmin, gmax, &prep.s2);
            nodes.push(WalkNode {
                cluster,
                min: bmin,
                max: bmax,
                leaf: None,
                children: Vec::new(),
                meets_ends,
            });
            // Children in reverse so that they are visited in stored order.
            for c in cluster.children().rev() {
                stack.push((c, Some(me)));
            }
        }
        Ok(Walk { nodes, blockers })
    }
}

/// A cut through the walk: leaves kept exact and clusters approximated.
#[derive(Default)]
pub(super) struct Cut {
    pub(super) leaves: Vec<usize>,
    pub(super) boxes: Vec<usize>,
    pub(super) visited: usize,
}

impl Cut {
    /// Classify walk node `i` (and, if it must be opened, its subtree): a leaf stays
    /// exact, a cluster meeting S1'/S2' is opened, any other is approximated when
    /// `approx` says so.
    pub(super) fn add<D: AsRef<[u8]>>(
        &mut self,
        walk: &Walk<'_, D>,
        i: usize,
        approx: &mut dyn FnMut(usize) -> Result<bool, QueryError>,
    ) -> Result<(), QueryError> {
        let mut stack = vec![i];
        while let Some(i) = stack.pop() {
            self.visited += 1;
            let n = &walk.nodes[i];
            if n.leaf.is_some() {
                self.leaves.push(i);
            } else if !n.meets_ends && approx(i)? {
                self.boxes.push(i);
            } else {
                stack.extend(n.children.iter().rev());
            }
        }
        Ok(())
    }

    pub(super) fn blocker_count<D: AsRef<[u8]>>(&self, walk: &Walk<'_, D>) -> usize {
        self.leaves
            .iter()
            .map(|&i| walk.nodes[i].leaf.clone().map_or(0, |r| r.len()))
            .sum()
    }
}

/// The worst-case line-space bound of approximating walk node `i` (docs/design.md §5).
pub(super) fn node_bound<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    n: &WalkNode<'_, D>,
) -> Result<f64, QueryError> {
    let Some(m) = scale else {
        return Ok(f64::INFINITY);
    };
    let root_dr = geo.max_width(n.max - n.min).sqrt();
    let r1_max = geo.max_over_range(n.cluster.r1(m)?);
    let r2_max = geo.max_over_range(n.cluster.r2_exact()?);
    Ok(geo.delta_theta * root_dr * (r1_max + r2_max) / geo.prep.len1)
}

pub(super) fn cut_boxes<'a, D: AsRef<[u8]>>(
    walk: &Walk<'a, D>,
    cut: &Cut,
    nearest: bool,
) -> Result<Vec<CutBox<'a>>, QueryError> {
    let mut out = Vec::with_capacity(cut.boxes.len());
    for &i in &cut.boxes {
        let n = &walk.nodes[i];
        out.push(CutBox {
            min: n.min,
            max: n.max,
            tau_bar: n.cluster.tau_bar()?,
            nearest,
        });
    }
    Ok(out)
}

pub(super) fn cut_pieces<D: AsRef<[u8]>>(
    scene: &RequestPieces,
    walk: &Walk<'_, D>,
    cut: &Cut,
) -> Vec<u32> {
    let mut out = Vec::new();
    for &i in &cut.leaves {
        if let Some(r) = walk.nodes[i].leaf.clone() {
            out.extend(scene.pieces_of(r));
        }
    }
    out
}
