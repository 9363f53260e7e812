//! Black-box tests of the learner API against the real `grasplab` binary.

use api_tests::Server;
use serde_json::{Value, json};

fn x_of(v: &Value) -> Vec<f64> {
    v["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_f64().unwrap())
        .collect()
}

/// A smooth reward with its peak at 0.62 in every dimension.
fn reward(x: &[f64]) -> f64 {
    let q: f64 = x.iter().map(|c| ((c - 0.62) / 0.25).powi(2)).sum();
    (0.95 * (-0.5 * q).exp()).clamp(0.0, 1.0)
}

#[test]
fn health_and_openapi_answer() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let (status, v) = s.get("/api/health");
    assert_eq!(status, 200);
    assert_eq!(v["status"], "ok");
    let (status, v) = s.get("/api/openapi.json");
    assert_eq!(status, 200);
    assert!(v["paths"]["/api/learners/{id}/tell"].is_object());
}

#[test]
fn ask_tell_climbs_a_1d_reward() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let (status, created) = s.post(
        "/api/learners",
        &json!({"bounds": [[0.0, 1.0]], "kernel_widths": [0.1]}),
    );
    assert_eq!(status, 201, "{created}");
    let id = created["id"].as_str().unwrap().to_owned();
    let (_, first) = s.post(&format!("/api/learners/{id}/ask"), &json!({}));
    assert_eq!(x_of(&first), vec![0.5], "no data: the centre");
    assert!((first["merit"].as_f64().unwrap() - 0.75).abs() < 1e-9);
    for _ in 0..20 {
        let (status, a) = s.post(&format!("/api/learners/{id}/ask"), &json!({}));
        assert_eq!(status, 200, "{a}");
        let x = x_of(&a);
        assert!((0.0..=1.0).contains(&x[0]));
        let (status, t) = s.post(
            &format!("/api/learners/{id}/tell"),
            &json!({"x": x, "reward": reward(&x)}),
        );
        assert_eq!(status, 200, "{t}");
    }
    let (_, a) = s.post(&format!("/api/learners/{id}/ask"), &json!({}));
    assert!((x_of(&a)[0] - 0.62).abs() < 0.05, "{a}");
    let (_, detail) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(detail["observations"].as_array().unwrap().len(), 20);
    assert!(
        (detail["best"]["x"][0].as_f64().unwrap() - 0.62).abs() < 0.1,
        "{detail}"
    );
    let (status, m) = s.get(&format!("/api/learners/{id}/merit?resolution=32"));
    assert_eq!(status, 200, "{m}");
    assert_eq!(m["merit"].as_array().unwrap().len(), 32);
}

#[test]
fn ask_tell_on_a_6d_problem_with_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let initial: Vec<Value> = (0..20)
        .map(|i| {
            let x: Vec<f64> = (0..6)
                .map(|d| 0.47 + 0.03 * ((i * 7 + d * 3) % 11) as f64)
                .collect();
            json!({"x": x, "reward": reward(&x)})
        })
        .collect();
    let (status, created) = s.post(
        "/api/learners",
        &json!({"bounds": vec![[0.0, 1.0]; 6], "initial": initial, "fit_widths": true}),
    );
    assert_eq!(status, 201, "{created}");
    assert_eq!(created["observation_count"], 20);
    let widths: Vec<f64> = created["hyperparameters"]["kernel_widths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_f64().unwrap())
        .collect();
    assert!(
        widths.iter().all(|w| (0.001..=1.0).contains(w)),
        "{widths:?}"
    );
    assert!(
        widths.iter().any(|w| (w - 0.15).abs() > 1e-3),
        "widths were not fitted: {widths:?}"
    );
    let id = created["id"].as_str().unwrap().to_owned();
    for _ in 0..15 {
        let (_, a) = s.post(&format!("/api/learners/{id}/ask"), &json!({}));
        let x = x_of(&a);
        assert_eq!(x.len(), 6);
        let (status, _) = s.post(
            &format!("/api/learners/{id}/tell"),
            &json!({"x": x, "reward": reward(&x)}),
        );
        assert_eq!(status, 200);
    }
    let (_, detail) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(detail["observation_count"], 35);
    let trials = &detail["observations"].as_array().unwrap()[20..];
    assert!(trials.iter().all(|o| o["source"] == "trial"));
    let best_trial = trials
        .iter()
        .map(|o| o["reward"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(
        best_trial > 0.5,
        "the learner never found a good action: {detail}"
    );
    let (status, m) = s.get(&format!(
        "/api/learners/{id}/merit?dims=2,4&resolution=8&at=0.5,0.5,0.5,0.5,0.5,0.5"
    ));
    assert_eq!(status, 200, "{m}");
    assert_eq!(m["mean"].as_array().unwrap().len(), 64);
}

#[test]
fn tell_accepts_every_point_ask_returns_at_the_bounds() {
    // Issue 13: a scripted loop in the watering-can bounds died at the first ask that reached
    // the upper end of x, 0.18, which came back as 0.18000000000000002 and was refused.
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let bounds = json!([
        [-0.16, 0.18],
        [-0.1, 0.1],
        [0.04, 0.25],
        [-0.8, 0.8],
        [-0.8, 0.8],
        [-1.6, 1.6]
    ]);
    let lo_hi: Vec<[f64; 2]> = serde_json::from_value(bounds.clone()).unwrap();
    let initial = json!([
        {"x": [0.18, -0.1, 0.04, -0.8, 0.8, -1.6], "reward": 1.0},
        {"x": [0.0, 0.0, 0.1, 0.0, 0.0, 0.0], "reward": 0.4},
        {"x": [-0.16, 0.1, 0.25, 0.8, -0.8, 1.6], "reward": 0.2}
    ]);
    let (status, created) = s.post(
        "/api/learners",
        &json!({"bounds": bounds, "kernel_widths": [0.67, 0.03, 0.03, 0.24, 0.24, 0.48],
                "initial": initial}),
    );
    assert_eq!(status, 201, "{created}");
    let id = created["id"].as_str().unwrap().to_owned();
    let inside = |x: &[f64]| x.iter().zip(&lo_hi).all(|(v, [lo, hi])| lo <= v && v <= hi);
    for trial in 0..25 {
        let (status, a) = s.post(&format!("/api/learners/{id}/ask"), &json!({}));
        assert_eq!(status, 200, "{a}");
        let x = x_of(&a);
        assert!(inside(&x), "trial {trial}: x = {x:?}");
        for c in a["candidates"].as_array().unwrap() {
            assert!(inside(&x_of(c)), "trial {trial}: candidate {c}");
        }
        // Rewards grow towards the upper end of x, so the loop keeps asking at that bound.
        let reward = ((x[0] + 0.16) / 0.34).clamp(0.0, 1.0);
        let (status, t) = s.post(
            &format!("/api/learners/{id}/tell"),
            &json!({"x": x, "reward": reward}),
        );
        assert_eq!(status, 200, "trial {trial}: tell of {x:?} refused: {t}");
    }
}

#[test]
fn every_acknowledged_observation_survives_kill_minus_9() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let (_, created) = s.post(
        "/api/learners",
        &json!({"bounds": [[0.0, 1.0], [0.0, 1.0]]}),
    );
    let id = created["id"].as_str().unwrap().to_owned();
    // Tell from a second thread and kill the server while tells are in flight.
    let url = s.url.clone();
    let path = format!("/api/learners/{id}/tell");
    let teller = std::thread::spawn(move || {
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .build()
            .into();
        let mut acked = Vec::new();
        for i in 0..10_000 {
            let x = [(i % 97) as f64 / 96.0, (i % 89) as f64 / 88.0];
            let res = agent
                .post(&format!("{url}{path}"))
                .send_json(json!({"x": x, "reward": 0.5}));
            match res {
                Ok(r) if r.status() == 200 => acked.push(x),
                _ => break,
            }
        }
        acked
    });
    std::thread::sleep(std::time::Duration::from_millis(700));
    s.kill();
    let acked = teller.join().unwrap();
    assert!(
        acked.len() > 5,
        "only {} tells before the kill",
        acked.len()
    );

    let s = Server::start(dir.path());
    let (status, detail) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(status, 200);
    let stored: Vec<Vec<f64>> = detail["observations"]
        .as_array()
        .unwrap()
        .iter()
        .map(x_of)
        .collect();
    assert!(stored.len() >= acked.len());
    for (i, x) in acked.iter().enumerate() {
        assert_eq!(stored[i], x.to_vec(), "acknowledged observation {i} lost");
    }
    // The restarted learner keeps learning.
    let (status, _) = s.post(
        &format!("/api/learners/{id}/tell"),
        &json!({"x": [0.5, 0.5], "reward": 1.0}),
    );
    assert_eq!(status, 200);
}

#[test]
fn bad_input_gets_a_named_4xx_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let (_, created) = s.post(
        "/api/learners",
        &json!({"bounds": [[0.0, 1.0], [-1.0, 1.0]]}),
    );
    let id = created["id"].as_str().unwrap().to_owned();
    let tell = format!("/api/learners/{id}/tell");
    s.post(&tell, &json!({"x": [0.5, 0.0], "reward": 0.3}));

    let cases: Vec<(&str, &[u8], u16, &str)> = vec![
        ("malformed", b"{\"x\": [0.5, 0.0], \"reward\": ", 400, "EOF"),
        (
            "nan",
            b"{\"x\": [NaN, 0.0], \"reward\": 0.5}",
            400,
            "line 1",
        ),
        (
            "huge number",
            b"{\"x\": [1e999, 0.0], \"reward\": 0.5}",
            400,
            "number out of range",
        ),
        (
            "wrong dimension",
            b"{\"x\": [0.5], \"reward\": 0.5}",
            422,
            "expected 2 values",
        ),
        (
            "out of bounds",
            b"{\"x\": [0.5, 3.0], \"reward\": 0.5}",
            422,
            "x[1]",
        ),
        (
            "reward range",
            b"{\"x\": [0.5, 0.0], \"reward\": 1.5}",
            422,
            "reward",
        ),
        ("missing field", b"{\"x\": [0.5, 0.0]}", 422, "reward"),
        (
            "wrong type",
            b"{\"x\": \"left\", \"reward\": 0.5}",
            422,
            "x",
        ),
    ];
    for (name, body, status, needle) in cases {
        let (got, v) = s.raw("POST", &tell, Some(body));
        assert_eq!(got, status, "{name}: {v}");
        assert!(v["error"].is_string(), "{name}: {v}");
        assert!(
            v["message"].as_str().unwrap().contains(needle),
            "{name}: {v}"
        );
    }
    // A body over the 8 MiB limit is refused from its declared length, before it is read.
    let addr = s.url.trim_start_matches("http://").to_owned();
    let mut tcp = std::net::TcpStream::connect(addr).unwrap();
    tcp.set_read_timeout(Some(std::time::Duration::from_secs(10)))
        .unwrap();
    use std::io::{Read, Write};
    write!(tcp, "POST {tell} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{{", 9 * 1024 * 1024).unwrap();
    let mut buf = [0u8; 64];
    let n = tcp.read(&mut buf).unwrap();
    let answer = String::from_utf8_lossy(&buf[..n]);
    assert!(answer.starts_with("HTTP/1.1 413"), "{answer}");

    let (got, v) = s.post("/api/learners", &json!({"bounds": [[1.0, 1.0]]}));
    assert_eq!(got, 422);
    assert!(v["message"].as_str().unwrap().contains("bounds[0]"), "{v}");
    let (got, _) = s.post(
        "/api/learners",
        &json!({"bounds": [[0.0, 1.0]], "kernel_widths": [0.1, 0.2]}),
    );
    assert_eq!(got, 422);
    let (got, _) = s.post(
        "/api/learners",
        &json!({"bounds": [[0.0, 1.0]], "initial": [{"x": [2.0], "reward": 0.5}]}),
    );
    assert_eq!(got, 422);
    let (got, v) = s.post("/api/learners/no-such-id/ask", &json!({}));
    assert_eq!((got, v["error"].as_str()), (404, Some("not_found")));
    let (got, _) = s.get(&format!("/api/learners/{id}/merit?dims=0,7"));
    assert_eq!(got, 422);
    let (got, _) = s.get(&format!("/api/learners/{id}/merit?at=0.5,zz"));
    assert_eq!(got, 400);

    let (_, detail) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(detail["observation_count"], 1, "{detail}");
    let (_, list) = s.get("/api/learners");
    assert_eq!(list.as_array().unwrap().len(), 1);

    let (got, _) = s.delete(&format!("/api/learners/{id}"));
    assert_eq!(got, 204);
    let (got, _) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(got, 404);
}
