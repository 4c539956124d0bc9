//! Every bundled scene goes through bake → verify → info → query, and two bakes of the
//! same scene give the same bytes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&std::ffi::OsStr]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `--s1 X --s2 Y` from the scene's header.
fn request(scene: &Path) -> (String, String) {
    let text = std::fs::read_to_string(scene).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with('#') && l.contains("--s1 "))
        .expect("header names S1 and S2");
    let w: Vec<&str> = line.split_whitespace().collect();
    let at = |k: &str| w[w.iter().position(|x| *x == k).unwrap() + 1].to_string();
    (at("--s1"), at("--s2"))
}

fn form_factor(out: &Output) -> f64 {
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v["form_factor"].as_f64().unwrap()
}

#[test]
fn bundled_scenes_bake_verify_info_and_query() {
    let dir = std::env::temp_dir().join(format!("penumbra-scenes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut scenes: Vec<PathBuf> =
        std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "scene"))
            .collect();
    scenes.sort();
    assert!(scenes.len() >= 3, "{scenes:?}");
    for scene in &scenes {
        let stem = scene.file_stem().unwrap().to_string_lossy().to_string();
        let (a, b) = (
            dir.join(format!("{stem}-a.pbc")),
            dir.join(format!("{stem}-b.pbc")),
        );
        run(&[
            "bake".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            a.as_os_str(),
        ]);
        run(&[
            "bake".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            b.as_os_str(),
        ]);
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{stem}: two bakes differ"
        );
        run(&["verify".as_ref(), a.as_os_str()]);
        let info = run(&["info".as_ref(), a.as_os_str(), "--json".as_ref()]);
        let _: serde_json::Value =
            serde_json::from_slice(&info.stdout).expect("info --json is JSON");
        let (s1, s2) = request(scene);
        let q = |cmd: &str, file: &Path, extra: &[&str]| {
            let mut args: Vec<&std::ffi::OsStr> = vec![cmd.as_ref(), file.as_os_str()];
            for x in ["--s1", s1.as_str(), "--s2", s2.as_str(), "--json"] {
                args.push(x.as_ref());
            }
            for x in extra {
                args.push(x.as_ref());
            }
            form_factor(&run(&args))
        };
        let exact = q("ff", scene, &[]);
        let cached = q("query", &a, &[]);
        assert!(exact > 0.0, "{stem}: S1 sees nothing of S2");
        assert!(
            (exact - cached).abs() < 1e-9,
            "{stem}: ff {exact} vs query at eps 0 {cached}"
        );
        let approx = q("query", &a, &["--eps", "0.01"]);
        assert!((0.0..=1.0).contains(&approx));
    }
}
