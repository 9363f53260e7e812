//! The emergency stop: ask every active background run of every session to stop.

use axum::Json;
use axum::extract::State;
use serde::Serialize;
use utoipa::ToSchema;

use super::AppState;
use super::error::ApiError;
use super::sessions::{RunOut, run_out};

/// A run the emergency stop reached.
#[derive(Debug, Serialize, ToSchema)]
pub struct StoppedRunOut {
    /// The session it belongs to.
    pub session: String,
    /// The run, with `stop_requested` set.
    pub run: RunOut,
}

/// What the emergency stop did.
#[derive(Debug, Serialize, ToSchema)]
pub struct StopAllOut {
    /// Every run that was active, each now asked to stop after its current trial.
    pub stopped: Vec<StoppedRunOut>,
}

/// Stop every active run of every session after its current trial (the dashboard's emergency
/// stop). A single trial started with `POST /api/sessions/{id}/trials` runs to its end.
#[utoipa::path(post, path = "/api/runs/stop", tag = "sessions",
    responses((status = 200, description = "Every active run asked to stop", body = StopAllOut)))]
pub async fn stop_all_runs(
    State(state): State<AppState>,
    _: super::json::IgnoredBody,
) -> Result<Json<StopAllOut>, ApiError> {
    let mut stopped = Vec::new();
    for view in state.sessions.list() {
        let Some(run) = view.active_run else { continue };
        let session = state.sessions.get(&view.id)?;
        let run = session.stop_run(&run)?;
        stopped.push(StoppedRunOut {
            session: view.id.to_string(),
            run: run_out(&run),
        });
    }
    tracing::warn!(runs = stopped.len(), "emergency stop");
    Ok(Json(StopAllOut { stopped }))
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{send, test_app};
    use axum::http::StatusCode;
    use std::time::Duration;

    #[tokio::test]
    async fn the_emergency_stop_stops_every_sessions_run() {
        let (app, _) = test_app();
        let (s, v) = send(&app, "POST", "/api/runs/stop", "").await;
        assert_eq!(
            (s, v["stopped"].as_array().map(Vec::len)),
            (StatusCode::OK, Some(0))
        );
        let mut runs = Vec::new();
        for seed in [1, 2] {
            let body = format!(r#"{{"scene": "wooden-box", "seed": {seed}}}"#);
            let (_, session) = send(&app, "POST", "/api/sessions", body).await;
            let id = session["id"].as_str().unwrap().to_owned();
            let (s, run) = send(
                &app,
                "POST",
                &format!("/api/sessions/{id}/runs"),
                r#"{"trials": 1000}"#,
            )
            .await;
            assert_eq!(s, StatusCode::ACCEPTED, "{run}");
            runs.push((id, run["id"].as_str().unwrap().to_owned()));
        }
        let (s, v) = send(&app, "POST", "/api/runs/stop", "").await;
        assert_eq!(s, StatusCode::OK);
        let stopped = v["stopped"].as_array().unwrap();
        assert_eq!(stopped.len(), 2, "{v}");
        for (id, run) in &runs {
            let hit = stopped
                .iter()
                .find(|s| s["session"] == id.as_str())
                .unwrap_or_else(|| panic!("{id} not stopped: {v}"));
            assert_eq!(hit["run"]["id"], run.as_str());
            assert_eq!(hit["run"]["stop_requested"], true);
        }
        for (id, run) in &runs {
            loop {
                let (_, r) = send(&app, "GET", &format!("/api/sessions/{id}/runs/{run}"), "").await;
                if r["state"] != "running" {
                    assert_eq!(r["state"], "stopped", "{r}");
                    assert!(r["completed"].as_u64().unwrap() < 1000, "{r}");
                    break;
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        }
    }
}
