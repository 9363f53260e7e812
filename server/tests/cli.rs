//! Tests of the `grasplab` command line (they also make cargo build the binary the api-tests run).

use std::process::Command;

fn grasplab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_grasplab"))
}

#[test]
fn help_lists_the_serve_command() {
    let out = grasplab().arg("--help").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("serve"));
}

#[test]
fn serve_refuses_a_malformed_address() {
    let out = grasplab()
        .args(["serve", "--addr", "not-an-address"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--addr"));
}
