//! `penumbra query` end to end: the binary on a baked scene.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("penumbra-cli-query-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small scene with S1, S2 and a row of occluders between them, baked.
fn setup(name: &str) -> (PathBuf, PathBuf) {
    let d = tmp(name);
    let scene = d.join("s.scene");
    let mut text = String::from("# test scene\n0 0 1 0\n1 2 0 2\n");
    for i in 0..40 {
        let x = -0.2 + i as f64 * 0.035;
        text.push_str(&format!(
            "{x} {} {} {}\n",
            1.0 + 0.3 * ((i * 7) % 5) as f64 / 5.0,
            x + 0.02,
            1.05
        ));
    }
    std::fs::write(&scene, text).unwrap();
    let cache = d.join("s.pbc");
    let out = bin()
        .args(["bake"])
        .arg(&scene)
        .arg("-o")
        .arg(&cache)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (scene, cache)
}

fn json_field(stdout: &[u8], field: &str) -> f64 {
    let v: serde_json::Value = serde_json::from_slice(stdout).expect("json");
    v[field]
        .as_f64()
        .unwrap_or_else(|| panic!("no {field} in {v}"))
}

#[test]
fn query_at_eps_zero_and_exact_match_ff() {
    let (scene, cache) = setup("match");
    let q = ["--s1", "0,0,1,0", "--s2", "1,2,0,2", "--json"];
    let ff = bin().arg("ff").arg(&scene).args(q).output().unwrap();
    assert!(ff.status.success());
    let f = json_field(&ff.stdout, "form_factor");
    let e0 = bin().arg("query").arg(&cache).args(q).output().unwrap();
    assert!(
        e0.status.success(),
        "{}",
        String::from_utf8_lossy(&e0.stderr)
    );
    assert!((json_field(&e0.stdout, "form_factor") - f).abs() < 1e-9);
    for key in ["error_estimate", "clusters_visited", "eps", "time_s"] {
        json_field(&e0.stdout, key);
    }
    let ex = bin()
        .arg("query")
        .arg(&cache)
        .args(q)
        .arg("--exact")
        .output()
        .unwrap();
    assert!((json_field(&ex.stdout, "form_factor") - f).abs() < 1e-9);
    let approx = bin()
        .arg("query")
        .arg(&cache)
        .args(q)
        .args(["--eps", "0.05", "--criterion", "bound"])
        .output()
        .unwrap();
    assert!(approx.status.success());
    assert_eq!(json_field(&approx.stdout, "eps"), 0.05);
}

#[test]
fn batch_answers_in_order_and_refuses_a_bad_line() {
    let (_, cache) = setup("batch");
    let d = tmp("batch");
    let good = d.join("good.txt");
    std::fs::write(
        &good,
        "0 0 1 0 1 2 0 2 0\n# comment\n0 0 1 0 1 2 0 2 0.5\n0 0 0.5 0 1 2 0 2 0\n",
    )
    .unwrap();
    let out = bin()
        .arg("query")
        .arg(&cache)
        .arg("--batch")
        .arg(&good)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(json_field(lines[1].as_bytes(), "eps"), 0.5);
    let bad = d.join("bad.txt");
    std::fs::write(&bad, "0 0 1 0 1 2 0 2 0\n0 0 1 0 1 2 0 2 oops\n").unwrap();
    let out = bin()
        .arg("query")
        .arg(&cache)
        .arg("--batch")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(out.stdout.is_empty(), "a refused batch prints no answers");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("bad.txt:2:17"),
        "{err}"
    );
}

#[test]
fn bad_inputs_give_one_error_line() {
    let (scene, cache) = setup("bad");
    let cases: Vec<Vec<std::ffi::OsString>> = vec![
        vec![
            "query".into(),
            cache.clone().into(),
            "--s1".into(),
            "0,0,1,0".into(),
            "--s2".into(),
            "1,2,0,2".into(),
            "--eps".into(),
            "-1".into(),
        ],
        vec![
            "query".into(),
            cache.clone().into(),
            "--s1".into(),
            "0,0,1,0".into(),
            "--s2".into(),
            "1,2,0,2".into(),
            "--eps".into(),
            "inf".into(),
        ],
        vec![
            "query".into(),
            "/nonexistent/x.pbc".into(),
            "--s1".into(),
            "0,0,1,0".into(),
            "--s2".into(),
            "1,2,0,2".into(),
        ],
        vec![
            "query".into(),
            scene.clone().into(),
            "--s1".into(),
            "0,0,1,0".into(),
            "--s2".into(),
            "1,2,0,2".into(),
        ],
        vec![
            "query".into(),
            cache.clone().into(),
            "--batch".into(),
            "/nonexistent/batch.txt".into(),
        ],
    ];
    for args in cases {
        let out = bin().args(&args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
    }
}

/// `query --eps -0.0` echoed `eps -0.0` (and a batch line `-0` wrote `"eps":-0.0`): ε
/// = -0 is ε = 0, and the answer now says 0, in text, JSON and JSON lines.
#[test]
fn eps_minus_zero_is_echoed_as_zero_not_minus_zero() {
    let (_, cache) = setup("eps-minus-zero");
    let q = ["--s1", "0,0,1,0", "--s2", "1,2,0,2", "--eps", "-0.0"];
    let text = bin().arg("query").arg(&cache).args(q).output().unwrap();
    assert!(
        text.status.success(),
        "{}",
        String::from_utf8_lossy(&text.stderr)
    );
    let line = String::from_utf8_lossy(&text.stdout);
    assert!(line.contains(" eps 0.0 "), "{line}");
    assert!(!line.contains("-0"), "{line}");
    let json = bin()
        .arg("query")
        .arg(&cache)
        .args(q)
        .arg("--json")
        .output()
        .unwrap();
    assert!(json.status.success());
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let eps = v["eps"].as_f64().unwrap();
    assert!(eps == 0.0 && eps.is_sign_positive(), "{v}");
    let batch = tmp("eps-minus-zero").join("b.batch");
    std::fs::write(&batch, "0 0 1 0 1 2 0 2 -0\n").unwrap();
    let lines = bin()
        .arg("query")
        .arg(&cache)
        .arg("--batch")
        .arg(&batch)
        .arg("--json-lines")
        .output()
        .unwrap();
    assert!(
        lines.status.success(),
        "{}",
        String::from_utf8_lossy(&lines.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&lines.stdout).unwrap();
    let eps = v["eps"].as_f64().unwrap();
    assert!(eps == 0.0 && eps.is_sign_positive(), "{v}");
    assert!(!String::from_utf8_lossy(&lines.stdout).contains("-0.0"));
}

/// `query --batch --json-lines --json` was accepted with `--json` ignored: the two
/// are refused together, by a message that names both.
#[test]
fn json_lines_with_json_is_refused_not_ignored() {
    let (_, cache) = setup("json-lines-json");
    let batch = tmp("json-lines-json").join("b.batch");
    std::fs::write(&batch, "0 0 1 0 1 2 0 2 0\n").unwrap();
    let out = bin()
        .arg("query")
        .arg(&cache)
        .arg("--batch")
        .arg(&batch)
        .args(["--json-lines", "--json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(out.stdout.is_empty(), "nothing answered");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains("--json-lines") && err.contains("--json") && err.contains("cannot be used"),
        "{err}"
    );
}

/// A batch line asking `max-error=` answered by the exact path (`--exact`) said
/// `"target": null`: every answer of a batch says the target its request met, in JSON
/// lines and in JSON, from the tables or exact.
#[test]
fn batch_json_line_with_max_error_says_its_target_not_null() {
    let (_, cache) = setup("batch-target");
    let batch = tmp("batch-target").join("b.batch");
    std::fs::write(
        &batch,
        "0 0 1 0 1 2 0 2 max-error=1e-3\n0 0 1 0 1 2 0 2 max-rel-error=0.01\n",
    )
    .unwrap();
    for extra in [
        &["--json-lines"][..],
        &["--json-lines", "--exact"],
        &["--json", "--exact"],
    ] {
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
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(v.len(), 2, "{text}");
        assert_eq!(
            v[0]["target"],
            serde_json::json!(["max_error", 1e-3]),
            "{extra:?}: {text}"
        );
        assert_eq!(
            v[1]["target"],
            serde_json::json!(["max_rel_error", 0.01]),
            "{extra:?}: {text}"
        );
        assert_eq!(v[0]["stopped_by"], "exact", "{extra:?}: {text}");
    }
}
