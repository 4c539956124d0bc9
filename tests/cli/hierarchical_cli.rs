//! `penumbra solve --hierarchical` from the command line: the outputs of `solve` plus
//! the solve's own figures, and its refusals as one located `error:` line.

use crate::support::cli;

use std::path::PathBuf;

fn temp_dir(test: &str) -> PathBuf {
    cli::temp_dir("penumbra-hier", test)
}

use cli::penumbra;

fn building(dir: &std::path::Path) -> String {
    let path = dir.join("b.scene");
    let p = path.to_str().unwrap().to_string();
    let out = penumbra(&[
        "scene", "building", "--rooms", "1,2", "--piece", "0.4", "-o", &p,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    p
}

#[test]
fn hierarchical_json_csv_and_svg() {
    let dir = temp_dir("outputs");
    let scene = building(&dir);
    let text = std::fs::read_to_string(&scene).unwrap();
    let surfaces = text
        .lines()
        .filter(|l| l.contains("reflectance=") || l.contains("emission="))
        .count();
    let out = penumbra(&["solve", &scene, "--hierarchical", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["radiosity"].as_array().unwrap().len(), surfaces);
    assert_eq!(v["irradiance"].as_array().unwrap().len(), surfaces);
    assert!(v["links"].as_u64().unwrap() > 0);
    assert_eq!(v["elements"].as_u64().unwrap() as usize, surfaces);
    assert!(v["error_estimate"].as_f64().unwrap() <= 0.01);
    assert!(v["memory_bytes"].as_u64().unwrap() > 0);
    let b = &v["balance"];
    assert!(b["imbalance"].as_f64().unwrap().abs() < 0.02, "{b}");
    // The CSV has the dense solve's columns, and the summary goes to stderr.
    let csv = dir.join("b.csv");
    let svg = dir.join("b.svg");
    let out = penumbra(&[
        "solve",
        &scene,
        "--hierarchical",
        "--max-error",
        "0.05",
        "-o",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("links") && stdout.contains("estimated error"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(csv).unwrap();
    assert!(csv.starts_with("surface,length,emission,reflectance,radiosity,irradiance\n"));
    assert_eq!(csv.lines().count(), surfaces + 1);
    assert!(std::fs::read_to_string(svg).unwrap().contains("<svg"));
}

fn refused(args: &[&str], wanted: &str) {
    let out = penumbra(args);
    assert_eq!(out.status.code(), Some(1), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(wanted), "{args:?}: {err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn hierarchical_refusals_are_located() {
    let dir = temp_dir("refusals");
    let scene = building(&dir);
    refused(
        &["solve", &scene, "--hierarchical", "--memory-cap", "1000"],
        "over the memory cap",
    );
    assert!(std::fs::read_to_string(&scene).is_ok());
    refused(
        &["solve", &scene, "--hierarchical", "--max-error", "0"],
        "max error 0",
    );
    let dark = dir.join("dark.scene");
    std::fs::write(
        &dark,
        "#penumbra-scene 2\n0 0 1 0 reflectance=0.5\n1 1 0 1 reflectance=0.5\n",
    )
    .unwrap();
    let d = dark.to_str().unwrap();
    refused(
        &["solve", d, "--hierarchical"],
        &format!("{d}: no surface emits"),
    );
    let hot = dir.join("hot.scene");
    std::fs::write(
        &hot,
        "#penumbra-scene 2\n0 0 1 0 emission=1.7e308 reflectance=0.9\n1 0.01 0 0.01 reflectance=0.99\n",
    )
    .unwrap();
    refused(
        &["solve", hot.to_str().unwrap(), "--hierarchical"],
        "overflows",
    );
    // The dense solve refuses a matrix beyond the cap before allocating it.
    refused(
        &["solve", &scene, "--memory-cap", "1000"],
        "over the memory cap of 1000 bytes; use --hierarchical",
    );
}

#[test]
fn tol_below_rounding_was_run_before_it_was_refused() {
    // `--tol 1e-300` ran the whole solve, then refused its balance: it is now refused
    // first, by both solves, with the reason, and no output is written.
    let dir = temp_dir("tol_rounding");
    let scene = building(&dir);
    let out = dir.join("out.csv");
    for hierarchical in [false, true] {
        let mut args = vec![
            "solve",
            &scene,
            "--tol",
            "1e-300",
            "-o",
            out.to_str().unwrap(),
        ];
        if hierarchical {
            args.push("--hierarchical");
        }
        refused(&args, "tolerance 1e-300 is below the rounding of f64");
        assert!(!out.exists());
    }
}
