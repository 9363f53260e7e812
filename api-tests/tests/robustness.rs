//! Malformed and oversized input on every route of the real binary: each is answered with a
//! 4xx JSON error naming the problem, and nothing changes (lists, counts and files compared
//! before and after).

use api_tests::{Answer, Server};
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::path::Path;

const JSON: &str = "application/json";
/// The server's body limit (`http::MAX_BODY_BYTES`).
const LIMIT: usize = 8 * 1024 * 1024;

/// One bad request and the statuses it may get.
struct Bad {
    method: &'static str,
    path: String,
    headers: Vec<(&'static str, String)>,
    body: Vec<u8>,
    expect: &'static [u16],
    /// Words the error message must contain.
    names: &'static [&'static str],
}

fn bad(method: &'static str, path: impl Into<String>, expect: &'static [u16]) -> Bad {
    Bad {
        method,
        path: path.into(),
        headers: Vec::new(),
        body: Vec::new(),
        expect,
        names: &[],
    }
}

impl Bad {
    fn body(mut self, content_type: &str, body: impl Into<Vec<u8>>) -> Self {
        self.headers.push(("Content-Type", content_type.to_owned()));
        self.body = body.into();
        self
    }

    /// A body without any Content-Type.
    fn untyped(mut self, body: impl Into<Vec<u8>>) -> Self {
        self.body = body.into();
        self
    }

    fn json(self, body: &str) -> Self {
        self.body(JSON, body.as_bytes().to_vec())
    }

    fn header(mut self, name: &'static str, value: &str) -> Self {
        self.headers.push((name, value.to_owned()));
        self
    }

    fn naming(mut self, names: &'static [&'static str]) -> Self {
        self.names = names;
        self
    }
}

/// Sends `b` and checks its answer: one of the expected statuses, a JSON error body with a
/// code and a message naming what it must. Returns what is wrong, if anything.
fn refused(s: &Server, b: &Bad) -> Result<Answer, String> {
    let headers: Vec<(&str, &str)> = b.headers.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let a = s.exchange(b.method, &b.path, &headers, &b.body);
    let what = format!(
        "{} {} ({} bytes, {:?}): {} {}",
        b.method,
        b.path,
        b.body.len(),
        b.headers,
        a.status,
        a.body
    );
    if !b.expect.contains(&a.status) {
        return Err(format!("expected {:?}: {what}", b.expect));
    }
    if !a.content_type.starts_with(JSON) {
        return Err(format!("not JSON ({}): {what}", a.content_type));
    }
    let message = a.body["message"].as_str().unwrap_or_default();
    if a.body["error"].as_str().is_none_or(str::is_empty) || message.is_empty() {
        return Err(format!("no error body: {what}"));
    }
    for name in b.names {
        if !message.contains(name) {
            return Err(format!("message does not name {name:?}: {what}"));
        }
    }
    Ok(a)
}

/// What the lab holds, as far as a client can see it, and the files of its data directory
/// (without SQLite's own files, which reads may touch).
fn snapshot(s: &Server, data: &Path) -> Value {
    let (_, learners) = s.get("/api/learners");
    let (_, sessions) = s.get("/api/sessions");
    let (_, demonstrations) = s.get("/api/demonstrations");
    let (_, scenes) = s.get("/api/scenes");
    let learners: Vec<Value> = learners
        .as_array()
        .unwrap()
        .iter()
        .map(|l| json!([l["id"], l["observation_count"], l["bounds"]]))
        .collect();
    let sessions: Vec<Value> = sessions
        .as_array()
        .unwrap()
        .iter()
        .map(|v| json!([v["id"], v["trials"], v["runs"].as_array().unwrap().len()]))
        .collect();
    let mut files = BTreeSet::new();
    list_files(data, data, &mut files);
    json!({
        "learners": learners,
        "sessions": sessions,
        "demonstrations": demonstrations.as_array().unwrap().len(),
        "scenes": scenes,
        "files": files,
    })
}

fn list_files(root: &Path, dir: &Path, out: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = p.strip_prefix(root).unwrap().display().to_string();
        if p.is_dir() {
            list_files(root, &p, out);
        } else if !name.contains(".db") && !name.contains("sqlite") {
            out.insert(name);
        }
    }
}

/// Every route with the bad inputs it must refuse.
fn bad_inputs(learner: &str, session: &str, run: &str, demo: &str) -> Vec<Bad> {
    let l = format!("/api/learners/{learner}");
    let ss = format!("/api/sessions/{session}");
    let big_json = format!(
        "{{\"bounds\": [[0, 1]], \"pad\": \"{}\"}}",
        "x".repeat(LIMIT)
    );
    let mut v = vec![
        // POST /api/learners
        bad("POST", "/api/learners", &[400]).json("{\"bounds\": [[0, 1]").naming(&["line 1"]),
        bad("POST", "/api/learners", &[415]).body("text/plain", "{\"bounds\": [[0, 1]]}"),
        bad("POST", "/api/learners", &[415]).untyped("{\"bounds\": [[0, 1]]}"),
        bad("POST", "/api/learners", &[400, 422]).json("{\"bounds\": [[0, NaN]]}"),
        bad("POST", "/api/learners", &[400, 422]).json("{\"bounds\": [[0, 1e999]]}"),
        bad("POST", "/api/learners", &[422]).json("{\"bounds\": []}").naming(&["bounds"]),
        bad("POST", "/api/learners", &[422]).json("{\"bounds\": [[1, 0]]}").naming(&["bounds[0]"]),
        bad("POST", "/api/learners", &[400, 422]).json("{\"bounds\": [[0, 1, 2]]}"),
        bad("POST", "/api/learners", &[400, 422]).json("{\"bounds\": [[0]]}"),
        bad("POST", "/api/learners", &[422])
            .json("{\"bounds\": [[0, 1]], \"kernel_widths\": [0.1, 0.1]}")
            .naming(&["kernel_widths"]),
        bad("POST", "/api/learners", &[422])
            .json("{\"bounds\": [[0, 1]], \"signal_std\": -1}")
            .naming(&["signal_std"]),
        bad("POST", "/api/learners", &[422])
            .json("{\"bounds\": [[0, 1]], \"initial\": [{\"x\": [2], \"reward\": 0.5}]}")
            .naming(&["x[0]", "bounds"]),
        bad("POST", "/api/learners", &[422])
            .json("{\"bounds\": [[0, 1]], \"initial\": [{\"x\": [0.5, 0.5], \"reward\": 0.5}]}"),
        bad("POST", "/api/learners", &[422])
            .json("{\"bounds\": [[0, 1]], \"initial\": [{\"x\": [0.5], \"reward\": 1.5}]}")
            .naming(&["reward"]),
        bad("POST", "/api/learners", &[400, 422])
            .json("{\"bounds\": [[0, 1]], \"colour\": 1}")
            .naming(&["colour"]),
        bad("POST", "/api/learners", &[400, 422]).json("[]"),
        bad("POST", "/api/learners", &[413]).json(&big_json).naming(&["8388608"]),
        // GET/DELETE /api/learners/{id}
        bad("GET", "/api/learners/nope", &[404]).naming(&["nope"]),
        bad("GET", "/api/learners/..%2F..%2Fetc", &[404]),
        bad("GET", format!("/api/learners/{}", "a".repeat(65)), &[404]),
        bad("DELETE", "/api/learners/nope", &[404]),
        // POST /api/learners/{id}/ask
        bad("POST", format!("{l}/ask"), &[400]).json("{\"count\": 2}").naming(&["count"]),
        bad("POST", format!("{l}/ask"), &[400]).json("[]"),
        bad("POST", format!("{l}/ask"), &[400]).json("{"),
        bad("POST", format!("{l}/ask"), &[415]).body("text/plain", "{}"),
        bad("POST", "/api/learners/nope/ask", &[404]).json("{}"),
        // POST /api/learners/{id}/tell
        bad("POST", format!("{l}/tell"), &[400]).json("{\"x\": [0.5], \"reward\": NaN}"),
        bad("POST", format!("{l}/tell"), &[422])
            .json("{\"x\": [0.5, 0.5], \"reward\": 0.5}")
            .naming(&["x"]),
        bad("POST", format!("{l}/tell"), &[422]).json("{\"x\": [], \"reward\": 0.5}"),
        bad("POST", format!("{l}/tell"), &[422])
            .json("{\"x\": [1.5], \"reward\": 0.5}")
            .naming(&["bounds"]),
        bad("POST", format!("{l}/tell"), &[422])
            .json("{\"x\": [0.5], \"reward\": 1.01}")
            .naming(&["reward"]),
        bad("POST", format!("{l}/tell"), &[422]).json("{\"x\": [0.5]}").naming(&["reward"]),
        bad("POST", format!("{l}/tell"), &[422]).json("{\"x\": \"0.5\", \"reward\": 0.5}"),
        bad("POST", format!("{l}/tell"), &[415]).untyped("{\"x\": [0.5], \"reward\": 0.5}"),
        bad("POST", format!("{l}/tell"), &[400]).json("{\"x\": [0.5], \"reward\": 0.5} trailing"),
        bad("POST", "/api/learners/nope/tell", &[404]).json("{\"x\": [0.5], \"reward\": 0.5}"),
        // GET /api/learners/{id}/merit
        bad("GET", format!("{l}/merit?dims=a"), &[400]).naming(&["dims"]),
        bad("GET", format!("{l}/merit?dims=0,%201"), &[400]).naming(&["dims"]),
        bad("GET", format!("{l}/merit?dims=3"), &[422]).naming(&["dims"]),
        bad("GET", format!("{l}/merit?dims=0,1,2"), &[400, 422]),
        bad("GET", format!("{l}/merit?resolution=1"), &[422]).naming(&["resolution"]),
        bad("GET", format!("{l}/merit?resolution=-1"), &[400]).naming(&["resolution"]),
        bad("GET", format!("{l}/merit?resolution=100000"), &[422]),
        bad("GET", format!("{l}/merit?at=NaN"), &[400]).naming(&["at"]),
        bad("GET", format!("{l}/merit?at=0.5,0.5"), &[422]).naming(&["at"]),
        bad("GET", format!("{l}/merit?at=7"), &[422]).naming(&["at"]),
        bad("GET", "/api/learners/nope/merit", &[404]),
        // Scenes
        bad("GET", "/api/scenes/..%2Fsecret", &[404, 422]),
        bad("GET", "/api/scenes/Paddle", &[404, 422]),
        bad("GET", "/api/scenes/no-such-scene", &[404]),
        bad("POST", "/api/scenes", &[422])
            .json("{\"name\": \"../evil\", \"toml\": \"\"}")
            .naming(&["name"]),
        bad("POST", "/api/scenes", &[422])
            .json("{\"name\": \"mine\", \"toml\": \"this is not toml [\"}"),
        bad("POST", "/api/scenes", &[409, 422]).json("{\"name\": \"paddle\", \"toml\": \"\"}"),
        bad("POST", "/api/scenes", &[400, 422]).json("{\"name\": \"mine\"}").naming(&["toml"]),
        bad("POST", "/api/scenes", &[415]).body("application/toml", "name = 1"),
        bad("GET", "/api/scenes/paddle/ecvd?format=xml", &[422]).naming(&["format"]),
        bad("GET", "/api/scenes/paddle/ecvd?camera=nope", &[404]).naming(&["nope"]),
        bad("GET", "/api/scenes/paddle/ecvd?seed=-1", &[400]).naming(&["seed"]),
        bad("GET", "/api/scenes/paddle/ecvd?colour=red", &[400]).naming(&["colour"]),
        bad("GET", "/api/scenes/no-such-scene/ecvd", &[404]),
        bad("POST", "/api/scenes/paddle/ecvd", &[422]).body("application/octet-stream", "not a ply"),
        bad("POST", "/api/scenes/paddle/ecvd", &[422])
            .body("application/octet-stream", "ply\nformat ascii 1.0\nend_header\n")
            .naming(&["vertex"]),
        bad("POST", "/api/scenes/no-such-scene/ecvd", &[404]).body("application/octet-stream", "ply"),
        bad("POST", "/api/scenes/..%2F..%2Ftmp/ecvd", &[404, 422]).body("application/octet-stream", "ply"),
        // Demonstrations
        bad("POST", "/api/demonstrations", &[415]).json("{}"),
        bad("POST", "/api/demonstrations", &[400]).body("multipart/form-data", "--x--"),
        bad("POST", "/api/demonstrations", &[400])
            .body("multipart/form-data; boundary=B", "--B\r\nContent-Disposition: form-data; name=\"other\"\r\n\r\nhi\r\n--B--\r\n")
            .naming(&["file"]),
        bad("POST", "/api/demonstrations", &[415])
            .body("multipart/form-data; boundary=B", multipart("reach.exe", "hello")),
        bad("POST", "/api/demonstrations", &[422])
            .body("multipart/form-data; boundary=B", multipart("../../../escape.csv", "t,px\n0,zero\n")),
        bad("GET", "/api/demonstrations/nope", &[404]),
        // Motions
        bad("POST", "/api/motions/plan", &[404]).json(&plan_body("nope", "[1, 0, 0, 0]", "0.01")),
        bad("POST", "/api/motions/plan", &[422])
            .json(&plan_body(demo, "[0, 0, 0, 0]", "0.01"))
            .naming(&["orientation"]),
        bad("POST", "/api/motions/plan", &[422])
            .json(&plan_body(demo, "[1, 0, 0, 0]", "0"))
            .naming(&["dt"]),
        bad("POST", "/api/motions/plan", &[400, 422]).json(&plan_body(demo, "[1, 0, 0]", "0.01")),
        bad("POST", "/api/motions/plan", &[400]).json("{\"demonstration\": "),
        // Sessions
        bad("POST", "/api/sessions", &[422]).json("{\"scene\": \"no-such-scene\"}").naming(&["scene"]),
        bad("POST", "/api/sessions", &[422]).json("{\"scene\": \"../paddle\"}").naming(&["scene"]),
        bad("POST", "/api/sessions", &[422])
            .json("{\"scene\": \"wooden-box\", \"backend\": \"real\"}")
            .naming(&["backend"]),
        bad("POST", "/api/sessions", &[400, 422])
            .json("{\"scene\": \"wooden-box\", \"seed\": -1}")
            .naming(&["seed"]),
        bad("POST", "/api/sessions", &[400, 422])
            .json("{\"scene\": \"wooden-box\", \"seed\": 1.5}")
            .naming(&["seed"]),
        bad("POST", "/api/sessions", &[422])
            .json("{\"scene\": \"wooden-box\", \"learner\": {\"kernel_widths\": [0.1]}}")
            .naming(&["kernel_widths"]),
        bad("POST", "/api/sessions", &[422])
            .json("{\"scene\": \"wooden-box\", \"demonstration\": \"nope\"}")
            .naming(&["demonstration"]),
        bad("POST", "/api/sessions", &[415]).untyped("{\"scene\": \"wooden-box\"}"),
        bad("GET", "/api/sessions/nope", &[404]),
        bad("DELETE", "/api/sessions/nope", &[404]),
        bad("POST", "/api/sessions/nope/trials", &[404]),
        bad("GET", format!("{ss}/trials?limit=0"), &[422]).naming(&["limit"]),
        bad("GET", format!("{ss}/trials?limit=x"), &[400]).naming(&["limit"]),
        bad("GET", format!("{ss}/trials?offset=-1"), &[400]).naming(&["offset"]),
        bad("GET", format!("{ss}/trials?page=2"), &[400]).naming(&["page"]),
        bad("GET", format!("{ss}/trials/0"), &[404]),
        bad("GET", format!("{ss}/trials/abc"), &[404]),
        bad("GET", format!("{ss}/trials/99"), &[404]),
        bad("POST", format!("{ss}/runs"), &[422]).json("{\"trials\": 0}").naming(&["trials"]),
        bad("POST", format!("{ss}/runs"), &[422]).json("{\"trials\": 10001}").naming(&["trials"]),
        bad("POST", format!("{ss}/runs"), &[400, 422]).json("{\"trials\": 1.5}").naming(&["trials"]),
        bad("POST", format!("{ss}/runs"), &[400, 422]).json("{\"trials\": \"5\"}"),
        bad("POST", format!("{ss}/runs"), &[400, 422]).json("{}").naming(&["trials"]),
        bad("POST", format!("{ss}/runs"), &[415]).body("text/plain", "{\"trials\": 1}"),
        bad("POST", "/api/sessions/nope/runs", &[404]).json("{\"trials\": 1}"),
        bad("GET", format!("{ss}/runs/nope"), &[404]),
        bad("GET", format!("/api/sessions/nope/runs/{run}"), &[404]),
        bad("POST", format!("{ss}/runs/nope/stop"), &[404]),
        bad("GET", format!("{ss}/events"), &[400]).naming(&["upgrade"]),
        bad("GET", "/api/sessions/nope/events", &[404])
            .header("Connection", "Upgrade")
            .header("Upgrade", "websocket")
            .header("Sec-WebSocket-Version", "13")
            .header("Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="),
        bad("GET", format!("{ss}/merit?dims=6"), &[422]).naming(&["dims"]),
        bad("GET", format!("{ss}/merit?dims=0,0"), &[422]).naming(&["dims"]),
        bad("GET", format!("{ss}/merit?at=1,2"), &[422]).naming(&["at"]),
        bad("GET", "/api/sessions/nope/merit", &[404]),
        bad("GET", format!("{ss}/ecvd?trial=0"), &[422]).naming(&["trial"]),
        bad("GET", format!("{ss}/ecvd?trial=99"), &[404]).naming(&["trial"]),
        bad("GET", format!("{ss}/ecvd?format=obj"), &[422]).naming(&["format"]),
        bad("GET", format!("{ss}/ecvd?camera=nope"), &[404]).naming(&["nope"]),
        bad("GET", "/api/sessions/nope/ecvd", &[404]),
        bad("POST", format!("{ss}/grasps"), &[422]).json("{\"grasps\": []}").naming(&["grasps"]),
        bad("POST", format!("{ss}/grasps"), &[400, 422])
            .json("{\"grasps\": [{\"x\": [0, 0, 0.1], \"reward\": 0.5}]}"),
        bad("POST", format!("{ss}/grasps"), &[422])
            .json("{\"grasps\": [{\"x\": [0, 0, 0.1, 0, 0, 0], \"reward\": 0.5}, {\"x\": [9, 0, 0.1, 0, 0, 0], \"reward\": 0.5}]}")
            .naming(&["grasps[1]"]),
        bad("POST", format!("{ss}/grasps"), &[422])
            .json("{\"grasps\": [{\"x\": [0, 0, 0.1, 0, 0, 0], \"reward\": -0.1}]}")
            .naming(&["reward"]),
        bad("POST", format!("{ss}/grasps"), &[400]).json("{\"grasps\": [{\"x\": [0, 0, 0.1, 0, 0, NaN]}]}"),
        bad("POST", format!("{ss}/grasps"), &[422]).body("text/csv", "x,y\n1,2\n").naming(&["CSV"]),
        bad("POST", format!("{ss}/grasps"), &[415]).body("text/plain", "x,y,z,rx,ry,rz,reward\n"),
        bad("POST", "/api/sessions/nope/grasps", &[404]).json("{\"grasps\": [{\"x\": [0, 0, 0.1, 0, 0, 0], \"reward\": 0.5}]}"),
        // Unknown routes.
        bad("GET", "/api/nothing", &[404]),
        bad("POST", "/api/nothing", &[404]).json("{}"),
    ];
    // An oversized body, declared and undeclared (chunked), on every route that takes one,
    // and declared on every other: refused with the limit named before anything runs.
    let routes = [
        "/api/learners".to_owned(),
        format!("{l}/ask"),
        format!("{l}/tell"),
        "/api/scenes".to_owned(),
        "/api/scenes/paddle/ecvd".to_owned(),
        "/api/demonstrations".to_owned(),
        "/api/motions/plan".to_owned(),
        "/api/sessions".to_owned(),
        format!("{ss}/trials"),
        format!("{ss}/runs"),
        format!("{ss}/runs/{run}/stop"),
        format!("{ss}/grasps"),
        "/api/runs/stop".to_owned(),
    ];
    let declared = (LIMIT + 1).to_string();
    for path in routes {
        let content_type = if path == "/api/demonstrations" {
            "multipart/form-data; boundary=B"
        } else {
            JSON
        };
        v.push(
            bad("POST", path.clone(), &[413])
                .header("Content-Type", content_type)
                .header("Content-Length", &declared)
                .untyped(b"{".to_vec())
                .naming(&["8388608"]),
        );
        v.push(
            bad("POST", path, &[413])
                .header("Content-Type", content_type)
                .header("Transfer-Encoding", "chunked")
                .untyped(chunked(LIMIT + 64 * 1024))
                .naming(&["8388608"]),
        );
    }
    for path in [
        "/api/health".to_owned(),
        "/api/learners".to_owned(),
        format!("{ss}/trials"),
        format!("{l}/merit"),
    ] {
        v.push(
            bad("GET", path, &[413])
                .header("Content-Length", &declared)
                .untyped(b"{".to_vec())
                .naming(&["8388608"]),
        );
    }
    for path in [l.clone(), ss.clone()] {
        v.push(
            bad("DELETE", path.clone(), &[413])
                .header("Content-Length", &declared)
                .untyped(b"{".to_vec()),
        );
        v.push(
            bad("DELETE", path, &[413])
                .header("Transfer-Encoding", "chunked")
                .untyped(chunked(LIMIT + 64 * 1024))
                .naming(&["8388608"]),
        );
    }
    v
}

fn multipart(file_name: &str, content: &str) -> Vec<u8> {
    format!(
        "--B\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{file_name}\"\r\n\
         Content-Type: application/octet-stream\r\n\r\n{content}\r\n--B--\r\n"
    )
    .into_bytes()
}

fn plan_body(demo: &str, orientation: &str, dt: &str) -> String {
    format!(
        "{{\"demonstration\": \"{demo}\", \"start\": {{\"position\": [0.4, 0, 0.5], \"orientation\": [1, 0, 0, 0]}}, \
         \"grasp\": {{\"position\": [0.6, 0, 0.2], \"orientation\": {orientation}}}, \"params\": {{\"dt\": {dt}}}}}"
    )
}

/// `len` bytes of JSON-ish text as one HTTP chunk after another, without a declared length.
fn chunked(len: usize) -> Vec<u8> {
    let piece = vec![b' '; 64 * 1024];
    let mut out = Vec::with_capacity(len + len / 1000);
    let mut sent = 0;
    while sent < len {
        out.extend_from_slice(format!("{:x}\r\n", piece.len()).as_bytes());
        out.extend_from_slice(&piece);
        out.extend_from_slice(b"\r\n");
        sent += piece.len();
    }
    out.extend_from_slice(b"0\r\n\r\n");
    out
}

#[test]
fn malformed_and_oversized_input_on_every_route_is_refused_by_name_and_changes_nothing() {
    let data = tempfile::tempdir().unwrap();
    let s = Server::start(data.path());
    let (status, learner) = s.post("/api/learners", &json!({"bounds": [[0.0, 1.0]]}));
    assert_eq!(status, 201, "{learner}");
    let learner = learner["id"].as_str().unwrap().to_owned();
    let (status, told) = s.post(
        &format!("/api/learners/{learner}/tell"),
        &json!({"x": [0.25], "reward": 0.5}),
    );
    assert_eq!(status, 200, "{told}");
    let (status, session) = s.post("/api/sessions", &json!({"scene": "wooden-box", "seed": 3}));
    assert_eq!(status, 201, "{session}");
    let session = session["id"].as_str().unwrap().to_owned();
    let (status, run) = s.post(
        &format!("/api/sessions/{session}/runs"),
        &json!({"trials": 1}),
    );
    assert_eq!(status, 202, "{run}");
    let run = run["id"].as_str().unwrap().to_owned();
    loop {
        let (_, r) = s.get(&format!("/api/sessions/{session}/runs/{run}"));
        if r["state"] != "running" {
            assert_eq!(r["state"], "finished", "{r}");
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let csv = grasplab::motion::generator::reach_to_grasp_csv();
    let (status, demo) = s.upload("/api/demonstrations", "reach.csv", csv.as_bytes());
    assert_eq!(status, 201, "{demo}");
    let demo = demo["id"].as_str().unwrap().to_owned();

    let before = snapshot(&s, data.path());
    let inputs = bad_inputs(&learner, &session, &run, &demo);
    let wrong: Vec<String> = inputs.iter().filter_map(|b| refused(&s, b).err()).collect();
    assert!(
        wrong.is_empty(),
        "{} of {} answers wrong:\n{}",
        wrong.len(),
        inputs.len(),
        wrong.join("\n")
    );
    let after = snapshot(&s, data.path());
    assert_eq!(before, after, "a refused request changed the lab");
    let (_, detail) = s.get(&format!("/api/learners/{learner}"));
    assert_eq!(detail["observations"].as_array().unwrap().len(), 1);
    eprintln!(
        "robustness: {} malformed or oversized requests, every one refused with a JSON 4xx and \
         nothing changed",
        inputs.len()
    );

    // A file name is a label, never a path: a good file with a traversing name is stored in
    // the database under that name, and no file appears where the name points.
    let (status, v) = s.upload(
        "/api/demonstrations",
        "../../../../tmp/grasplab-escape.csv",
        csv.as_bytes(),
    );
    assert_eq!(status, 201, "{v}");
    assert_eq!(v["file_name"], "../../../../tmp/grasplab-escape.csv");
    assert!(!Path::new("/tmp/grasplab-escape.csv").exists());
    let mut files = BTreeSet::new();
    list_files(data.path(), data.path(), &mut files);
    assert!(files.iter().all(|f| !f.contains("escape")), "{files:?}");
}
