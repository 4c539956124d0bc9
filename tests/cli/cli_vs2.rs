//! View2D files straight into the commands that read scenes: `matrix FILE.vs2` gives
//! the same matrix as `matrix` on the scene `import` writes from it.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
}

#[test]
fn matrix_reads_vs2_files_directly() {
    let dir = std::env::temp_dir().join(format!("penumbra-cli-vs2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["box", "room", "plate"] {
        let vs2 = format!("{}/scenes/vs2/{name}.vs2", env!("CARGO_MANIFEST_DIR"));
        let scene = dir.join(format!("{name}.scene"));
        let out = bin()
            .arg("import")
            .arg(&vs2)
            .arg("-o")
            .arg(&scene)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let direct = bin()
            .args(["matrix", &vs2, "--exact", "--json"])
            .output()
            .unwrap();
        assert!(
            direct.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&direct.stderr)
        );
        let via = bin()
            .arg("matrix")
            .arg(&scene)
            .args(["--exact", "--json"])
            .output()
            .unwrap();
        assert!(via.status.success());
        let (a, b): (serde_json::Value, serde_json::Value) = (
            serde_json::from_slice(&direct.stdout).unwrap(),
            serde_json::from_slice(&via.stdout).unwrap(),
        );
        assert_eq!(a["names"], b["names"], "{name}");
        assert_eq!(a["F"], b["F"], "{name}");
    }
}
