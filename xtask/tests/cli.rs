//! `xtask` as CI runs it: its commands are there, and a bad one is a usage error. (This test also
//! makes `cargo test --workspace` build `target/debug/xtask` with the tests' features, which
//! `.ci/run` then runs without a second, feature-flipping build.)

use std::process::Command;

#[test]
fn xtask_lists_its_commands_and_rejects_an_unknown_one() {
    let exe = env!("CARGO_BIN_EXE_xtask");
    let help = Command::new(exe).arg("--help").output().unwrap();
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    for command in ["test", "fixtures", "bench", "fuzz", "reference"] {
        assert!(text.lines().any(|l| l.trim_start().starts_with(command)), "{command} missing from:\n{text}");
    }
    let bad = Command::new(exe).arg("no-such-task").output().unwrap();
    assert_eq!(bad.status.code(), Some(2), "{}", String::from_utf8_lossy(&bad.stderr));
}
