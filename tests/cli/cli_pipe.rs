//! Regression: `penumbra ff ... | head -0` panicked in println! once the pipe closed.

use std::process::{Command, Stdio};

#[test]
fn a_closed_stdout_pipe_ends_quietly_without_a_panic() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/validation.scene");
    let mut child = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(["ff", scene, "--s1", "0,0.5,0,-0.5", "--s2", "3,-0.5,3,0.5"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end at once: the form factor takes about a second, so the first
    // println! meets a closed pipe.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}
