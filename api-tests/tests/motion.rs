//! Black-box tests of the demonstration and motion-planning routes against the real binary.

use api_tests::Server;

fn start(data: &std::path::Path) -> Server {
    Server::start(data)
}

fn upload(server: &Server, file_name: &str, content: &[u8]) -> (u16, serde_json::Value) {
    server.upload("/api/demonstrations", file_name, content)
}

fn get(server: &Server, path: &str) -> (u16, serde_json::Value) {
    server.get(path)
}

fn post(server: &Server, path: &str, v: &serde_json::Value) -> (u16, serde_json::Value) {
    server.post(path, v)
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
