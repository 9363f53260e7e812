//! Access control against the real binary (issue 14, "Access"): bound beyond loopback the server
//! generates a token (or reads `--token-file`) and refuses changes without it; reads stay open.

use api_tests::Server;
use serde_json::json;

const LEARNER: &str = r#"{"bounds": [[0, 1]]}"#;

#[test]
fn bound_beyond_loopback_the_server_refuses_changes_without_its_printed_token() {
    let data = tempfile::tempdir().unwrap();
    let s = Server::start_with(data.path(), "0.0.0.0:0", &[]);
    let token = s
        .printed_token
        .clone()
        .expect("a generated token is printed");
    assert_eq!(token.len(), 64, "{token}");

    let (status, v) = s.raw("POST", "/api/learners", Some(LEARNER.as_bytes()));
    assert_eq!(status, 401, "{v}");
    assert_eq!(v["error"], "unauthorized", "{v}");
    let (status, v) = s.raw_as(
        Some("not-the-token"),
        "POST",
        "/api/learners",
        Some(LEARNER.as_bytes()),
    );
    assert_eq!((status, v["error"].as_str()), (401, Some("invalid_token")));
    let (status, v) = s.raw("POST", "/api/runs/stop", None);
    assert_eq!(status, 401, "even the emergency stop needs the token: {v}");
    let (_, list) = s.get("/api/learners");
    assert_eq!(list, json!([]), "nothing was created");

    let (status, v) = s.raw_as(
        Some(&token),
        "POST",
        "/api/learners",
        Some(LEARNER.as_bytes()),
    );
    assert_eq!(status, 201, "{v}");
    let (status, health) = s.get("/api/health");
    assert_eq!(status, 200);
    assert_eq!(health["token_required"], true, "{health}");
    assert_eq!(health["learners"], 1, "{health}");
    let (status, _) = s.get_bytes("/");
    assert_eq!(status, 200, "the dashboard's page stays open");
}

#[test]
fn a_token_file_sets_the_token_and_a_weak_one_stops_the_start() {
    let data = tempfile::tempdir().unwrap();
    let file = data.path().join("token");
    std::fs::write(&file, "lab-secret-0123456789\n").unwrap();
    let path = file.to_str().unwrap();
    let s = Server::start_with(data.path(), "127.0.0.1:0", &["--token-file", path]);
    assert_eq!(s.printed_token, None, "a token from a file is not printed");
    let (status, _) = s.raw("POST", "/api/learners", Some(LEARNER.as_bytes()));
    assert_eq!(status, 401);
    let (status, v) = s.raw_as(
        Some("lab-secret-0123456789"),
        "POST",
        "/api/learners",
        Some(LEARNER.as_bytes()),
    );
    assert_eq!(status, 201, "{v}");
    drop(s);

    std::fs::write(&file, "short").unwrap();
    let out = std::process::Command::new(api_tests::binary())
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--token-file",
            path,
            "--data-dir",
        ])
        .arg(data.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("at least 16"), "{err}");
}

#[test]
fn an_open_loopback_server_says_so() {
    let s = Server::start_temp();
    let (_, health) = s.get("/api/health");
    assert_eq!(health["token_required"], false, "{health}");
}
