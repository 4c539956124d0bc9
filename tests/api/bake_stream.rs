//! The streamed bake (`cache::write_plan`) and the shared atomic writer: the same bytes
//! as the in-memory bake, non-regular targets refused, symbolic links followed, and no
//! temporary file left behind by a signal or by a dead process.

use penumbra::bake::{BakeParams, BakePlan};
use penumbra::cache::{Cache, CacheError};
use penumbra::scene::generate::random_cloud;
use penumbra::scene::Scene;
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

/// Every file in `dir` whose name holds `.tmp-`.
fn temps_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

/// The streamed bake reports progress up to its total, like the in-memory one.
#[test]
fn streamed_progress_reaches_its_total() {
    let d = temp_dir("progress");
    let scene = Scene::from_segments(random_cloud(600, 4));
    let plan = BakePlan::new(&scene, &BakeParams::default()).unwrap();
    let seen = std::sync::Mutex::new((0u64, 0u64));
    plan.write(
        d.join("p.pbc"),
        penumbra::Progress::new(&|done, total| {
            let mut g = seen.lock().unwrap();
            *g = (g.0.max(done), total);
        }),
    )
    .unwrap();
    let (done, total) = *seen.lock().unwrap();
    assert_eq!(done, total);
    assert_eq!(
        total,
        plan.params.n_theta as u64 + plan.hierarchy.internal_count() as u64
    );
    std::fs::remove_dir_all(&d).unwrap();
}

fn refused(e: &penumbra::fs::Error, path: &Path, what: &str) {
    match e {
        penumbra::fs::Error::NotRegularFile { path: p, what: w } => {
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
        let e = penumbra::fs::write_atomic(path, b"bytes").unwrap_err();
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
    match plan
        .write(&fifo, penumbra::Progress::default())
        .unwrap_err()
    {
        CacheError::File(e) => refused(&e, &fifo, "FIFO"),
        other => panic!("expected the writer's refusal, got {other}"),
    }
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
    penumbra::fs::write_atomic(&link, b"new bytes").unwrap();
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
    let removed = penumbra::fs::remove_stale_temps(&d.join("c.pbc")).unwrap();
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
