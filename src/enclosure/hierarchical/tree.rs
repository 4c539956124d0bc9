//! The radiosity tree: the bake's one hierarchy over every segment, kept where it holds
//! surfaces. A node is an *element* (one surface) or a *cluster* (two or more nodes);
//! chains of single-child nodes collapse. Ids are post-order, children before their
//! parent, so a pull runs up the ids and a push down them.
//!
//! Every node knows its projected length toward the `K` direction bins,
//! `P(φ_k) = Σ_i A_i max(0, n_i · u(φ_k))` over its surfaces (summed up the tree, so a
//! cluster's is exactly the sum of its children's): the cluster's anisotropic "size"
//! seen from a direction, which weighs both how much a cluster emits toward a direction
//! and how the flux it receives from there is shared among its children.

use super::coincide::Coincident;
use crate::bake::{Baked, Hierarchy};
use crate::geometry::{Aabb, DVec2, Segment};
use crate::scene::Scene;

/// Direction bins of the projected lengths and of the flux pushed down the tree.
pub(crate) const K: usize = 64;

/// The unit vector of bin `k`'s centre direction.
pub(crate) fn bin_dir(k: usize) -> DVec2 {
    // Read for every element's projected length: computed once.
    static DIRS: std::sync::OnceLock<[DVec2; K]> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        std::array::from_fn(|k| {
            let phi = (k as f64 + 0.5) * std::f64::consts::TAU / K as f64;
            DVec2::new(phi.cos(), phi.sin())
        })
    })[k]
}

/// The bin of direction `d` (any length > 0).
pub(crate) fn bin_of(d: DVec2) -> usize {
    let phi = d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU);
    ((phi / std::f64::consts::TAU * K as f64) as usize).min(K - 1)
}

/// One node of the radiosity tree.
#[derive(Clone, Debug)]
pub(crate) struct RNode {
    /// `Some(surface index)` for an element.
    pub surface: Option<u32>,
    /// Children (ids into `Tree::nodes`), a range of `Tree::child_ids`.
    pub children: std::ops::Range<u32>,
    /// Range of the bake hierarchy's segment order that holds the node's segments.
    pub hsegs: std::ops::Range<u32>,
    /// Index into `Tree::pp` (clusters only).
    pub cluster: u32,
    /// Tight box of the node's surfaces.
    pub bbox: Aabb,
    /// Length-weighted centroid of the surfaces.
    pub centre: DVec2,
    /// Radius around `centre` that holds every surface.
    pub radius: f64,
    /// Total surface length `A`.
    pub length: f64,
    /// Largest reflectance of the node's surfaces.
    pub rho_max: f64,
    /// `Σ A_i n_i` over the node's surfaces: toward a direction that every one of
    /// them faces, the node's projected length is exactly this vector's component.
    pub nsum: DVec2,
    /// The arc of the surfaces' normal angles `(start, width)` (counter-clockwise,
    /// radians), when it is narrower than a half-turn.
    pub narc: Option<(f64, f64)>,
    /// When the node's surfaces all lie on one line and face the same way: the
    /// segment that spans them, oriented like them. No line leaving a flat node
    /// toward its front can be blocked by the node's own surfaces, so the node's
    /// shaft toward another is that of its span (see [`super::shaft::clear`]).
    pub flat: Option<Segment>,
}

/// The radiosity tree and what the links read from it.
pub(crate) struct Tree {
    pub nodes: Vec<RNode>,
    pub child_ids: Vec<u32>,
    /// `pp[cluster * K + k]`: projected length of a cluster toward bin k.
    pub pp: Vec<f64>,
    /// Per hierarchy segment: the surface it is, if any.
    pub surface_of: Vec<Option<u32>>,
    /// Prefix sums of surface lengths in hierarchy order (length n + 1).
    cum: Vec<f64>,
    /// Per surface: its segment, normal and element node id.
    pub seg: Vec<Segment>,
    pub normal: Vec<DVec2>,
    pub element: Vec<u32>,
    /// Per surface: its hierarchy segment index.
    pub hseg_of: Vec<u32>,
    /// Per surface: the hierarchy segments lying on it (formats/scene.md §10).
    pub coincide: Coincident,
    /// The root's id (the last node).
    pub root: u32,
}

impl Tree {
    /// Element projected length toward bin k.
    pub fn element_pp(&self, s: usize, k: usize) -> f64 {
        self.seg[s].length() * self.normal[s].dot(bin_dir(k)).max(0.0)
    }

    /// Projected length of node `n` toward bin k.
    pub fn pp_of(&self, n: u32, k: usize) -> f64 {
        let nd = &self.nodes[n as usize];
        match nd.surface {
            Some(s) => self.element_pp(s as usize, k),
            None => self.pp[nd.cluster as usize * K + k],
        }
    }

    /// The children of `n`.
    pub fn children(&self, n: u32) -> &[u32] {
        let r = &self.nodes[n as usize].children;
        &self.child_ids[r.start as usize..r.end as usize]
    }

    /// The point at fraction `f` in [0, 1) of the node's surfaces (concatenated in
    /// hierarchy order), with its surface's hierarchy segment index and normal.
    pub fn sample(&self, n: u32, f: f64) -> (DVec2, u32, DVec2) {
        let nd = &self.nodes[n as usize];
        let (a, b) = (nd.hsegs.start as usize, nd.hsegs.end as usize);
        let target = self.cum[a] + f * (self.cum[b] - self.cum[a]);
        // The last hierarchy segment of the range whose start is at or below target
        // and that has length.
        let mut j = a + self.cum[a..=b].partition_point(|&c| c <= target) - 1;
        j = j.min(b - 1);
        while self.surface_of[j].is_none() && j > a {
            j -= 1;
        }
        let mut j2 = j;
        while self.surface_of[j2].is_none() {
            j2 += 1;
        }
        let s = self.surface_of[j2].unwrap_or(0) as usize;
        let len = self.cum[j2 + 1] - self.cum[j2];
        let local = ((target - self.cum[j2]) / len).clamp(0.0, 1.0);
        // Keep off the ends: a sample at a shared corner sees along the neighbour.
        let local = local.clamp(1e-6, 1.0 - 1e-6);
        let sg = &self.seg[s];
        (sg.a + (sg.b - sg.a) * local, j2 as u32, self.normal[s])
    }

    /// Does a line between the surfaces whose hierarchy segments are `ends` pass
    /// hierarchy segment `j` without meeting it: `j` is one of the ends or lies on one
    /// (S-COINCIDE: it cannot block a line that leaves or reaches a surface it lies on).
    #[inline]
    pub fn passes(&self, j: usize, ends: [u32; 2]) -> bool {
        if j as u32 == ends[0] || j as u32 == ends[1] {
            return true;
        }
        self.coincide.lies_on_surface[j]
            && ends.iter().any(|&e| {
                self.surface_of
                    .get(e as usize)
                    .copied()
                    .flatten()
                    .is_some_and(|s| {
                        self.coincide
                            .on(s as usize)
                            .binary_search(&(j as u32))
                            .is_ok()
                    })
            })
    }

    /// Do surfaces `i` and `j` lie on one another (a plate's two faces, or two faces
    /// one over the other): they never exchange light (S-PLATE, S-OVERLAP).
    pub fn lie_on_one_another(&self, i: usize, j: usize) -> bool {
        self.coincide.on(i).binary_search(&self.hseg_of[j]).is_ok()
    }

    /// Number of elements.
    pub fn elements(&self) -> usize {
        self.seg.len()
    }

    /// Bytes held by the tree (for the memory report).
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<RNode>()
            + self.child_ids.len() * 4
            + self.pp.len() * 8
            + self.surface_of.len() * 8
            + self.cum.len() * 8
            + self.seg.len() * (32 + 16 + 8)
            + self.coincide.bytes()
    }
}

/// Builds the tree over `baked`'s hierarchy for `scene`'s surfaces, of reflectances
/// `rho` (one per surface: a union's members take the union's).
pub(crate) fn build(scene: &Scene, baked: &Baked, rho: &[f64]) -> Tree {
    let h: &Hierarchy = &baked.hierarchy;
    let n_seg = h.segments.len();
    let mut scene_to_surface = vec![None; scene.segments.len()];
    for (i, s) in scene.surfaces.iter().enumerate() {
        scene_to_surface[s.segment] = Some(i as u32);
    }
    let surface_of: Vec<Option<u32>> = h
        .order
        .iter()
        .map(|&o| scene_to_surface[o as usize])
        .collect();
    let mut cum = Vec::with_capacity(n_seg + 1);
    cum.push(0.0);
    let mut hseg_of = vec![0u32; scene.surfaces.len()];
    for (j, s) in surface_of.iter().enumerate() {
        let l = match s {
            Some(i) => {
                hseg_of[*i as usize] = j as u32;
                h.segments[j].seg.length()
            }
            None => 0.0,
        };
        cum.push(cum[j] + l);
    }
    let seg: Vec<Segment> = scene
        .surfaces
        .iter()
        .map(|s| scene.segments[s.segment].seg)
        .collect();
    let normal = seg.iter().map(|s| s.normal()).collect();
    let coincide = Coincident::find(h, &hseg_of);
    let mut t = Tree {
        nodes: Vec::new(),
        child_ids: Vec::new(),
        pp: Vec::new(),
        surface_of,
        cum,
        seg,
        normal,
        element: vec![0; scene.surfaces.len()],
        hseg_of,
        coincide,
        root: 0,
    };
    let root = build_node(&mut t, h, 0, rho);
    t.root = root.unwrap_or(0);
    t
}

fn element(t: &mut Tree, j: usize, rho: &[f64]) -> u32 {
    let s = t.surface_of[j].unwrap_or(0) as usize;
    let sg = t.seg[s];
    let id = t.nodes.len() as u32;
    t.nodes.push(RNode {
        surface: Some(s as u32),
        children: 0..0,
        hsegs: j as u32..j as u32 + 1,
        cluster: u32::MAX,
        bbox: Aabb::from_segment(&sg),
        centre: sg.midpoint(),
        radius: 0.5 * sg.length(),
        length: sg.length(),
        rho_max: rho[s],
        nsum: t.normal[s] * sg.length(),
        narc: Some((angle(t.normal[s]), 0.0)),
        flat: Some(sg),
    });
    t.element[s] = id;
    id
}

fn build_node(t: &mut Tree, h: &Hierarchy, n: usize, rho: &[f64]) -> Option<u32> {
    let node = h.nodes[n];
    let kids: Vec<u32> = if node.is_leaf() {
        let js: Vec<usize> = node
            .seg_range()
            .filter(|&j| t.surface_of[j].is_some())
            .collect();
        js.into_iter().map(|j| element(t, j, rho)).collect()
    } else {
        node.children()
            .filter_map(|c| build_node(t, h, c, rho))
            .collect()
    };
    match kids.len() {
        0 => None,
        1 => Some(kids[0]),
        _ if node.is_leaf() => Some(binary(t, &kids)),
        _ => Some(cluster(t, &kids)),
    }
}

/// A binary tree of clusters over `kids` (in order, halved): a leaf of the bake's
/// hierarchy holds up to 8 segments, and a pair split at one of its leaves would
/// otherwise fall from a cluster of 8 straight to its elements.
fn binary(t: &mut Tree, kids: &[u32]) -> u32 {
    if kids.len() == 1 {
        return kids[0];
    }
    let mid = kids.len() / 2;
    let (a, b) = (binary(t, &kids[..mid]), binary(t, &kids[mid..]));
    cluster(t, &[a, b])
}

/// Orders each leaf's segments along its box's longer side (ties in their order), so
/// that halving a leaf's surfaces in order ([`binary`]) halves it in space. The
/// tables are per node, so only the segments' order within leaves changes.
pub(crate) fn order_leaves(h: &mut Hierarchy) {
    for n in 0..h.nodes.len() {
        let node = h.nodes[n];
        if !node.is_leaf() || node.seg_count < 3 {
            continue;
        }
        let r = node.seg_range();
        let size = node.bbox.size();
        let key = |s: &Segment| {
            let m = s.midpoint();
            if size.x >= size.y {
                m.x
            } else {
                m.y
            }
        };
        let mut idx: Vec<usize> = r.clone().collect();
        idx.sort_by(|&i, &j| {
            key(&h.segments[i].seg)
                .total_cmp(&key(&h.segments[j].seg))
                .then(i.cmp(&j))
        });
        let segs: Vec<_> = idx.iter().map(|&i| h.segments[i]).collect();
        let order: Vec<_> = idx.iter().map(|&i| h.order[i]).collect();
        h.segments[r.clone()].copy_from_slice(&segs);
        h.order[r].copy_from_slice(&order);
    }
}

fn cluster(t: &mut Tree, kids: &[u32]) -> u32 {
    let start = t.child_ids.len() as u32;
    t.child_ids.extend_from_slice(kids);
    let (mut bbox, mut length, mut moment, mut rho_max) = (Aabb::EMPTY, 0.0, DVec2::ZERO, 0.0f64);
    let (mut lo, mut hi) = (u32::MAX, 0u32);
    let (mut nsum, mut narc) = (DVec2::ZERO, t.nodes[kids[0] as usize].narc);
    for &c in kids {
        let nd = &t.nodes[c as usize];
        nsum += nd.nsum;
        narc = match (narc, nd.narc) {
            (Some(a), Some(b)) => merge_arcs(a, b),
            _ => None,
        };
        bbox = bbox.union(&nd.bbox);
        length += nd.length;
        moment += nd.centre * nd.length;
        rho_max = rho_max.max(nd.rho_max);
        lo = lo.min(nd.hsegs.start);
        hi = hi.max(nd.hsegs.end);
    }
    let centre = moment / length;
    let radius = bbox
        .corners()
        .iter()
        .map(|p| (*p - centre).length())
        .fold(0.0, f64::max);
    let cl = (t.pp.len() / K) as u32;
    let mut pp = [0.0; K];
    for &c in kids {
        for (k, v) in pp.iter_mut().enumerate() {
            *v += t.pp_of(c, k);
        }
    }
    t.pp.extend_from_slice(&pp);
    let flat = flat_span(t, kids);
    let id = t.nodes.len() as u32;
    t.nodes.push(RNode {
        surface: None,
        children: start..start + kids.len() as u32,
        hsegs: lo..hi,
        cluster: cl,
        bbox,
        centre,
        radius,
        length,
        rho_max,
        nsum,
        narc,
        flat,
    });
    id
}

/// The angle of `d` in [0, 2π).
pub(crate) fn angle(d: DVec2) -> f64 {
    d.y.atan2(d.x).rem_euclid(std::f64::consts::TAU)
}

/// The shortest arc (start, width) holding both arcs, if narrower than a half-turn.
fn merge_arcs(a: (f64, f64), b: (f64, f64)) -> Option<(f64, f64)> {
    let tau = std::f64::consts::TAU;
    let from_a = a.1.max((b.0 - a.0).rem_euclid(tau) + b.1);
    let from_b = b.1.max((a.0 - b.0).rem_euclid(tau) + a.1);
    let best = if from_a <= from_b {
        (a.0, from_a)
    } else {
        (b.0, from_b)
    };
    (best.1 < std::f64::consts::PI).then_some(best)
}

/// The span of `kids` when they are all flat on one line, facing the same way.
fn flat_span(t: &Tree, kids: &[u32]) -> Option<Segment> {
    let first = t.nodes[kids[0] as usize].flat?;
    let n = first.normal();
    let dir = first.b - first.a;
    let scale = kids
        .iter()
        .map(|&c| t.nodes[c as usize].radius)
        .fold(0.0, f64::max)
        * 4.0
        + first.a.abs().max_element();
    // Off the line by less than this counts as on it: the shaft that the span bounds
    // is shrunk by far more (1e-9 of its size), so a member off by less cannot be
    // missed as a blocker of its own cluster.
    let eps = 1e-12 * scale.max(1.0);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut plo, mut phi) = (first.a, first.b);
    for &c in kids {
        let f = t.nodes[c as usize].flat?;
        if f.normal().dot(n) < 1.0 - 1e-12 {
            return None;
        }
        for q in [f.a, f.b] {
            if first.side(q).abs() > eps {
                return None;
            }
            let u = (q - first.a).dot(dir);
            if u < lo {
                lo = u;
                plo = q;
            }
            if u > hi {
                hi = u;
                phi = q;
            }
        }
    }
    Some(Segment { a: plo, b: phi })
}
