//! The browser dashboard: the files `build.rs` built from `web/` with Vite, embedded in the
//! binary and served at `/` (hash routing, so no path falls back to `index.html`). Any other path
//! — and every unknown `/api/...` one — answers the API's JSON 404.

use axum::http::{HeaderValue, Method, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};

use super::error::ApiError;

/// Every built file: its URL path (`/index.html`, `/assets/index-3f2a.js`, ...) and its bytes.
static ASSETS: &[(&str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/dashboard_assets.rs"));

/// The content type of a built file, by extension.
fn content_type(path: &str) -> &'static str {
    match path.rsplit_once('.').map(|(_, ext)| ext) {
        Some("html") => "text/html; charset=utf-8",
        Some("js" | "mjs") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("json" | "map") => "application/json",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("ico") => "image/x-icon",
        Some("wasm") => "application/wasm",
        Some("woff2") => "font/woff2",
        Some("txt") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// The built file at `path` (`/` is `/index.html`).
fn asset(path: &str) -> Option<(&'static str, &'static [u8])> {
    let path = if path == "/" { "/index.html" } else { path };
    ASSETS
        .iter()
        .find(|(p, _)| *p == path)
        .map(|&(p, bytes)| (p, bytes))
}

/// The router's fallback: a dashboard file for GET/HEAD of a built path, else the JSON 404.
pub async fn serve(method: Method, uri: Uri) -> Response {
    let path = uri.path();
    let found = (method == Method::GET || method == Method::HEAD)
        .then(|| asset(path))
        .flatten();
    let Some((name, bytes)) = found else {
        return ApiError::no_route(path).into_response();
    };
    // Vite names the bundle files by content hash, so they never change under one name; the
    // page itself must be re-read to pick up a new build.
    let cache = if name.starts_with("/assets/") {
        "public, max-age=31536000, immutable"
    } else {
        "no-cache"
    };
    let mut response = (StatusCode::OK, bytes).into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(content_type(name)),
    );
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static(cache));
    response
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{call_raw, request, send, test_app};
    use axum::http::StatusCode;

    #[tokio::test]
    async fn the_page_and_its_bundle_are_served_with_their_types() {
        let (app, _) = test_app();
        let res = tower::ServiceExt::oneshot(app.clone(), request("GET", "/", ""))
            .await
            .unwrap();
        assert_eq!(res.status(), StatusCode::OK);
        assert_eq!(res.headers()["content-type"], "text/html; charset=utf-8");
        let (_, body) = call_raw(&app, request("GET", "/", "")).await;
        let html = String::from_utf8(body).unwrap();
        assert!(html.contains("GraspLab"), "{html}");
        let script = html
            .split("src=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .expect("index.html loads a script");
        assert!(
            script.starts_with("/assets/") && script.ends_with(".js"),
            "{script}"
        );
        let res = tower::ServiceExt::oneshot(app.clone(), request("GET", script, ""))
            .await
            .unwrap();
        assert_eq!(res.status(), StatusCode::OK);
        assert_eq!(
            res.headers()["content-type"],
            "text/javascript; charset=utf-8"
        );
        assert!(
            res.headers()["cache-control"]
                .to_str()
                .unwrap()
                .contains("immutable")
        );
    }

    #[tokio::test]
    async fn unknown_paths_stay_json_404s() {
        let (app, _) = test_app();
        for path in ["/api/nothing", "/nothing.js", "/sessions/abc"] {
            let (s, v) = send(&app, "GET", path, "").await;
            assert_eq!(
                (s, v["error"].as_str()),
                (StatusCode::NOT_FOUND, Some("not_found")),
                "{path}"
            );
        }
        let (s, _) = send(&app, "POST", "/", "").await;
        assert_eq!(s, StatusCode::NOT_FOUND, "the page is read-only");
    }

    /// The dashboard's API types are generated from `web/src/api/openapi.json`; this fails when
    /// that committed copy no longer matches the routes the server has.
    #[test]
    fn the_committed_openapi_document_matches_the_server() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/src/api/openapi.json");
        let committed: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
        )
        .expect("the committed OpenAPI is JSON");
        let served = serde_json::to_value(super::super::openapi()).unwrap();
        assert!(
            committed == served,
            "web/src/api/openapi.json differs from the server's OpenAPI document; regenerate it \
             with `cargo run -p grasplab -- openapi > web/src/api/openapi.json` and rebuild"
        );
    }
}
