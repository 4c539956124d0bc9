//! The two passes of the bake: one per θ sample (density propagated bottom-up, τ̄, R2
//! and the filtered rows of every cluster), then one per cluster (R1 from the rows of
//! all θ samples, and the final table layout).

use super::density::{self, Event};
use super::wavelet;
use crate::geometry::{u, v};
use crate::hierarchy::Hierarchy;

/// How the filtered row of a cluster is obtained (both give the same values up to
/// rounding; see `crate::bake` for which one the bake uses and why).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowPath {
    /// `n_r` cell averages, Haar forward transform, levels `>= k` dropped, inverse
    /// transform, then one value per block of `n_r / 2^k` cells.
    Wavelet,
    /// The `2^k` block averages integrated directly from the events.
    Direct,
}

/// What the per-θ pass needs, already checked.
#[derive(Clone, Copy, Debug)]
pub struct PassParams {
    pub n_theta: usize,
    pub n_r: usize,
    pub k: u32,
    pub fixed: density::Fixed,
    pub path: RowPath,
}

impl PassParams {
    /// Cells of a filtered row: `2^k`.
    pub fn cells(&self) -> usize {
        1usize << self.k
    }
}

/// The per-θ results for every table row (internal node, in row order).
pub struct ThetaOut {
    /// `[τ̄, R2_FILTERED, R2_EXACT]` per row.
    pub stats: Vec<[f32; 3]>,
    /// `τ_f` per row, `2^k` values each, over the cells of `[-R, R]`.
    pub rows: Vec<f32>,
}

/// θ sample `i`: `i π / n_theta`.
pub fn theta_of(i: usize, n_theta: usize) -> f64 {
    i as f64 * std::f64::consts::PI / n_theta as f64
}

/// Scratch buffers of one θ pass, reused from node to node.
#[derive(Default)]
struct Scratch {
    pieces: Vec<(f64, f64)>,
    cells: Vec<f64>,
    wave: Vec<f64>,
    tmp: Vec<Event>,
    merge: [Vec<Event>; 2],
}

/// Everything at θ sample `i` (see the module docs of `crate::bake`).
pub fn theta_pass(
    h: &Hierarchy,
    table_row: &[u32],
    n_rows: usize,
    i: usize,
    p: &PassParams,
) -> ThetaOut {
    let theta = theta_of(i, p.n_theta);
    let uu = u(theta);
    let cells = p.cells();
    let mut out = ThetaOut {
        stats: vec![[0.0; 3]; n_rows],
        rows: vec![0.0; n_rows * cells],
    };
    // `lists[n]` holds node n's events from when it is computed until its parent has
    // merged it. Nodes are visited last to first; children come after their parent, so
    // they are ready when it is visited, and the lists alive at any time belong to
    // disjoint subtrees: at most 2 events per segment (plus the one being built).
    let mut lists: Vec<Vec<Event>> = vec![Vec::new(); h.nodes.len()];
    let mut sc = Scratch::default();
    for n in (0..h.nodes.len()).rev() {
        let node = &h.nodes[n];
        let centre = node.bbox.center();
        let mut ev = Vec::new();
        if node.is_leaf() {
            let segs = h.segments.get(node.seg_range()).unwrap_or(&[]);
            density::leaf_events(segs, centre, uu, &p.fixed, &mut ev);
        } else {
            let children: Vec<Vec<Event>> = node
                .children()
                .map(|c| std::mem::take(&mut lists[c]))
                .collect();
            let parts: Vec<(&[Event], f64)> = node
                .children()
                .zip(&children)
                .map(|(c, l)| (l.as_slice(), (h.nodes[c].bbox.center() - centre).dot(uu)))
                .collect();
            density::merge_shifted(&parts, &mut ev, &mut sc.merge);
        }
        if let Some(&row) = table_row.get(n) {
            if row != u32::MAX {
                let row = row as usize;
                let (st, tau_f) = node_row(h, n, &ev, theta, p, &mut sc);
                out.stats[row] = st;
                out.rows[row * cells..(row + 1) * cells].copy_from_slice(&tau_f);
            }
        }
        if n > 0 {
            lists[n] = ev;
        }
    }
    out
}

/// τ̄, R2_FILTERED, R2_EXACT and the filtered row of internal node `n` at `theta`.
fn node_row(
    h: &Hierarchy,
    n: usize,
    ev: &[Event],
    theta: f64,
    p: &PassParams,
    sc: &mut Scratch,
) -> ([f32; 3], Vec<f32>) {
    let node = &h.nodes[n];
    let half = 0.5 * node.bbox.width_at(theta);
    let big_r = 0.5 * node.bbox.size().length();
    let cells = p.cells();
    let grid = match p.path {
        RowPath::Direct => cells,
        RowPath::Wavelet => p.n_r,
    };
    sc.cells.resize(grid, 0.0);
    let (mut tau_bar, r2_exact) =
        density::sweep_node(ev, half, big_r, &p.fixed, &mut sc.cells, &mut sc.pieces);
    if !(half > 0.0) {
        // A box of zero width at θ (all its segments on one line parallel to the lines,
        // e.g. collinear vertical segments seen at θ = 0): τ̄ is defined by continuity.
        // As θ' → θ the lines crossing the box are spread along the box's length in
        // proportion to the distance along v(θ), so the limit of τ̄ is the mean, along
        // v(θ), of the transmittance of the segments covering each point. R2 ~ sqrt(w)
        // tends to 0 (`sweep_node` gives 0 for an empty interval).
        let vv = v(theta);
        let s = node.bbox.size();
        let half_v = 0.5 * (s.x * theta.sin().abs() + s.y * theta.cos().abs());
        let segs = h.segments.get(node.seg_range()).unwrap_or(&[]);
        density::leaf_events(segs, node.bbox.center(), vv, &p.fixed, &mut sc.tmp);
        tau_bar = if half_v > 0.0 {
            density::tau_bar_and_r2(&sc.tmp, half_v, &p.fixed, &mut sc.pieces).0
        } else {
            1.0
        };
    }
    if p.path == RowPath::Wavelet {
        // n_r is a power of two and k <= log2 n_r: checked by the caller.
        wavelet::smooth(&mut sc.cells, p.k, &mut sc.wave).expect("checked n_r and k");
    }
    // After the filter the row is constant on blocks of n_r / 2^k cells.
    let block = grid / cells;
    let tau_f: Vec<f64> = (0..cells).map(|b| (-sc.cells[b * block]).exp()).collect();
    let r2_filtered = density::row_r2(&tau_f, big_r, half);
    (
        [tau_bar as f32, r2_filtered as f32, r2_exact as f32],
        tau_f.iter().map(|&t| t as f32).collect(),
    )
}

/// Fill one table row (`kinds × n_theta` values, layout of `Baked::tables`) of table
/// row `row` from the per-θ results.
pub fn assemble_row(
    chunk: &mut [f32],
    row: usize,
    per_theta: &[ThetaOut],
    big_r: f64,
    r1_scales: usize,
    cells: usize,
) {
    use super::table;
    let n = per_theta.len();
    for (i, t) in per_theta.iter().enumerate() {
        let [tb, r2f, r2e] = t.stats[row];
        chunk[table::TAU_BAR * n + i] = tb;
        chunk[table::R2_FILTERED * n + i] = r2f;
        chunk[table::R2_EXACT * n + i] = r2e;
    }
    let rows: Vec<&[f32]> = per_theta
        .iter()
        .map(|t| &t.rows[row * cells..(row + 1) * cells])
        .collect();
    let h = 2.0 * big_r / cells as f64;
    // dist[s-1][i] = ‖τ_f(θ_i) - τ_f(θ_{i+s})‖ over [-R, R]; past π the row of
    // θ_{j} is the reversed row of θ_{j-n} (τ(r, θ + π) = τ(-r, θ)).
    let max_s = 1usize << (r1_scales - 1);
    let mut dist = vec![0.0f64; max_s * n];
    for s in 1..=max_s {
        for i in 0..n {
            let j = i + s;
            let a = rows[i];
            let d2: f64 = if j < n {
                a.iter().zip(rows[j]).map(|(&x, &y)| sq(x, y)).sum()
            } else {
                let b = rows[(j - n) % n];
                a.iter().zip(b.iter().rev()).map(|(&x, &y)| sq(x, y)).sum()
            };
            dist[(s - 1) * n + i] = (h * d2).sqrt();
        }
    }
    // R1 at scale m: the max over the partners j = i ± s, s <= 2^m; the pair
    // (i - s, i) is dist_s at (i - s) mod n (the reversal is an isometry).
    for i in 0..n {
        let mut best = 0.0f64;
        let mut s_done = 0usize;
        for m in 0..r1_scales {
            let s_max = 1usize << m;
            for s in s_done + 1..=s_max {
                let fwd = dist[(s - 1) * n + i];
                let back = dist[(s - 1) * n + (i + n * s - s) % n];
                best = best.max(fwd).max(back);
            }
            s_done = s_max;
            chunk[(table::R1_FIRST + m) * n + i] = best as f32;
        }
    }
}

#[inline]
fn sq(x: f32, y: f32) -> f64 {
    let d = x as f64 - y as f64;
    d * d
}
