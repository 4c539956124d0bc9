//! What the bake parameters do, measured (the figures behind `BakeParams::default()`;
//! was examples/bake_params.rs, which needs the bake's internals):
//!
//!     cargo test --release --lib bake::tests::measure -- --ignored --nocapture
//!
//! For each setting, over every internal cluster and θ sample: the mean of R2_EXACT,
//! R2_FILTERED, R1 at scales 0 and 5 (each divided by sqrt(w), so clusters of all
//! sizes weigh alike), and `|mean_w τ_f - τ̄|`, how far the filtered transmittance's
//! mean over the box's lines is from the exact τ̄ (what the filter and the cap distort),
//! and R2 of the *ideal* filtered row (the cell means of the exact τ on the same 2^k
//! cells) with the mean |R2_FILTERED - ideal|: how well exp(-mean capped density)
//! stands for the mean transmittance at the cluster's scale.

use crate::bake::table::NO_ROW;
use crate::bake::{density, table, tables, BakeParams, Baked};
use crate::scene::Scene;
use std::time::Instant;

struct Row {
    r2e: f64,
    r2f: f64,
    r1_0: f64,
    r1_5: f64,
    dmean: f64,
    r2_ideal: f64,
    dr2: f64,
}

fn measure(scene: &Scene, p: &BakeParams) -> (Row, f64) {
    let t = Instant::now();
    let b: Baked = scene.bake(p).expect("valid");
    let secs = t.elapsed().as_secs_f64();
    let h = &b.hierarchy;
    let n = p.n_theta as usize;
    let kinds = p.table_kinds();
    let pass = tables::PassParams {
        n_theta: n,
        n_r: p.n_r as usize,
        k: p.k,
        fixed: density::Fixed::for_scene(&h.segments, p.density_cap),
        path: tables::RowPath::Direct,
    };
    let rows = h.internal_count();
    let levels = tables::levels(h).expect("built by Hierarchy::build");
    let mut scratch = tables::Scratch::default();
    let cells = 1usize << p.k;
    let mut acc = Row {
        r2e: 0.0,
        r2f: 0.0,
        r1_0: 0.0,
        r1_5: 0.0,
        dmean: 0.0,
        r2_ideal: 0.0,
        dr2: 0.0,
    };
    let mut ev: Vec<density::Event> = Vec::new();
    let mut count = 0.0;
    for i in 0..n {
        let out = tables::theta_pass(h, &levels, &b.table_row, rows, i, &pass, &mut scratch);
        let th = tables::theta_of(i, n);
        for (k, nd) in h.nodes.iter().enumerate() {
            let row = b.table_row[k];
            if row == NO_ROW {
                continue;
            }
            let row = row as usize;
            let w = nd.bbox.width_at(th);
            if w <= 0.0 {
                continue;
            }
            let v = |kind: usize| b.tables[(row * kinds + kind) * n + i] as f64 / w.sqrt();
            acc.r2e += v(table::R2_EXACT);
            acc.r2f += v(table::R2_FILTERED);
            acc.r1_0 += v(table::R1_FIRST);
            acc.r1_5 += v(table::R1_FIRST + (p.r1_scales as usize - 1).min(5));
            let big_r = 0.5 * nd.bbox.size().length();
            let tau_f = &out.rows[row * cells..(row + 1) * cells];
            acc.dmean += (filtered_mean(tau_f, big_r, w)
                - b.tables[(row * kinds + table::TAU_BAR) * n + i] as f64)
                .abs();
            // The ideal filtered row: cell means of the exact τ (not exp of the mean
            // capped density), and its R2.
            let segs = &h.segments[nd.seg_range()];
            let centre = nd.bbox.center();
            let cell_tau = ideal_row(segs, centre, th, &pass.fixed, big_r, cells, &mut ev);
            let ideal = density::row_r2(&cell_tau, big_r, 0.5 * w) / w.sqrt();
            acc.r2_ideal += ideal;
            acc.dr2 += (v(table::R2_FILTERED) - ideal).abs();
            count += 1.0;
        }
    }
    for x in [
        &mut acc.r2e,
        &mut acc.r2f,
        &mut acc.r1_0,
        &mut acc.r1_5,
        &mut acc.dmean,
        &mut acc.r2_ideal,
        &mut acc.dr2,
    ] {
        *x /= count;
    }
    (acc, secs)
}

/// Mean of the filtered transmittance τ_f over |r| <= w/2 (its cells over
/// `[-big_r, big_r]` weighted by their overlap).
fn filtered_mean(tau_f: &[f32], big_r: f64, w: f64) -> f64 {
    let cells = tau_f.len();
    let (mut len, mut sum) = (0.0, 0.0);
    for (j, &t) in tau_f.iter().enumerate() {
        let a = density::cell_edge(big_r, j, cells).max(-0.5 * w);
        let z = density::cell_edge(big_r, j + 1, cells).min(0.5 * w);
        if z > a {
            len += z - a;
            sum += (z - a) * t as f64;
        }
    }
    sum / len
}

/// The cell means of the exact transmittance of `segs` at θ `th` (the ideal filtered
/// row), over `cells` cells of `[-big_r, big_r]` around `centre`; `ev` is scratch.
fn ideal_row(
    segs: &[crate::scene::SceneSegment],
    centre: crate::geometry::DVec2,
    th: f64,
    fixed: &density::Fixed,
    big_r: f64,
    cells: usize,
    ev: &mut Vec<density::Event>,
) -> Vec<f64> {
    ev.clear();
    density::leaf_events(segs, centre, crate::geometry::u(th), fixed, ev);
    let mut cell_tau = vec![0.0f64; cells];
    let hcell = 2.0 * big_r / cells as f64;
    density::for_each_piece(ev, -big_r, big_r, fixed.qcap, |a, z, c| {
        let t = c.tau(fixed);
        for (j, ct) in cell_tau.iter_mut().enumerate() {
            let lo = density::cell_edge(big_r, j, cells).max(a);
            let hi = density::cell_edge(big_r, j + 1, cells).min(z);
            if hi > lo {
                *ct += t * (hi - lo) / hcell;
            }
        }
    });
    cell_tau
}

fn report(which: &str) {
    let segs = match which {
        "cloud" => crate::scene::generate::random_cloud(10_000, 1),
        _ => crate::scene::generate::validation_scene(),
    };
    let scene = Scene::from_segments(segs);
    let d = BakeParams::default();
    println!(
        "scene {which}: {} segments; means over clusters x θ, R values / sqrt(w)",
        scene.segments.len()
    );
    println!(
        "{:<20} {:>8} {:>8} {:>8} {:>8} {:>8} {:>10} {:>9} {:>7}",
        "setting", "R2exact", "R2ideal", "R2filt", "|R2f-id|", "R1[0]", "R1[5]", "|τf-τ̄|", "bake s"
    );
    let mut settings: Vec<(String, BakeParams)> = Vec::new();
    for cap in [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 8.0, 16.0] {
        settings.push((
            format!("density_cap {cap}"),
            BakeParams {
                density_cap: cap,
                ..d
            },
        ));
    }
    for k in 0..=6 {
        settings.push((format!("k {k}"), BakeParams { k, ..d }));
    }
    for n_theta in [32, 64, 128, 256] {
        settings.push((format!("n_theta {n_theta}"), BakeParams { n_theta, ..d }));
    }
    for n_r in [8, 16, 64, 256] {
        settings.push((format!("n_r {n_r}"), BakeParams { n_r, ..d }));
    }
    for (name, p) in settings {
        let (r, secs) = measure(&scene, &p);
        println!(
            "{name:<20} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>10.4} {:>9.4} {:>7.2}",
            r.r2e, r.r2_ideal, r.r2f, r.dr2, r.r1_0, r.r1_5, r.dmean, secs
        );
    }
}

#[test]
#[ignore = "a measurement (a minute in release), not a check: run with --ignored --nocapture"]
fn measure_bake_parameters_on_the_validation_scene() {
    report("validation");
}

#[test]
#[ignore = "a measurement (minutes in release), not a check: run with --ignored --nocapture"]
fn measure_bake_parameters_on_a_cloud() {
    report("cloud");
}
