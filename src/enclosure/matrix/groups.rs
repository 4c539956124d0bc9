//! Surfaces combined into one (`Surface::combine`): their groups, and the matrix of
//! the unions.

use super::Matrix;
use crate::scene::Scene;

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
pub(crate) fn combine(m: &Matrix, groups: &[usize]) -> Matrix {
    let k = m.k();
    let g = groups.iter().map(|&x| x + 1).max().unwrap_or(0);
    if g == k && groups.iter().enumerate().all(|(i, &x)| x == i) {
        return m.clone();
    }
    let mut names = vec![String::new(); g];
    let mut lengths = vec![0.0; g];
    for i in (0..k).rev() {
        names[groups[i]] = m.names[i].clone();
    }
    for i in 0..k {
        lengths[groups[i]] += m.lengths[i];
    }
    let mut f = vec![0.0; g * g];
    let mut e = vec![0.0; g * g];
    for i in 0..k {
        for j in 0..k {
            let (a, b) = (groups[i], groups[j]);
            f[a * g + b] += m.lengths[i] * m.f[i * k + j];
            e[a * g + b] += m.lengths[i] * m.error_estimate[i * k + j];
        }
    }
    for a in 0..g {
        for b in 0..g {
            f[a * g + b] /= lengths[a];
            e[a * g + b] /= lengths[a];
        }
    }
    Matrix {
        names,
        lengths,
        f,
        error_estimate: e,
        directions: m.directions,
        time_s: m.time_s,
    }
}
