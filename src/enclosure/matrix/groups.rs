//! Surfaces combined into one (`Surface::combine`): their groups, and the matrix of
//! the unions.

use super::Matrix;
use crate::geometry::Segment;
use crate::scene::Scene;

/// What the sweep accumulates: per input surface its owner (the surface itself, or its
/// union), and the accumulated rows' names and lengths.
pub(super) struct Accumulated {
    /// The sweep's owner of each input surface.
    pub(super) owner: Vec<u32>,
    /// Names of the accumulated rows (of a union: its first member's).
    pub(super) names: Vec<String>,
    /// Lengths of the accumulated rows (of a union: the sum).
    pub(super) lengths: Vec<f64>,
    /// Rows are unions, so pairs inside one union count (`F_ii`).
    pub(super) unions: bool,
}

impl Accumulated {
    /// Each surface for itself, or with `groups` (not the identity) the unions.
    pub(super) fn new(surfaces: &[(String, Segment)], groups: Option<&[usize]>) -> Accumulated {
        let lengths: Vec<f64> = surfaces.iter().map(|(_, s)| s.length()).collect();
        match groups.filter(|g| !is_identity(g)) {
            None => Accumulated {
                owner: (0..surfaces.len() as u32).collect(),
                names: surfaces.iter().map(|(n, _)| n.clone()).collect(),
                lengths,
                unions: false,
            },
            Some(g) => {
                let gl = group_lengths(&lengths, g);
                let mut names = vec![String::new(); gl.len()];
                for (i, (n, _)) in surfaces.iter().enumerate().rev() {
                    names[g[i]] = n.clone();
                }
                Accumulated {
                    owner: g.iter().map(|&x| x as u32).collect(),
                    names,
                    lengths: gl,
                    unions: true,
                }
            }
        }
    }
}

/// For each surface, the index of its group; groups numbered in order of first member.
pub(crate) fn surface_groups(scene: &Scene) -> Vec<usize> {
    let n = scene.surfaces.len();
    let mut root: Vec<usize> = (0..n).collect();
    for i in 0..n {
        // `combine` points to an earlier surface, so its root is already final.
        if let Some(c) = scene.surfaces[i].combine {
            if c < i {
                root[i] = root[c];
            }
        }
    }
    let mut group_of_root = vec![usize::MAX; n];
    let mut next = 0;
    root.iter()
        .map(|&r| {
            if group_of_root[r] == usize::MAX {
                group_of_root[r] = next;
                next += 1;
            }
            group_of_root[r]
        })
        .collect()
}

/// The matrix of unions of surfaces: `groups[i]` is the group of surface i (numbered
/// from 0 in order of first member, which names the group).
pub(crate) fn combine(m: Matrix, groups: &[usize]) -> Matrix {
    let k = m.k();
    let g = groups.iter().map(|&x| x + 1).max().unwrap_or(0);
    if g == k && is_identity(groups) {
        return m;
    }
    let mut names = vec![String::new(); g];
    for i in (0..k).rev() {
        names[groups[i]] = m.names[i].clone();
    }
    let lengths = group_lengths(&m.lengths, groups);
    let f = combine_entries(&m.f, &m.lengths, groups, &lengths);
    let e = combine_entries(&m.error_estimate, &m.lengths, groups, &lengths);
    Matrix {
        names,
        lengths,
        f,
        error_estimate: e,
        exact: m.exact,
        directions: m.directions,
        time_s: m.time_s,
    }
}

/// Per-entry values (`F_ij` or its estimate, K × K by rows) of the unions, with
/// `group_lengths` the unions' lengths: the length-weighted mean over the emitting
/// union's members of the sum over the receiving union's. An estimate combines as a
/// sum, so the union's estimate bounds its error whenever the members' do. Only the
/// exact path's matrix is combined this way; the fast path accumulates the unions
/// directly ([`Accumulated`]).
pub(crate) fn combine_entries(
    values: &[f64],
    lengths: &[f64],
    groups: &[usize],
    group_lengths: &[f64],
) -> Vec<f64> {
    let k = lengths.len();
    let g = group_lengths.len();
    let mut out = vec![0.0; g * g];
    for i in 0..k {
        for j in 0..k {
            let (a, b) = (groups[i], groups[j]);
            out[a * g + b] += lengths[i] * values[i * k + j];
        }
    }
    for a in 0..g {
        for b in 0..g {
            out[a * g + b] /= group_lengths[a];
        }
    }
    out
}

/// Whether `groups` combines nothing (every surface its own group, in order).
pub(crate) fn is_identity(groups: &[usize]) -> bool {
    groups.iter().enumerate().all(|(i, &x)| x == i)
}

/// The unions' lengths.
pub(crate) fn group_lengths(lengths: &[f64], groups: &[usize]) -> Vec<f64> {
    let g = groups.iter().map(|&x| x + 1).max().unwrap_or(0);
    let mut out = vec![0.0; g];
    for (i, &a) in groups.iter().enumerate() {
        out[a] += lengths[i];
    }
    out
}
