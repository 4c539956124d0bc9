//! `penumbra heat`: its help states the units and σ, a View2D file runs end to end with
//! conditions from the command line, every output format is written, and every bad
//! input gives one located `error:` line and a non-zero exit.

use crate::support::cli;
use std::path::{Path, PathBuf};
use std::process::Output;

fn temp_dir(test: &str) -> PathBuf {
    cli::temp_dir("penumbra-heat-cli", test)
}

fn run(args: &[&str]) -> Output {
    cli::penumbra(args)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Exit status `code`, one stderr line starting with `error: `, no panic; that line.
fn one_error(out: &Output, code: i32) -> String {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "stderr {err:?}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line: {err:?}");
    assert!(lines[0].starts_with("error: "), "{err:?}");
    lines[0].to_string()
}

fn vs2(name: &str) -> String {
    format!("{}/scenes/vs2/{name}", env!("CARGO_MANIFEST_DIR"))
}

const FURNACE: &str = "#penumbra-scene 2\nsurroundings=300\n\
0 0 4 0 name=floor emissivity=0.85 T=1400\n4 0 4 2 name=right emissivity=0.6 q=0\n\
4 2 0 2 name=roof emissivity=0.7 T=500\n0 2 0 1.2 name=left emissivity=0.6 q=0\n";

fn furnace_in(dir: &Path) -> PathBuf {
    let p = dir.join("furnace.scene");
    std::fs::write(&p, FURNACE).unwrap();
    p
}

#[test]
fn help_states_the_units_sigma_and_the_surroundings() {
    let out = run(&["heat", "--help"]);
    assert!(out.status.success());
    let help = stdout(&out);
    for needle in [
        "5.670374419e-8",
        "kelvin",
        "W/m²",
        "per unit depth",
        "0 K",
        "q = J − G",
        "re-radiating",
        "1e-70 to 1e70 K",
    ] {
        assert!(help.contains(needle), "--help lacks {needle:?}");
    }
}

#[test]
fn a_view2d_file_runs_with_conditions_from_the_command_line() {
    let out = run(&[
        "heat",
        &vs2("test1.vs2"),
        "-T",
        "surface-1=1000",
        "-T",
        "surface-3=300",
        "--rest",
        "q=0",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let csv = stdout(&out);
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "surface,length,emissivity,given,temperature,flux,radiosity,irradiation,temperature_error,flux_error"
    );
    assert_eq!(rows.len(), 5);
    let cells = |r: &str| -> Vec<String> { r.split(',').map(str::to_string).collect() };
    let one = cells(rows[1]);
    assert_eq!(
        (one[0].as_str(), one[2].as_str(), one[3].as_str()),
        ("surface-1", "0.9", "T")
    );
    let q1: f64 = one[5].parse().unwrap();
    let three = cells(rows[3]);
    let q3: f64 = three[5].parse().unwrap();
    // Equal lengths (2 and 2), adiabatic sides: what one loses the other gains.
    assert!((q1 + q3).abs() < 1e-9 * q1, "{q1} {q3}");
    let two = cells(rows[2]);
    assert_eq!(two[3], "q");
    let t2: f64 = two[4].parse().unwrap();
    assert!(t2 > 300.0 && t2 < 1000.0);
    let err = stderr(&out);
    assert!(err.contains("closed enclosure: no surroundings"), "{err}");
}

#[test]
fn every_output_is_written_and_the_summary_names_the_default_surroundings() {
    let dir = temp_dir("outputs");
    let scene = furnace_in(&dir);
    let (csv, npy, svg) = (dir.join("f.csv"), dir.join("f.npy"), dir.join("f.svg"));
    let out = run(&[
        "heat",
        scene.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
        "--npy",
        npy.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary = stdout(&out);
    assert!(summary.contains("surroundings at 300 K:"), "{summary}");
    assert!(summary.contains("energy imbalance"), "{summary}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 5);
    let npy = std::fs::read(&npy).unwrap();
    assert_eq!(&npy[..8], b"\x93NUMPY\x01\x00");
    let header_len = u16::from_le_bytes([npy[8], npy[9]]) as usize;
    let header = std::str::from_utf8(&npy[10..10 + header_len]).unwrap();
    assert!(
        header.contains("('temperature', '<f8')") && header.contains("'shape': (4,)"),
        "{header}"
    );
    assert_eq!((10 + header_len) % 64, 0);
    assert_eq!(npy.len(), 10 + header_len + 4 * 10 * 8);
    // The floor's temperature is the fourth field of the first record.
    let at = 10 + header_len + 3 * 8;
    let t = f64::from_le_bytes(npy[at..at + 8].try_into().unwrap());
    assert_eq!(t, 1400.0);
    let svg = std::fs::read_to_string(&svg).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("T = 5.000000e2 K")
            && svg.contains("T = 1.400000e3 K"),
        "{svg}"
    );
    // Coloured by flux on request.
    let svg2 = dir.join("q.svg");
    let out = run(&[
        "heat",
        scene.to_str().unwrap(),
        "--colour",
        "flux",
        "--svg",
        svg2.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(std::fs::read_to_string(&svg2).unwrap().contains("W/m²"));
    // Without surroundings= the summary says the 0 K is a default.
    let open = run(&["heat", &vs2("test2.vs2"), "--rest", "T=400"]);
    assert!(out.status.success());
    assert!(
        stderr(&open).contains("surroundings at 0 K (the default)"),
        "{}",
        stderr(&open)
    );
}

#[test]
fn json_reports_every_array_the_balance_and_the_notes() {
    let out = run(&[
        "heat",
        &vs2("box.vs2"),
        "-T",
        "floor=1000",
        "--rest",
        "q=0",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    for key in [
        "names",
        "temperature",
        "flux",
        "radiosity",
        "irradiation",
        "temperature_error",
        "flux_error",
        "net",
        "to_surroundings",
        "imbalance",
        "notes",
    ] {
        assert!(v.get(key).is_some(), "no {key}");
    }
    assert_eq!(v["sigma"], 5.670374419e-8);
    assert_eq!(v["surroundings"], 0.0);
    assert_eq!(v["given"][0], "T");
    // The box's occluder absorbs: said in the notes and on stderr.
    assert!(v["notes"][0].as_str().unwrap().contains("occluder"));
    assert!(stderr(&out).contains("note: "), "{}", stderr(&out));
    let net = v["net"].as_f64().unwrap();
    let env = v["to_surroundings"].as_f64().unwrap();
    assert!((net - env).abs() < 1e-10 * net.abs());
}

#[test]
fn bad_inputs_give_one_error_line() {
    let dir = temp_dir("errors");
    let furnace = furnace_in(&dir);
    let furnace = furnace.to_str().unwrap();
    let bad_t = dir.join("bad.scene");
    std::fs::write(
        &bad_t,
        "#penumbra-scene 2\n0 0 1 0 name=a T=-5\n1 1 0 1 name=b T=1\n",
    )
    .unwrap();
    let both = dir.join("both.scene");
    std::fs::write(&both, "#penumbra-scene 2\n0 0 1 0 name=a T=5 q=1\n").unwrap();
    let missing = dir.join("missing.scene");
    std::fs::write(
        &missing,
        "#penumbra-scene 2\n0 0 1 0 name=a T=5\n1 1 0 1 name=b\n",
    )
    .unwrap();
    let closed = dir.join("closed.scene");
    std::fs::write(
        &closed,
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=a q=1\n1 0 1 1 name=b q=0\n\
         1 1 0 1 name=c q=0\n0 1 0 0 name=d q=-1\n",
    )
    .unwrap();
    let t1 = vs2("test1.vs2");
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        (
            vec![bad_t.to_str().unwrap()],
            1,
            "bad.scene:2:16: field 6 (T): -5 is outside [0, 1e70]",
        ),
        (
            vec![both.to_str().unwrap()],
            1,
            "both.scene:2:20: field 7: 'q' and 'T' on one surface",
        ),
        (
            vec![missing.to_str().unwrap()],
            1,
            "missing.scene:3:9: surface 'b' has neither T= nor q=",
        ),
        (
            vec![closed.to_str().unwrap()],
            1,
            "no surface has a temperature in a closed enclosure",
        ),
        (
            vec![&t1],
            1,
            "surface 1 (surface-1) has no thermal condition",
        ),
        (
            vec![&t1, "-T", "nope=300", "--rest", "q=0"],
            1,
            "no surface named 'nope'",
        ),
        (
            vec![&t1, "-T", "surface-1=-5", "--rest", "q=0"],
            1,
            "T=-5.0 is outside [0, 1e70]",
        ),
        (
            vec![
                &t1,
                "-T",
                "surface-1=300",
                "-q",
                "surface-1=0",
                "--rest",
                "q=0",
            ],
            1,
            "given a condition twice",
        ),
        (
            vec![furnace, "--surroundings", "-1"],
            1,
            "surroundings temperature -1.0 K is outside",
        ),
        (
            vec![furnace, "-q", "floor=-1e9"],
            1,
            "no temperature gives q=-1000000000.0",
        ),
        (
            vec![furnace, "-T", "floor=abc"],
            2,
            "\"abc\" is not a finite number",
        ),
        (
            vec![furnace, "-T", "floor=nan"],
            2,
            "is not a finite number",
        ),
        (vec![furnace, "-T", "floor"], 2, "expected NAME=VALUE"),
        (vec![furnace, "--rest", "x=1"], 2, "expected T=K or q=Q"),
        (
            vec![furnace, "--exact", "--max-error", "1e-3"],
            2,
            "cannot be used with",
        ),
        (vec![furnace, "--sampled", "--max-error", "-1"], 1, "max"),
        (
            vec![furnace, "--memory-cap", "10"],
            1,
            "over the memory cap of 10 bytes",
        ),
    ];
    for (args, code, want) in cases {
        let mut all = vec!["heat"];
        all.extend(&args);
        let line = one_error(&run(&all), code);
        assert!(line.contains(want), "{args:?}: {line}");
        if code == 1 && !line.contains(".scene:") {
            // Errors of the solve name the file too.
            assert!(
                line.contains(".scene: ") || line.contains(".vs2: "),
                "{args:?}: {line}"
            );
        }
    }
}

#[test]
fn the_readme_thermal_example_prints_what_the_readme_shows() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let cmd =
        "$ penumbra heat scenes/vs2/test1.vs2 -T surface-1=1000 -T surface-3=300 --rest q=0\n";
    let at = readme.find(cmd).expect("the README's thermal example") + cmd.len();
    let shown: Vec<&str> = readme[at..].lines().take(5).collect();
    let out = run(&[
        "heat",
        &vs2("test1.vs2"),
        "-T",
        "surface-1=1000",
        "-T",
        "surface-3=300",
        "--rest",
        "q=0",
    ]);
    assert!(out.status.success());
    let printed = stdout(&out);
    let printed: Vec<&str> = printed.lines().collect();
    assert_eq!(shown, printed);
    let summary = readme[at..].lines().nth(5).unwrap();
    let first = summary.trim_end_matches("...");
    assert!(
        stderr(&out).starts_with(first),
        "{summary} vs {}",
        stderr(&out)
    );
}
