//! `GET /api/health`: liveness and a few counters.

use super::AppState;
use axum::Json;
use axum::extract::State;
use serde::Serialize;

/// The server's health.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Health {
    /// Always `ok` when the server answers.
    pub status: &'static str,
    /// The server's version.
    pub version: &'static str,
    /// Seconds since the server started.
    pub uptime_s: f64,
    /// Number of hosted learners.
    pub learners: usize,
    /// Whether changes and WebSocket upgrades need the access token (README, "Access").
    pub token_required: bool,
}

/// Liveness probe.
#[utoipa::path(get, path = "/api/health", tag = "server",
    responses((status = 200, description = "The server is up", body = Health)))]
pub async fn health(State(state): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
        uptime_s: state.started.elapsed().as_secs_f64(),
        learners: state.learners.len(),
        token_required: state.access.token.is_some(),
    })
}
