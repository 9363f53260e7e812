//! Black-box tests of the scene and ECVD routes against the real `grasplab serve` binary.

use api_tests::Server;
use serde_json::{Value, json};

fn start() -> Server {
    Server::start_temp()
}

fn get(server: &Server, path: &str) -> (u16, Vec<u8>) {
    server.get_bytes(path)
}

fn post(server: &Server, path: &str, content_type: &str, body: Vec<u8>) -> (u16, Value) {
    server.post_bytes(path, content_type, &body)
}

fn as_json(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes).expect("JSON body")
}

#[test]
fn scenes_can_be_listed_shown_and_uploaded() {
    let server = start();
    let (status, body) = get(&server, "/api/scenes");
    assert_eq!(status, 200);
    let list = as_json(&body);
    for name in ["paddle", "watering-can-clutter", "wooden-box"] {
        assert!(
            list.as_array()
                .unwrap()
                .iter()
                .any(|s| s["name"] == name && s["error"].is_null()),
            "{name} missing or invalid in {list}"
        );
    }
    let (status, body) = get(&server, "/api/scenes/watering-can");
    assert_eq!(status, 200);
    let scene = as_json(&body);
    assert_eq!(scene["cameras"], json!(["front", "side"]));
    let toml = scene["toml"].as_str().unwrap().to_owned();

    let upload =
        |name: &str, toml: &str| serde_json::to_vec(&json!({"name": name, "toml": toml})).unwrap();
    let broken = toml.replace("radius = 0.06", "radius = -0.06");
    let (status, err) = post(
        &server,
        "/api/scenes",
        "application/json",
        upload("my-can", &broken),
    );
    assert_eq!(status, 422, "{err}");
    assert_eq!(err["error"], "invalid_input");
    assert!(
        err["message"]
            .as_str()
            .unwrap()
            .contains("objects[0].parts[0].radius"),
        "{err}"
    );
    let (status, err) = post(
        &server,
        "/api/scenes",
        "application/json",
        upload("My Can", &toml),
    );
    assert_eq!(status, 422);
    assert!(
        err["message"].as_str().unwrap().starts_with("name:"),
        "{err}"
    );
    let (status, created) = post(
        &server,
        "/api/scenes",
        "application/json",
        upload("my-can", &toml),
    );
    assert_eq!(status, 201, "{created}");
    assert_eq!(created["name"], "my-can");
    let (status, _) = post(
        &server,
        "/api/scenes",
        "application/json",
        upload("my-can", &toml),
    );
    assert_eq!(status, 409);
    let (status, body) = get(&server, "/api/scenes/my-can");
    assert_eq!(status, 200);
    assert_eq!(as_json(&body)["target"], "watering-can");
}

#[test]
fn ecvd_clouds_are_served_as_json_and_ply_and_accepted_back() {
    let server = start();
    let (status, body) = get(
        &server,
        "/api/scenes/wooden-box-clutter/ecvd?camera=side&seed=11",
    );
    assert_eq!(status, 200);
    let cloud = as_json(&body);
    let count = cloud["count"].as_u64().unwrap();
    assert!(count > 100, "{count} descriptors");
    let first = &cloud["ecvds"][0];
    let d: Vec<f64> = first["direction"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!((d.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-9);

    let (status, again) = get(
        &server,
        "/api/scenes/wooden-box-clutter/ecvd?camera=side&seed=11",
    );
    assert_eq!(status, 200);
    assert_eq!(as_json(&again), cloud, "the same seed gives the same cloud");

    let (status, ply) = get(
        &server,
        "/api/scenes/wooden-box-clutter/ecvd?camera=side&seed=11&format=ply-ascii",
    );
    assert_eq!(status, 200);
    assert!(ply.starts_with(b"ply\nformat ascii 1.0\n"));
    let (status, answer) = post(
        &server,
        "/api/scenes/wooden-box-clutter/ecvd",
        "application/octet-stream",
        ply,
    );
    assert_eq!(status, 201, "{answer}");
    assert_eq!(answer["count"].as_u64().unwrap(), count);
    assert!(
        answer["pose"]["residual"].as_f64().unwrap() < 0.003,
        "{answer}"
    );

    let (status, err) = post(
        &server,
        "/api/scenes/wooden-box-clutter/ecvd",
        "application/octet-stream",
        b"ply\nformat ascii 1.0\nend_header\n".to_vec(),
    );
    assert_eq!(status, 422);
    assert!(err["message"].as_str().unwrap().contains("vertex"), "{err}");
    let (status, _) = get(&server, "/api/scenes/wooden-box-clutter/ecvd?camera=top");
    assert_eq!(status, 404, "a camera the scene lacks is not found");
    let (status, _) = get(&server, "/api/scenes/no-such-scene/ecvd");
    assert_eq!(status, 404);
}
