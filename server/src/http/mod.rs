//! The HTTP API: axum routes, JSON DTOs and errors, and the OpenAPI document.
//!
//! Only this module knows the wire format; handlers translate DTOs to lab calls and run any
//! blocking work (search, SQLite commits) on the blocking pool.

mod demonstrations;
mod error;
mod health;
mod json;
mod learners;
mod motions;

pub use error::{ApiError, ErrorBody};

use crate::lab::{Demonstrations, Learners};
use axum::Router;
use axum::extract::DefaultBodyLimit;
use std::sync::Arc;
use std::time::Instant;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

/// Largest accepted request body (8 MiB): room for thousands of prior observations.
pub const MAX_BODY_BYTES: usize = 8 * 1024 * 1024;

/// What every handler can reach.
#[derive(Clone)]
pub struct AppState {
    /// The hosted learners.
    pub learners: Arc<Learners>,
    /// The uploaded demonstrations and their skills.
    pub demonstrations: Arc<Demonstrations>,
    /// When the server started.
    pub started: Instant,
}

#[derive(OpenApi)]
#[openapi(info(
    title = "GraspLab",
    description = "Lab server for learning robot grasps: CGB learner, DMP controller, robots."
))]
struct ApiDoc;

fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(health::health))
        .routes(routes!(learners::create_learner, learners::list_learners))
        .routes(routes!(learners::get_learner, learners::delete_learner))
        .routes(routes!(learners::ask))
        .routes(routes!(learners::tell))
        .routes(routes!(learners::merit))
        .routes(routes!(
            demonstrations::upload_demonstration,
            demonstrations::list_demonstrations
        ))
        .routes(routes!(demonstrations::get_demonstration))
        .routes(routes!(motions::plan_motion))
}

/// The OpenAPI document of every route.
pub fn openapi() -> utoipa::openapi::OpenApi {
    routes().split_for_parts().1
}

/// The application router.
pub fn app(state: AppState) -> Router {
    let (router, api) = routes().split_for_parts();
    let api = Arc::new(api);
    router
        .route(
            "/api/openapi.json",
            axum::routing::get(move || {
                let api = api.clone();
                async move { axum::Json((*api).clone()) }
            }),
        )
        .fallback(|uri: axum::http::Uri| async move { ApiError::no_route(uri.path()) })
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(tower_http::trace::TraceLayer::new_for_http())
        .with_state(state)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::Store;
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use tower::ServiceExt;

    fn test_app() -> Router {
        let store = Arc::new(Store::in_memory().unwrap());
        app(AppState {
            learners: Arc::new(Learners::load(store.clone()).unwrap()),
            demonstrations: Arc::new(Demonstrations::load(store).unwrap()),
            started: Instant::now(),
        })
    }

    async fn send(
        app: &Router,
        method: &str,
        uri: &str,
        body: &str,
    ) -> (StatusCode, serde_json::Value) {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .header("content-type", "application/json")
            .body(Body::from(body.to_owned()))
            .unwrap();
        let res = app.clone().oneshot(req).await.unwrap();
        let status = res.status();
        let bytes = axum::body::to_bytes(res.into_body(), usize::MAX)
            .await
            .unwrap();
        let v = serde_json::from_slice(&bytes).unwrap_or(serde_json::Value::Null);
        (status, v)
    }

    #[tokio::test]
    async fn errors_have_the_stable_shape_and_name_the_field() {
        let app = test_app();
        let (s, v) = send(&app, "POST", "/api/learners", "{\"bounds\": [[0, 1]").await;
        assert_eq!(s, StatusCode::BAD_REQUEST);
        assert_eq!(v["error"], "malformed_json");
        let (s, v) = send(&app, "POST", "/api/learners", r#"{"bounds": [[1, 0]]}"#).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
        assert!(v["message"].as_str().unwrap().contains("bounds[0]"), "{v}");
        let (s, v) = send(
            &app,
            "POST",
            "/api/learners",
            r#"{"bounds": [[0, 1]], "kernel_width": [1]}"#,
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
        assert!(
            v["message"].as_str().unwrap().contains("kernel_width"),
            "{v}"
        );
        let (s, v) = send(&app, "POST", "/api/learners/nope/ask", "{}").await;
        assert_eq!(s, StatusCode::NOT_FOUND);
        assert_eq!(v["error"], "not_found");
        let (s, _) = send(&app, "GET", "/api/nothing", "").await;
        assert_eq!(s, StatusCode::NOT_FOUND);
    }

    #[tokio::test]
    async fn openapi_lists_every_learner_route() {
        let app = test_app();
        let (s, v) = send(&app, "GET", "/api/openapi.json", "").await;
        assert_eq!(s, StatusCode::OK);
        let paths = v["paths"].as_object().unwrap();
        for p in [
            "/api/health",
            "/api/learners",
            "/api/learners/{id}",
            "/api/learners/{id}/ask",
            "/api/learners/{id}/tell",
            "/api/learners/{id}/merit",
        ] {
            assert!(paths.contains_key(p), "missing {p}");
        }
    }
}
