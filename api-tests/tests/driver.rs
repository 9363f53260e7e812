//! Black-box tests of the remote backend against the real binaries: a session through the
//! reference driver (`grasplab driver --sim`) as through the built-in simulator, a driver killed
//! in the middle of a trial and replaced, drivers that break the protocol or go silent, the
//! emergency stop's latency to the driver, and a driver declaring the real arm's limits.

use std::net::TcpListener;
use std::time::{Duration, Instant};

use api_tests::{Driver, Server};
use serde_json::{Value, json};
use tungstenite::Message;

/// Observations the session's learner holds.
fn observations(s: &Server, session: &Value) -> usize {
    let id = session["learner_id"].as_str().unwrap();
    let (status, l) = s.get(&format!("/api/learners/{id}"));
    assert_eq!(status, 200, "{l}");
    l["observations"].as_array().unwrap().len()
}

fn create(s: &Server, body: Value) -> Value {
    let (status, session) = s.post("/api/sessions", &body);
    assert_eq!(status, 201, "{session}");
    session
}

fn trial(s: &Server, session: &Value) -> Value {
    let id = session["id"].as_str().unwrap();
    let (status, t) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
    assert_eq!(status, 201, "{t}");
    t
}

#[test]
fn a_remote_session_runs_through_the_reference_driver_as_through_the_simulator_and_stops_in_time() {
    let driver = Driver::start("wooden-box", "127.0.0.1:0");
    let s = Server::start_temp();
    let sim = create(&s, json!({"scene": "wooden-box", "seed": 5}));
    let remote = create(
        &s,
        json!({"scene": "wooden-box", "seed": 5, "backend": "remote", "driver": driver.url}),
    );
    assert_eq!(
        (remote["backend"].as_str(), remote["driver"].as_str()),
        (Some("remote"), Some(driver.url.as_str()))
    );
    for n in 1..=2 {
        let a = trial(&s, &sim);
        let b = trial(&s, &remote);
        println!(
            "trial {n}: sim reward {:.4}, remote reward {:.4} (grasps equal: {})",
            a["reward"],
            b["reward"],
            a["grasp"] == b["grasp"]
        );
        assert!(b["failure"].is_null(), "{b}");
        assert_eq!(
            b["observation_seq"].as_i64(),
            Some(a["observation_seq"].as_i64().unwrap())
        );
        // The same seed gives the same grasp, placement and observation, so the same reach;
        // the driver runs it in the same simulator.
        assert_eq!(a["grasp"], b["grasp"]);
        let (ra, rb) = (a["reward"].as_f64().unwrap(), b["reward"].as_f64().unwrap());
        assert!((ra - rb).abs() < 0.02, "sim {ra} against remote {rb}");
    }
    let id = remote["id"].as_str().unwrap();
    let (_, trials) = s.get(&format!("/api/sessions/{id}/trials"));
    assert_eq!(
        trials["trials"].as_array().map(Vec::len),
        Some(2),
        "{trials}"
    );
    assert_eq!(observations(&s, &remote), observations(&s, &sim));

    // The emergency stop during a run: measured to the driver's answer.
    let (status, run) = s.post(&format!("/api/sessions/{id}/runs"), &json!({"trials": 50}));
    assert_eq!(status, 202, "{run}");
    let told_before = observations(&s, &remote);
    std::thread::sleep(Duration::from_millis(400));
    let sent = Instant::now();
    let (status, stop) = s.post("/api/robot/estop", &json!({}));
    let round_trip = sent.elapsed().as_secs_f64() * 1000.0;
    assert_eq!(status, 200, "{stop}");
    let drivers = stop["drivers"].as_array().unwrap();
    assert_eq!(drivers.len(), 1, "{stop}");
    let ack = drivers[0]["acknowledged_ms"]
        .as_f64()
        .expect("the driver answered");
    println!(
        "e-stop: driver acknowledged after {ack:.2} ms (server side), HTTP round trip {round_trip:.2} ms"
    );
    assert!(ack < 100.0, "{ack} ms");
    assert_eq!(stop["stopped"].as_array().map(Vec::len), Some(1), "{stop}");
    let run_id = run["id"].as_str().unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let run = loop {
        let (_, r) = s.get(&format!("/api/sessions/{id}/runs/{run_id}"));
        if r["state"] != "running" {
            break r;
        }
        assert!(Instant::now() < deadline, "{r}");
        std::thread::sleep(Duration::from_millis(50));
    };
    // The trial the stop interrupted is stored failed and was not told to the learner.
    let (_, trials) = s.get(&format!("/api/sessions/{id}/trials?limit=100"));
    let trials = trials["trials"].as_array().unwrap();
    let last = trials.last().unwrap().clone();
    println!(
        "run after the e-stop: {}; last trial failure: {}",
        run["state"], last["failure"]
    );
    assert!(
        last["failure"]
            .as_str()
            .is_some_and(|f| f.contains("emergency stop")),
        "{last}"
    );
    let completed = trials.iter().filter(|t| t["failure"].is_null()).count();
    assert_eq!(observations(&s, &remote), told_before + completed - 2);
}

/// A port nobody listens on now.
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn a_driver_killed_in_a_trial_fails_it_with_a_reason_and_a_new_driver_continues() {
    let addr = format!("127.0.0.1:{}", free_port());
    let driver = Driver::start("wooden-box", &addr);
    let s = Server::start_temp();
    let session = create(
        &s,
        json!({"scene": "wooden-box", "seed": 2, "backend": "remote", "driver": driver.url}),
    );
    let first = trial(&s, &session);
    assert!(first["failure"].is_null(), "{first}");
    let told = observations(&s, &session);
    let killer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        driver.kill();
    });
    let failed = trial(&s, &session);
    killer.join().unwrap();
    let reason = failed["failure"]
        .as_str()
        .unwrap_or_else(|| panic!("{failed}"));
    println!("trial 2 with the driver killed: {reason}");
    assert!(reason.contains("driver"), "{reason}");
    assert_eq!(
        (failed["n"].as_u64(), failed["reward"].as_f64()),
        (Some(2), Some(0.0))
    );
    assert_eq!(observations(&s, &session), told, "the learner was told");

    // No driver: the next trial fails at once, saying so.
    let unreachable = trial(&s, &session);
    assert!(
        unreachable["failure"]
            .as_str()
            .is_some_and(|f| f.contains("cannot reach")),
        "{unreachable}"
    );
    let _driver = Driver::start("wooden-box", &addr);
    let resumed = trial(&s, &session);
    assert!(resumed["failure"].is_null(), "{resumed}");
    assert_eq!(resumed["n"].as_u64(), Some(4));
    assert_eq!(observations(&s, &session), told + 1);
}

/// A fake driver: accepts one connection after another and answers each with `script`.
fn fake_driver(script: fn(&mut tungstenite::WebSocket<std::net::TcpStream>)) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("ws://{}", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            if let Ok(mut ws) = tungstenite::accept(stream) {
                script(&mut ws);
            }
        }
    });
    url
}

/// A hello the server accepts for the scene's PA-10 + Barrett.
fn good_hello() -> Value {
    let urdf = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/robots/pa10-barrett.urdf"),
    )
    .unwrap();
    let joints: Vec<Value> = (1..=7)
        .map(|j| json!({"name": format!("j{j}"), "lower": -5.0, "upper": 5.0, "velocity": 10.0, "acceleration": 100.0}))
        .collect();
    json!({
        "type": "hello", "protocol": 1, "robot": "pa10-barrett", "urdf": urdf,
        "arm_joints": joints, "hand_joints": [], "home": [0.0, 0.2847, 0.0, -2.1641, 0.0, -1.2621, 0.0],
        "setpoint_rate": 100.0, "heartbeat_period": 0.1, "watchdog_timeout": 0.5, "lift_height": 0.12
    })
}

/// A fake driver's script: a good hello, `ready` to every reset, and `at_observe` where the
/// observation should be sent.
fn ready_then_at_observe(
    ws: &mut tungstenite::WebSocket<std::net::TcpStream>,
    at_observe: impl Fn(&mut tungstenite::WebSocket<std::net::TcpStream>),
) {
    let _ = ws.send(Message::text(good_hello().to_string()));
    while let Ok(m) = ws.read() {
        if let Message::Text(t) = m {
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            match v["type"].as_str() {
                Some("reset") => {
                    let ready = json!({"type": "ready", "seed": v["seed"]});
                    let _ = ws.send(Message::text(ready.to_string()));
                }
                Some("observe") => at_observe(ws),
                _ => {}
            }
        }
    }
}

#[test]
fn a_driver_that_breaks_the_protocol_fails_the_trial_with_a_clear_reason_and_tells_nothing() {
    let s = Server::start_temp();
    let wrong_version = fake_driver(|ws| {
        let mut hello = good_hello();
        hello["protocol"] = json!(99);
        let _ = ws.send(Message::text(hello.to_string()));
        let _ = ws.read();
    });
    // Answers the reset, then garbage instead of an observation.
    let garbage = fake_driver(|ws| {
        ready_then_at_observe(ws, |ws| {
            let _ = ws.send(Message::text("{\"type\": \"observation\", \"oops"));
        })
    });
    // Answers the reset, then goes silent at the observation: no heartbeat, no answer.
    let silent =
        fake_driver(|ws| ready_then_at_observe(ws, |_| std::thread::sleep(Duration::from_secs(3))));
    let not_json_hello = fake_driver(|ws| {
        let _ = ws.send(Message::text("hello?"));
        let _ = ws.read();
    });
    for (url, expected) in [
        (wrong_version, "protocol version 99"),
        (garbage, "broke the protocol"),
        (silent, "went silent"),
        (not_json_hello, "not a message of the driver protocol"),
    ] {
        let session = create(
            &s,
            json!({"scene": "wooden-box", "backend": "remote", "driver": url}),
        );
        let told = observations(&s, &session);
        let t = trial(&s, &session);
        let reason = t["failure"].as_str().unwrap_or_else(|| panic!("{t}"));
        println!("{url}: {reason}");
        assert!(reason.contains(expected), "{reason:?} lacks {expected:?}");
        assert_eq!(observations(&s, &session), told, "the learner was told");
    }
    // A remote session without a driver, or a sim one with one, is refused at creation.
    for body in [
        json!({"scene": "wooden-box", "backend": "remote"}),
        json!({"scene": "wooden-box", "backend": "remote", "driver": "http://x:1"}),
        json!({"scene": "wooden-box", "driver": "ws://127.0.0.1:1"}),
    ] {
        let (status, e) = s.post("/api/sessions", &body);
        assert_eq!(status, 422, "{body}: {e}");
        assert!(e["message"].as_str().unwrap().contains("driver"), "{e}");
    }
}

/// Polls `GET path` until `done` holds for the answer.
fn wait_for(s: &Server, path: &str, what: &str, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (status, v) = s.get(path);
        assert_eq!(status, 200, "{v}");
        if done(&v) {
            return v;
        }
        assert!(Instant::now() < deadline, "{what}: {v}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Reads the session's event frames until one of `kind` arrives.
fn next_event(
    socket: &mut tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>,
    kind: &str,
) -> Value {
    loop {
        match socket.read().expect("an event frame") {
            Message::Text(text) => {
                let v: Value = serde_json::from_str(text.as_str()).unwrap();
                if v["type"] == kind {
                    return v;
                }
            }
            Message::Close(frame) => panic!("closed: {frame:?}"),
            _ => {}
        }
    }
}

#[test]
fn a_driver_without_a_measured_reward_lets_the_operator_enter_it_through_runs_stops_and_restarts() {
    let driver = Driver::start_with("wooden-box", "127.0.0.1:0", &["--operator-reward"]);
    let data = tempfile::tempdir().unwrap();
    let s = Server::start(data.path());
    let session = create(
        &s,
        json!({"scene": "wooden-box", "seed": 4, "backend": "remote", "driver": driver.url}),
    );
    let id = session["id"].as_str().unwrap().to_owned();
    let url = format!(
        "{}/api/sessions/{id}/events",
        s.url.replacen("http", "ws", 1)
    );
    let (mut socket, _) = tungstenite::connect(url).expect("WebSocket handshake");
    let prior = observations(&s, &session);

    // A single trial: committed without a reward, announced, the learner not told.
    let first = trial(&s, &session);
    assert_eq!(
        (
            first["awaiting_reward"].as_bool(),
            first["reward"].as_f64(),
            first["observation_seq"].as_i64()
        ),
        (Some(true), Some(0.0), Some(-1)),
        "{first}"
    );
    assert!(first["failure"].is_null(), "{first}");
    let event = next_event(&mut socket, "trial_awaiting_reward");
    assert_eq!(event["trial"]["n"], 1, "{event}");
    println!(
        "trial 1 awaits the operator; the driver measured: lifted {}, rise {:.4} m, held {}",
        first["lifted"], first["object_rise"], first["held_at_end"]
    );
    assert_eq!(observations(&s, &session), prior);
    let (_, view) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(view["awaiting_reward"], 1, "{view}");

    // Bad rewards are refused by name and change nothing; nothing else starts meanwhile.
    let reward_path = |n: &str| format!("/api/sessions/{id}/trials/{n}/reward");
    for (n, body, status) in [
        ("1", &b"{\"reward\": NaN}"[..], 400),
        ("1", b"{\"reward\": \"0.5\"}", 422),
        ("1", b"{}", 422),
        ("1", b"{\"reward\": 0.5, \"extra\": 1}", 422),
        ("1", b"{\"reward\": 1.5}", 422),
        ("1", b"{\"reward\": -0.01}", 422),
        ("2", b"{\"reward\": 0.5}", 404),
        ("0", b"{\"reward\": 0.5}", 404),
        ("x", b"{\"reward\": 0.5}", 404),
    ] {
        let (got, e) = s.raw("POST", &reward_path(n), Some(body));
        let text = String::from_utf8_lossy(body);
        assert_eq!(got, status, "trial {n}, {text}: {e}");
        assert!(e["error"].is_string() && e["message"].is_string(), "{e}");
    }
    let (status, e) = s.post(
        "/api/sessions/nope/trials/1/reward",
        &json!({"reward": 0.5}),
    );
    assert_eq!(status, 404, "{e}");
    let (status, e) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
    assert_eq!(status, 409, "{e}");
    assert!(e["message"].as_str().unwrap().contains("reward"), "{e}");
    let (status, e) = s.post(&format!("/api/sessions/{id}/runs"), &json!({"trials": 2}));
    assert_eq!(status, 409, "{e}");
    let (_, trials) = s.get(&format!("/api/sessions/{id}/trials"));
    assert_eq!(trials["total"], 1, "{trials}");
    assert_eq!(trials["trials"][0]["awaiting_reward"], true);
    assert_eq!(observations(&s, &session), prior);

    // The operator's reward completes it: told, committed, announced; once only.
    let (status, done) = s.post(&reward_path("1"), &json!({"reward": 0.8}));
    assert_eq!(status, 200, "{done}");
    assert_eq!(
        (done["reward"].as_f64(), done["awaiting_reward"].as_bool()),
        (Some(0.8), Some(false))
    );
    assert!(done["reward_entered_at"].is_string(), "{done}");
    assert_eq!(done["observation_seq"].as_i64(), Some(prior as i64));
    let event = next_event(&mut socket, "trial_finished");
    assert_eq!(event["trial"]["reward"], 0.8, "{event}");
    assert_eq!(observations(&s, &session), prior + 1);
    let (status, e) = s.post(&reward_path("1"), &json!({"reward": 0.1}));
    assert_eq!(status, 409, "{e}");
    assert_eq!(observations(&s, &session), prior + 1);

    // A background run waits for each reward and shows it in its progress.
    let (status, run) = s.post(&format!("/api/sessions/{id}/runs"), &json!({"trials": 3}));
    assert_eq!(status, 202, "{run}");
    let run_path = format!("/api/sessions/{id}/runs/{}", run["id"].as_str().unwrap());
    let waiting = wait_for(&s, &run_path, "waiting for trial 2", |r| {
        r["awaiting_reward"] == 2
    });
    assert_eq!(
        (waiting["state"].as_str(), waiting["completed"].as_u64()),
        (Some("running"), Some(1))
    );
    let (status, done) = s.post(&reward_path("2"), &json!({"reward": 0.25}));
    assert_eq!(status, 200, "{done}");
    wait_for(&s, &run_path, "waiting for trial 3", |r| {
        r["awaiting_reward"] == 3
    });

    // The emergency stop ends the waiting run; the trial keeps waiting.
    let (status, stop) = s.post("/api/robot/estop", &json!({}));
    assert_eq!(status, 200, "{stop}");
    let ended = wait_for(&s, &run_path, "the run ending", |r| r["state"] != "running");
    assert_eq!(ended["state"], "stopped", "{ended}");
    assert!(ended["awaiting_reward"].is_null(), "{ended}");
    assert_eq!(observations(&s, &session), prior + 2);

    // A restart (SIGKILL) keeps it waiting: its reward is entered after.
    drop(socket);
    s.kill();
    let s = Server::start(data.path());
    let (_, view) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(view["awaiting_reward"], 3, "{view}");
    let (_, t3) = s.get(&format!("/api/sessions/{id}/trials/3"));
    assert_eq!(t3["awaiting_reward"], true, "{t3}");
    let (status, done) = s.post(&reward_path("3"), &json!({"reward": 1.0}));
    assert_eq!(status, 200, "{done}");
    assert_eq!(observations(&s, &session), prior + 3);
    let (_, view) = s.get(&format!("/api/sessions/{id}"));
    assert!(view["awaiting_reward"].is_null(), "{view}");
    let (_, trials) = s.get(&format!("/api/sessions/{id}/trials"));
    let rewards: Vec<f64> = trials["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["reward"].as_f64().unwrap())
        .collect();
    assert_eq!(rewards, [0.8, 0.25, 1.0]);
}

#[test]
fn a_driver_that_sends_raw_ecvds_has_the_server_estimate_the_pose_as_the_simulator_does() {
    let driver = Driver::start_with("wooden-box", "127.0.0.1:0", &["--raw-ecvds"]);
    let s = Server::start_temp();
    let sim = create(&s, json!({"scene": "wooden-box", "seed": 7}));
    let remote = create(
        &s,
        json!({"scene": "wooden-box", "seed": 7, "backend": "remote", "driver": driver.url}),
    );
    let a = trial(&s, &sim);
    let b = trial(&s, &remote);
    println!(
        "raw ECVDs: sim support {:.3} reward {:.4}, remote (server-side estimate) support {:.3} reward {:.4}",
        a["pose_support"], a["reward"], b["pose_support"], b["reward"]
    );
    assert!(b["failure"].is_null(), "{b}");
    // The same cloud through the same estimator against the same model: the same pose, so the
    // same placed grasp and reach.
    assert_eq!(a["grasp"], b["grasp"]);
    let (sa, sb) = (
        a["pose_support"].as_f64().unwrap(),
        b["pose_support"].as_f64().unwrap(),
    );
    assert!(
        sb > 0.0 && (sa - sb).abs() < 1e-6 * sa.max(1.0),
        "support {sa} against {sb}"
    );
    let (ra, rb) = (a["reward"].as_f64().unwrap(), b["reward"].as_f64().unwrap());
    assert!((ra - rb).abs() < 0.02, "sim {ra} against remote {rb}");
}

#[test]
fn a_driver_declaring_the_real_arms_limits_gets_every_reach_timed_to_them() {
    // The reference driver with --real-limits declares the PA-10's URDF speeds and 20 rad/s²:
    // the server times each reach to them (slower than planned, never refused), and the
    // simulated arm under those limits still reaches and lifts. A built-in simulator session
    // with `"limits": "real"` runs the same trial as the driver does.
    let driver = Driver::start_with("wooden-box", "127.0.0.1:0", &["--real-limits"]);
    let s = Server::start_temp();
    let sim = create(&s, json!({"scene": "wooden-box", "seed": 1}));
    let remote = create(
        &s,
        json!({"scene": "wooden-box", "seed": 1, "backend": "remote", "driver": driver.url}),
    );
    let sim_real = create(
        &s,
        json!({"scene": "wooden-box", "seed": 1, "limits": "real"}),
    );
    // Stored and shown: the simulator's own by default, the driver's (null) for remote.
    assert_eq!(sim["limits"], "simulator", "{sim}");
    assert_eq!(remote["limits"], Value::Null, "{remote}");
    let id = sim_real["id"].as_str().unwrap();
    let (_, shown) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(shown["limits"], "real", "{shown}");
    let a = trial(&s, &sim);
    let b = trial(&s, &remote);
    let c = trial(&s, &sim_real);
    let time = |t: &Value| t["timings"]["trial_time"].as_f64().unwrap();
    println!(
        "real limits: sim trial {:.2} s reward {:.3}, remote trial {:.2} s reward {:.3}, \
         sim at the real limits {:.2} s reward {:.3}",
        time(&a),
        a["reward"],
        time(&b),
        b["reward"],
        time(&c),
        c["reward"]
    );
    assert!(b["failure"].is_null(), "{b}");
    assert_eq!(a["grasp"], b["grasp"]);
    assert!(
        time(&b) > time(&a) + 1.0,
        "the reach was not slowed: {} s against {} s",
        time(&b),
        time(&a)
    );
    assert!(b["lifted"].as_bool().unwrap(), "{b}");
    assert!(b["reward"].as_f64().unwrap() > 0.5, "{b}");
    assert!(c["failure"].is_null(), "{c}");
    assert_eq!(a["grasp"], c["grasp"]);
    assert!(
        (time(&c) - time(&b)).abs() < 0.1,
        "the simulator at the real limits took {} s, the driver declaring them {} s",
        time(&c),
        time(&b)
    );
    assert!(c["lifted"].as_bool().unwrap(), "{c}");
}
