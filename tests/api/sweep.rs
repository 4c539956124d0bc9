//! The ε sweep (docs/design.md §6) on a small baked cloud: rows in ε order, ε = 0 equal to
//! the exact reference, clusters visited falling with ε, a CSV that reads back to the
//! same numbers, SVGs that are SVG, parameter checks, and `penumbra sweep` end to end.

use penumbra::bake::BakeParams;
use penumbra::cache::{self, Cache};
use penumbra::figures::experiment::{self as sweep, Experiment, ExperimentError, ExperimentParams};
use penumbra::query::Criterion;
use penumbra::scene::generate::random_cloud;
use penumbra::scene::{to_text, Scene};
use penumbra::{DVec2, Segment};
use std::path::{Path, PathBuf};
use std::process::Command;

/// S1 below the unit square facing up, S2 above it facing down: every line between
/// them crosses the cloud.
const S1: Segment = Segment::new(DVec2::new(0.0, -0.5), DVec2::new(1.0, -0.5));
const S2: Segment = Segment::new(DVec2::new(1.0, 1.5), DVec2::new(0.0, 1.5));

fn cloud_scene() -> Scene {
    Scene::from_segments(random_cloud(300, 7))
}

fn cloud_cache() -> Cache<cache::AlignedBytes> {
    let baked = cloud_scene().bake(&BakeParams::default()).expect("bake");
    Cache::from_bytes(baked.to_aligned_bytes()).expect("open")
}

fn params(criterion: Criterion, samples: usize, eps_max: f64) -> ExperimentParams {
    ExperimentParams {
        s1: S1,
        s2: S2,
        eps_max,
        samples,
        criterion,
        repeat: 1,
    }
}

struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let d =
            std::env::temp_dir().join(format!("penumbra-sweep-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        TempDir(d)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn assert_svg(path: &Path) {
    let s = std::fs::read_to_string(path).expect("svg written");
    assert!(
        s.starts_with("<svg") || s.starts_with("<?xml"),
        "{} does not start as SVG",
        path.display()
    );
    assert!(
        s.trim_end().ends_with("</svg>"),
        "{} is not closed",
        path.display()
    );
    assert!(
        s.contains("<polyline") || s.contains("<path"),
        "{} has no curve",
        path.display()
    );
    assert!(s.contains("<title>") && s.contains("<desc>"));
}

#[test]
fn sweep_rows_follow_eps_and_start_exact() {
    let cache = cloud_cache();
    // The bound criterion refines gradually over this range on this cloud; the paper's
    // criterion is checked too (its rows obey the same invariants).
    for (criterion, eps_max) in [(Criterion::Bound, 0.05), (Criterion::Paper, 0.04)] {
        let p = params(criterion, 9, eps_max);
        let calls = std::cell::Cell::new(0u64);
        let s = sweep::Experiment::run(&cache, &p, &|done, total| {
            assert_eq!(total, 9);
            assert_eq!(done, calls.get() + 1, "progress counts up by one");
            calls.set(done);
        })
        .expect("sweep");
        assert_eq!(calls.get(), 9);
        assert_eq!(s.rows.len(), 9);
        assert_eq!(s.rows[0].eps, 0.0);
        assert_eq!(s.rows[8].eps, eps_max);
        for (i, w) in s.rows.windows(2).enumerate() {
            assert!(w[0].eps < w[1].eps, "row {i}: eps not increasing");
            assert!(
                w[1].clusters_visited <= w[0].clusters_visited,
                "{criterion:?} row {}: clusters visited rose from {} to {}",
                i + 1,
                w[0].clusters_visited,
                w[1].clusters_visited
            );
        }
        for (i, r) in s.rows.iter().enumerate() {
            assert!((r.eps - eps_max * i as f64 / 8.0).abs() <= 1e-15);
            assert!(r.time_s >= 0.0 && r.time_s.is_finite());
            assert_eq!(r.runs, 1);
            assert!((r.abs_error - (r.form_factor - s.exact.form_factor).abs()).abs() == 0.0);
        }
        let exact = cache.query_exact(&S1, &S2).expect("exact");
        assert_eq!(exact.form_factor, s.exact.form_factor);
        assert!(exact.form_factor > 0.0 && exact.form_factor < 1.0);
        let r0 = &s.rows[0];
        assert!(
            (r0.form_factor - exact.form_factor).abs() <= 1e-9,
            "eps = 0 gives {} but the exact value is {}",
            r0.form_factor,
            exact.form_factor
        );
        assert!(s.exact_gap() <= 1e-9);
        assert_eq!(r0.clusters_approximated, 0);
        assert_eq!(r0.error_estimate, 0.0);
        // Every ε up to eps_within(1%) is within 1% of the exact value, and the next
        // one (if any) is not.
        let bound = 0.01 * exact.form_factor;
        let e = s.eps_within(0.01).expect("eps = 0 is exact");
        for r in &s.rows {
            if r.eps <= e {
                assert!(r.abs_error < bound);
            }
        }
        if let Some(next) = s.rows.iter().find(|r| r.eps > e) {
            assert!(next.abs_error >= bound);
        }
    }
}

#[test]
fn bound_criterion_approximates_somewhere_in_the_range() {
    // Without this the monotonicity test above could pass on a sweep that never
    // approximates anything.
    let cache = cloud_cache();
    let s = sweep::Experiment::run(&cache, &params(Criterion::Bound, 5, 0.05), &|_, _| {})
        .expect("sweep");
    let last = s.rows.last().expect("rows");
    assert!(last.clusters_approximated > 0, "{last:?}");
    assert!(last.clusters_visited < s.rows[0].clusters_visited);
    assert!(last.error_estimate > 0.0);
}

#[test]
fn csv_reads_back_and_svgs_are_written() {
    let cache = cloud_cache();
    let s = sweep::Experiment::run(&cache, &params(Criterion::Bound, 6, 0.05), &|_, _| {})
        .expect("sweep");
    let dir = TempDir::new("files");
    let out = dir.0.join("nested/out");
    let w = s.write_all(&out).expect("write");
    let text = std::fs::read_to_string(&w.csv).expect("csv");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 6 + 1, "header + one line per sample");
    assert_eq!(lines[0], Experiment::CSV_HEADER);
    let columns = Experiment::CSV_HEADER.split(',').count();
    for (line, r) in lines[1..].iter().zip(&s.rows) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), columns, "{line}");
        let num = |i: usize| -> f64 { f[i].parse().expect("number") };
        let int = |i: usize| -> usize { f[i].parse().expect("integer") };
        // Full precision: every float reads back to the same bits.
        assert_eq!(num(0), r.eps);
        assert_eq!(num(1), r.form_factor);
        assert_eq!(num(2), r.error_estimate);
        assert_eq!(num(3), r.error_bound);
        assert_eq!(num(4), r.abs_error);
        assert_eq!(int(5), r.clusters_visited);
        assert_eq!(int(6), r.clusters_approximated);
        assert_eq!(int(7), r.leaves_opened);
        assert_eq!(int(8), r.segments);
        assert_eq!(num(9), r.time_s);
        assert_eq!(int(10), r.runs);
        assert_eq!(r.runs, 1, "repeat 1 runs each ε once");
    }
    assert_svg(&w.fig6);
    assert_svg(&w.fig7);
    assert_eq!(w.fig6, out.join(sweep::Written::FIG6_NAME));
    assert_eq!(w.fig7, out.join(sweep::Written::FIG7_NAME));
    // Same rows, same bytes.
    assert_eq!(s.fig6_svg().unwrap(), s.fig6_svg().unwrap());
    assert_eq!(
        std::fs::read_to_string(&w.fig7).unwrap(),
        s.fig7_svg().unwrap()
    );
    assert_eq!(s.csv(), text);
}

/// Says whether an error is the one a case expects.
type IsExpected = fn(&ExperimentError) -> bool;

#[test]
fn bad_parameters_are_refused_before_any_query() {
    let cache = cloud_cache();
    let ok = params(Criterion::Paper, 5, 0.04);
    let cases: Vec<(ExperimentParams, IsExpected)> = vec![
        (ExperimentParams { eps_max: 0.0, ..ok }, |e| {
            matches!(e, ExperimentError::EpsMax(_))
        }),
        (
            ExperimentParams {
                eps_max: -1.0,
                ..ok
            },
            |e| matches!(e, ExperimentError::EpsMax(_)),
        ),
        (
            ExperimentParams {
                eps_max: f64::NAN,
                ..ok
            },
            |e| matches!(e, ExperimentError::EpsMax(_)),
        ),
        (
            ExperimentParams {
                eps_max: f64::INFINITY,
                ..ok
            },
            |e| matches!(e, ExperimentError::EpsMax(_)),
        ),
        (ExperimentParams { samples: 0, ..ok }, |e| {
            matches!(e, ExperimentError::Samples(0))
        }),
        (ExperimentParams { samples: 1, ..ok }, |e| {
            matches!(e, ExperimentError::Samples(1))
        }),
        (
            ExperimentParams {
                samples: sweep::ExperimentParams::MAX_SAMPLES + 1,
                ..ok
            },
            |e| matches!(e, ExperimentError::Samples(_)),
        ),
        (ExperimentParams { repeat: 0, ..ok }, |e| {
            matches!(e, ExperimentError::Repeat(0))
        }),
    ];
    for (p, want) in cases {
        let calls = std::cell::Cell::new(0);
        let err =
            sweep::Experiment::run(&cache, &p, &|_, _| calls.set(calls.get() + 1)).unwrap_err();
        assert!(want(&err), "{p:?} gave {err:?}");
        assert_eq!(calls.get(), 0);
        let msg = err.to_string();
        assert!(!msg.contains('\n') && msg.contains("--"), "{msg}");
    }
    // A degenerate segment is the query's to refuse; the sweep passes its error on.
    let bad = ExperimentParams {
        s1: Segment::from_coords(0.0, 0.0, 0.0, 0.0),
        ..ok
    };
    let err = sweep::Experiment::run(&cache, &bad, &|_, _| {}).unwrap_err();
    assert!(matches!(err, ExperimentError::Query { .. }), "{err:?}");
}

#[test]
fn unwritable_output_names_the_path() {
    let cache = cloud_cache();
    let s = sweep::Experiment::run(&cache, &params(Criterion::Paper, 2, 0.04), &|_, _| {})
        .expect("sweep");
    let dir = TempDir::new("unwritable");
    // A file where the output folder should be.
    let blocker = dir.0.join("file");
    std::fs::write(&blocker, "x").unwrap();
    let err = s.write_all(&blocker.join("out")).unwrap_err();
    assert!(matches!(err, ExperimentError::Io(_)), "{err:?}");
    assert!(err.to_string().contains("file"), "{err}");
}

fn penumbra(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .output()
        .expect("run penumbra")
}

fn one_error_line(out: &std::process::Output) -> String {
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.lines().count(), 1, "stderr: {err}");
    assert!(err.starts_with("error: "), "stderr: {err}");
    err
}

#[test]
fn cli_sweep_end_to_end() {
    let dir = TempDir::new("cli");
    let d = &dir.0;
    let scene = d.join("cloud.scene");
    std::fs::write(&scene, to_text(&random_cloud(300, 7))).unwrap();
    let pbc = d.join("x.pbc");
    let (scene_s, pbc_s) = (scene.to_str().unwrap(), pbc.to_str().unwrap());
    let out = penumbra(&["bake", scene_s, "-o", pbc_s]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let out_dir = d.join("out");
    let seg = |s: &Segment| format!("{:?},{:?},{:?},{:?}", s.a.x, s.a.y, s.b.x, s.b.y);
    let (s1, s2) = (seg(&S1), seg(&S2));
    let base = ["sweep", pbc_s, "--s1", &s1, "--s2", &s2];
    let mut args = base.to_vec();
    args.extend([
        "--samples",
        "5",
        "--repeat",
        "1",
        "--eps-max",
        "0.05",
        "--criterion",
        "bound",
        "--scene",
        scene_s,
        "--out-dir",
        out_dir.to_str().unwrap(),
    ]);
    let out = penumbra(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("exact F"), "{stdout}");
    let csv = std::fs::read_to_string(out_dir.join(sweep::Written::CSV_NAME)).expect("csv");
    assert_eq!(csv.lines().count(), 6);
    assert_svg(&out_dir.join(sweep::Written::FIG6_NAME));
    assert_svg(&out_dir.join(sweep::Written::FIG7_NAME));
    for f in [
        sweep::Written::CSV_NAME,
        sweep::Written::FIG6_NAME,
        sweep::Written::FIG7_NAME,
    ] {
        assert!(stdout.contains(f), "summary names {f}: {stdout}");
    }

    // Bad numbers: one `error:` line naming the flag, non-zero exit.
    for (flag, value) in [
        ("--samples", "0"),
        ("--samples", "1"),
        ("--eps-max", "-1"),
        ("--eps-max", "0"),
        ("--eps-max", "nan"),
        ("--repeat", "0"),
    ] {
        let mut a = base.to_vec();
        a.extend([flag, value, "--out-dir", out_dir.to_str().unwrap()]);
        let err = one_error_line(&penumbra(&a));
        assert!(err.contains(flag), "{flag} {value}: {err}");
    }

    // --check-only: the cache is the scene's bake, nothing is swept.
    let none = d.join("none");
    let mut a = base.to_vec();
    a.extend([
        "--scene",
        scene_s,
        "--check-only",
        "--out-dir",
        none.to_str().unwrap(),
    ]);
    let out = penumbra(&a);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("ok: "));
    assert!(!none.exists(), "--check-only writes nothing");

    // A scene that changed since the bake: refused, with the fix, with or without
    // --check-only.
    let changed = d.join("changed.scene");
    std::fs::write(&changed, to_text(&random_cloud(300, 8))).unwrap();
    for extra in [&["--samples", "2"][..], &["--check-only"][..]] {
        let mut a = base.to_vec();
        a.extend(["--scene", changed.to_str().unwrap()]);
        a.extend(extra);
        let err = one_error_line(&penumbra(&a));
        assert!(err.contains("bake it again"), "{err}");
    }

    // A missing cache: named.
    let missing = d.join("missing.pbc");
    let mut a = base.to_vec();
    a[1] = missing.to_str().unwrap();
    let err = one_error_line(&penumbra(&a));
    assert!(err.contains("missing.pbc"), "{err}");
}

#[test]
fn repeats_are_bounded_and_do_not_change_the_answers() {
    let cache = cloud_cache();
    let once =
        sweep::Experiment::run(&cache, &params(Criterion::Bound, 4, 0.05), &|_, _| {}).unwrap();
    let p = ExperimentParams {
        repeat: 3,
        ..params(Criterion::Bound, 4, 0.05)
    };
    let thrice = sweep::Experiment::run(&cache, &p, &|_, _| {}).unwrap();
    for (a, b) in once.rows.iter().zip(&thrice.rows) {
        assert!((1..=3).contains(&b.runs), "{b:?}");
        // Only the time may differ between runs.
        let strip = |r: &sweep::Row| sweep::Row {
            time_s: 0.0,
            runs: 0,
            ..*r
        };
        assert_eq!(strip(a), strip(b));
    }
}
