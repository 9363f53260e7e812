//! The HTTP API: axum routes, JSON DTOs and errors, and the OpenAPI document.
//!
//! Only this module knows the wire format; handlers translate DTOs to lab calls and run any
//! blocking work (search, SQLite commits) on the blocking pool.

mod access;
mod dashboard;
mod demonstrations;
mod error;
mod health;
mod json;
mod learners;
mod motions;
mod openapi;
mod runs;
mod scenes;
mod sessions;
#[cfg(test)]
mod test_support;
mod viewer;

pub use access::{AccessError, AccessPolicy, MIN_TOKEN_CHARS, Token, TokenSource, token_for};
pub use error::{ApiError, ErrorBody};

use crate::lab::{Demonstrations, Learners};
use crate::scene::SceneLibrary;
use crate::session::{BackendFactory, RobotFactory, Sessions};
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
    /// Shipped and uploaded scenes.
    pub scenes: Arc<SceneLibrary>,
    /// The grasp sessions.
    pub sessions: Arc<Sessions>,
    /// Who may change the lab (open by default: loopback without a token).
    pub access: Arc<AccessPolicy>,
}

impl AppState {
    /// Loads every hosted learner, demonstration and session from `store`, with `scenes` to
    /// serve; sessions get their robots from the real backends.
    pub fn load(
        store: Arc<crate::store::Store>,
        scenes: SceneLibrary,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        Self::load_with_factory(store, scenes, Arc::new(BackendFactory::default()))
    }

    /// Like [`load`](Self::load), with the sessions' robots from `factory`.
    pub fn load_with_factory(
        store: Arc<crate::store::Store>,
        scenes: SceneLibrary,
        factory: Arc<dyn RobotFactory>,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        Self::load_with_sinks(store, scenes, factory, Default::default())
    }

    /// Like [`load_with_factory`](Self::load_with_factory), the session recordings streaming to
    /// `sinks` besides their files (a gRPC server each, a viewer to push to).
    pub fn load_with_sinks(
        store: Arc<crate::store::Store>,
        scenes: SceneLibrary,
        factory: Arc<dyn RobotFactory>,
        sinks: crate::telemetry::RecordingSinks,
    ) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        let learners = Arc::new(Learners::load(store.clone())?);
        let demonstrations = Arc::new(Demonstrations::load(store.clone())?);
        let scenes = Arc::new(scenes);
        let sessions = Arc::new(Sessions::load_with_sinks(
            store.clone(),
            learners.clone(),
            demonstrations.clone(),
            scenes.clone(),
            factory,
            sinks,
        )?);
        Ok(Self {
            learners,
            demonstrations,
            started: Instant::now(),
            scenes,
            sessions,
            access: Arc::new(AccessPolicy::default()),
        })
    }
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
        .routes(routes!(scenes::list_scenes, scenes::create_scene))
        .routes(routes!(scenes::get_scene))
        .routes(routes!(scenes::get_ecvd, scenes::upload_ecvd))
        .routes(routes!(
            demonstrations::upload_demonstration,
            demonstrations::list_demonstrations
        ))
        .routes(routes!(demonstrations::get_demonstration))
        .routes(routes!(motions::plan_motion))
        .routes(routes!(sessions::create_session, sessions::list_sessions))
        .routes(routes!(sessions::get_session, sessions::delete_session))
        .routes(routes!(sessions::run_trial, sessions::list_trials))
        .routes(routes!(sessions::get_trial))
        .routes(routes!(sessions::enter_reward))
        .routes(routes!(sessions::start_run))
        .routes(routes!(sessions::get_run))
        .routes(routes!(sessions::stop_run))
        .routes(routes!(sessions::events))
        .routes(routes!(sessions::merit))
        .routes(routes!(sessions::upload_grasps))
        .routes(routes!(runs::stop_all_runs))
        .routes(routes!(runs::estop))
        .routes(routes!(sessions::get_ecvd))
}

/// The OpenAPI document of every route.
pub fn openapi() -> utoipa::openapi::OpenApi {
    exact(routes().split_for_parts().1)
}

/// `api` with what the annotations leave out: the error answers every route gives by its
/// shape, and the bodies a route may go without.
fn exact(mut api: utoipa::openapi::OpenApi) -> utoipa::openapi::OpenApi {
    openapi::complete(&mut api);
    openapi::make_body_optional(&mut api, "/api/learners/{id}/ask");
    api
}

/// Answers 413 at once to a request whose declared length exceeds the limit, instead of
/// reading the body first. Bodies without a declared length are cut off while read.
async fn refuse_oversized(
    req: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    use axum::response::IntoResponse;
    let declared = req
        .headers()
        .get(axum::http::header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    match declared {
        Some(n) if n > MAX_BODY_BYTES as u64 => ApiError::new(
            axum::http::StatusCode::PAYLOAD_TOO_LARGE,
            "payload_too_large",
            format!("request body of {n} bytes exceeds the limit of {MAX_BODY_BYTES} bytes"),
        )
        .into_response(),
        _ => next.run(req).await,
    }
}

/// The application router.
pub fn app(state: AppState) -> Router {
    let access = state.access.clone();
    let (router, api) = routes().split_for_parts();
    let api = Arc::new(exact(api));
    let router = router
        .merge(viewer::routes())
        .route(
            "/api/openapi.json",
            axum::routing::get(move || {
                let api = api.clone();
                async move { axum::Json((*api).clone()) }
            }),
        )
        .fallback(dashboard::serve)
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(axum::middleware::from_fn(refuse_oversized))
        // The token is checked before a body is read or its size judged.
        .layer(axum::middleware::from_fn_with_state(
            access.clone(),
            access::require_token,
        ))
        .layer(tower_http::trace::TraceLayer::new_for_http());
    // Without allowed origins no CORS header is sent, so browsers keep other origins' pages
    // from reading answers and from sending anything but simple requests (which need the token
    // anyway when the server is reachable from elsewhere).
    let router = if access.allowed_origins.is_empty() {
        router
    } else {
        router.layer(
            tower_http::cors::CorsLayer::new()
                .allow_origin(access.allowed_origins.clone())
                .allow_methods([
                    axum::http::Method::GET,
                    axum::http::Method::POST,
                    axum::http::Method::DELETE,
                ])
                .allow_headers([
                    axum::http::header::AUTHORIZATION,
                    axum::http::header::CONTENT_TYPE,
                ]),
        )
    };
    router.with_state(state)
}

#[cfg(test)]
mod tests {
    use super::test_support::{send, test_app};
    use axum::http::StatusCode;

    #[tokio::test]
    async fn errors_have_the_stable_shape_and_name_the_field() {
        let (app, _) = test_app();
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
    async fn openapi_lists_every_learner_and_session_route() {
        let (app, _) = test_app();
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
            "/api/sessions",
            "/api/sessions/{id}",
            "/api/sessions/{id}/trials",
            "/api/sessions/{id}/trials/{n}",
            "/api/sessions/{id}/trials/{n}/reward",
            "/api/sessions/{id}/runs",
            "/api/sessions/{id}/runs/{run}",
            "/api/sessions/{id}/runs/{run}/stop",
            "/api/sessions/{id}/events",
            "/api/sessions/{id}/merit",
            "/api/sessions/{id}/grasps",
            "/api/sessions/{id}/ecvd",
        ] {
            assert!(paths.contains_key(p), "missing {p}");
        }
    }
}
