//! Black-box tests of grasp sessions against the real `grasplab` binary on the simulated robot:
//! trials over HTTP, background runs (one at a time, stoppable), events over a WebSocket, and
//! every acknowledged trial surviving `kill -9`.

use std::net::TcpStream;
use std::time::{Duration, Instant};

use api_tests::Server;
use serde_json::{Value, json};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

fn events(s: &Server, id: &str) -> WebSocket<MaybeTlsStream<TcpStream>> {
    let url = format!(
        "{}/api/sessions/{id}/events",
        s.url.replacen("http", "ws", 1)
    );
    let (socket, response) = tungstenite::connect(url).expect("WebSocket handshake");
    assert_eq!(response.status().as_u16(), 101);
    if let MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        tcp.set_read_timeout(Some(Duration::from_secs(120)))
            .unwrap();
    }
    socket
}

/// Reads event frames until `count` events of `kind` have arrived; returns every event read.
fn read_until(
    socket: &mut WebSocket<MaybeTlsStream<TcpStream>>,
    kind: &str,
    count: usize,
) -> Vec<Value> {
    let mut seen = Vec::new();
    while seen.iter().filter(|e: &&Value| e["type"] == kind).count() < count {
        match socket.read().expect("an event frame") {
            Message::Text(text) => seen.push(serde_json::from_str(text.as_str()).unwrap()),
            Message::Close(frame) => panic!("closed: {frame:?}"),
            _ => {}
        }
    }
    seen
}

/// Polls a run until `done` holds for it.
fn wait_for_run(s: &Server, path: &str, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let (status, run) = s.get(path);
        assert_eq!(status, 200, "{run}");
        if done(&run) {
            return run;
        }
        assert!(
            Instant::now() < deadline,
            "the run did not get there: {run}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn a_session_runs_trials_streams_them_and_keeps_every_acknowledged_one_through_kill_9() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let (status, session) = s.post("/api/sessions", &json!({"scene": "wooden-box", "seed": 1}));
    assert_eq!(status, 201, "{session}");
    let id = session["id"].as_str().unwrap().to_owned();
    let learner = session["learner_id"].as_str().unwrap().to_owned();
    let (status, l) = s.get(&format!("/api/learners/{learner}"));
    assert_eq!(status, 200, "the session's learner is hosted: {l}");
    let prior = l["observation_count"].as_u64().unwrap();
    assert!(prior > 0, "demonstrated grasps are prior data");
    let (_, all) = s.get("/api/learners");
    assert!(all.as_array().unwrap().iter().any(|l| l["id"] == learner));

    // Three single trials, each committed before it is answered, each streamed.
    let mut socket = events(&s, &id);
    for n in 1..=3 {
        let (status, trial) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
        assert_eq!(status, 201, "{trial}");
        assert_eq!(trial["n"], n);
        let r = trial["reward"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&r));
        assert!(trial["timings"]["total"].as_f64().unwrap() > 0.0);
        assert!(
            trial.get("trajectories").is_none(),
            "summaries carry no trajectories"
        );
    }
    let streamed = read_until(&mut socket, "trial_finished", 3);
    let finished: Vec<&Value> = streamed
        .iter()
        .filter(|e| e["type"] == "trial_finished")
        .collect();
    assert_eq!(
        finished
            .iter()
            .map(|e| e["trial"]["n"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        [1, 2, 3]
    );
    assert!(streamed.iter().any(|e| e["type"] == "trial_started"));
    assert!(streamed.iter().any(|e| e["type"] == "learner_updated"));
    let rrd = dir.path().join("recordings").join(format!("{id}.rrd"));
    let (_, shown) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(
        shown["recording"].as_str().map(std::path::PathBuf::from),
        Some(rrd.clone())
    );
    let recorded = std::fs::metadata(&rrd).expect("the session's .rrd").len();
    assert!(recorded > 10_000, "{recorded} bytes after three trials");
    let (_, detail) = s.get(&format!("/api/sessions/{id}/trials/2"));
    assert!(
        !detail["trajectories"]["planned"]["times"]
            .as_array()
            .unwrap()
            .is_empty()
    );
    assert!(
        !detail["trajectories"]["executed"]["times"]
            .as_array()
            .unwrap()
            .is_empty()
    );

    // A background run: a second one is refused, a stop ends it after its current trial.
    let (status, run) = s.post(&format!("/api/sessions/{id}/runs"), &json!({"trials": 40}));
    assert_eq!(status, 202, "{run}");
    let run_path = format!("/api/sessions/{id}/runs/{}", run["id"].as_str().unwrap());
    let (status, v) = s.post(&format!("/api/sessions/{id}/runs"), &json!({"trials": 1}));
    assert_eq!(
        (status, v["error"].as_str()),
        (409, Some("conflict")),
        "{v}"
    );
    let (status, _) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
    assert_eq!(status, 409);
    wait_for_run(&s, &run_path, |r| r["completed"].as_u64() >= Some(1));
    let (status, stopping) = s.post(&format!("{run_path}/stop"), &json!({}));
    assert_eq!(status, 200, "{stopping}");
    assert_eq!(stopping["stop_requested"], true);
    let stopped = wait_for_run(&s, &run_path, |r| r["state"] != "running");
    assert_eq!(stopped["state"], "stopped", "{stopped}");
    assert!(stopped["completed"].as_u64().unwrap() < 40);
    let grown = std::fs::metadata(&rrd).unwrap().len();
    assert!(
        grown > recorded,
        "the recording grows with the trials: {recorded} → {grown}"
    );
    let progress = read_until(&mut socket, "run_progress", 1);
    assert!(progress.iter().any(|e| e["type"] == "run_progress"));

    // Another run, killed mid-way with SIGKILL.
    let (status, run) = s.post(&format!("/api/sessions/{id}/runs"), &json!({"trials": 40}));
    assert_eq!(status, 202, "{run}");
    let killed_run = run["id"].as_str().unwrap().to_owned();
    let killed_path = format!("/api/sessions/{id}/runs/{killed_run}");
    wait_for_run(&s, &killed_path, |r| r["completed"].as_u64() >= Some(1));
    let (_, before) = s.get(&format!("/api/sessions/{id}/trials?limit=1000"));
    s.kill();

    let s = Server::start(dir.path());
    assert!(
        dir.path()
            .join("recordings")
            .join(format!("{id}.2.rrd"))
            .exists(),
        "after a restart the session records into a new file beside the old one"
    );
    let (status, run) = s.get(&killed_path);
    assert_eq!(status, 200, "{run}");
    assert_eq!(run["state"], "interrupted", "{run}");
    let (_, session) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(session["active_run"], Value::Null);
    let (_, after) = s.get(&format!("/api/sessions/{id}/trials?limit=1000"));
    let acknowledged = before["trials"].as_array().unwrap();
    let kept = after["trials"].as_array().unwrap();
    assert!(
        kept.len() >= acknowledged.len() && acknowledged.len() >= 5,
        "{before}\n{after}"
    );
    for (a, k) in acknowledged.iter().zip(kept) {
        assert_eq!(
            (a["n"].clone(), a["reward"].clone()),
            (k["n"].clone(), k["reward"].clone())
        );
    }
    // Every trial's reward is the learner's observation it names.
    let (_, l) = s.get(&format!("/api/learners/{learner}"));
    let observations = l["observations"].as_array().unwrap();
    for t in kept {
        let o = &observations[t["observation_seq"].as_u64().unwrap() as usize];
        assert_eq!(
            (o["x"].clone(), o["reward"].clone()),
            (t["grasp"].clone(), t["reward"].clone())
        );
    }
    // The session goes on where it stopped.
    let (status, next) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
    assert_eq!(status, 201, "{next}");
    assert_eq!(next["n"].as_u64().unwrap(), kept.len() as u64 + 1);
}

#[test]
fn session_requests_with_bad_input_are_refused() {
    let s = Server::start_temp();
    let (status, v) = s.post(
        "/api/sessions",
        &json!({"scene": "wooden-box", "backend": "real"}),
    );
    assert_eq!(status, 422, "{v}");
    let (status, v) = s.post("/api/sessions", &json!({"scene": "../etc"}));
    assert_eq!(status, 422, "{v}");
    let (status, v) = s.post("/api/sessions/nope/runs", &json!({"trials": 2}));
    assert_eq!(status, 404, "{v}");
    let (status, v) = s.post(
        "/api/sessions",
        &json!({"scene": "wooden-box", "demonstration": "no-such-demo"}),
    );
    assert_eq!(status, 422, "{v}");
    assert!(
        v["message"]
            .as_str()
            .unwrap()
            .starts_with("demonstration: "),
        "{v}"
    );
    for (body, field) in [
        (json!({"scene": "wooden-box", "limits": "fast"}), "limits: "),
        (
            json!({"scene": "wooden-box", "backend": "remote", "driver": "ws://127.0.0.1:9",
                   "limits": "real"}),
            "limits: ",
        ),
    ] {
        let (status, v) = s.post("/api/sessions", &body);
        assert_eq!(status, 422, "{body}: {v}");
        assert!(v["message"].as_str().unwrap().starts_with(field), "{v}");
    }
    let (_, list) = s.get("/api/sessions");
    assert_eq!(list, json!([]));
    let (_, learners) = s.get("/api/learners");
    assert_eq!(learners, json!([]), "a refused session leaves no learner");
    let (_, doc) = s.get("/api/openapi.json");
    assert!(doc["paths"]["/api/sessions/{id}/events"].is_object());
}
