//! Black-box tests of the Rerun side of the real `grasplab` binary: the web viewer's files
//! under `/viewer/`, each session's live recording served over gRPC at its `rerun_url` (again
//! after a restart), the `.rrd` growing per trial, and the session's ECVD cloud.

use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use api_tests::Server;
use serde_json::{Value, json};

/// GET with the headers of the answer (the `Server` helpers give bodies only).
fn get_with_headers(
    s: &Server,
    path: &str,
    if_none_match: Option<&str>,
) -> (u16, ureq::http::HeaderMap, Vec<u8>) {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .max_redirects(0)
        .timeout_global(Some(Duration::from_secs(60)))
        .build()
        .into();
    let mut req = agent.get(format!("{}{path}", s.url));
    if let Some(tag) = if_none_match {
        req = req.header("if-none-match", tag);
    }
    let mut res = req.call().unwrap_or_else(|e| panic!("GET {path}: {e}"));
    let status = res.status().as_u16();
    let headers = res.headers().clone();
    let body = res
        .body_mut()
        .with_config()
        .limit(128 * 1024 * 1024)
        .read_to_vec()
        .unwrap_or_default();
    (status, headers, body)
}

fn header<'a>(headers: &'a ureq::http::HeaderMap, name: &str) -> &'a str {
    headers
        .get(name)
        .unwrap_or_else(|| panic!("no {name} header"))
        .to_str()
        .unwrap()
}

#[test]
fn the_web_viewer_is_served_under_viewer() {
    let s = Server::start_temp();
    let (status, headers, body) = get_with_headers(&s, "/viewer/", None);
    assert_eq!(status, 200);
    assert!(header(&headers, "content-type").starts_with("text/html"));
    let html = String::from_utf8_lossy(&body);
    assert!(body.len() > 5_000, "index.html is {} bytes", body.len());
    // Relative references: they resolve under /viewer/.
    assert!(html.contains("src=\"re_viewer.js\""), "{html:.300}");
    assert!(html.contains("./re_viewer_bg.wasm"));

    let (status, headers, wasm) = get_with_headers(&s, "/viewer/re_viewer_bg.wasm", None);
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), "application/wasm");
    assert!(wasm.len() > 10_000_000, "the wasm is {} bytes", wasm.len());
    assert_eq!(&wasm[..4], b"\0asm");
    assert_eq!(header(&headers, "cache-control"), "no-cache");
    let tag = header(&headers, "etag").to_owned();
    let (status, _, body) = get_with_headers(&s, "/viewer/re_viewer_bg.wasm", Some(&tag));
    assert_eq!(status, 304, "an unchanged wasm is not sent again");
    assert!(body.is_empty());

    let (status, headers, js) = get_with_headers(&s, "/viewer/re_viewer.js", None);
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), "text/javascript");
    assert!(js.len() > 100_000, "re_viewer.js is {} bytes", js.len());
    let (status, headers, _) = get_with_headers(&s, "/viewer/sw.js", None);
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), "text/javascript");
    let (status, headers, _) = get_with_headers(&s, "/viewer/favicon.ico", None);
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), "image/x-icon");

    let (status, headers, _) = get_with_headers(
        &s,
        "/viewer?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A1%2Fproxy",
        None,
    );
    assert_eq!(status, 308);
    assert_eq!(
        header(&headers, "location"),
        "/viewer/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A1%2Fproxy"
    );
    let (status, v) = s.get("/viewer/secret.txt");
    assert_eq!(status, 404, "{v}");

    let (_, api) = s.get("/api/openapi.json");
    let paths = api["paths"].as_object().unwrap();
    assert!(paths.contains_key("/api/sessions/{id}/ecvd"));
    assert!(
        paths.keys().all(|p| p.starts_with("/api/")),
        "the viewer's files are not API"
    );
}

/// The gRPC address in a session's `rerun_url`, checked for shape.
fn grpc_addr(session: &Value) -> SocketAddr {
    let url = session["rerun_url"]
        .as_str()
        .unwrap_or_else(|| panic!("no rerun_url in {session}"));
    url.strip_prefix("rerun+http://127.0.0.1:")
        .and_then(|s| s.strip_suffix("/proxy"))
        .unwrap_or_else(|| panic!("{url} is not rerun+http://127.0.0.1:PORT/proxy"));
    url["rerun+http://".len()..url.len() - "/proxy".len()]
        .parse()
        .unwrap()
}

fn connects(addr: SocketAddr) -> bool {
    TcpStream::connect_timeout(&addr, Duration::from_secs(5)).is_ok()
}

#[test]
fn each_session_is_served_over_grpc_and_again_after_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let s = Server::start(dir.path());
    let (status, session) = s.post("/api/sessions", &json!({"scene": "wooden-box", "seed": 4}));
    assert_eq!(status, 201, "{session}");
    let id = session["id"].as_str().unwrap().to_owned();
    let addr = grpc_addr(&session);
    assert!(connects(addr), "nothing listens at {addr}");
    let (_, other) = s.post("/api/sessions", &json!({"scene": "wooden-box", "seed": 5}));
    assert_ne!(grpc_addr(&other), addr, "one server per session");
    let (_, listed) = s.get("/api/sessions");
    assert!(
        listed
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v["id"] == id.as_str() && v["rerun_url"] == session["rerun_url"])
    );

    let rrd = std::path::PathBuf::from(session["recording"].as_str().unwrap());
    let before = std::fs::metadata(&rrd).unwrap().len();
    let (status, trial) = s.post(&format!("/api/sessions/{id}/trials"), &json!({}));
    assert_eq!(status, 201, "{trial}");
    let after = std::fs::metadata(&rrd).unwrap().len();
    assert!(
        after > before,
        "the .rrd grows with a trial: {before} → {after}"
    );
    assert!(connects(addr), "the server still listens after the trial");

    // The session's cloud is the scene's as placed in trial 1 (seed 4 · 10000 + 1).
    let (status, cloud) = s.get(&format!("/api/sessions/{id}/ecvd"));
    assert_eq!(status, 200, "{cloud}");
    let (_, scene_cloud) = s.get("/api/scenes/wooden-box/ecvd?seed=40001");
    assert_eq!(cloud["frame"], "world");
    assert!(cloud["count"].as_u64().unwrap() > 50, "{}", cloud["count"]);
    assert_eq!(cloud, scene_cloud);
    let (status, next) = s.get(&format!("/api/sessions/{id}/ecvd?trial=2"));
    assert_eq!(status, 200);
    assert_ne!(next, cloud, "trial 2 is placed anew");
    // A trial beyond the next and an unknown camera name nothing: 404, naming it.
    let (status, v) = s.get(&format!("/api/sessions/{id}/ecvd?trial=3"));
    assert_eq!(status, 404, "{v}");
    assert!(v["message"].as_str().unwrap().contains("trial"), "{v}");
    let (status, v) = s.get(&format!("/api/sessions/{id}/ecvd?camera=nope"));
    assert_eq!(status, 404, "{v}");
    assert!(v["message"].as_str().unwrap().contains("nope"), "{v}");
    let (status, _) = s.get("/api/sessions/nope/ecvd");
    assert_eq!(status, 404);

    // After kill -9 the sessions are rebuilt, each with a server of its own again.
    s.kill();
    let s = Server::start(dir.path());
    let (status, again) = s.get(&format!("/api/sessions/{id}"));
    assert_eq!(status, 200, "{again}");
    let addr = grpc_addr(&again);
    assert!(
        connects(addr),
        "nothing listens at {addr} after the restart"
    );
}
