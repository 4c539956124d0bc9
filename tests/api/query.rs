//! The query through the cache (docs/design.md §5) against the exact form factor.

use crate::support;

use penumbra::bake::BakeParams;
use penumbra::cache::{AlignedBytes, Cache};
use penumbra::geometry::{DVec2, Segment};
use penumbra::query::{parse_batch, Criterion, QueryOptions, Request};
use penumbra::scene::generate::Rng;
use penumbra::scene::{Scene, SceneSegment};
use penumbra::visibility::form_factor;

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::from_coords(x0, y0, x1, y1)
}

fn baked(segments: Vec<SceneSegment>) -> (Vec<SceneSegment>, Cache<AlignedBytes>) {
    let scene = Scene::from_segments(segments.clone());
    let b = scene.bake(&BakeParams::default()).expect("bake");
    (
        segments,
        Cache::from_bytes(b.to_aligned_bytes()).expect("open"),
    )
}

/// S1 below and S2 above the occluders of `support::random_occluders`, jittered.
fn random_request(rng: &mut Rng) -> (Segment, Segment) {
    let x = rng.range(-0.3, 0.8);
    let s1 = seg(
        x,
        rng.range(-0.1, 0.1),
        x + rng.range(0.2, 0.8),
        rng.range(-0.1, 0.1),
    );
    let x = rng.range(-0.3, 0.8);
    let s2 = seg(
        x + rng.range(0.2, 0.8),
        rng.range(1.9, 2.1),
        x,
        rng.range(1.9, 2.1),
    );
    (s1, s2)
}

const EPS: [f64; 8] = [0.0, 1e-4, 1e-3, 3e-3, 0.01, 0.02, 0.04, 0.2];

#[test]
fn eps_zero_and_exact_equal_the_exact_form_factor() {
    let (segs, cache) = baked(support::random_occluders(250, 5, true));
    let mut rng = Rng::new(9);
    for _ in 0..4 {
        let (s1, s2) = random_request(&mut rng);
        let f = form_factor(&s1, &s2, &segs).unwrap();
        for crit in [Criterion::Paper, Criterion::Bound] {
            let a = cache
                .query(
                    &s1,
                    &s2,
                    &QueryOptions {
                        eps: 0.0,
                        criterion: crit,
                        target: None,
                    },
                )
                .unwrap();
            assert!((a.form_factor - f).abs() < 1e-9, "{} vs {f}", a.form_factor);
            assert_eq!(a.clusters_approximated, 0);
            assert_eq!(a.error_estimate, 0.0);
        }
        let e = cache.query_exact(&s1, &s2).unwrap();
        assert!((e.form_factor - f).abs() < 1e-9);
    }
}

#[test]
fn clusters_visited_never_increase_with_eps_and_answers_stay_in_range() {
    let (_, cache) = baked(support::random_occluders(400, 6, false));
    let mut rng = Rng::new(10);
    for _ in 0..6 {
        let (s1, s2) = random_request(&mut rng);
        for crit in [Criterion::Paper, Criterion::Bound] {
            let mut last = usize::MAX;
            for eps in EPS {
                let a = cache
                    .query(
                        &s1,
                        &s2,
                        &QueryOptions {
                            eps,
                            criterion: crit,
                            target: None,
                        },
                    )
                    .unwrap();
                assert!((0.0..=1.0).contains(&a.form_factor));
                assert!(a.error_estimate >= 0.0 && a.error_estimate.is_finite());
                assert!(
                    a.clusters_visited <= last,
                    "{crit:?} eps {eps}: {} > {last}",
                    a.clusters_visited
                );
                last = a.clusters_visited;
            }
        }
    }
}

#[test]
fn answers_do_not_depend_on_the_thread_count() {
    let (_, cache) = baked(support::random_occluders(300, 7, true));
    let mut rng = Rng::new(11);
    let reqs: Vec<Request> = (0..24)
        .map(|i| {
            let (s1, s2) = random_request(&mut rng);
            Request {
                s1,
                s2,
                eps: EPS[i % EPS.len()],
                target: None,
                line: 0,
            }
        })
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            cache.query_batch(
                &reqs,
                &penumbra::query::BatchOptions {
                    criterion: Criterion::Bound,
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
    // Batch answers come in request order: each equals the single query.
    for (r, a) in reqs.iter().zip(&one) {
        let s = cache
            .query(
                &r.s1,
                &r.s2,
                &QueryOptions {
                    eps: r.eps,
                    criterion: Criterion::Bound,
                    target: None,
                },
            )
            .unwrap();
        assert_eq!(
            s.form_factor.to_bits(),
            a.as_ref().unwrap().form_factor.to_bits()
        );
    }
}

#[test]
fn the_error_estimate_holds_on_random_requests() {
    let mut held = 0usize;
    let mut total = 0usize;
    let mut worst = 0.0f64;
    for seed in [21u64, 22, 23] {
        let (segs, cache) = baked(support::random_occluders(300, seed, seed % 2 == 0));
        let mut rng = Rng::new(seed * 7);
        for _ in 0..8 {
            let (s1, s2) = random_request(&mut rng);
            let f = form_factor(&s1, &s2, &segs).unwrap();
            for crit in [Criterion::Paper, Criterion::Bound] {
                for eps in [3e-3, 0.01, 0.04, 0.2] {
                    let a = cache
                        .query(
                            &s1,
                            &s2,
                            &QueryOptions {
                                eps,
                                criterion: crit,
                                target: None,
                            },
                        )
                        .unwrap();
                    if a.clusters_approximated == 0 {
                        continue;
                    }
                    let err = (a.form_factor - f).abs();
                    total += 1;
                    if err <= a.error_estimate {
                        held += 1;
                    }
                    if a.error_estimate > 0.0 {
                        worst = worst.max(err / a.error_estimate);
                    }
                }
            }
        }
    }
    let frac = held as f64 / total as f64;
    println!("error estimate held on {held}/{total} approximated answers ({:.1}%), worst true/estimate {worst:.3}", 100.0 * frac);
    assert!(
        total >= 50,
        "too few approximated answers to judge: {total}"
    );
    assert!(frac >= 0.95, "estimate held on only {:.1}%", 100.0 * frac);
}

#[test]
fn degenerate_requests() {
    let (_, cache) = baked(support::random_occluders(100, 8, false));
    let o = QueryOptions {
        eps: 0.01,
        criterion: Criterion::Bound,
        target: None,
    };
    // S2 behind S1, collinear, facing away: 0 with nothing visited.
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    for s2 in [
        seg(1.0, -1.0, 0.0, -1.0),
        seg(3.0, 0.0, 2.0, 0.0),
        seg(0.0, 2.0, 1.0, 2.0),
    ] {
        let a = cache.query(&s1, &s2, &o).unwrap();
        assert_eq!(a.form_factor, 0.0);
        assert_eq!(a.clusters_visited, 0);
    }
    // Shared endpoint: rmin = 0, the paper's Γ is infinite: nothing approximated.
    let a = cache
        .query(
            &s1,
            &seg(0.0, 2.0, 0.0, 0.0),
            &QueryOptions {
                eps: 1.0,
                criterion: Criterion::Paper,
                target: None,
            },
        )
        .unwrap();
    assert_eq!(a.clusters_approximated, 0);
    // Bad ε and bad segments are errors, not panics.
    assert!(cache
        .query(
            &s1,
            &seg(1.0, 2.0, 0.0, 2.0),
            &QueryOptions { eps: -1.0, ..o }
        )
        .is_err());
    assert!(cache
        .query(
            &s1,
            &seg(1.0, 2.0, 0.0, 2.0),
            &QueryOptions { eps: f64::NAN, ..o }
        )
        .is_err());
    assert!(cache.query(&s1, &seg(1.0, 2.0, 1.0, 2.0), &o).is_err());
    assert!(cache
        .query(
            &seg(f64::INFINITY, 0.0, 1.0, 0.0),
            &seg(1.0, 2.0, 0.0, 2.0),
            &o
        )
        .is_err());
    // A request far outside the scene sees no occluder.
    let (s1, s2) = (seg(100.0, 0.0, 101.0, 0.0), seg(101.0, 1.0, 100.0, 1.0));
    let a = cache.query(&s1, &s2, &o).unwrap();
    assert!((a.form_factor - (2f64.sqrt() - 1.0)).abs() < 1e-12);
    let _ = DVec2::ZERO;
}

#[test]
fn batch_files_are_checked_whole() {
    let good = b"# S1 then S2 then eps\n0 0 1 0  1 1 0 1  0.01\n\n0 0 1 0 1 1 0 1 0 # exact\r\n";
    let r = parse_batch(good, "b.txt").unwrap();
    assert_eq!(r.len(), 2);
    assert_eq!(r[1].eps, 0.0);
    for (text, line, col, what) in [
        (&b"0 0 1 0 1 1 0 1\n"[..], 1, 1, "expected 9 fields"),
        (
            b"0 0 1 0 1 1 0 1 0.1\n0 0 1 0 1 1 0 x 0.1\n",
            2,
            15,
            "field 8",
        ),
        (b"0 0 1 0 1 1 0 1 nan\n", 1, 17, "field 9"),
        (b"0 0 1 0 1 1 0 1 -0.5\n", 1, 17, "negative"),
        (b"0 0 0 0 1 1 0 1 0.1\n", 1, 1, "S1 has zero length"),
        (b"0 0 1 0 1 1 1 1 0.1\n", 1, 9, "S2 has zero length"),
        (b"0 0 1 0 1 1 0 1 1e999\n", 1, 17, "field 9"),
        (b"0 0 1 0 1 1 0 1 0.1\n\xff\n", 2, 1, "UTF-8"),
    ] {
        let e = parse_batch(text, "b.txt").unwrap_err();
        assert_eq!((e.line, e.column), (line, col), "{e}");
        assert!(e.to_string().contains(what), "{e}");
        assert!(e.to_string().starts_with(&format!("b.txt:{line}:{col}: ")));
    }
}

/// Regression: T(α, β, θ12) was evaluated with θ12 as the normal angle of the line,
/// which makes T = 0 for two facing parallel segments (the paper's own set-up), so the
/// paper's Γ was 0 and every cluster was approximated at any ε > 0.
#[test]
fn paper_criterion_t_uses_the_line_direction_not_its_normal() {
    let (segs, cache) = baked(support::random_occluders(300, 31, false));
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.0, 2.0, 0.0, 2.0));
    let tiny = cache
        .query(
            &s1,
            &s2,
            &QueryOptions {
                eps: 1e-6,
                criterion: Criterion::Paper,
                target: None,
            },
        )
        .unwrap();
    assert_eq!(
        tiny.clusters_approximated, 0,
        "Γ vanished: T was evaluated at the normal angle"
    );
    let f = form_factor(&s1, &s2, &segs).unwrap();
    assert!((tiny.form_factor - f).abs() < 1e-9);
    // Rotating the whole set-up must not change Γ's decisions much either: the same
    // scene turned by 90° approximates nothing at tiny ε too.
    let rot = |s: &Segment| Segment::new(DVec2::new(-s.a.y, s.a.x), DVec2::new(-s.b.y, s.b.x));
    let rsegs: Vec<SceneSegment> = segs
        .iter()
        .map(|o| SceneSegment {
            seg: rot(&o.seg),
            t: o.t,
        })
        .collect();
    let (_, rcache) = baked(rsegs);
    let r = rcache
        .query(
            &rot(&s1),
            &rot(&s2),
            &QueryOptions {
                eps: 1e-6,
                criterion: Criterion::Paper,
                target: None,
            },
        )
        .unwrap();
    assert_eq!(r.clusters_approximated, 0);
}
