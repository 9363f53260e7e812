//! Black-box tests of the demonstration and motion-planning routes against the real binary.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// A `grasplab serve` process on a free loopback port with its own data directory.
struct Server {
    child: Child,
    base: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The grasplab binary next to this test's executable, built first if needed.
fn binary() -> PathBuf {
    let status = Command::new(env!("CARGO"))
        .args(["build", "-q", "-p", "grasplab", "--bin", "grasplab"])
        .status()
        .expect("cargo runs");
    assert!(status.success(), "building grasplab failed");
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target directory");
    dir.join(format!("grasplab{}", std::env::consts::EXE_SUFFIX))
}

fn start(data: &std::path::Path) -> Server {
    let mut child = Command::new(binary())
        .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
        .arg(data)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("grasplab starts");
    let stdout = child.stdout.take().unwrap();
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let base = line
        .trim()
        .strip_prefix("grasplab listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_owned();
    Server { child, base }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

fn upload(server: &Server, file_name: &str, content: &[u8]) -> (u16, serde_json::Value) {
    let mut body = format!(
        "--XBOUNDARY\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{file_name}\"\r\n\
         Content-Type: application/octet-stream\r\n\r\n"
    )
    .into_bytes();
    body.extend_from_slice(content);
    body.extend_from_slice(b"\r\n--XBOUNDARY--\r\n");
    let mut res = agent()
        .post(format!("{}/api/demonstrations", server.base))
        .header("content-type", "multipart/form-data; boundary=XBOUNDARY")
        .send(&body[..])
        .unwrap();
    let status = res.status().as_u16();
    (
        status,
        res.body_mut()
            .read_json()
            .unwrap_or(serde_json::Value::Null),
    )
}

fn get(server: &Server, path: &str) -> (u16, serde_json::Value) {
    let mut res = agent()
        .get(format!("{}{path}", server.base))
        .call()
        .unwrap();
    let status = res.status().as_u16();
    (
        status,
        res.body_mut()
            .read_json()
            .unwrap_or(serde_json::Value::Null),
    )
}

fn post(server: &Server, path: &str, v: &serde_json::Value) -> (u16, serde_json::Value) {
    let mut res = agent()
        .post(format!("{}{path}", server.base))
        .send_json(v)
        .unwrap();
    let status = res.status().as_u16();
    (
        status,
        res.body_mut()
            .read_json()
            .unwrap_or(serde_json::Value::Null),
    )
}

#[test]
fn demonstrations_upload_list_survive_a_restart_and_plan() {
    let shipped = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/demonstrations/reach-to-grasp.csv"
    ))
    .unwrap();
    let data = tempfile::tempdir().unwrap();
    let server = start(data.path());
    // A broken file: 422 naming line, column and field, and nothing stored.
    let (s, v) = upload(
        &server,
        "broken.csv",
        b"t,px,py,pz\n0,0,0,0\n0.1,0,0,oops\n",
    );
    assert_eq!(s, 422, "{v}");
    let msg = v["message"].as_str().unwrap();
    assert!(
        msg.contains("line 3") && msg.contains("column 4") && msg.contains("`pz`"),
        "{msg}"
    );
    assert_eq!(get(&server, "/api/demonstrations").1, serde_json::json!([]));

    let (s, v) = upload(&server, "reach-to-grasp.csv", &shipped);
    assert_eq!(s, 201, "{v}");
    let id = v["id"].as_str().unwrap().to_owned();
    assert!(v["fit"]["position_rmse"].as_f64().unwrap() < 5e-3, "{v}");

    let (s, detail) = get(&server, &format!("/api/demonstrations/{id}"));
    assert_eq!(s, 200);
    assert_eq!(detail["dmp"]["finger_weights"].as_array().unwrap().len(), 3);

    let half = std::f64::consts::FRAC_1_SQRT_2;
    let request = serde_json::json!({
        "demonstration": id,
        "start": {"position": [0.25, -0.3, 0.4], "orientation": [1, 0, 0, 0]},
        "grasp": {"position": [0.6, 0.0, 0.25], "orientation": [half, 0, half, 0]},
    });
    let (s, plan) = post(&server, "/api/motions/plan", &request);
    assert_eq!(s, 200, "{plan}");
    let times = plan["times"].as_array().unwrap();
    assert!(times.len() > 100);
    assert_eq!(plan["positions"].as_array().unwrap().len(), times.len());
    let (s, v) = post(
        &server,
        "/api/motions/plan",
        &serde_json::json!({"demonstration": id}),
    );
    assert_eq!(s, 422, "{v}");

    // The stored file comes back after a restart, with the same id and fit.
    drop(server);
    let server = start(data.path());
    let (s, list) = get(&server, "/api/demonstrations");
    assert_eq!(s, 200);
    assert_eq!(list[0]["id"], id.as_str(), "{list}");
    assert_eq!(list[0]["fit"], v_fit(&detail));
}

fn v_fit(detail: &serde_json::Value) -> serde_json::Value {
    detail["fit"].clone()
}
