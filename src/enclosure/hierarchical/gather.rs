//! Push–pull gathering over the links (Hanrahan–Salzman–Aupperle), with directional
//! clusters.
//!
//! *Pull*: a cluster's directional radiosity toward bin k is the projected-length
//! weighted mean of its surfaces' radiosities, `B̃[k] = Σ_i B_i P_i(k) / P(k)`, summed
//! up the tree. *Gather*: over every link, each end receives `G B̃` of the other end
//! (an element as irradiance per unit length, a cluster as flux in the bin of the
//! direction it came from). *Push*: a cluster's flux in bin k goes to its children in
//! proportion to their projected lengths toward k, which sum to the parent's, so no
//! flux is made or lost on the way down and a child facing away gets none. Then
//! `B = E + ρ H` on the elements (Jacobi), until the change is below the tolerance.
//!
//! The gather runs over the links in their (deterministic) order on one thread: it is
//! a few milliseconds per sweep, and a sum in a fixed order makes the answer the same
//! whatever the number of threads.

use super::links::Link;
use super::tree::{Tree, K};

/// The directional radiosity of every cluster (`bt[cluster * K + k]`) from the
/// element radiosities `b`.
pub(crate) fn directional(t: &Tree, b: &[f64]) -> Vec<f64> {
    let mut bp = vec![0.0; t.pp.len()];
    for (id, nd) in t.nodes.iter().enumerate() {
        if nd.surface.is_some() {
            continue;
        }
        let cl = nd.cluster as usize;
        let mut acc = [0.0f64; K];
        for &c in t.children(id as u32) {
            let cn = &t.nodes[c as usize];
            match cn.surface {
                Some(s) => {
                    let bs = b[s as usize];
                    if bs != 0.0 {
                        for (k, a) in acc.iter_mut().enumerate() {
                            *a += bs * t.element_pp(s as usize, k);
                        }
                    }
                }
                None => {
                    let cc = cn.cluster as usize;
                    for (k, a) in acc.iter_mut().enumerate() {
                        *a += bp[cc * K + k];
                    }
                }
            }
        }
        bp[cl * K..(cl + 1) * K].copy_from_slice(&acc);
    }
    // B̃ = BP / P (0 toward a direction the cluster does not face).
    for (v, p) in bp.iter_mut().zip(&t.pp) {
        *v = if *p > 0.0 { *v / p } else { 0.0 };
    }
    bp
}

/// The source value of node `n` toward bin k.
fn source(t: &Tree, b: &[f64], bt: &[f64], n: u32, k: usize) -> f64 {
    let nd = &t.nodes[n as usize];
    match nd.surface {
        Some(s) => b[s as usize],
        None => bt[nd.cluster as usize * K + k],
    }
}

/// One gather and push: the irradiance of every element from the radiosities `b`,
/// and (when `err` is given) the per-unit-length error estimate of that irradiance:
/// the links' systematic errors summed, their random errors in quadrature (counted at
/// [`RANDOM_SIGMAS`] standard errors).
pub(crate) fn irradiance(
    t: &Tree,
    links: &[Link],
    b: &[f64],
    bt: &[f64],
    mut err: Option<&mut Vec<f64>>,
) -> Vec<f64> {
    let mut h = vec![0.0; t.elements()];
    let mut phi = vec![0.0; t.pp.len()];
    // Per node: error of the irradiance per unit length (pushed down unchanged).
    // Per node: (systematic, squared random) error of the irradiance per unit length.
    let mut node_err = err.as_ref().map(|_| vec![(0.0, 0.0); t.nodes.len()]);
    let mut receive = |n: u32, k: usize, flux: f64, dflux: (f64, f64), h: &mut Vec<f64>| {
        let nd = &t.nodes[n as usize];
        let per = match nd.surface {
            Some(s) => {
                h[s as usize] += flux / nd.length;
                nd.length
            }
            None => {
                phi[nd.cluster as usize * K + k] += flux;
                t.pp[nd.cluster as usize * K + k].max(1e-300)
            }
        };
        if let Some(e) = node_err.as_mut() {
            let x = &mut e[n as usize];
            x.0 += dflux.0 / per;
            x.1 += (dflux.1 / per) * (dflux.1 / per);
        }
    };
    for l in links {
        let (kp, kq) = (l.kp as usize, l.kq as usize);
        let (bq, bp) = (source(t, b, bt, l.q, kq), source(t, b, bt, l.p, kp));
        let (dg, dr) = (l.dg as f64, l.dr as f64);
        receive(l.p, kp, l.g * bq, (dg * bq, dr * bq), &mut h);
        receive(l.q, kq, l.g * bp, (dg * bp, dr * bp), &mut h);
    }
    // Push, parents before children (ids descend).
    for id in (0..t.nodes.len()).rev() {
        let nd = &t.nodes[id];
        if nd.surface.is_some() {
            continue;
        }
        let cl = nd.cluster as usize;
        for &c in t.children(id as u32) {
            if let Some(e) = node_err.as_mut() {
                let up = e[id];
                let x = &mut e[c as usize];
                x.0 += up.0;
                x.1 += up.1;
            }
        }
        for k in 0..K {
            let f = phi[cl * K + k];
            if f == 0.0 {
                continue;
            }
            let pn = t.pp[cl * K + k];
            for &c in t.children(id as u32) {
                let cn = &t.nodes[c as usize];
                match cn.surface {
                    Some(s) => {
                        let share = t.element_pp(s as usize, k) / pn;
                        h[s as usize] += f * share / cn.length;
                    }
                    None => {
                        let cc = cn.cluster as usize;
                        phi[cc * K + k] += f * t.pp[cc * K + k] / pn;
                    }
                }
            }
        }
    }
    if let (Some(out), Some(ne)) = (err.as_mut(), node_err) {
        out.clear();
        out.extend(t.element.iter().map(|&n| {
            let (sys, sq) = ne[n as usize];
            sys + RANDOM_SIGMAS * sq.sqrt()
        }));
    }
    h
}

/// The links' estimated error of the total flux they deliver, both ways: each link's
/// systematic error plus [`RANDOM_SIGMAS`] of its random one, times the radiosity it
/// carries from each end. (What the energy balance may be off by because of them;
/// no division by a receiver's size, so a receiver of no reflectance, whose own error
/// the refinement ignores, still counts.)
pub(crate) fn flux_error(t: &Tree, links: &[Link], b: &[f64], bt: &[f64]) -> f64 {
    links
        .iter()
        .map(|l| {
            let (bq, bp) = (
                source(t, b, bt, l.q, l.kq as usize),
                source(t, b, bt, l.p, l.kp as usize),
            );
            (l.dg as f64 + RANDOM_SIGMAS * l.dr as f64) * (bq + bp)
        })
        .sum()
}

/// The random part of an error estimate is counted at this many standard errors
/// (about a 95% interval): at one, the largest error over a building's elements
/// passed the estimate (2.1% against 2.0% on a 2 × 2 building at `max_error` 0.05, once
/// the pairs proved blocked no longer padded it with their sampling floor).
const RANDOM_SIGMAS: f64 = 3.0;

/// Jacobi iteration of `B = update(H(B))` from `start` until the largest change is at
/// most `tol` times the largest radiosity (or `max_iter` sweeps). `update` is
/// `E + ρ H` per unknown (a union's members share one). Returns (B, H, sweeps, last
/// change).
pub(crate) fn solve(
    t: &Tree,
    links: &[Link],
    update: &dyn Fn(&[f64]) -> Vec<f64>,
    start: &[f64],
    tol: f64,
    max_iter: usize,
) -> (Vec<f64>, Vec<f64>, usize, f64) {
    let mut b = start.to_vec();
    let mut iter = 0;
    loop {
        let bt = directional(t, &b);
        let h = irradiance(t, links, &b, &bt, None);
        let nb = update(&h);
        let change = nb
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let scale = nb.iter().cloned().fold(0.0, f64::max);
        b = nb;
        iter += 1;
        if change <= tol * scale || iter >= max_iter || !change.is_finite() {
            let bt = directional(t, &b);
            let h = irradiance(t, links, &b, &bt, None);
            return (b, h, iter, change);
        }
    }
}

/// Per element, the sum of its row of the links' view factors `Σ_j F_ij`: the
/// irradiance when every radiosity is 1 (a cluster's directional radiosity is then 1
/// toward every direction it faces).
pub(crate) fn row_sums(t: &Tree, links: &[Link]) -> Vec<f64> {
    let ones = vec![1.0; t.elements()];
    let bt = directional(t, &ones);
    irradiance(t, links, &ones, &bt, None)
}
