//! The binary against a hostile user: outputs that are inputs, failing standard output,
//! bad usage and wrong kinds of files. Each test pins one defect that was reproduced.

use crate::support::cli;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
}

/// A fresh folder for one test (tests run in parallel threads of one process).
fn temp_dir(test: &str) -> PathBuf {
    cli::temp_dir("penumbra-cli-hostile", test)
}

const SCENE: &str = "# S1, S2 and one occluder\n0 0 1 0\n1 2 0 2\n0.3 1 0.6 1.1\n";
/// A box of surfaces (scene format version 2) for `matrix` and `solve`.
const ROOM: &str = "#penumbra-scene 2\nenclosure=1\n0 0 4 0 name=floor reflectance=0.3\n\
4 0 4 2 name=right reflectance=0.5\n4 2 0 2 name=ceiling emission=10\n\
0 2 0 0 name=left reflectance=0.5\n1.5 0.7 2.5 0.7\n";

fn room_in(dir: &Path) -> PathBuf {
    let p = dir.join("room.scene");
    std::fs::write(&p, ROOM).unwrap();
    p
}

const S1: &str = "0,0,1,0";
const S2: &str = "1,2,0,2";

fn scene_in(dir: &Path) -> PathBuf {
    let p = dir.join("r.scene");
    std::fs::write(&p, SCENE).unwrap();
    p
}

fn bake(scene: &Path, cache: &Path, extra: &[&str]) {
    let out = bin()
        .arg("bake")
        .arg(scene)
        .arg("-o")
        .arg(cache)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The failure contract: exit status `code`, exactly one stderr line starting with
/// `error: `, no panic. Returns that line.
fn one_error_line(out: &Output, code: i32) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "stderr {err:?}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: "), "{err:?}");
    assert_eq!(err.matches('\n').count(), 1, "not one line: {err:?}");
    err
}

#[test]
fn bake_refuses_to_write_the_cache_over_its_own_scene() {
    let d = temp_dir("bake-self");
    let scene = scene_in(&d);
    let out = bin()
        .arg("bake")
        .arg(&scene)
        .arg("-o")
        .arg(&scene)
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("is the input file"), "{err}");
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), SCENE);
}

#[cfg(unix)]
#[test]
fn bake_refuses_an_output_that_is_a_symlink_to_its_scene() {
    let d = temp_dir("bake-link");
    let scene = scene_in(&d);
    let link = d.join("link.pbc");
    std::os::unix::fs::symlink(&scene, &link).unwrap();
    let out = bin()
        .arg("bake")
        .arg(&scene)
        .arg("-o")
        .arg(&link)
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("is the input file"), "{err}");
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), SCENE);
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
}

#[test]
fn render_refuses_to_write_the_svg_over_its_own_scene() {
    let d = temp_dir("render-self");
    let scene = scene_in(&d);
    // Another spelling of the same path must not slip through.
    let other = d.join(".").join("r.scene");
    let out = bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&other)
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("is the input file"), "{err}");
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), SCENE);
}

#[test]
fn render_refuses_a_default_output_that_is_its_scene_named_svg() {
    let d = temp_dir("render-default");
    let scene = d.join("x.svg");
    std::fs::write(&scene, SCENE).unwrap();
    let out = bin().arg("render").arg(&scene).output().unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("is the input file"), "{err}");
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), SCENE);
}

#[test]
fn sweep_refuses_an_output_file_that_is_its_cache() {
    let d = temp_dir("sweep-self");
    let scene = scene_in(&d);
    let cache = d.join("sweep.csv");
    bake(&scene, &cache, &[]);
    let before = std::fs::read(&cache).unwrap();
    let out = bin()
        .arg("sweep")
        .arg(&cache)
        .args([
            "--s1",
            S1,
            "--s2",
            S2,
            "--samples",
            "2",
            "--repeat",
            "1",
            "--out-dir",
        ])
        .arg(&d)
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("is the input file"), "{err}");
    assert_eq!(std::fs::read(&cache).unwrap(), before);
}

/// A hard link keeps the old inode: an atomic replace (new file, rename) leaves it with
/// the old bytes, a write in place would change them too.
#[cfg(unix)]
fn assert_replaced_not_rewritten(path: &Path, keep: &Path, old: &[u8]) {
    assert_eq!(
        std::fs::read(keep).unwrap(),
        old,
        "{} was written in place",
        path.display()
    );
    assert_ne!(
        std::fs::read(path).unwrap(),
        old,
        "{} not written",
        path.display()
    );
}

#[cfg(unix)]
#[test]
fn scene_render_and_sweep_outputs_are_replaced_atomically_not_written_in_place() {
    let d = temp_dir("atomic");
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    let old = b"old bytes".to_vec();
    let targets = [
        d.join("gen.scene"),
        d.join("pic.svg"),
        d.join("out").join("sweep.csv"),
        d.join("out").join("fig6_time_clusters.svg"),
        d.join("out").join("fig7_form_factor.svg"),
    ];
    std::fs::create_dir_all(d.join("out")).unwrap();
    let mut keeps = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        std::fs::write(t, &old).unwrap();
        let keep = d.join(format!("keep{i}"));
        std::fs::hard_link(t, &keep).unwrap();
        keeps.push(keep);
    }
    let runs: [Vec<&std::ffi::OsStr>; 3] = [
        vec![
            "scene".as_ref(),
            "validation".as_ref(),
            "-o".as_ref(),
            targets[0].as_os_str(),
        ],
        vec![
            "render".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            targets[1].as_os_str(),
        ],
        vec![
            "sweep".as_ref(),
            cache.as_os_str(),
            "--s1".as_ref(),
            S1.as_ref(),
            "--s2".as_ref(),
            S2.as_ref(),
            "--samples".as_ref(),
            "2".as_ref(),
            "--repeat".as_ref(),
            "1".as_ref(),
            "--out-dir".as_ref(),
            d.join("out").into_os_string().leak(),
        ],
    ];
    for args in &runs {
        let out = bin().args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for (t, k) in targets.iter().zip(&keeps) {
        assert_replaced_not_rewritten(t, k, &old);
    }
}

/// Every subcommand that prints, with stdout on a full device.
#[cfg(target_os = "linux")]
#[test]
fn every_subcommand_reports_a_failed_stdout_instead_of_panicking() {
    let d = temp_dir("dev-full");
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    let s = scene.to_str().unwrap();
    let c = cache.to_str().unwrap();
    let c2 = d.join("c2.pbc");
    let out_dir = d.join("out");
    let room = room_in(&d);
    let m_out = d.join("m.csv");
    let vs2 = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/vs2/box.vs2");
    let runs: Vec<Vec<&str>> = vec![
        vec!["ff", s, "--s1", S1, "--s2", S2],
        vec!["ff", s, "--s1", S1, "--s2", S2, "--json"],
        vec!["info", c],
        vec!["info", c, "--json"],
        vec!["verify", c],
        vec!["bake", s, "-o", c2.to_str().unwrap()],
        vec![
            "sweep",
            c,
            "--s1",
            S1,
            "--s2",
            S2,
            "--samples",
            "2",
            "--repeat",
            "1",
            "--out-dir",
            out_dir.to_str().unwrap(),
        ],
        vec!["sweep", c, "--s1", S1, "--s2", S2, "--check-only"],
        vec!["query", c, "--s1", S1, "--s2", S2],
        vec!["scene", "validation"],
        vec!["matrix", room.to_str().unwrap()],
        vec!["matrix", room.to_str().unwrap(), "--json"],
        vec![
            "matrix",
            room.to_str().unwrap(),
            "-o",
            m_out.to_str().unwrap(),
        ],
        vec!["solve", room.to_str().unwrap()],
        vec!["solve", room.to_str().unwrap(), "--json"],
        vec!["import", vs2],
    ];
    for args in runs {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = bin()
            .args(&args)
            .stdout(Stdio::from(full))
            .output()
            .unwrap();
        let err = one_error_line(&out, 1);
        assert!(
            err.starts_with("error: writing to standard output: "),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn a_missing_argument_error_names_the_missing_arguments() {
    let out = bin().args(["query", "v.pbc"]).output().unwrap();
    let err = one_error_line(&out, 2);
    assert!(err.contains("--s1") && err.contains("--s2"), "{err}");
    assert!(err.contains("penumbra query --help"), "{err}");
}

#[test]
fn a_bad_enum_value_error_lists_the_valid_values() {
    let out = bin()
        .args([
            "query",
            "v.pbc",
            "--s1",
            S1,
            "--s2",
            S2,
            "--criterion",
            "foo",
        ])
        .output()
        .unwrap();
    let err = one_error_line(&out, 2);
    assert!(
        err.contains("'foo'") && err.contains("paper") && err.contains("bound"),
        "{err}"
    );
}

#[test]
fn long_help_shows_the_subcommands_long_description() {
    let out = bin().args(["query", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Batch mode (--batch FILE"), "{text}");
    for sub in [
        "ff", "bake", "sweep", "verify", "info", "import", "matrix", "solve",
    ] {
        let out = bin().args([sub, "--help"]).output().unwrap();
        let long = String::from_utf8_lossy(&out.stdout).into_owned();
        let out = bin().args([sub, "-h"]).output().unwrap();
        let short = String::from_utf8_lossy(&out.stdout).into_owned();
        // The first paragraph is long_about under --help and about under -h; a doc
        // comment on the Command variant made both the short one.
        let first = |t: &str| t.lines().next().unwrap_or("").to_string();
        assert_ne!(
            first(&long),
            first(&short),
            "{sub}: --help shows no long help"
        );
    }
}

#[test]
fn a_directory_given_as_a_cache_is_called_a_directory() {
    let d = temp_dir("dir-cache");
    for sub in [
        &["info"][..],
        &["verify"],
        &["query", "--s1", S1, "--s2", S2],
    ] {
        let out = bin().arg(sub[0]).arg(&d).args(&sub[1..]).output().unwrap();
        let err = one_error_line(&out, 1);
        assert!(err.contains("is a directory"), "{sub:?}: {err}");
        assert!(!err.contains("No such device"), "{err}");
    }
}

#[test]
fn a_directory_given_as_a_scene_is_called_a_directory() {
    let d = temp_dir("dir-scene");
    let out = bin()
        .arg("ff")
        .arg(&d)
        .args(["--s1", S1, "--s2", S2])
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.to_lowercase().contains("is a directory"), "{err}");
}

#[test]
fn a_cache_of_another_scene_is_reported_as_baked_from_a_different_scene() {
    let d = temp_dir("other-scene");
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    let other = d.join("other.scene");
    std::fs::write(&other, "0 0 1 0\n1 2 0 2\n").unwrap();
    let out = bin()
        .arg("sweep")
        .arg(&cache)
        .args(["--s1", S1, "--s2", S2, "--check-only", "--scene"])
        .arg(&other)
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("baked from a different scene"), "{err}");
    let prefix = |bytes: &[u8]| blake3::hash(bytes).to_hex()[..16].to_string();
    assert!(err.contains(&prefix(SCENE.as_bytes())), "{err}");
    assert!(err.contains(&prefix(b"0 0 1 0\n1 2 0 2\n")), "{err}");
}

#[test]
fn bake_parses_a_negative_density_cap_and_refuses_it_with_the_range() {
    let d = temp_dir("neg-cap");
    let scene = scene_in(&d);
    let out = bin()
        .arg("bake")
        .arg(&scene)
        .args([
            "-o",
            d.join("c.pbc").to_str().unwrap(),
            "--density-cap",
            "-1",
        ])
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(
        err.contains("density_cap = -1") && err.contains("(0, 700]"),
        "{err}"
    );
}

#[test]
fn bake_refuses_negative_and_huge_integers_by_value_with_the_range() {
    let d = temp_dir("neg-int");
    let scene = scene_in(&d);
    for (flag, value, field) in [
        ("--leaf-size", "-1", "leaf_size = -1"),
        ("--max-depth", "-3", "max_depth = -3"),
        ("--n-theta", "-128", "n_theta = -128"),
        ("--k", "99999999999", "k = 99999999999"),
    ] {
        let out = bin()
            .arg("bake")
            .arg(&scene)
            .args(["-o", d.join("c.pbc").to_str().unwrap(), flag, value])
            .output()
            .unwrap();
        let err = one_error_line(&out, 1);
        assert!(err.contains(field), "{flag} {value}: {err}");
        assert!(!err.contains("unexpected argument"), "{err}");
    }
    assert!(!d.join("c.pbc").exists());
}

#[test]
fn render_refuses_leaf_size_zero_with_the_same_rule_as_bake() {
    let d = temp_dir("render-leaf0");
    let scene = scene_in(&d);
    let svg = d.join("p.svg");
    let render = bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&svg)
        .args(["--leaf-size", "0"])
        .output()
        .unwrap();
    let render_err = one_error_line(&render, 1);
    assert!(!svg.exists());
    let bake = bin()
        .arg("bake")
        .arg(&scene)
        .args(["-o", d.join("c.pbc").to_str().unwrap(), "--leaf-size", "0"])
        .output()
        .unwrap();
    assert_eq!(render_err, one_error_line(&bake, 1));
    let neg = bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&svg)
        .args(["--max-depth", "-1"])
        .output()
        .unwrap();
    assert!(one_error_line(&neg, 1).contains("max_depth = -1"));
}

#[test]
fn sweep_check_only_reports_a_cache_baked_with_non_default_parameters() {
    let d = temp_dir("check-params");
    let scene = scene_in(&d);
    let default = d.join("default.pbc");
    let custom = d.join("custom.pbc");
    bake(&scene, &default, &[]);
    bake(&scene, &custom, &["--leaf-size", "2", "--n-theta", "64"]);
    let check = |cache: &Path| {
        bin()
            .arg("sweep")
            .arg(cache)
            .args(["--s1", S1, "--s2", S2, "--check-only", "--scene"])
            .arg(&scene)
            .output()
            .unwrap()
    };
    let ok = check(&default);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let err = one_error_line(&check(&custom), 1);
    assert!(err.contains("non-default parameters"), "{err}");
    assert!(
        err.contains("leaf_size 2 (default 8)") && err.contains("n_theta 64 (default 128)"),
        "{err}"
    );
}

#[test]
fn ff_refuses_a_short_emitter_beyond_f64_instead_of_printing_nan() {
    let d = temp_dir("ff-range");
    let scene = scene_in(&d);
    let out = bin()
        .arg("ff")
        .arg(&scene)
        .args(["--s1", "0,0,5e-324,0", "--s2", "1e90,1e90,0,1e90"])
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("S1 is 5e-324 long"), "{err}");
    // The same emitter with S2 at unit distance is computed (it printed 1.0 once).
    let out = bin()
        .arg("ff")
        .arg(&scene)
        .args(["--s1", "0,0,5e-324,0", "--s2", "1,1,0,1", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f = v["form_factor"].as_f64().unwrap();
    assert!((f - 0.5 * 0.5f64.sqrt()).abs() < 1e-14, "{f}");
}

/// Regression: `cp other.pbc c.pbc` under a running query killed it with SIGBUS and no
/// message. Deterministic: `query --batch FIFO` maps the cache before it opens the
/// batch file, so once our write end of the FIFO opens, the cache is mapped; we then
/// truncate it and only then send the request that makes the query read it.
#[cfg(target_os = "linux")]
#[test]
fn a_cache_truncated_while_mapped_reports_sigbus_in_one_line() {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let d = temp_dir("sigbus");
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    let fifo = d.join("requests.fifo");
    let c_path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) }, 0);
    let mut child = bin()
        .arg("query")
        .arg(&cache)
        .arg("--batch")
        .arg(&fifo)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // A non-blocking open for writing fails (ENXIO) until the reader has opened the
    // FIFO; polling it keeps the test from hanging if the query failed before that.
    let mut writer = loop {
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(&fifo)
        {
            Ok(f) => break f,
            Err(e) if e.raw_os_error() == Some(libc::ENXIO) => {
                if let Some(status) = child.try_wait().unwrap() {
                    let out = child.wait_with_output().unwrap();
                    panic!(
                        "query ended first: {status:?} {}",
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            Err(e) => panic!("{e}"),
        }
    };
    std::fs::OpenOptions::new()
        .write(true)
        .open(&cache)
        .unwrap()
        .set_len(0)
        .unwrap();
    writer
        .write_all(format!("{} {} 0\n", S1.replace(',', " "), S2.replace(',', " ")).as_bytes())
        .unwrap();
    drop(writer);
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{:?} {err}", out.status);
    assert_eq!(
        err,
        "error: the cache file was truncated or replaced while in use (SIGBUS); bake writes \
         atomically, do not copy over a cache in use\n"
    );
}

#[test]
fn an_output_that_cannot_be_written_is_one_error_line_naming_it() {
    let d = temp_dir("unwritable");
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    // A regular file where a folder is needed: no folder can be created under it.
    let under_file = scene.join("x.out");
    let runs: Vec<Vec<&std::ffi::OsStr>> = vec![
        vec![
            "scene".as_ref(),
            "room".as_ref(),
            "-o".as_ref(),
            under_file.as_os_str(),
        ],
        vec![
            "render".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            under_file.as_os_str(),
        ],
        vec![
            "sweep".as_ref(),
            cache.as_os_str(),
            "--s1".as_ref(),
            S1.as_ref(),
            "--s2".as_ref(),
            S2.as_ref(),
            "--samples".as_ref(),
            "2".as_ref(),
            "--repeat".as_ref(),
            "1".as_ref(),
            "--out-dir".as_ref(),
            under_file.as_os_str(),
        ],
    ];
    for args in runs {
        let out = bin().args(&args).output().unwrap();
        let err = one_error_line(&out, 1);
        assert!(err.contains(scene.to_str().unwrap()), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_to_string(&scene).unwrap(), SCENE);
}

#[test]
fn matrix_and_solve_refuse_outputs_that_are_their_scene() {
    let d = temp_dir("matrix-self");
    let room = room_in(&d);
    let same = d.join(".").join("room.scene");
    for args in [
        vec!["matrix", "-o"],
        vec!["matrix", "--npy"],
        vec!["solve", "-o"],
        vec!["solve", "--svg"],
    ] {
        let out = bin()
            .arg(args[0])
            .arg(&room)
            .arg(args[1])
            .arg(&same)
            .output()
            .unwrap();
        let err = one_error_line(&out, 1);
        assert!(err.contains("is the input file"), "{args:?}: {err}");
        assert_eq!(std::fs::read_to_string(&room).unwrap(), ROOM);
    }
}

/// `matrix -o X --npy X` and `solve -o X --svg X` silently lost the
/// CSV (the second output replaced the first). Both are refused before any work.
#[test]
fn two_outputs_on_one_path_silently_lose_the_csv() {
    let d = temp_dir("two-outputs");
    let room = room_in(&d);
    let x = d.join("x.out");
    for (cmd, second) in [("matrix", "--npy"), ("solve", "--svg")] {
        let out = bin()
            .arg(cmd)
            .arg(&room)
            .arg("-o")
            .arg(&x)
            .arg(second)
            .arg(&x)
            .output()
            .unwrap();
        let err = one_error_line(&out, 1);
        assert!(err.contains("same file"), "{err}");
        assert!(!x.exists(), "{cmd} wrote {}", x.display());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A directory as `-o` failed only after the work, and one output
/// could be written while the other failed. Every output is checked first, and a
/// failing one leaves every other unwritten.
#[test]
fn outputs_checked_only_after_the_work_half_written() {
    let d = temp_dir("outputs-first");
    let room = room_in(&d);
    let dir = d.join("a-directory");
    std::fs::create_dir(&dir).unwrap();
    let npy = d.join("F.npy");
    let svg = d.join("B.svg");
    for (cmd, flag, other) in [("matrix", "--npy", &npy), ("solve", "--svg", &svg)] {
        // The good output first, the directory second, and the other way round.
        for (o, second) in [
            (other.as_path(), dir.as_path()),
            (dir.as_path(), other.as_path()),
        ] {
            let out = bin()
                .arg(cmd)
                .arg(&room)
                .arg("-o")
                .arg(o)
                .arg(flag)
                .arg(second)
                .output()
                .unwrap();
            let err = one_error_line(&out, 1);
            assert!(err.contains("directory"), "{err}");
            assert!(!other.exists(), "{cmd} wrote {}", other.display());
        }
    }
    // Nothing was computed: the summary line is never printed.
    let out = bin()
        .arg("matrix")
        .arg(&room)
        .arg("-o")
        .arg(&dir)
        .output()
        .unwrap();
    one_error_line(&out, 1);
    assert!(out.stdout.is_empty());
    // No temporary file is left next to the good output.
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// `matrix --exact --max-error` ignored --max-error, and
/// `query --max-error --criterion bound` ignored --criterion. Both are usage errors.
#[test]
fn exact_silently_ignores_max_error_and_target_ignores_criterion() {
    let d = temp_dir("ignored-flags");
    let room = room_in(&d);
    for cmd in ["matrix", "solve"] {
        let out = bin()
            .arg(cmd)
            .arg(&room)
            .args(["--exact", "--max-error", "1e-3"])
            .output()
            .unwrap();
        let err = one_error_line(&out, 2);
        assert!(err.contains("--max-error"), "{err}");
    }
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    for target in [["--max-error", "1e-3"], ["--max-rel-error", "1e-3"]] {
        let out = bin()
            .arg("query")
            .arg(&cache)
            .args(["--s1", S1, "--s2", S2])
            .args(target)
            .args(["--criterion", "bound"])
            .output()
            .unwrap();
        let err = one_error_line(&out, 2);
        assert!(err.contains("--criterion"), "{err}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// With standard output closed (`>&-`) the answer was lost and the
/// exit status was 0.
#[test]
fn closed_stdout_exits_0_and_the_output_is_lost() {
    let d = temp_dir("closed-stdout");
    let room = room_in(&d);
    let out = Command::new("sh")
        .arg("-c")
        .arg("exec \"$0\" matrix \"$1\" >&-")
        .arg(env!("CARGO_BIN_EXE_penumbra"))
        .arg(&room)
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains("standard output is closed"), "{err}");
    // A redirection to /dev/null is not a closed output.
    let out = Command::new("sh")
        .arg("-c")
        .arg("exec \"$0\" matrix \"$1\" >/dev/null")
        .arg(env!("CARGO_BIN_EXE_penumbra"))
        .arg(&room)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    std::fs::remove_dir_all(&d).unwrap();
}

/// An output whose temporary file cannot be created was reported
/// under the temporary file's name, which the user never gave.
#[test]
fn output_error_names_the_temporary_file_not_the_users_path() {
    let d = temp_dir("temp-name");
    let room = room_in(&d);
    // The target's name fits the file system's 255 bytes, its `.NAME.tmp-PID-N` does not.
    let name = "x".repeat(250);
    let out = bin()
        .arg("matrix")
        .arg(&room)
        .arg("-o")
        .arg(d.join(&name))
        .output()
        .unwrap();
    let err = one_error_line(&out, 1);
    assert!(err.contains(&format!("/{name}: ")), "{err}");
    assert!(!err.contains(".tmp-"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Regression: SIGHUP (a closed terminal) during a bake left its temporary file, as
/// large as the cache; it is handled like SIGTERM (exit 128 + 1): the temporary file
/// is removed and the target never appears.
#[test]
fn sighup_during_bake_leaves_a_temporary_file() {
    let d = temp_dir("sighup");
    let out = bin()
        .current_dir(&d)
        .args(["scene", "cloud", "--n", "200000", "-o", "cloud.txt"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let target = d.join("out").join("c.pbc");
    let temps = || -> Vec<String> {
        std::fs::read_dir(d.join("out"))
            .map(|r| {
                r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                    .filter(|n| n.contains(".tmp-"))
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut child = bin()
        .current_dir(&d)
        .args(["bake", "cloud.txt", "-o"])
        .arg(&target)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Poll with a generous bound (no timing is asserted) for the cache's temporary
    // file: the bake's own, after the output check's one is gone.
    let mut seen = false;
    for _ in 0..60_000 {
        if !temps().is_empty() && child.try_wait().unwrap().is_none() {
            seen = true;
            std::thread::sleep(std::time::Duration::from_millis(50));
            if !temps().is_empty() {
                break;
            }
        }
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(seen, "the bake ended before its temporary file was seen");
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGHUP) },
        0
    );
    let result = child.wait_with_output().unwrap();
    assert_eq!(
        result.status.code(),
        Some(129),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    assert!(temps().is_empty(), "{:?}", temps());
    assert!(!target.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// A batch was all or nothing. `--json-lines` streams one object per
/// answer with its request's line, in input order; the default output is unchanged.
#[test]
fn long_batch_is_all_or_nothing_and_silent() {
    let d = temp_dir("json-lines");
    let scene = scene_in(&d);
    let cache = d.join("c.pbc");
    bake(&scene, &cache, &[]);
    let batch = d.join("b.txt");
    let mut text = String::from("# requests\n");
    for i in 0..600 {
        text.push_str(&format!(
            "0 0 1 0 1 2 0 2 {}\n",
            if i % 2 == 0 { "0" } else { "max-error=1e-3" }
        ));
    }
    std::fs::write(&batch, &text).unwrap();
    let run = |extra: &[&str]| {
        let out = bin()
            .arg("query")
            .arg(&cache)
            .arg("--batch")
            .arg(&batch)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let streamed = run(&["--json-lines"]);
    let all = run(&["--json"]);
    let lines: Vec<&str> = streamed.lines().collect();
    assert_eq!(lines.len(), 600);
    for ((k, l), whole) in lines.iter().enumerate().zip(all.lines()) {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(v["line"], serde_json::json!(k + 2));
        let w: serde_json::Value = serde_json::from_str(whole).unwrap();
        assert_eq!(v["form_factor"], w["form_factor"]);
    }
    // --json-lines needs a batch.
    let out = bin()
        .arg("query")
        .arg(&cache)
        .args(["--s1", S1, "--s2", S2, "--json-lines"])
        .output()
        .unwrap();
    one_error_line(&out, 1);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Regression: `--mtx nosuch/` (a folder's path, no such folder) wrote the whole output
/// and then failed at the rename with the system's "Not a directory". A path that can
/// only name a folder is refused before any work, naming the folder and a file in it.
#[test]
fn output_path_ending_in_a_slash_says_not_a_directory() {
    let d = temp_dir("folder-path");
    let room = room_in(&d);
    for (args, path) in [
        (&["matrix", "--mtx"][..], "nosuch/"),
        (&["solve", "-o"][..], "nosuch/"),
        (&["bake", "-o"][..], "nosuch/."),
    ] {
        let out = bin()
            .current_dir(&d)
            .arg(args[0])
            .arg(&room)
            .args(&args[1..])
            .arg(path)
            .output()
            .unwrap();
        let err = one_error_line(&out, 1);
        assert!(!err.contains("Not a directory"), "{args:?}: {err}");
        assert!(
            err.starts_with(&format!("error: {path}: names a folder (it ends in '")),
            "{args:?}: {err}"
        );
        assert!(err.contains(&format!("such as {path}")), "{err}");
        assert!(!d.join("nosuch").exists(), "{args:?}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// Regression: a summary line printed the emitted power 1e308 as its 309 decimal
/// digits. Summary numbers are the shortest round-trip text, in scientific notation
/// when that is shorter (`1e308`).
#[test]
fn summary_lines_print_309_digit_decimals_for_1e308() {
    let d = temp_dir("huge-summary");
    let scene = d.join("huge.scene");
    std::fs::write(
        &scene,
        "#penumbra-scene 2\n0 0 1 0 name=a emission=1e308\n1 0 1 1 name=b\n\
         1 1 0 1 name=c\n0 1 0 0 name=d\n",
    )
    .unwrap();
    for extra in [&[][..], &["--hierarchical"]] {
        let out = bin().arg("solve").arg(&scene).args(extra).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{extra:?}: {err}");
        let summary = err.lines().last().unwrap_or_default();
        assert!(summary.contains("emitted 1e308"), "{extra:?}: {summary}");
        assert!(!summary.contains("0000000000"), "{extra:?}: {summary}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}
