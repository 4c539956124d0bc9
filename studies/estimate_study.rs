//! Calibration study of the sampled error estimate (docs/design.md §5.1).
//!
//! `cargo run --release --example estimate_study [PAIRS_PER_KIND]`
//!
//! Generated scenes of every bundled kind (band clouds, unit-square clouds, the room,
//! the blinds, enclosure wall pairs, semi-transparent clouds) are baked in memory; for
//! each request the exact form factor is the kinetic sweep (`visibility::form_factor`), and
//! the cache is queried at four ε (paper's criterion) and three relative targets. Over
//! the answers where something was approximated it prints the coverage (estimate ≥
//! true error) and the distribution of estimate / true; over the target queries, how
//! often the true error met the target. An answer within 1e-12·F of the exact value
//! (+ 1e-15) counts as held (rounding), and is left out of the ratios.
use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::geometry::{DVec2, Segment};
use penumbra::query::{Criterion, QueryOptions, Target};
use penumbra::scene::generate;
use penumbra::scene::generate::Rng;
use penumbra::scene::{Scene, SceneSegment};
use penumbra::visibility::form_factor;
use rayon::prelude::*;

struct Case {
    kind: &'static str,
    segments: Vec<SceneSegment>,
    pairs: Vec<(Segment, Segment)>,
}

fn jitter(rng: &mut Rng, s: Segment, amount: f64) -> Segment {
    let d = |rng: &mut Rng| DVec2::new(rng.range(-amount, amount), rng.range(-amount, amount));
    Segment::new(s.a + d(rng), s.b + d(rng))
}

fn cases(per_kind: usize) -> Vec<Case> {
    let mut out = Vec::new();
    let band_s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let band_s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let mut rng = Rng::new(2026);
    // Band clouds of optical depth ~1, opaque and semi-transparent.
    for (kind, transparent) in [("band", false), ("semi-transparent", true)] {
        for seed in 0..3u64 {
            let mut segs = generate::band_cloud(1500, 100 + seed);
            if transparent {
                let mut r = Rng::new(seed);
                for s in &mut segs {
                    if r.f64() < 0.5 {
                        s.t = r.range(0.2, 0.8);
                    }
                }
            }
            let pairs = (0..per_kind / 3)
                .map(|_| {
                    (
                        jitter(&mut rng, band_s1, 0.3),
                        jitter(&mut rng, band_s2, 0.3),
                    )
                })
                .collect();
            out.push(Case {
                kind,
                segments: segs,
                pairs,
            });
        }
    }
    // Unit-square clouds with S1 below and S2 above.
    for seed in 0..3u64 {
        let segs = generate::random_cloud(1500, 200 + seed);
        let pairs = (0..per_kind / 3)
            .map(|_| {
                let x = rng.range(-0.3, 0.8);
                let s1 = Segment::from_coords(
                    x,
                    rng.range(-0.2, -0.05),
                    x + rng.range(0.2, 0.8),
                    rng.range(-0.2, -0.05),
                );
                let x = rng.range(-0.3, 0.8);
                let s2 = Segment::from_coords(
                    x + rng.range(0.2, 0.8),
                    rng.range(1.05, 1.2),
                    x,
                    rng.range(1.05, 1.2),
                );
                (s1, s2)
            })
            .collect();
        out.push(Case {
            kind: "cloud",
            segments: segs,
            pairs,
        });
    }
    for (kind, b) in [
        ("room", generate::Bundled::room()),
        ("blinds", generate::Bundled::blinds()),
    ] {
        let (s1, s2) = (b.s1.expect("s1"), b.s2.expect("s2"));
        let pairs = (0..per_kind)
            .map(|_| (jitter(&mut rng, s1, 0.05), jitter(&mut rng, s2, 0.05)))
            .collect();
        out.push(Case {
            kind,
            segments: b.segments,
            pairs,
        });
    }
    // Enclosure: wall pairs of a 12-wall box around 300 occluders.
    let e = generate::Bundled::enclosure(12, 300, 7).expect("enclosure");
    let walls = generate::enclosure_walls(12);
    let mut pairs = Vec::new();
    'o: for i in 0..walls.len() {
        for j in 0..walls.len() {
            if i != j && pairs.len() < per_kind {
                pairs.push((walls[i], walls[j]));
            }
            if pairs.len() >= per_kind {
                break 'o;
            }
        }
    }
    out.push(Case {
        kind: "enclosure",
        segments: e.segments,
        pairs,
    });
    out
}

#[derive(Clone, Copy)]
struct Obs {
    kind: &'static str,
    target: Option<f64>,
    truth: f64,
    err: f64,
    est: f64,
    bound: f64,
    approximated: bool,
    time_s: f64,
}

fn main() {
    let per_kind: usize = std::env::args()
        .nth(1)
        .map_or(36, |s| s.parse().expect("number"));
    let mut all: Vec<Obs> = Vec::new();
    for case in cases(per_kind) {
        let scene = Scene::from_segments(case.segments.clone());
        let baked = scene.bake(&BakeParams::default()).expect("bake");
        let cache = Cache::from_bytes(baked.to_aligned_bytes()).expect("open");
        let obs: Vec<Vec<Obs>> = case
            .pairs
            .par_iter()
            .map(|&(s1, s2)| {
                let f = form_factor(&s1, &s2, &case.segments).unwrap();
                let mut v = Vec::new();
                let mut opts: Vec<QueryOptions> = [0.01, 0.03, 0.1, 0.3]
                    .iter()
                    .map(|&eps| QueryOptions {
                        eps,
                        criterion: Criterion::Paper,
                        target: None,
                    })
                    .collect();
                for r in [3e-2, 1e-2, 1e-3] {
                    opts.push(QueryOptions {
                        target: Some(Target::Rel(r)),
                        ..QueryOptions::default()
                    });
                }
                for o in opts {
                    let a = cache.query(&s1, &s2, &o).expect("query");
                    v.push(Obs {
                        kind: case.kind,
                        target: o.target.map(|t| t.value() * f),
                        truth: f,
                        err: (a.form_factor - f).abs(),
                        est: a.error_estimate,
                        bound: a.error_bound,
                        approximated: a.clusters_approximated > 0,
                        time_s: a.time_s,
                    });
                    if std::env::var_os("STUDY_MISSES").is_some()
                        && a.clusters_approximated > 0
                        && (a.form_factor - f).abs() > a.error_estimate
                    {
                        eprintln!("miss {} {:?} {:?} {:?}: f {f} {a:?}", case.kind, s1, s2, o);
                    }
                }
                v
            })
            .collect();
        all.extend(obs.into_iter().flatten());
        eprintln!("{}: done", case.kind);
    }
    report(&all);
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn report(all: &[Obs]) {
    println!(
        "answers: {}; the table counts those with F > 0 where something was approximated\n",
        all.len()
    );
    println!(
        "| kind | n | coverage | est/true p10 | median | p90 | bound/true median | mean time ms |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut kinds: Vec<&str> = all.iter().map(|o| o.kind).collect();
    kinds.dedup();
    kinds.push("all");
    for k in kinds {
        let sel: Vec<&Obs> = all
            .iter()
            .filter(|o| (k == "all" || o.kind == k) && o.approximated && o.truth > 0.0)
            .collect();
        if sel.is_empty() {
            continue;
        }
        // Rounding: an answer within 1e-12·F + 1e-15 of the truth is exact for every
        // purpose (a cluster that the rest hides completely errs by 1e-18 and its
        // estimate is 0; a blocked pair's exact value is 4e-31 of rounding residue).
        let tiny = |o: &Obs| o.err <= 1e-12 * o.truth + 1e-15;
        let held = sel.iter().filter(|o| o.err <= o.est || tiny(o)).count();
        let rounding = sel.iter().filter(|o| tiny(o)).count();
        let mut ratio: Vec<f64> = sel
            .iter()
            .filter(|o| !tiny(o))
            .map(|o| o.est / o.err)
            .collect();
        let mut bratio: Vec<f64> = sel.iter().map(|o| o.bound / o.err.max(1e-16)).collect();
        let t = sel.iter().map(|o| o.time_s).sum::<f64>() / sel.len() as f64;
        println!(
            "| {k} | {} ({rounding} at rounding level) | {:.1}% | {:.2} | {:.2} | {:.2} | {:.3e} | {:.2} |",
            sel.len(),
            100.0 * held as f64 / sel.len() as f64,
            quantile(&mut ratio, 0.1),
            quantile(&mut ratio, 0.5),
            quantile(&mut ratio, 0.9),
            quantile(&mut bratio, 0.5),
            1e3 * t
        );
    }
    let tq: Vec<&Obs> = all.iter().filter(|o| o.target.is_some()).collect();
    // The same rounding allowance: a relative target on a blocked pair (F = 1e-31 of
    // rounding residue) asks for nothing meaningful.
    let met = tq
        .iter()
        .filter(|o| o.err <= o.target.unwrap() + 1e-15)
        .count();
    let est_ok = tq
        .iter()
        .filter(|o| o.est <= o.target.unwrap() || !o.approximated)
        .count();
    println!(
        "\ntarget queries: {}; true error within target: {} ({:.1}%); estimate within target: {} ({:.1}%)",
        tq.len(),
        met,
        100.0 * met as f64 / tq.len() as f64,
        est_ok,
        100.0 * est_ok as f64 / tq.len() as f64
    );
}
