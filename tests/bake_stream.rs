//! The streamed bake (`cache::write_plan`) and the shared atomic writer: the same bytes
//! as the in-memory bake, non-regular targets refused, symbolic links followed, and no
//! temporary file left behind by a signal or by a dead process.

use penumbra::bake::{self, BakeParams, BakePlan};
use penumbra::cache::{self, Cache, CacheError};
use penumbra::scene::generate::{random_cloud, validation_scene};
use penumbra::scene::generate::Rng;
use penumbra::scene::{Scene, SceneSegment};
use penumbra::Segment;
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "penumbra-bake-stream-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn translucent_cloud(n: usize, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    random_cloud(n, seed)
        .into_iter()
        .map(|s| SceneSegment {
            t: if rng.below(3) == 0 { 0.0 } else { rng.f64() },
            ..s
        })
        .collect()
}

/// Every file in `dir` whose name holds `.tmp-`.
fn temps_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The streamed file is byte for byte `to_bytes` of the in-memory bake, on 1 and 2
/// threads and whatever the block size of the second pass (one row per block, an odd
/// number of rows, the default): scenes with translucent segments, k = 0 (one cell per
/// filtered row, fewer than the three stats), and a scene whose root is a leaf (no
/// table rows at all).
#[test]
fn streamed_file_equals_in_memory_bytes() {
    let d = temp_dir("equal");
    let small = BakeParams {
        n_theta: 16,
        r1_scales: 3,
        ..BakeParams::default()
    };
    let cases: Vec<(&str, Vec<SceneSegment>, BakeParams)> = vec![
        ("cloud", random_cloud(3000, 1), BakeParams::default()),
        ("translucent", translucent_cloud(1500, 7), small),
        ("validation", validation_scene(), BakeParams::default()),
        ("k0", random_cloud(800, 3), BakeParams { k: 0, ..small }),
        ("leaf-root", random_cloud(5, 2), BakeParams::default()),
    ];
    for (name, segs, params) in cases {
        let scene = Scene::from_segments(segs);
        let want = cache::to_bytes(&bake::bake(&scene, &params).unwrap());
        let rows = BakePlan::new(&scene, &params).unwrap().table_rows();
        if name == "leaf-root" {
            assert_eq!(rows, 0);
        } else {
            assert!(rows > 10, "{name}: {rows} rows");
        }
        let row_bytes = (params.table_kinds() + 3 + (1 << params.k)) * params.n_theta as usize * 4;
        for threads in [1, 2] {
            for block in [1, 7 * row_bytes, usize::MAX] {
                let p = d.join(format!("{name}-{threads}-{block}.pbc"));
                let plan = BakePlan::new(&scene, &params)
                    .unwrap()
                    .with_block_bytes(block);
                in_pool(threads, || cache::write_plan(&p, &plan, &|_, _| {})).unwrap();
                let got = std::fs::read(&p).unwrap();
                assert!(
                    got == want,
                    "{name}, {threads} threads, blocks of {block} bytes: {} bytes written, {} expected, first difference at {:?}",
                    got.len(),
                    want.len(),
                    got.iter().zip(&want).position(|(a, b)| a != b)
                );
                Cache::open(&p).unwrap().verify().unwrap();
                std::fs::remove_file(&p).unwrap();
            }
        }
    }
    assert!(temps_in(&d).is_empty(), "{:?}", temps_in(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The streamed bake reports progress up to its total, like the in-memory one.
#[test]
fn streamed_progress_reaches_its_total() {
    let d = temp_dir("progress");
    let scene = Scene::from_segments(random_cloud(600, 4));
    let plan = BakePlan::new(&scene, &BakeParams::default()).unwrap();
    let seen = std::sync::Mutex::new((0u64, 0u64));
    cache::write_plan(&d.join("p.pbc"), &plan, &|done, total| {
        let mut g = seen.lock().unwrap();
        *g = (g.0.max(done), total);
    })
    .unwrap();
    let (done, total) = *seen.lock().unwrap();
    assert_eq!(done, total);
    assert_eq!(
        total,
        plan.params.n_theta as u64 + plan.hierarchy.internal_count() as u64
    );
    std::fs::remove_dir_all(&d).unwrap();
}

fn refused(e: &CacheError, path: &Path, what: &str) {
    match e {
        CacheError::NotRegularFile { path: p, what: w } => {
            assert_eq!(p, path);
            assert!(w.contains(what), "{w:?} should say {what:?}");
        }
        other => panic!(
            "expected NotRegularFile for {}, got {other}",
            path.display()
        ),
    }
    let msg = e.to_string();
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
}

/// Regression: `bake -o /dev/null` (or any device, FIFO, socket or folder) replaced the
/// node by the cache through the temp file + rename. The node is refused and kept, and
/// no temporary file is left. (Devices are reached through a symbolic link: the test
/// runs as root, and must never risk /dev/null itself.)
#[test]
fn non_regular_targets_are_refused_and_kept() {
    use std::os::unix::fs::FileTypeExt;
    let d = temp_dir("nonregular");
    let fifo = d.join("fifo");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let sock = d.join("sock");
    let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
    let dir = d.join("folder");
    std::fs::create_dir(&dir).unwrap();
    let to_null = d.join("to-null");
    std::os::unix::fs::symlink("/dev/null", &to_null).unwrap();
    let to_dir = d.join("to-folder");
    std::os::unix::fs::symlink(&dir, &to_dir).unwrap();
    let dangling = d.join("dangling");
    std::os::unix::fs::symlink(d.join("nothing-here"), &dangling).unwrap();
    for (path, what) in [
        (&fifo, "FIFO"),
        (&sock, "socket"),
        (&dir, "directory"),
        (&to_null, "symbolic link to a character device"),
        (&to_dir, "symbolic link to a directory"),
        (&dangling, "symbolic link to a missing file"),
    ] {
        let e = cache::write_bytes_atomic(path, b"bytes").unwrap_err();
        refused(&e, path, what);
    }
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    assert!(std::fs::symlink_metadata(&sock)
        .unwrap()
        .file_type()
        .is_socket());
    assert!(std::fs::symlink_metadata(&dir).unwrap().is_dir());
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
    assert!(!d.join("nothing-here").exists());
    // The streamed bake goes through the same check.
    let scene = Scene::from_segments(random_cloud(50, 1));
    let plan = BakePlan::new(&scene, &BakeParams::default()).unwrap();
    let e = cache::write_plan(&fifo, &plan, &|_, _| {}).unwrap_err();
    refused(&e, &fifo, "FIFO");
    assert!(temps_in(&d).is_empty(), "{:?}", temps_in(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A symbolic link to a regular file is followed: the file it points to gets the new
/// bytes (its temporary file next to it, in the other folder), the link stays a link.
#[test]
fn a_symlink_to_a_regular_file_writes_that_file() {
    let d = temp_dir("symlink");
    std::fs::create_dir_all(d.join("real")).unwrap();
    std::fs::create_dir_all(d.join("links")).unwrap();
    let real = d.join("real/c.pbc");
    std::fs::write(&real, b"old").unwrap();
    let link = d.join("links/c.pbc");
    std::os::unix::fs::symlink("../real/c.pbc", &link).unwrap();
    cache::write_bytes_atomic(&link, b"new bytes").unwrap();
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(&real).unwrap(), b"new bytes");
    assert!(temps_in(&d.join("real")).is_empty());
    assert!(temps_in(&d.join("links")).is_empty());
    std::fs::remove_dir_all(&d).unwrap();
}

fn penumbra(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_penumbra"));
    c.current_dir(dir);
    c
}

fn run(c: &mut Command) -> (i32, String, String) {
    let out = c.output().expect("run penumbra");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The CLI's side of the regression: one `error:` line naming the path, status 1, the
/// FIFO still a FIFO.
#[test]
fn cli_bake_onto_a_fifo_is_an_error() {
    use std::os::unix::fs::FileTypeExt;
    let d = temp_dir("cli-fifo");
    std::fs::write(
        d.join("s.txt"),
        penumbra::scene::to_text(&random_cloud(40, 1)),
    )
    .unwrap();
    let fifo = d.join("out.pbc");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let (code, out, err) = run(penumbra(&d).args(["bake", "s.txt", "-o", "out.pbc"]));
    assert_eq!(code, 1, "{out}{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: out.pbc: is a FIFO"), "{err}");
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    assert!(temps_in(&d).is_empty(), "{:?}", temps_in(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The PID of a process that has exited (and been reaped).
fn dead_pid() -> u32 {
    let mut child = Command::new("true").spawn().expect("run true");
    let pid = child.id();
    child.wait().unwrap();
    pid
}

/// Regression: temporary files of killed bakes stayed forever. The next bake of the
/// same target removes those of dead processes and keeps those of live ones (here the
/// test's own PID) and files that only look alike.
#[test]
fn stale_temp_of_a_dead_pid_is_removed_by_the_next_bake() {
    let d = temp_dir("stale");
    std::fs::write(
        d.join("s.txt"),
        penumbra::scene::to_text(&random_cloud(40, 1)),
    )
    .unwrap();
    let dead = format!(".c.pbc.tmp-{}-0", dead_pid());
    let live = format!(".c.pbc.tmp-{}-3", std::process::id());
    let other_target = format!(".d.pbc.tmp-{}-0", dead_pid());
    let not_a_pid = ".c.pbc.tmp-x1-0".to_string();
    for n in [&dead, &live, &other_target, &not_a_pid] {
        std::fs::write(d.join(n), b"partial").unwrap();
    }
    let (code, _, err) = run(penumbra(&d).args(["bake", "s.txt", "-o", "c.pbc"]));
    assert_eq!(code, 0, "{err}");
    assert!(
        !d.join(&dead).exists(),
        "the dead process's temp file was kept"
    );
    for n in [&live, &other_target, &not_a_pid] {
        assert!(d.join(n).exists(), "{n} was removed");
    }
    Cache::open(d.join("c.pbc")).unwrap().verify().unwrap();
    // The library function, directly: nothing left to remove but the dead one.
    std::fs::write(d.join(&dead), b"partial").unwrap();
    let removed = cache::remove_stale_temps(&d.join("c.pbc")).unwrap();
    assert_eq!(removed, vec![d.join(&dead)]);
    assert!(d.join(&live).exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// Regression: a signal during the write left `.NAME.tmp-PID-N` as large as the cache.
/// A bake killed with SIGTERM or SIGINT while its temporary file exists removes it and
/// exits with 128 + the signal; the target is not created.
#[test]
fn a_bake_killed_during_writing_leaves_no_temp_file() {
    let d = temp_dir("signal");
    let (code, _, err) =
        run(penumbra(&d).args(["scene", "cloud", "--n", "200000", "-o", "cloud.txt"]));
    assert_eq!(code, 0, "{err}");
    for (sig, status) in [(libc::SIGTERM, 143), (libc::SIGINT, 130)] {
        let out = d.join(format!("out-{sig}"));
        let target = out.join("c.pbc");
        let mut child = penumbra(&d)
            .args(["bake", "cloud.txt", "-o"])
            .arg(&target)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Poll with a generous bound (no timing is asserted): the temp file appears
        // once the scene is read and the hierarchy built.
        let mut seen = false;
        for _ in 0..60_000 {
            if out.exists() && !temps_in(&out).is_empty() {
                seen = true;
                break;
            }
            if child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(seen, "the bake ended before its temporary file was seen");
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, sig) }, 0);
        let result = child.wait_with_output().unwrap();
        assert_eq!(
            result.status.code(),
            Some(status),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        assert!(temps_in(&out).is_empty(), "{:?}", temps_in(&out));
        assert!(!target.exists());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// C-TABLES on the way out: a plan whose tables are not finite (a hierarchy of
/// segments so far apart that box diagonals overflow; `BakePlan::new` refuses such a
/// scene, `from_hierarchy` takes the hierarchy as given) is refused mid-stream, naming
/// the first bad value's row, kind, sample and byte, and the previous file and folder
/// are left as they were.
#[test]
fn a_non_finite_table_value_aborts_the_streamed_write() {
    use penumbra::bake::tables::RowPath;
    use penumbra::bake::hierarchy::Hierarchy;
    let d = temp_dir("nonfinite");
    let target = d.join("c.pbc");
    std::fs::write(&target, b"previous").unwrap();
    let mut segs = random_cloud(60, 5);
    for (i, s) in segs.iter_mut().enumerate().take(4) {
        let x = if i % 2 == 0 { -1e308 } else { 1e308 };
        s.seg = Segment::from_coords(x, 0.0, x, 1.0);
    }
    let params = BakeParams::default();
    let h = Hierarchy::build(&segs, &params.hierarchy_params());
    let plan = BakePlan::from_hierarchy(h, [0; 32], &params, RowPath::Direct).unwrap();
    let e = cache::write_plan(&target, &plan, &|_, _| {}).unwrap_err();
    match e.root() {
        CacheError::NonFiniteTable {
            row, offset, value, ..
        } => {
            assert!(!value.is_finite());
            assert_eq!(*row, 0, "the root's box is the one that overflows");
            assert!(*offset > 56);
        }
        other => panic!("expected NonFiniteTable, got {other}"),
    }
    assert!(matches!(e, CacheError::InvalidBaked(_)), "{e}");
    assert_eq!(std::fs::read(&target).unwrap(), b"previous");
    assert!(temps_in(&d).is_empty(), "{:?}", temps_in(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The streamed writer refuses, before creating anything, a plan whose hierarchy the
/// format forbids (a segment outside its leaf's box, taken as given by
/// `from_hierarchy`): the error names the segment, as `cache::write` would.
#[test]
fn a_plan_with_a_bad_hierarchy_is_refused_before_writing() {
    use penumbra::bake::tables::RowPath;
    use penumbra::bake::hierarchy::Hierarchy;
    let d = temp_dir("badplan");
    let target = d.join("c.pbc");
    let params = BakeParams::default();
    let mut h = Hierarchy::build(&random_cloud(300, 8), &params.hierarchy_params());
    let moved = h.segments.len() / 2;
    h.segments[moved].seg = Segment::from_coords(5.0, 5.0, 6.0, 6.0);
    let plan = BakePlan::from_hierarchy(h.clone(), [0; 32], &params, RowPath::Direct).unwrap();
    let e = cache::write_plan(&target, &plan, &|_, _| {}).unwrap_err();
    assert!(matches!(e, CacheError::InvalidBaked(_)), "{e}");
    assert!(
        matches!(e.root(), CacheError::BadSegment { .. }),
        "expected BadSegment, got {e}"
    );
    assert!(e.to_string().contains(&moved.to_string()), "{e}");
    // The same refusal as the in-memory writer's, word for word.
    let baked = plan.bake_in_memory(&|_, _| {}).unwrap();
    let e2 = cache::write(&target, &baked).unwrap_err();
    assert_eq!(e.to_string(), e2.to_string());
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
    std::fs::remove_dir_all(&d).unwrap();
}
