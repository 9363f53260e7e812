//! The in-process harness of the HTTP layer's tests: one app on an in-memory store, one way to
//! send a request and read its answer.

use std::path::Path;
use std::sync::Arc;

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode};
use serde_json::Value;
use tower::ServiceExt;

use super::{AccessPolicy, AppState, app};
use crate::scene::SceneLibrary;
use crate::store::Store;

/// The app on an in-memory store with the shipped scenes, and the store for checking what was
/// committed.
pub fn test_app() -> (Router, Arc<Store>) {
    app_with_scenes(SceneLibrary::shipped())
}

/// The app on an in-memory store with the shipped scenes and `data` as the uploads' directory.
pub fn test_app_with_data(data: &Path) -> (Router, Arc<Store>) {
    let builtin = SceneLibrary::shipped_dir();
    app_with_scenes(SceneLibrary::new(builtin, Some(data)))
}

fn app_with_scenes(scenes: SceneLibrary) -> (Router, Arc<Store>) {
    app_with_access(scenes, AccessPolicy::default())
}

/// The app on an in-memory store with the shipped scenes, demanding what `access` demands.
pub fn test_app_with_access(access: AccessPolicy) -> (Router, Arc<Store>) {
    app_with_access(SceneLibrary::shipped(), access)
}

fn app_with_access(scenes: SceneLibrary, access: AccessPolicy) -> (Router, Arc<Store>) {
    let store = Arc::new(Store::in_memory().expect("in-memory store"));
    let mut state = AppState::load(store.clone(), scenes).expect("app state");
    state.access = Arc::new(access);
    (app(state), store)
}

/// A request with a JSON content type (`body` may be empty for GET and DELETE).
pub fn request(method: &str, uri: &str, body: impl Into<Body>) -> Request<Body> {
    Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(body.into())
        .expect("a well-formed request")
}

/// Sends `req` and returns the status and the raw body.
pub async fn call_raw(app: &Router, req: Request<Body>) -> (StatusCode, Vec<u8>) {
    let res = app
        .clone()
        .oneshot(req)
        .await
        .expect("the router is infallible");
    let status = res.status();
    let bytes = axum::body::to_bytes(res.into_body(), usize::MAX)
        .await
        .expect("a readable body");
    (status, bytes.to_vec())
}

/// Sends `req` and returns the status and the body as JSON (`Null` when it is not JSON).
pub async fn call(app: &Router, req: Request<Body>) -> (StatusCode, Value) {
    let (status, bytes) = call_raw(app, req).await;
    (status, json(&bytes))
}

/// Sends a JSON request built from its parts: see [`request`] and [`call`].
pub async fn send(
    app: &Router,
    method: &str,
    uri: &str,
    body: impl Into<Body>,
) -> (StatusCode, Value) {
    call(app, request(method, uri, body)).await
}

/// `bytes` as JSON, or `Null` when they are not JSON.
pub fn json(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes).unwrap_or(Value::Null)
}
