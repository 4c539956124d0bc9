//! The bake against independent computations: τ̄ and R2 by brute-force line sampling
//! of each cluster's own segments, R1 from a closed form, determinism across thread
//! counts, the filter's extremes and parameter validation.
//!
//! `cargo test --release --test bake -- --nocapture` prints the max errors; with
//! `PENUMBRA_BRUTE_FACTOR=3000` the brute-force references use ten times more lines.

use penumbra::bake::{table, BakeError, BakeParams, BakePlan, Baked};
use penumbra::geometry::{u, DVec2, Segment};
use penumbra::scene::generate::Rng;
use penumbra::scene::generate::{random_cloud, Bundled};
use penumbra::scene::{Scene, SceneSegment};
use rayon::prelude::*;
use std::f64::consts::PI;

fn scene(segs: Vec<SceneSegment>) -> Scene {
    Scene::from_segments(segs)
}

fn value(b: &Baked, row: usize, kind: usize, i: usize) -> f64 {
    let n = b.params.n_theta as usize;
    b.tables[(row * b.params.table_kinds() + kind) * n + i] as f64
}

fn theta(i: usize, n: usize) -> f64 {
    i as f64 * PI / n as f64
}

/// Lines sampled per cluster and θ, at least (stratified: one at the centre of each
/// stratum). A stratified mean of a piecewise-constant function errs by up to half a
/// stratum at every jump, so its error grows like sqrt(jumps) / lines: `lines_for`
/// scales the count so that the reference is about ten times finer than the 0.01 that
/// is asserted, whatever the cluster's size.
const LINES: usize = 2000;

fn lines_for(segments: usize) -> usize {
    // PENUMBRA_BRUTE_FACTOR=3000 gives a ten times finer reference (and a ten times
    // smaller max error if the bake is exact and the residual is the reference's).
    let factor: f64 = std::env::var("PENUMBRA_BRUTE_FACTOR")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300.0);
    LINES.max((factor * (segments as f64).sqrt()) as usize)
}

/// For each `rho`, `fold` over the segments of `segs` that the whole line
/// `x·u(th) = rho` meets, straight from the geometry: a line meets a segment iff its
/// two ends are on opposite sides of the line or on it. Segments are first binned by
/// the ρ-range of their ends so that each line tests a few candidates, not all of
/// them; the binning only skips segments whose both ends are strictly on one side.
fn fold_lines(
    segs: &[SceneSegment],
    th: f64,
    rhos: &[f64],
    init: f64,
    fold: impl Fn(f64, &SceneSegment) -> f64,
) -> Vec<f64> {
    let uu = u(th);
    let ends: Vec<(f64, f64)> = segs
        .iter()
        .map(|s| {
            let (a, b) = (s.seg.a.dot(uu), s.seg.b.dot(uu));
            (a.min(b), a.max(b))
        })
        .collect();
    let lo = rhos.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = rhos.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let nb = (rhos.len() / 4).max(1);
    let width = (hi - lo).max(1e-300) / nb as f64;
    let bin = |x: f64| (((x - lo) / width).floor().max(0.0) as usize).min(nb - 1);
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); nb];
    for (k, &(a, b)) in ends.iter().enumerate() {
        if b < lo || a > hi {
            continue;
        }
        for bb in &mut bins[bin(a)..=bin(b)] {
            bb.push(k);
        }
    }
    rhos.iter()
        .map(|&rho| {
            let mut acc = init;
            for &k in &bins[bin(rho)] {
                let s = &segs[k];
                let sa = s.seg.a.dot(uu) - rho;
                let sb = s.seg.b.dot(uu) - rho;
                if sa * sb <= 0.0 {
                    acc = fold(acc, s);
                }
            }
            acc
        })
        .collect()
}

/// Transmittance of each line: the product of the `t` of the segments it meets.
fn line_transmittances(segs: &[SceneSegment], th: f64, rhos: &[f64]) -> Vec<f64> {
    fold_lines(segs, th, rhos, 1.0, |acc, s| acc * s.t)
}

/// Brute-force τ̄ and R2 of `segs` in the box of centre `c` and width `w` at `th`.
fn brute(segs: &[SceneSegment], c: DVec2, w: f64, th: f64) -> (f64, f64) {
    let rho0 = c.dot(u(th));
    let m = lines_for(segs.len());
    let rhos: Vec<f64> = (0..m)
        .map(|j| rho0 - 0.5 * w + (j as f64 + 0.5) * w / m as f64)
        .collect();
    let taus = line_transmittances(segs, th, &rhos);
    let mean = taus.iter().sum::<f64>() / m as f64;
    let var = taus.iter().map(|t| (t - mean) * (t - mean)).sum::<f64>() / m as f64;
    (mean, (var * w).sqrt())
}

/// Max |τ̄ - brute| and max |R2_EXACT² - brute²| / w over every internal node and
/// every θ sample.
fn max_errors(b: &Baked) -> (f64, f64) {
    let h = &b.hierarchy;
    let n = b.params.n_theta as usize;
    let rows: Vec<(usize, usize)> = (0..h.nodes.len())
        .filter(|&k| b.table_row[k] != u32::MAX)
        .map(|k| (k, b.table_row[k] as usize))
        .collect();
    assert!(!rows.is_empty());
    rows.par_iter()
        .map(|&(k, row)| {
            let nd = &h.nodes[k];
            let segs = &h.segments[nd.seg_range()];
            let mut worst = (0.0f64, 0.0f64);
            for i in 0..n {
                let th = theta(i, n);
                let w = nd.bbox.width_at(th);
                if w == 0.0 {
                    continue; // covered by `zero_width_boxes_take_the_limit`
                }
                let (tb, r2) = brute(segs, nd.bbox.center(), w, th);
                let e_tb = (value(b, row, table::TAU_BAR, i) - tb).abs();
                // Compared as variances (R2² / w): the square root amplifies the
                // reference's sampling noise without bound near R2 = 0.
                let e_r2 = (value(b, row, table::R2_EXACT, i).powi(2) - r2 * r2).abs() / w;
                worst = (worst.0.max(e_tb), worst.1.max(e_r2));
            }
            worst
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)))
}

fn check_against_brute(name: &str, segs: Vec<SceneSegment>) {
    let b = scene(segs).bake(&BakeParams::default()).unwrap();
    b.hierarchy.assert_well_formed();
    let (e_tb, e_r2) = max_errors(&b);
    println!(
        "{name}: {} segments, {} clusters with tables: max |τ̄ - brute| = {e_tb:.2e}, \
         max |R2² - brute²| / w = {e_r2:.2e}",
        b.hierarchy.segments.len(),
        b.hierarchy.internal_count()
    );
    assert!(e_tb < 0.01, "{name}: τ̄ off by {e_tb}");
    assert!(e_r2 < 0.01, "{name}: R2² off by {e_r2} w");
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

#[test]
fn tau_bar_matches_brute_force_on_the_validation_scene() {
    check_against_brute("validation scene", Bundled::validation().segments);
}

#[test]
fn tau_bar_matches_brute_force_on_random_clouds() {
    for (n, seed) in [(300, 1), (1000, 2), (3000, 3), (2000, 4)] {
        check_against_brute(
            &format!("random cloud n={n} seed={seed}"),
            random_cloud(n, seed),
        );
    }
}

#[test]
fn tau_bar_matches_brute_force_with_semi_transparent_segments() {
    for (n, seed) in [(400, 11), (2500, 12)] {
        check_against_brute(
            &format!("translucent cloud n={n} seed={seed}"),
            translucent_cloud(n, seed),
        );
    }
}

/// Collinear segments on x = 0 (zero-width box at θ = 0) and on y = 0 (a box of width
/// `W |cos θ|`, 6e-17 W, at θ = π/2): τ̄ there is the limit of τ̄(θ') for θ' → θ.
#[test]
fn zero_width_boxes_take_the_limit() {
    let mut segs = Vec::new();
    for j in 0..20 {
        let y = j as f64 * 0.1;
        let t = if j % 3 == 0 { 0.0 } else { 0.5 };
        segs.push(SceneSegment {
            seg: Segment::from_coords(0.0, y, 0.0, y + 0.06),
            t,
        });
        segs.push(SceneSegment {
            seg: Segment::from_coords(5.0 + y, 3.0, 5.06 + y, 3.0),
            t,
        });
    }
    let b = scene(segs).bake(&BakeParams::default()).unwrap();
    let h = &b.hierarchy;
    let n = b.params.n_theta as usize;
    let mut checked = 0;
    for (k, nd) in h.nodes.iter().enumerate() {
        let row = b.table_row[k];
        let s = nd.bbox.size();
        if row == u32::MAX || (s.x != 0.0 && s.y != 0.0) {
            continue;
        }
        let row = row as usize;
        // θ sample and a direction just off it where the box has a proper width.
        let i = if s.x == 0.0 { 0 } else { n / 2 };
        if s.x == 0.0 {
            assert_eq!(nd.bbox.width_at(0.0), 0.0);
        }
        let th = theta(i, n) + 1e-6;
        let segs = &h.segments[nd.seg_range()];
        let (tb, _) = brute(segs, nd.bbox.center(), nd.bbox.width_at(th), th);
        let got = value(&b, row, table::TAU_BAR, i);
        println!(
            "zero-width box {k} ({} segments): τ̄ = {got:.4}, limit by brute force {tb:.4}",
            segs.len()
        );
        assert!((got - tb).abs() < 0.01, "node {k}: τ̄ {got} vs limit {tb}");
        assert!(
            got > 0.05 && got < 0.95,
            "the limit is neither clear nor black here: {got}"
        );
        // R2 ~ sqrt(w) vanishes with the width (exactly 0 for an exactly zero width).
        let r2 = value(&b, row, table::R2_EXACT, i);
        assert!(
            if s.x == 0.0 { r2 == 0.0 } else { r2 < 1e-6 },
            "node {k}: R2 {r2}"
        );
        checked += 1;
    }
    assert!(
        checked >= 2,
        "expected a vertical and a horizontal degenerate cluster, got {checked}"
    );
}

#[test]
fn tables_are_finite_and_in_range_and_r1_grows_with_its_scale() {
    let b = scene(translucent_cloud(3000, 5))
        .bake(&BakeParams::default())
        .unwrap();
    let n = b.params.n_theta as usize;
    let rows = b.tables.len() / (b.params.table_kinds() * n);
    assert_eq!(rows, b.hierarchy.internal_count());
    assert!(b.tables.iter().all(|v| v.is_finite() && *v >= 0.0));
    let mut grew = 0;
    for row in 0..rows {
        for i in 0..n {
            let tb = value(&b, row, table::TAU_BAR, i);
            assert!((0.0..=1.0).contains(&tb));
            for m in 1..b.params.r1_scales as usize {
                let (lo, hi) = (
                    value(&b, row, table::R1_FIRST + m - 1, i),
                    value(&b, row, table::R1_FIRST + m, i),
                );
                assert!(
                    hi >= lo,
                    "row {row} θ {i}: R1 scale {m} = {hi} < scale {} = {lo}",
                    m - 1
                );
                grew += (hi > lo) as usize;
            }
        }
    }
    assert!(
        grew > 0,
        "R1 never grows with its scale: it is not measuring anything"
    );
    // Leaves have no row, internal nodes rows in node order.
    let mut next = 0;
    for (k, nd) in b.hierarchy.nodes.iter().enumerate() {
        if nd.is_leaf() {
            assert_eq!(b.table_row[k], u32::MAX);
        } else {
            assert_eq!(b.table_row[k], next);
            next += 1;
        }
    }
}

#[test]
fn bakes_are_bit_identical_across_thread_counts() {
    let sc = scene(translucent_cloud(2000, 8));
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| sc.bake(&BakeParams::default()).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.table_row, b.table_row);
    assert_eq!(a.tables.len(), b.tables.len());
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
    assert!(
        bits(&a.tables) == bits(&b.tables),
        "tables differ between 1 and 2 threads"
    );
    assert_eq!(a.hierarchy.order, b.hierarchy.order);
}

/// k = log2 n_r keeps every detail: R2_FILTERED is then the R2 of `exp(-cell averages
/// of the capped density)` on the n_r cells, estimated here by line sampling.
#[test]
fn keeping_every_level_is_the_identity() {
    let segs = translucent_cloud(600, 13);
    let p = BakeParams {
        n_r: 16,
        k: 4,
        n_theta: 16,
        r1_scales: 4,
        ..BakeParams::default()
    };
    let b = scene(segs).bake(&p).unwrap();
    let h = &b.hierarchy;
    let cap = p.density_cap;
    let n_r = p.n_r as usize;
    let per_cell = 4000;
    let mut worst: f64 = 0.0;
    for (k, nd) in h.nodes.iter().enumerate() {
        if b.table_row[k] == u32::MAX {
            continue;
        }
        let row = b.table_row[k] as usize;
        let segs = &h.segments[nd.seg_range()];
        let big_r = 0.5 * nd.bbox.size().length();
        for i in 0..p.n_theta as usize {
            let th = theta(i, p.n_theta as usize);
            let rho0 = nd.bbox.center().dot(u(th));
            let m = n_r * per_cell;
            let rhos: Vec<f64> = (0..m)
                .map(|j| rho0 - big_r + (j as f64 + 0.5) * 2.0 * big_r / m as f64)
                .collect();
            let dens = fold_lines(segs, th, &rhos, 0.0, |acc, s| {
                acc + if s.t == 0.0 {
                    cap
                } else {
                    (-s.t.ln()).min(cap)
                }
            });
            let cell_tau: Vec<f64> = dens
                .chunks(per_cell)
                .map(|c| (-c.iter().sum::<f64>() / per_cell as f64).exp())
                .collect();
            // R2 of the cell-constant τ_f over the sampled lines with |r| <= w/2.
            let half = 0.5 * nd.bbox.width_at(th);
            let inside: Vec<f64> = rhos
                .iter()
                .enumerate()
                .filter(|(_, &rho)| (rho - rho0).abs() <= half)
                .map(|(j, _)| cell_tau[j / per_cell])
                .collect();
            let mean = inside.iter().sum::<f64>() / inside.len() as f64;
            let var =
                inside.iter().map(|t| (t - mean) * (t - mean)).sum::<f64>() / inside.len() as f64;
            let want = (var * 2.0 * half).sqrt();
            let got = value(&b, row, table::R2_FILTERED, i);
            worst = worst.max((got - want).abs() / half.sqrt());
        }
    }
    println!("k = log2 n_r: max |R2_FILTERED - sampled| / sqrt(w/2) = {worst:.2e}");
    assert!(worst < 0.01, "{worst}");
}

/// k = 0 keeps only the mean of the capped density over [-R, R]:
/// `D̄(θ) = Σ min(d, cap) |(b - a)·u(θ)| / 2R`, so R2_FILTERED = 0 and
/// `R1_m(θ_i) = sqrt(2R) max_{|s| <= 2^m} |exp(-D̄(θ_{i+s})) - exp(-D̄(θ_i))|`.
#[test]
fn keeping_no_level_gives_the_closed_form_r1() {
    let segs = translucent_cloud(800, 17);
    let p = BakeParams {
        k: 0,
        ..BakeParams::default()
    };
    let b = scene(segs).bake(&p).unwrap();
    let h = &b.hierarchy;
    let n = p.n_theta as usize;
    let mut worst: f64 = 0.0;
    for (k, nd) in h.nodes.iter().enumerate() {
        if b.table_row[k] == u32::MAX {
            continue;
        }
        let row = b.table_row[k] as usize;
        let segs = &h.segments[nd.seg_range()];
        let big_r = 0.5 * nd.bbox.size().length();
        let tau_f: Vec<f64> = (0..n)
            .map(|i| {
                let uu = u(theta(i, n));
                let d: f64 = segs
                    .iter()
                    .map(|s| {
                        let dens = if s.t == 0.0 {
                            p.density_cap
                        } else {
                            (-s.t.ln()).min(p.density_cap)
                        };
                        dens * (s.seg.b - s.seg.a).dot(uu).abs()
                    })
                    .sum();
                (-d / (2.0 * big_r)).exp()
            })
            .collect();
        for i in 0..n {
            // A constant row: 0 up to the rounding of its mean.
            assert!(value(&b, row, table::R2_FILTERED, i) < 1e-9);
            for m in 0..p.r1_scales as usize {
                let reach = 1i64 << m;
                let want = (-reach..=reach)
                    .map(|s| (tau_f[(i as i64 + s).rem_euclid(n as i64) as usize] - tau_f[i]).abs())
                    .fold(0.0, f64::max)
                    * (2.0 * big_r).sqrt();
                let got = value(&b, row, table::R1_FIRST + m, i);
                worst = worst.max((got - want).abs() / (1.0 + want));
            }
        }
    }
    println!("k = 0: max relative |R1 - closed form| = {worst:.2e}");
    assert!(worst < 1e-5, "{worst}");
}

/// Nothing varies in a scene of fully transparent segments: τ̄ = 1 and every R is 0.
#[test]
fn clear_segments_change_nothing() {
    let segs: Vec<SceneSegment> = random_cloud(500, 21)
        .into_iter()
        .map(|s| SceneSegment { t: 1.0, ..s })
        .collect();
    let b = scene(segs).bake(&BakeParams::default()).unwrap();
    assert!(b.hierarchy.internal_count() > 10);
    let n = b.params.n_theta as usize;
    for row in 0..b.hierarchy.internal_count() {
        for i in 0..n {
            assert_eq!(value(&b, row, table::TAU_BAR, i), 1.0);
            for kind in 1..b.params.table_kinds() {
                assert_eq!(value(&b, row, kind, i), 0.0, "row {row} kind {kind} θ {i}");
            }
        }
    }
}

#[test]
fn small_scenes_have_no_tables() {
    let p8 = BakeParams {
        leaf_size: 8,
        ..BakeParams::default()
    };
    for (segs, p) in [
        (vec![], BakeParams::default()),
        (random_cloud(1, 1), BakeParams::default()),
        (random_cloud(8, 1), p8),
    ] {
        let n = segs.len();
        let b = scene(segs).bake(&p).unwrap();
        assert!(b.tables.is_empty(), "{n} segments");
        assert!(b.table_row.iter().all(|&r| r == u32::MAX));
    }
    // One more segment than a leaf holds: a root with a table row.
    let b = scene(random_cloud(9, 1)).bake(&p8).unwrap();
    assert_eq!(b.table_row[0], 0);
    assert_eq!(
        b.tables.len(),
        b.params.table_kinds() * b.params.n_theta as usize
    );
}

#[test]
fn bad_parameters_are_rejected_with_the_field_named() {
    let sc = scene(random_cloud(50, 1));
    let d = BakeParams::default();
    let cases: Vec<(BakeParams, &str)> = vec![
        (BakeParams { n_r: 48, ..d }, "n_r"),
        (BakeParams { n_r: 1, ..d }, "n_r"),
        (BakeParams { n_r: 1 << 20, ..d }, "n_r"),
        (BakeParams { n_theta: 3, ..d }, "n_theta"),
        (
            BakeParams {
                n_theta: u32::MAX,
                ..d
            },
            "n_theta",
        ),
        (BakeParams { k: 7, ..d }, "k"),
        (
            BakeParams {
                n_r: 1 << 16,
                k: 16,
                n_theta: 1 << 16,
                ..d
            },
            "k",
        ),
        (
            BakeParams {
                density_cap: 0.0,
                ..d
            },
            "density_cap",
        ),
        (
            BakeParams {
                density_cap: f64::NAN,
                ..d
            },
            "density_cap",
        ),
        (
            BakeParams {
                density_cap: f64::INFINITY,
                ..d
            },
            "density_cap",
        ),
        (BakeParams { r1_scales: 0, ..d }, "r1_scales"),
        (BakeParams { r1_scales: 9, ..d }, "r1_scales"),
        (
            BakeParams {
                n_theta: 4,
                r1_scales: 4,
                ..d
            },
            "r1_scales",
        ),
        (BakeParams { leaf_size: 0, ..d }, "leaf_size"),
        (
            BakeParams {
                max_depth: 1000,
                ..d
            },
            "max_depth",
        ),
    ];
    for (p, field) in cases {
        match sc.bake(&p) {
            Err(e @ BakeError::Param { field: f, .. }) => {
                assert_eq!(f, field, "{e}");
                let msg = e.to_string();
                assert!(msg.contains(field) && msg.contains("must"), "{msg}");
                assert!(!msg.contains('\n'));
            }
            other => panic!("{field}: expected a parameter error, got {other:?}"),
        }
    }
    // The largest valid r1_scales for n_theta = 4 is 3 (Δθ = 4π/4 = π).
    assert!(sc
        .bake(&BakeParams {
            n_theta: 4,
            r1_scales: 3,
            ..d
        })
        .is_ok());
}

#[test]
fn bad_segments_are_rejected_with_their_index() {
    let good = random_cloud(20, 2);
    let broken = [
        SceneSegment {
            seg: Segment::from_coords(0.0, f64::NAN, 1.0, 1.0),
            t: 0.0,
        },
        SceneSegment {
            seg: Segment::from_coords(0.5, 0.5, 0.5, 0.5),
            t: 0.0,
        },
        SceneSegment {
            seg: Segment::from_coords(0.0, 0.0, 1.0, 1.0),
            t: 1.5,
        },
        SceneSegment {
            seg: Segment::from_coords(0.0, 0.0, 1.0, 1.0),
            t: -0.0 - 1e-9,
        },
        SceneSegment {
            seg: Segment::from_coords(-1e308, 0.0, 1e308, 1.0),
            t: 0.0,
        },
    ];
    for bad in broken {
        let mut segs = good.clone();
        segs.insert(7, bad);
        match scene(segs).bake(&BakeParams::default()) {
            Err(e @ BakeError::Segment { index: 7, .. }) => {
                assert!(!e.to_string().contains('\n'));
                // The eighth segment, numbered from 1 as every message numbers them.
                assert!(e.to_string().starts_with("scene segment 8: "), "{e}");
            }
            other => panic!("{bad:?}: expected an error at segment 7, got {other:?}"),
        }
    }
}

#[test]
fn progress_reaches_its_total() {
    let done = std::sync::Mutex::new((0u64, 0u64));
    let b = BakePlan::new(&scene(random_cloud(500, 3)), &BakeParams::default())
        .unwrap()
        .bake(penumbra::Progress::new(&|d, t| {
            let mut g = done.lock().unwrap();
            *g = (g.0.max(d), t);
        }))
        .unwrap();
    let (d, t) = *done.lock().unwrap();
    assert_eq!(d, t);
    assert_eq!(
        t,
        b.params.n_theta as u64 + b.hierarchy.internal_count() as u64
    );
}

fn penumbra_cli(dir: &std::path::Path, args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run penumbra");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_bake_writes_the_cache_and_reports() {
    let dir = std::env::temp_dir().join(format!("penumbra-bake-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let segs = translucent_cloud(500, 31);
    std::fs::write(dir.join("cloud.txt"), penumbra::scene::to_text(&segs)).unwrap();

    // Default output: cache/<stem>.pbc under the working folder; the same bytes as the
    // library's bake of the parsed file.
    let (code, out, err) = penumbra_cli(
        &dir,
        &["bake", "cloud.txt", "--n-theta", "16", "--r1-scales", "3"],
    );
    assert_eq!(code, 0, "{err}");
    let written = dir.join("cache").join("cloud.pbc");
    let bytes = std::fs::read(&written).expect("cache/cloud.pbc written");
    for want in [
        "levels",
        "internal",
        "leaves",
        "bytes per internal cluster",
        "cache/cloud.pbc",
        "time",
    ] {
        assert!(out.contains(want), "missing {want:?} in:\n{out}");
    }
    assert!(out.contains(&format!("({} bytes)", bytes.len())), "{out}");
    // stderr is not a terminal here: no progress bar.
    assert!(err.is_empty(), "{err}");
    let sc = penumbra::Scene::load(dir.join("cloud.txt")).unwrap();
    let p = BakeParams {
        n_theta: 16,
        r1_scales: 3,
        ..BakeParams::default()
    };
    let b = sc.bake(&p).unwrap();
    assert_eq!(b.to_bytes().as_slice(), bytes.as_slice());

    // -o, and a parameter error: one `error:` line naming the field, status 1.
    let (code, _, err) = penumbra_cli(&dir, &["bake", "cloud.txt", "-o", "x/y.pbc", "--k", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("x/y.pbc").exists());
    let (code, out, err) = penumbra_cli(&dir, &["bake", "cloud.txt", "--n-r", "48"]);
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("n_r") && err.contains("power of two"),
        "{err}"
    );
    let (code, _, err) = penumbra_cli(&dir, &["bake", "missing.txt"]);
    assert_eq!(code, 1);
    assert!(
        err.starts_with("error: ") && err.contains("missing.txt"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
