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

#[test]
fn grasp_runs_one_simulated_trial_and_writes_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("trial.rrd");
    let out = grasplab()
        .args([
            "grasp",
            "--scene",
            "wooden-box",
            "--grasp=0,-0.025,0.14,0,0,0",
            "--rrd",
        ])
        .arg(&rrd)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in [
        "reward",
        "lift",
        "fingers",
        "tracking",
        "reverse check",
        "timing",
    ] {
        assert!(stdout.contains(line), "no {line:?} in\n{stdout}");
    }
    let size = std::fs::metadata(&rrd).unwrap().len();
    assert!(size > 10_000, "the recording has {size} bytes");
}

#[test]
fn grasp_refuses_a_grasp_with_five_numbers_or_outside_the_space() {
    let out = grasplab()
        .args(["grasp", "--scene", "wooden-box", "--grasp=0,0,0.1,0,0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("a grasp has 6"));
    let out = grasplab()
        .args(["grasp", "--scene", "wooden-box", "--grasp=0,0,0.5,0,0,0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("outside the scene's grasp space"));
}
