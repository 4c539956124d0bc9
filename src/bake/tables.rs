//! The two passes of the bake: one per θ sample (density propagated bottom-up, τ̄, R2
//! and the filtered rows of every cluster), then one per cluster (R1 from the rows of
//! all θ samples, and the final table layout).

use super::density::{self, Event};
use super::hierarchy::Hierarchy;
use super::table::NO_ROW;
#[cfg(test)]
use super::wavelet;
use crate::geometry::{u, v};

/// How the filtered row of a cluster is obtained (both give the same values up to
/// rounding; see `crate::bake` for which one the bake uses and why).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RowPath {
    /// `n_r` cell averages, Haar forward transform, levels `>= k` dropped, inverse
    /// transform, then one value per block of `n_r / 2^k` cells. The literal reading of
    /// docs/design.md §4, kept as the tests' cross-check of `Direct`.
    #[cfg(test)]
    Wavelet,
    /// The `2^k` block averages integrated directly from the events.
    Direct,
}

/// What the per-θ pass needs, already checked.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PassParams {
    /// θ samples over [0, π).
    pub(crate) n_theta: usize,
    /// Cells of the unfiltered row over `[-R, R]` (a power of two), for the wavelet
    /// path.
    #[cfg(test)]
    pub(crate) n_r: usize,
    /// Haar levels kept: the filtered row has `2^k` blocks.
    pub(crate) k: u32,
    /// The fixed-point scale and density cap of this bake.
    pub(crate) fixed: density::Fixed,
    /// How filtered rows are computed (both give the same tables).
    pub(crate) path: RowPath,
}

impl PassParams {
    /// Cells of a filtered row: `2^k`.
    pub(crate) fn cells(&self) -> usize {
        1usize << self.k
    }
}

/// The per-θ results for every table row (internal node, in row order).
pub(crate) struct ThetaOut {
    /// `[τ̄, R2_FILTERED, R2_EXACT]` per row.
    pub(crate) stats: Vec<[f32; 3]>,
    /// `τ_f` per row, `2^k` values each, over the cells of `[-R, R]`.
    pub(crate) rows: Vec<f32>,
}

/// θ sample `i`: `i π / n_theta`.
pub(crate) fn theta_of(i: usize, n_theta: usize) -> f64 {
    i as f64 * std::f64::consts::PI / n_theta as f64
}

/// Scratch buffers of θ passes, reused from node to node and from one θ to the next
/// (a fresh pair of level buffers per θ cost a page fault per 4 KiB and the copies of
/// their growth).
#[derive(Default)]
pub(crate) struct Scratch {
    pieces: Vec<(f64, f64)>,
    cells: Vec<f64>,
    #[cfg(test)]
    wave: Vec<f64>,
    tmp: Vec<Event>,
    merge: [Vec<Event>; 2],
    below: Vec<Event>,
    here: Vec<Event>,
    below_lists: Vec<(usize, usize, usize)>,
    here_lists: Vec<(usize, usize, usize)>,
    tau_f: Vec<f64>,
}

/// The node index ranges of the levels of a breadth-first hierarchy (root level
/// first), or a message naming the first node that breaks the layout that
/// [`theta_pass`] relies on: depths non-decreasing, and the nodes of each level the
/// concatenation of the children blocks of the previous level's internal nodes, in
/// node order (what `Hierarchy::build` produces).
pub(crate) fn levels(h: &Hierarchy) -> Result<Vec<std::ops::Range<usize>>, String> {
    let nodes = &h.nodes;
    if nodes.is_empty() {
        return Err("the hierarchy has no root node".into());
    }
    if nodes[0].depth != 0 {
        return Err(format!("the root has depth {}, not 0", nodes[0].depth));
    }
    let mut next_child = 1usize;
    for (n, nd) in nodes.iter().enumerate() {
        if n > 0 && nd.depth < nodes[n - 1].depth {
            return Err(format!(
                "node {n} has depth {} after a node of depth {}",
                nd.depth,
                nodes[n - 1].depth
            ));
        }
        if nd.is_leaf() {
            continue;
        }
        let (first, count) = (nd.first_child as usize, nd.child_count as usize);
        if first != next_child || first.checked_add(count).is_none_or(|e| e > nodes.len()) {
            return Err(format!(
                "node {n}: children {first}..{} are not the next block after {next_child}",
                first + count
            ));
        }
        for (c, child) in nodes.iter().enumerate().skip(first).take(count) {
            if child.depth != nd.depth + 1 {
                return Err(format!(
                    "node {c} has depth {} but its parent {n} has depth {}",
                    child.depth, nd.depth
                ));
            }
        }
        next_child += count;
    }
    if next_child != nodes.len() {
        return Err(format!("nodes {next_child}.. are nobody's children"));
    }
    let mut out = Vec::new();
    let mut start = 0;
    for n in 1..=nodes.len() {
        if n == nodes.len() || nodes[n].depth != nodes[start].depth {
            out.push(start..n);
            start = n;
        }
    }
    Ok(out)
}

/// Everything at θ sample `i` (see the module docs of `crate::bake`). `levels` comes
/// from [`levels`].
///
/// The levels are processed deepest first, each node of a level in reverse node order,
/// its events appended to one buffer for the whole level. In that order the children
/// blocks of a level's internal nodes were produced, one level down, in exactly the
/// order in which the parents now consume them, so each parent takes the next ranges
/// of the previous level's buffer. Two buffers alternate (at most 2 events per segment
/// each) and no node allocates anything.
pub(crate) fn theta_pass(
    h: &Hierarchy,
    levels: &[std::ops::Range<usize>],
    table_row: &[u32],
    n_rows: usize,
    i: usize,
    p: &PassParams,
    scratch: &mut Scratch,
) -> ThetaOut {
    let theta = theta_of(i, p.n_theta);
    let normal = u(theta);
    let cells = p.cells();
    let mut out = ThetaOut {
        stats: vec![[0.0; 3]; n_rows],
        rows: vec![0.0; n_rows * cells],
    };
    // Taken out of the scratch so that they can be borrowed apart from the rest.
    let mut below = std::mem::take(&mut scratch.below);
    let mut here = std::mem::take(&mut scratch.here);
    // (node, start, end) of each list of the level below / of this level.
    let mut below_lists = std::mem::take(&mut scratch.below_lists);
    let mut here_lists = std::mem::take(&mut scratch.here_lists);
    let mut tau_f = std::mem::take(&mut scratch.tau_f);
    tau_f.resize(cells, 0.0);
    for level in levels.iter().rev() {
        here.clear();
        here_lists.clear();
        let mut cursor = 0usize;
        for n in level.clone().rev() {
            let start = here.len();
            node_events(
                h,
                n,
                normal,
                p,
                &below,
                &below_lists,
                &mut cursor,
                &mut here,
                scratch,
            );
            let end = here.len();
            if let Some(&row) = table_row.get(n) {
                if row != NO_ROW {
                    let row = row as usize;
                    out.stats[row] =
                        node_row(h, n, &here[start..end], theta, p, scratch, &mut tau_f);
                    for (dst, &t) in out.rows[row * cells..(row + 1) * cells]
                        .iter_mut()
                        .zip(&tau_f)
                    {
                        *dst = t as f32;
                    }
                }
            }
            here_lists.push((n, start, end));
        }
        std::mem::swap(&mut below, &mut here);
        std::mem::swap(&mut below_lists, &mut here_lists);
    }
    below.clear();
    below_lists.clear();
    (
        scratch.below,
        scratch.here,
        scratch.below_lists,
        scratch.here_lists,
        scratch.tau_f,
    ) = (below, here, below_lists, here_lists, tau_f);
    out
}

/// Append node `n`'s sorted event list at `normal` to `here`: a leaf's from its
/// segments, an internal node's by merging its children's lists, the next ranges of
/// `below_lists` from `cursor` on, each shifted into the node's frame.
#[allow(clippy::too_many_arguments)]
fn node_events(
    h: &Hierarchy,
    n: usize,
    normal: crate::geometry::DVec2,
    p: &PassParams,
    below: &[Event],
    below_lists: &[(usize, usize, usize)],
    cursor: &mut usize,
    here: &mut Vec<Event>,
    scratch: &mut Scratch,
) {
    let node = &h.nodes[n];
    let centre = node.bbox.center();
    if node.is_leaf() {
        let segs = h.segments.get(node.seg_range()).unwrap_or(&[]);
        density::leaf_events(segs, centre, normal, &p.fixed, here);
        return;
    }
    let count = node.child_count as usize;
    let taken = below_lists.get(*cursor..*cursor + count).unwrap_or(&[]);
    *cursor += count;
    let part = |&(c, s, e): &(usize, usize, usize)| -> (&[Event], f64) {
        (
            &below[s..e],
            (h.nodes[c].bbox.center() - centre).dot(normal),
        )
    };
    // Taken in reverse node order: reversed back so that ties go to the first child.
    if count <= 4 {
        let mut parts: [(&[Event], f64); 4] = [(&[], 0.0); 4];
        for (slot, r) in parts.iter_mut().zip(taken.iter().rev()) {
            *slot = part(r);
        }
        density::merge_shifted(&parts[..taken.len()], here, &mut scratch.merge)
    } else {
        let parts: Vec<(&[Event], f64)> = taken.iter().rev().map(part).collect();
        density::merge_shifted(&parts, here, &mut scratch.merge)
    }
}

/// τ̄, R2_FILTERED, R2_EXACT and the filtered row of internal node `n` at `theta`.
fn node_row(
    h: &Hierarchy,
    n: usize,
    ev: &[Event],
    theta: f64,
    p: &PassParams,
    scratch: &mut Scratch,
    tau_f: &mut [f64],
) -> [f32; 3] {
    let node = &h.nodes[n];
    let half = 0.5 * node.bbox.width_at(theta);
    let big_r = 0.5 * node.bbox.size().length();
    let cells = p.cells();
    let grid = match p.path {
        RowPath::Direct => cells,
        #[cfg(test)]
        RowPath::Wavelet => p.n_r,
    };
    scratch.cells.resize(grid, 0.0);
    let (mut tau_bar, r2_exact) = density::sweep_node(
        ev,
        half,
        big_r,
        &p.fixed,
        &mut scratch.cells,
        &mut scratch.pieces,
    );
    if half <= 0.0 {
        // A box of zero width at θ (all its segments on one line parallel to the lines,
        // e.g. collinear vertical segments seen at θ = 0): τ̄ is defined by continuity.
        // As θ' → θ the lines crossing the box are spread along the box's length in
        // proportion to the distance along v(θ), so the limit of τ̄ is the mean, along
        // v(θ), of the transmittance of the segments covering each point. R2 ~ sqrt(w)
        // tends to 0 (`sweep_node` gives 0 for an empty interval).
        let along = v(theta);
        let s = node.bbox.size();
        let half_v = 0.5 * (s.x * theta.sin().abs() + s.y * theta.cos().abs());
        let segs = h.segments.get(node.seg_range()).unwrap_or(&[]);
        scratch.tmp.clear();
        density::leaf_events(segs, node.bbox.center(), along, &p.fixed, &mut scratch.tmp);
        tau_bar = if half_v > 0.0 {
            density::tau_bar_and_r2(&scratch.tmp, half_v, &p.fixed, &mut scratch.pieces).0
        } else {
            1.0
        };
    }
    #[cfg(test)]
    if p.path == RowPath::Wavelet {
        // n_r is a power of two and k <= log2 n_r: checked by the caller.
        wavelet::smooth(&mut scratch.cells, p.k, &mut scratch.wave).expect("checked n_r and k");
    }
    // After the filter the row is constant on blocks of n_r / 2^k cells.
    let block = grid / cells;
    for (b, t) in tau_f.iter_mut().enumerate() {
        *t = (-scratch.cells[b * block]).exp();
    }
    let r2_filtered = density::row_r2(tau_f, big_r, half);
    [tau_bar as f32, r2_filtered as f32, r2_exact as f32]
}

/// Fill one table row (`kinds × n_theta` values, layout of `Baked::tables`) of table
/// row `row` from the per-θ results.
pub(crate) fn assemble_row(
    chunk: &mut [f32],
    row: usize,
    per_theta: &[ThetaOut],
    big_r: f64,
    r1_scales: usize,
    cells: usize,
) {
    use super::table::{self, TableLayout};
    let n = per_theta.len();
    // The chunk is one row of the tables.
    let layout = TableLayout {
        kinds: table::R1_FIRST + r1_scales,
        n_theta: n,
    };
    let at = |kind: usize, i: usize| layout.start(0, kind) + i;
    for (i, t) in per_theta.iter().enumerate() {
        let [tb, r2f, r2e] = t.stats[row];
        chunk[at(table::TAU_BAR, i)] = tb;
        chunk[at(table::R2_FILTERED, i)] = r2f;
        chunk[at(table::R2_EXACT, i)] = r2e;
    }
    // The rows of θ_0 .. θ_{2n-1} in one contiguous buffer: past π the row of θ_j is
    // the reversed row of θ_{j-n} (τ(r, θ + π) = τ(-r, θ)). Then the distance of
    // θ_i to θ_{i+s} for every i is one pass over two slices `s` rows apart, which
    // vectorises (this pass was a quarter of a bake when done row pair by row pair).
    let mut ext = vec![0.0f64; 2 * n * cells];
    for (i, t) in per_theta.iter().enumerate() {
        let src = &t.rows[row * cells..(row + 1) * cells];
        for (c, &x) in src.iter().enumerate() {
            ext[i * cells + c] = x as f64;
            ext[(n + i) * cells + (cells - 1 - c)] = x as f64;
        }
    }
    let h = 2.0 * big_r / cells as f64;
    // dist[s-1][i] = ‖τ_f(θ_i) - τ_f(θ_{i+s})‖² / h over [-R, R].
    // For s = 1, 2, ..: dist[i] = ‖τ_f(θ_i) - τ_f(θ_{i+s})‖² / h over [-R, R]; R1 at
    // scale m is the max over the partners j = i ± s, s <= 2^m, and the pair (i - s, i)
    // is dist[(i - s) mod n] (the reversal is an isometry). Kept squared: the max is
    // taken before the one square root per table value. O(n) memory whatever the
    // number of scales.
    let mut best = vec![0.0f64; n];
    let mut dist = vec![0.0f64; n];
    let mut sq = vec![0.0f64; n * cells];
    let mut next_scale = 0usize;
    for s in 1..=1usize << (r1_scales - 1) {
        let a = &ext[..n * cells];
        let b = &ext[s * cells..(s + n) * cells];
        for ((d, &x), &y) in sq.iter_mut().zip(a).zip(b) {
            *d = (x - y) * (x - y);
        }
        for (i, d) in dist.iter_mut().enumerate() {
            *d = sq[i * cells..(i + 1) * cells].iter().sum::<f64>();
        }
        for (i, bst) in best.iter_mut().enumerate() {
            let fwd = dist[i];
            let back = dist[(i + n - s % n) % n];
            // Plain comparisons: the values are sums of squares, never NaN.
            *bst = if fwd > *bst { fwd } else { *bst };
            *bst = if back > *bst { back } else { *bst };
        }
        if s == 1usize << next_scale {
            for (i, &bst) in best.iter().enumerate() {
                chunk[at(table::R1_FIRST + next_scale, i)] = (h * bst).sqrt() as f32;
            }
            next_scale += 1;
        }
    }
}
