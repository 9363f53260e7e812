//! The Rerun web viewer under `/viewer/`: the files `re_web_viewer_server` ships (built into
//! this binary), served as its own server serves them, so that
//! `/viewer/?url=rerun%2Bhttp://HOST:PORT/proxy` opens a session's live recording.
//!
//! Not in the OpenAPI document: these are a third-party web application's static files, not
//! API; README.md says how to open them. index.html loads its files by relative paths
//! (`re_viewer.js`, `./re_viewer_bg.wasm`), which is why `/viewer` redirects to `/viewer/`.

use std::sync::OnceLock;

use axum::Router;
use axum::extract::{Path, RawQuery};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Redirect, Response};
use axum::routing::get;
use re_web_viewer_server::WebViewerData;

use super::AppState;
use super::error::ApiError;

/// The viewer's routes.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/viewer", get(redirect))
        .route("/viewer/", get(index))
        .route("/viewer/{file}", get(file))
}

/// One file of the viewer: its bytes, content type and entity tag.
struct Asset {
    bytes: &'static [u8],
    content_type: &'static str,
    etag: HeaderValue,
}

/// The viewer's files by name, loaded once (the bytes are static in the binary; the tags are
/// hashes of them, so a rebuilt viewer is fetched anew).
fn assets() -> Result<&'static [(&'static str, Asset)], ApiError> {
    static ASSETS: OnceLock<Result<Vec<(&'static str, Asset)>, String>> = OnceLock::new();
    let loaded = ASSETS.get_or_init(|| {
        let data = WebViewerData::load(None).map_err(|e| e.to_string())?;
        // Kept for the whole process (its accessors borrow from it; the builtin files are
        // static bytes anyway).
        let data: &'static WebViewerData = Box::leak(Box::new(data));
        let files: [(&'static str, &'static [u8], &'static str); 8] = [
            ("index.html", data.index_html(), "text/html; charset=utf-8"),
            ("re_viewer.js", data.viewer_js(), "text/javascript"),
            ("re_viewer_bg.wasm", data.viewer_wasm(), "application/wasm"),
            ("sw.js", data.sw_js(), "text/javascript"),
            ("favicon.ico", data.favicon(), "image/x-icon"),
            ("apple-touch-icon.png", data.apple_touch_icon(), "image/png"),
            (
                "signed-in",
                data.signed_in_html(),
                "text/html; charset=utf-8",
            ),
            (
                "signed-out",
                data.signed_out_html(),
                "text/html; charset=utf-8",
            ),
        ];
        Ok(files
            .into_iter()
            .map(|(name, bytes, content_type)| {
                let etag = HeaderValue::from_str(&format!("\"{:016x}\"", fingerprint(bytes)))
                    .expect("hex is a valid header value");
                (
                    name,
                    Asset {
                        bytes,
                        content_type,
                        etag,
                    },
                )
            })
            .collect())
    });
    match loaded {
        Ok(files) => Ok(files.as_slice()),
        Err(e) => Err(ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "viewer_unavailable",
            format!("the web viewer's files could not be loaded: {e}"),
        )),
    }
}

/// A stable 64-bit FNV-1a hash of `bytes` (the same in every build of the same files).
fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// `/viewer` → `/viewer/`, keeping the query (the `url` to open).
async fn redirect(RawQuery(query): RawQuery) -> Redirect {
    match query {
        Some(q) => Redirect::permanent(&format!("/viewer/?{q}")),
        None => Redirect::permanent("/viewer/"),
    }
}

async fn index(headers: HeaderMap) -> Result<Response, ApiError> {
    serve("index.html", &headers)
}

async fn file(Path(name): Path<String>, headers: HeaderMap) -> Result<Response, ApiError> {
    serve(&name, &headers)
}

/// The file with its type and `Cache-Control: no-cache` plus an entity tag: the names carry no
/// content hash, so a browser revalidates on every load and gets 304 while the files are
/// unchanged — the 40 MB wasm is fetched once, and never stale after an upgrade.
fn serve(name: &str, headers: &HeaderMap) -> Result<Response, ApiError> {
    let Some((_, asset)) = assets()?.iter().find(|(n, _)| *n == name) else {
        return Err(ApiError::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("the web viewer has no file {name:?}"),
        ));
    };
    let cache = [
        (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
        (header::ETAG, asset.etag.clone()),
    ];
    let unchanged = headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|tags| {
            tags.split(',')
                .any(|t| t.trim() == "*" || asset.etag == t.trim())
        });
    if unchanged {
        return Ok((StatusCode::NOT_MODIFIED, cache).into_response());
    }
    let length = HeaderValue::from(asset.bytes.len());
    Ok((
        cache,
        [
            (
                header::CONTENT_TYPE,
                HeaderValue::from_static(asset.content_type),
            ),
            // index.html reads this for its download progress (Rerun's own server sends it).
            (
                header::HeaderName::from_static("rerun-final-length"),
                length,
            ),
        ],
        asset.bytes,
    )
        .into_response())
}

#[cfg(test)]
mod tests {
    use super::super::test_support::test_app;
    use axum::body::Body;
    use axum::http::{Request, StatusCode, header};
    use tower::ServiceExt;

    async fn get(app: &axum::Router, uri: &str, etag: Option<&str>) -> axum::response::Response {
        let mut req = Request::get(uri);
        if let Some(tag) = etag {
            req = req.header(header::IF_NONE_MATCH, tag);
        }
        app.clone()
            .oneshot(req.body(Body::empty()).unwrap())
            .await
            .unwrap()
    }

    #[tokio::test]
    async fn the_viewer_files_come_with_their_types_and_revalidate() {
        let (app, _) = test_app();
        let index = get(&app, "/viewer/", None).await;
        assert_eq!(index.status(), StatusCode::OK);
        assert_eq!(
            index.headers()[header::CONTENT_TYPE],
            "text/html; charset=utf-8"
        );
        let body = axum::body::to_bytes(index.into_body(), usize::MAX)
            .await
            .unwrap();
        let html = String::from_utf8_lossy(&body);
        assert!(html.contains("re_viewer.js"), "index.html loads the viewer");

        let wasm = get(&app, "/viewer/re_viewer_bg.wasm", None).await;
        assert_eq!(wasm.status(), StatusCode::OK);
        assert_eq!(wasm.headers()[header::CONTENT_TYPE], "application/wasm");
        assert_eq!(wasm.headers()[header::CACHE_CONTROL], "no-cache");
        let tag = wasm.headers()[header::ETAG].to_str().unwrap().to_owned();
        let bytes = axum::body::to_bytes(wasm.into_body(), usize::MAX)
            .await
            .unwrap();
        assert_eq!(&bytes[..4], b"\0asm", "a WebAssembly module");

        let again = get(&app, "/viewer/re_viewer_bg.wasm", Some(&tag)).await;
        assert_eq!(again.status(), StatusCode::NOT_MODIFIED);
        let js = get(&app, "/viewer/re_viewer.js", Some("\"other\"")).await;
        assert_eq!(js.status(), StatusCode::OK);
        assert_eq!(js.headers()[header::CONTENT_TYPE], "text/javascript");

        assert_eq!(
            get(&app, "/viewer/nope.txt", None).await.status(),
            StatusCode::NOT_FOUND
        );
        let redirect = get(&app, "/viewer?url=rerun%2Bhttp%3A%2F%2Fh%3A1%2Fproxy", None).await;
        assert_eq!(redirect.status(), StatusCode::PERMANENT_REDIRECT);
        assert_eq!(
            redirect.headers()[header::LOCATION],
            "/viewer/?url=rerun%2Bhttp%3A%2F%2Fh%3A1%2Fproxy"
        );
    }

    #[test]
    fn the_fingerprint_is_fnv1a() {
        assert_eq!(super::fingerprint(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(super::fingerprint(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
