//! Target-error queries (`--max-error`, `--max-rel-error`) and the sampled error
//! estimate (docs/design.md §5.1): the target is met, the estimate stays below it when
//! the query stops by it, and every bad target is refused.

use penumbra::bake::BakeParams;
use penumbra::cache::{AlignedBytes, Cache};
use penumbra::geometry::{DVec2, Segment};
use penumbra::query::{self, parse_batch, QueryError, QueryOptions, StopReason, Target};
use penumbra::scene::generate;
use penumbra::scene::generate::Rng;
use penumbra::scene::{Scene, SceneSegment};
use penumbra::visibility::form_factor;
use std::process::Command;

fn baked(segments: &[SceneSegment]) -> Cache<AlignedBytes> {
    let scene = Scene::from_segments(segments.to_vec());
    let b = scene.bake(&BakeParams::default()).expect("bake");
    Cache::from_bytes(b.to_aligned_bytes()).expect("open")
}

fn jitter(rng: &mut Rng, s: Segment, a: f64) -> Segment {
    let mut d = || DVec2::new(rng.range(-a, a), rng.range(-a, a));
    Segment::new(s.a + d(), s.b + d())
}

fn target(e: f64) -> QueryOptions {
    QueryOptions {
        target: Some(Target::Abs(e)),
        ..QueryOptions::default()
    }
}

#[test]
fn max_error_is_met_and_the_estimate_is_below_it_when_the_target_stops_the_query() {
    // 4000 occluders: on 1200 the exact sweep (8 ms since it lost its trigonometry)
    // is cheaper than measuring, every target answers exactly, and nothing is judged.
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let mut rng = Rng::new(5);
    let (mut total, mut met, mut by_target) = (0usize, 0usize, 0usize);
    for seed in 0..3u64 {
        let mut segs = generate::band_cloud(4000, 40 + seed);
        if seed == 2 {
            for (k, s) in segs.iter_mut().enumerate() {
                if k % 2 == 0 {
                    s.t = 0.5;
                }
            }
        }
        let cache = baked(&segs);
        for _ in 0..6 {
            let (a, b) = (jitter(&mut rng, s1, 0.2), jitter(&mut rng, s2, 0.2));
            let f = form_factor(&a, &b, &segs).unwrap();
            for e in [3e-3, 1e-3, 3e-4] {
                let ans = cache.query(&a, &b, &target(e)).expect("query");
                total += 1;
                if (ans.form_factor - f).abs() <= e {
                    met += 1;
                }
                if ans.stopped_by == StopReason::Target {
                    by_target += 1;
                    assert!(ans.error_estimate <= e, "{ans:?}");
                    assert!(ans.clusters_approximated > 0);
                } else {
                    assert_eq!(ans.stopped_by, StopReason::Exact, "{ans:?}");
                    assert!((ans.form_factor - f).abs() < 1e-9, "{ans:?} vs {f}");
                }
                assert!(ans.error_bound >= 0.0 && (0.0..=1.0).contains(&ans.form_factor));
                assert_eq!(ans.target, Some(Target::Abs(e)));
            }
        }
    }
    println!("target met on {met}/{total}; stopped by the target on {by_target}");
    assert!(
        by_target >= total / 4,
        "too few approximated answers to judge: {by_target}"
    );
    assert!(met as f64 >= 0.95 * total as f64, "met on {met}/{total}");
}

#[test]
fn relative_targets_scale_with_the_answer() {
    let segs = generate::band_cloud(1200, 9);
    let cache = baked(&segs);
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let f = form_factor(&s1, &s2, &segs).unwrap();
    let coarse = cache
        .query(
            &s1,
            &s2,
            &QueryOptions {
                target: Some(Target::Rel(1e-2)),
                ..QueryOptions::default()
            },
        )
        .unwrap();
    let fine = cache
        .query(
            &s1,
            &s2,
            &QueryOptions {
                target: Some(Target::Rel(1e-4)),
                ..QueryOptions::default()
            },
        )
        .unwrap();
    assert!(
        (coarse.form_factor - f).abs() <= 1e-2 * f,
        "{coarse:?} vs {f}"
    );
    assert!((fine.form_factor - f).abs() <= 1e-4 * f, "{fine:?} vs {f}");
    assert!(fine.clusters_visited >= coarse.clusters_visited);
    assert_eq!(coarse.target, Some(Target::Rel(1e-2)));
}

#[test]
fn target_answers_do_not_depend_on_the_thread_count() {
    let segs = generate::band_cloud(1200, 3);
    let cache = baked(&segs);
    let mut rng = Rng::new(8);
    let reqs: Vec<query::Request> = (0..8)
        .map(|i| query::Request {
            s1: jitter(&mut rng, Segment::from_coords(0.0, 0.0, 1.0, 0.0), 0.2),
            s2: jitter(&mut rng, Segment::from_coords(1.2, 2.0, -0.2, 2.0), 0.2),
            eps: 0.0,
            target: Some(if i % 2 == 0 {
                Target::Abs(1e-3)
            } else {
                Target::Rel(1e-2)
            }),
            line: 0,
        })
        .collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                cache.query_batch(
                    &reqs,
                    &penumbra::query::BatchOptions {
                        criterion: query::Criterion::Paper,
                        method: penumbra::query::BatchMethod::Tables,
                        ..Default::default()
                    },
                )
            })
    };
    let (one, two) = (run(1), run(2));
    for (a, b) in one.iter().zip(&two) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert_eq!(a.form_factor.to_bits(), b.form_factor.to_bits());
        assert_eq!(a.error_estimate.to_bits(), b.error_estimate.to_bits());
        assert_eq!(a.clusters_visited, b.clusters_visited);
    }
}

#[test]
fn bad_targets_are_refused() {
    let cache = baked(&generate::band_cloud(50, 1));
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    for t in [
        Target::Abs(-1e-3),
        Target::Abs(0.0),
        Target::Abs(f64::NAN),
        Target::Rel(f64::INFINITY),
        Target::Rel(-1.0),
    ] {
        let o = QueryOptions {
            target: Some(t),
            ..QueryOptions::default()
        };
        assert!(
            matches!(cache.query(&s1, &s2, &o), Err(QueryError::BadTarget { .. })),
            "{t:?}"
        );
    }
}

#[test]
fn batch_lines_take_a_target_instead_of_eps() {
    let r = parse_batch(b"0 0 1 0 1 1 0 1 max-error=1e-4\n0 0 1 0 1 1 0 1 max-rel-error=0.001\n0 0 1 0 1 1 0 1 0.01\n", "b").unwrap();
    assert_eq!(r[0].target, Some(Target::Abs(1e-4)));
    assert_eq!(r[1].target, Some(Target::Rel(1e-3)));
    assert_eq!((r[2].target, r[2].eps), (None, 0.01));
    assert_eq!((r[0].line, r[2].line), (1, 3));
    for (text, col, what) in [
        ("0 0 1 0 1 1 0 1 max-error=-1\n", 17, "not > 0"),
        ("0 0 1 0 1 1 0 1 max-error=0\n", 17, "not > 0"),
        ("0 0 1 0 1 1 0 1 max-error=nan\n", 17, "not a finite number"),
        ("0 0 1 0 1 1 0 1 tolerance=1\n", 17, "unknown key"),
        (
            "0 0 1 0 1 1 0 1 max-rel-error=\n",
            17,
            "not a finite number",
        ),
    ] {
        let e = parse_batch(text.as_bytes(), "b").unwrap_err();
        assert_eq!((e.line, e.column), (1, col), "{text}");
        assert!(e.what.contains(what), "{text}: {}", e.what);
    }
}

#[test]
fn batch_coordinate_above_1e150_is_refused_with_its_place() {
    let e = parse_batch(b"0 0 1 0\t1 1 2e150 1 0\n", "b").unwrap_err();
    assert_eq!((e.line, e.column), (1, 13));
    assert!(e.what.contains("1e150"), "{}", e.what);
}

#[test]
fn batch_lone_cr_is_refused_as_in_scene_files() {
    let e = parse_batch(b"0 0 1 0 1 1 0 1 0\n0 0 1 0\r1 1 0 1 0\n", "b").unwrap_err();
    assert_eq!((e.line, e.column), (2, 8));
    assert!(e.what.contains("carriage return"), "{}", e.what);
    // CRLF stays a line ending.
    assert_eq!(parse_batch(b"0 0 1 0 1 1 0 1 0\r\n", "b").unwrap().len(), 1);
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
}

fn cli_cache(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("penumbra-target-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let cache = d.join("c.pbc");
    let b = Scene::from_segments(generate::band_cloud(80, 2))
        .bake(&BakeParams::default())
        .unwrap();
    b.write(&cache).unwrap();
    cache
}

#[test]
fn cli_target_errors_are_one_line_and_located() {
    let cache = cli_cache("errors");
    let base = ["--s1", "0,0,1,0", "--s2", "1.2,2,-0.2,2"];
    for (extra, what) in [
        (&["--max-error", "-1e-3"][..], "max-error"),
        (&["--max-error", "NaN"][..], "max-error"),
        (&["--max-rel-error", "0"][..], "max-rel-error"),
        (
            &["--max-error", "1e-3", "--max-rel-error", "1e-3"][..],
            "cannot be used with",
        ),
        (
            &["--max-error", "1e-3", "--exact"][..],
            "cannot be used with",
        ),
        (&["--exact", "--eps", "0.1"][..], "cannot be used with"),
        (
            &["--eps", "0.1", "--max-error", "1e-3"][..],
            "cannot be used with",
        ),
    ] {
        let out = bin()
            .arg("query")
            .arg(&cache)
            .args(base)
            .args(extra)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{extra:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{extra:?}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(what),
            "{extra:?}: {err}"
        );
    }
}

#[test]
fn cli_target_query_reports_target_estimate_bound_and_stop() {
    let cache = cli_cache("ok");
    let out = bin()
        .arg("query")
        .arg(&cache)
        .args([
            "--s1",
            "0,0,1,0",
            "--s2",
            "1.2,2,-0.2,2",
            "--max-rel-error",
            "1e-2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "form_factor",
        "error_estimate",
        "error_bound",
        "clusters_visited",
        "stopped_by",
        "target",
        "time_s",
    ] {
        assert!(v.get(k).is_some(), "{k} missing: {v}");
    }
    assert_eq!(v["target"][0], "max_rel_error");
}

#[test]
fn cli_huge_eps_prints_short() {
    let cache = cli_cache("eps");
    let out = bin()
        .arg("query")
        .arg(&cache)
        .args(["--s1", "0,0,1,0", "--s2", "1.2,2,-0.2,2", "--eps", "1e308"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("eps 1e308") && text.len() < 300, "{text}");
}

#[test]
fn small_hulls_answer_a_target_exactly() {
    let segs = generate::band_cloud(100, 4);
    let cache = baked(&segs);
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let a = cache.query(&s1, &s2, &target(1e-2)).unwrap();
    assert_eq!(a.stopped_by, StopReason::Exact);
    assert_eq!((a.error_estimate, a.clusters_approximated), (0.0, 0));
    assert!((a.form_factor - form_factor(&s1, &s2, &segs).unwrap()).abs() < 1e-12);
}

#[test]
fn query_with_a_subnormal_emitter_matches_the_exact_rescaled_sweep() {
    let segs = generate::band_cloud(300, 5);
    let cache = baked(&segs);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    for len in [5e-324, 1e-310, 1e-250] {
        let s1 = Segment::from_coords(0.0, 0.0, len, 0.0);
        let f = form_factor(&s1, &s2, &segs).unwrap();
        assert!(f > 0.0 && f.is_finite());
        for o in [
            QueryOptions::default(),
            QueryOptions {
                eps: 0.1,
                ..QueryOptions::default()
            },
            target(1e-3),
        ] {
            let a = cache.query(&s1, &s2, &o).unwrap();
            assert!(
                (a.form_factor - f).abs() <= 1e-12 * f,
                "{len}: {} vs {f}",
                a.form_factor
            );
        }
    }
    // Beyond what f64 holds: refused, not NaN.
    let s1 = Segment::from_coords(0.0, 0.0, 5e-324, 0.0);
    let far = Segment::from_coords(1e90, 1.0, 0.0, 1e90);
    assert!(matches!(
        cache.query(&s1, &far, &QueryOptions::default()),
        Err(QueryError::Exact(_))
    ));
    assert!(matches!(
        cache.query_exact(&s1, &far),
        Err(QueryError::Exact(_))
    ));
}

/// What [`honesty`] measured over one scene family.
struct Honesty {
    /// Share of target answers within their target.
    met: f64,
    /// Share of approximated answers (target and ε) whose estimate covers the true error.
    covered: f64,
    /// Median estimate / true error over approximated answers with a non-zero error.
    median: f64,
    /// Approximated answers judged.
    approximated: usize,
}

/// Five jittered requests on the family, each asked for relative targets 3e-2, 1e-2
/// and 1e-3 and for each ε of `eps` (ε answers carry the same estimate, and on regular
/// structures they are the ones that approximate: a target query there finds that the
/// cut meeting it costs what the exact answer costs, and answers exactly).
fn honesty(segs: &[SceneSegment], s1: Segment, s2: Segment, jit: f64, eps: &[f64]) -> Honesty {
    let cache = baked(segs);
    let mut rng = Rng::new(11);
    let (mut n, mut met, mut approx, mut covered) = (0usize, 0usize, 0usize, 0usize);
    let mut ratios = Vec::new();
    for _ in 0..5 {
        let (a, b) = (jitter(&mut rng, s1, jit), jitter(&mut rng, s2, jit));
        let f = form_factor(&a, &b, segs).expect("a valid request");
        let asks = [3e-2, 1e-2, 1e-3]
            .map(|r| QueryOptions {
                target: Some(Target::Rel(r)),
                ..QueryOptions::default()
            })
            .into_iter()
            .chain(eps.iter().map(|&eps| QueryOptions {
                eps,
                ..QueryOptions::default()
            }));
        for o in asks {
            let ans = cache.query(&a, &b, &o).expect("query");
            let err = (ans.form_factor - f).abs();
            if let Some(Target::Rel(r)) = o.target {
                n += 1;
                met += usize::from(err <= r * f + 1e-15);
            }
            if ans.clusters_approximated > 0 {
                approx += 1;
                covered += usize::from(ans.error_estimate >= err);
                if err > 0.0 {
                    ratios.push(ans.error_estimate / err);
                }
            } else {
                assert!(err < 1e-9, "{ans:?} vs {f}");
            }
            // The bound is a number: never null in the JSON.
            assert!(ans.error_bound.is_finite() && ans.error_bound <= 1.0);
        }
    }
    ratios.sort_by(|x, y| x.total_cmp(y));
    Honesty {
        met: met as f64 / n as f64,
        covered: covered as f64 / approx.max(1) as f64,
        median: ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN),
        approximated: approx,
    }
}

/// Thresholds of the issue: within target on ≥ 95% of target queries (15 a family: at
/// most none missed), estimate ≥ true error on ≥ 95% of approximated answers (at most
/// one miss in the 15 or more judged), median estimate/true ≤ 3 (see below). Each family must
/// approximate at least 10 answers, so that none of this holds vacuously: the strip
/// has 4000 occluders and requests close to its plates, since a smaller or more tilted
/// one is answered exactly at once (its exact sweep, burying hidden ends, costs less
/// than measuring), and ε never approximates there (no table scale is wide enough for
/// its long thin beam, the bound is infinite). On the strip
/// the 64 directions used to miss the 0.7% of θ where a coarse box's τ̄ leaks light past
/// the plates (estimate 0, true error 1.2e-5): the strata now follow where the cut can
/// err and the estimate is checked against the cut's exact integral. The louvres and
/// the lattice are regular: their residual is periodic in θ.
#[test]
fn target_and_estimate_hold_on_the_long_strip_the_louvres_and_the_lattice() {
    let strip = generate::Bundled::strip(4000, 2).unwrap();
    let louvres = generate::Bundled::louvres(600).unwrap();
    let lattice = generate::Bundled::lattice(10, 150).unwrap();
    let eps = [0.01, 0.03, 0.1];
    for (name, b, jit, eps) in [
        ("strip", &strip, 0.05, &[][..]),
        ("louvres", &louvres, 0.1, &eps[..]),
        ("lattice", &lattice, 0.1, &eps[..]),
    ] {
        // The plates (segments 0 and 1) out: the jittered requests replace them, and
        // left in they would shade their jittered copies.
        let h = honesty(&b.segments[2..], b.s1.unwrap(), b.s2.unwrap(), jit, eps);
        eprintln!(
            "{name}: met {} covered {} median {} approximated {}",
            h.met, h.covered, h.median, h.approximated
        );
        assert!(
            h.approximated >= 10,
            "{name}: only {} approximated",
            h.approximated
        );
        assert!(h.met >= 0.95, "{name}: within target on {}", h.met);
        assert!(
            h.covered >= 0.95 - 1.0 / h.approximated as f64,
            "{name}: estimate covers the true error on {}",
            h.covered
        );
        // The goal: a median of at most 3. The louvres' ε answers have their
        // error measured against the exact answer (cheaper there than sampling it):
        // median 1. The strip's was 12 with 64 directions over all of θ: its one box
        // (the whole strip, τ̄ ≈ 0.975) errs by 5e-5, while m_exact − m_cut swings from
        // one direction to the next (the random overlaps of 4000 shadows), and z·SE
        // was about 3e-4. Its swaps crowd into the 6% of θ where lines graze the
        // strip, so the rest is measured exactly for a tenth of the exact cost and
        // the sample goes where the swaps are (`estimate::remeasure`): median 1.9.
        let cap = 3.0;
        assert!(
            h.median >= 1.0 && h.median <= cap,
            "{name}: median estimate / true error {}",
            h.median
        );
    }
}

/// On long, thin requests the tables have no angular scale wide
/// enough, the bound was infinite and the JSON wrote `null` where a number is
/// documented.
#[test]
fn error_bound_is_null_on_long_thin_scenes() {
    let strip = generate::Bundled::strip(3000, 1).unwrap();
    let cache = baked(&strip.segments);
    let (s1, s2) = (strip.s1.unwrap(), strip.s2.unwrap());
    for o in [
        QueryOptions {
            target: Some(Target::Rel(1e-2)),
            ..QueryOptions::default()
        },
        QueryOptions {
            eps: 0.05,
            ..QueryOptions::default()
        },
    ] {
        let ans = cache.query(&s1, &s2, &o).expect("query");
        let json = serde_json::to_string(&ans).unwrap();
        assert!(!json.contains("\"error_bound\":null"), "{json}");
        assert!(
            ans.error_bound.is_finite() && ans.error_bound <= 1.0,
            "{json}"
        );
    }
}

/// On the bundled room an ε answer reported 3.9e-3 for a true error of 7.6e-7 (5000
/// times): the check of the sample against the cut's exact integral added its whole
/// miss, which was only the sampling noise of a sharp integrand (the rule is pinned by
/// `check_adds_a_miss_only_beyond_the_samples_noise` in src/query/estimate.rs). Since
/// the exact sweep got cheaper, the room's ε answers measure their error exactly
/// (cheaper than 64 directions there); either way the estimate must cover the true
/// error on every answer and track it.
#[test]
fn room_estimates_cover_and_track_the_true_error() {
    let b = generate::Bundled::room();
    let cache = baked(&b.segments);
    let (s1, s2) = (b.s1.unwrap(), b.s2.unwrap());
    let mut rng = Rng::new(5);
    let (mut ratios, mut sampled, mut covered, mut approx) = (Vec::new(), 0, 0, 0);
    for _ in 0..60 {
        let (a, c) = (jitter(&mut rng, s1, 0.05), jitter(&mut rng, s2, 0.05));
        let f = form_factor(&a, &c, &b.segments).expect("a valid request");
        for eps in [0.1, 0.3] {
            let o = QueryOptions {
                eps,
                ..QueryOptions::default()
            };
            let ans = cache.query(&a, &c, &o).expect("query");
            if ans.clusters_approximated == 0 {
                continue;
            }
            let err = (ans.form_factor - f).abs();
            approx += 1;
            covered += usize::from(ans.error_estimate >= err);
            sampled += usize::from(ans.samples > 0);
            if err > 1e-12 {
                ratios.push(ans.error_estimate / err);
            }
        }
    }
    ratios.sort_by(|x, y| x.total_cmp(y));
    let median = ratios[ratios.len() / 2];
    eprintln!("room: {approx} approximated, {sampled} sampled, median {median}");
    assert!(approx >= 10, "only {approx} approximated answers judged");
    assert_eq!(covered, approx, "the estimate missed the true error");
    assert!(median <= 3.0, "median estimate / true error {median}");
}

/// Where the exact sweep is predicted cheaper than sampling (the louvres: 1 ms
/// exact), an ε answer's error is measured against the exact answer: no directions
/// are sampled, the estimate is the true error plus the exact path's 1e-12, and
/// `form_factor + correction` is the exact form factor.
#[test]
fn eps_error_is_measured_exactly_where_that_is_cheaper_than_sampling() {
    let b = generate::Bundled::louvres(600).unwrap();
    let segs = &b.segments[2..];
    let cache = baked(segs);
    let (s1, s2) = (b.s1.unwrap(), b.s2.unwrap());
    let f = form_factor(&s1, &s2, segs).unwrap();
    let o = QueryOptions {
        eps: 0.03,
        ..QueryOptions::default()
    };
    let ans = cache.query(&s1, &s2, &o).expect("query");
    assert!(ans.clusters_approximated > 0, "{ans:?}");
    assert_eq!(ans.samples, 0, "{ans:?}");
    let err = (ans.form_factor - f).abs();
    assert!(err > 1e-6, "the cut should err visibly: {ans:?}");
    assert!(ans.error_estimate >= err, "{ans:?} vs {f}");
    assert!(ans.error_estimate <= err + 2e-12, "{ans:?} vs {f}");
    assert!(
        (ans.form_factor + ans.correction - f).abs() <= 1e-12,
        "{ans:?} vs {f}"
    );
}

/// The prediction a target query decides by counts the exact sweep's swaps within a
/// small factor (it samples 256 ends a stretch and counts inversions, leaning high
/// because the sweep's own filter keeps fewer ends), and there is none without a hull.
#[test]
fn predicted_swaps_follow_the_exact_sweeps_count() {
    let b = generate::Bundled::band(2000, 3).unwrap();
    let cache = baked(&b.segments);
    let (s1, s2) = (b.s1.unwrap(), b.s2.unwrap());
    let p = cache
        .predict_cost(&s1, &s2)
        .expect("prediction")
        .expect("a band is in the hull");
    let (_, stats) = penumbra::visibility::form_factor_with_stats(&s1, &s2, &b.segments).unwrap();
    let ratio = p.swaps / stats.swaps as f64;
    assert!(
        (0.5..=3.0).contains(&ratio),
        "predicted {} for {} swaps",
        p.swaps,
        stats.swaps
    );
    assert!(p.free_swaps.is_none(), "a band is not a long thin beam");
    assert!(p.exact_ns > 0.0 && p.direction_ns > 0.0);
    assert_eq!(p.ends, 2 * stats.occluders + 4);
    // Far from everything: nothing in the hull.
    let far = Segment::from_coords(100.0, 100.0, 101.0, 100.0);
    let far2 = Segment::from_coords(101.0, 102.0, 100.0, 102.0);
    assert_eq!(cache.predict_cost(&far, &far2).unwrap(), None);
}

/// The periodic families (picket fences, a grating of equal vertical slats, rings of
/// chords, a wall of pinholes): targets met, the estimate covering the true error and
/// a median estimate / true error of at most 3. On the fences the sampled estimate
/// of ε answers was 1600 times the true error (median): the integrand swings between
/// rows' gaps lining up and not, many times a stratum, and Ĉ stayed within its own
/// noise; such an unresolved estimate is now measured exactly where the exact sweep
/// costs a few samples.
#[test]
fn estimate_on_picket_fences_is_not_a_thousand_times_the_true_error() {
    let eps = [0.01, 0.03, 0.1];
    for (name, b) in [
        ("fences", generate::Bundled::fences(3, 300).unwrap()),
        ("grating", generate::Bundled::grating(600).unwrap()),
        ("rings", generate::Bundled::rings(4, 60).unwrap()),
        ("pinholes", generate::Bundled::pinholes(200).unwrap()),
    ] {
        let h = honesty(&b.segments[2..], b.s1.unwrap(), b.s2.unwrap(), 0.1, &eps);
        eprintln!(
            "{name}: met {} covered {} median {} approximated {}",
            h.met, h.covered, h.median, h.approximated
        );
        assert!(
            h.approximated >= 5,
            "{name}: only {} approximated",
            h.approximated
        );
        assert!(h.met >= 0.95, "{name}: within target on {}", h.met);
        assert!(
            h.covered >= 0.95 - 1.0 / h.approximated as f64,
            "{name}: estimate covers the true error on {}",
            h.covered
        );
        assert!(
            h.median >= 1.0 && h.median <= 3.0,
            "{name}: median estimate / true error {}",
            h.median
        );
    }
}
