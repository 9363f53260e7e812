//! The emergency stop: `stop` to every connected robot driver, and every active background run
//! of every session asked to stop — `POST /api/robot/estop`, and `POST /api/runs/stop` (the
//! dashboard's button) which does the same and answers the runs only.

use std::time::Duration;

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

/// What the emergency stop did to the runs.
#[derive(Debug, Serialize, ToSchema)]
pub struct StopAllOut {
    /// Every run that was active, each now asked to stop after its current trial.
    pub stopped: Vec<StoppedRunOut>,
}

/// A robot driver the emergency stop reached.
#[derive(Debug, Serialize, ToSchema)]
pub struct StoppedDriverOut {
    /// The driver's URL, `ws://HOST:PORT`.
    pub driver: String,
    /// Milliseconds from the stop's start until the driver's `stopped` answer arrived (an
    /// upper bound of the time the stop took to reach it); null when it did not answer within
    /// the wait (250 ms).
    pub acknowledged_ms: Option<f64>,
}

/// What `POST /api/robot/estop` did.
#[derive(Debug, Serialize, ToSchema)]
pub struct EstopOut {
    /// Every run that was active, each now asked to stop after its current trial.
    pub stopped: Vec<StoppedRunOut>,
    /// Every connected driver, each sent `stop` (its arm stops at once and a trial in progress
    /// is stored failed).
    pub drivers: Vec<StoppedDriverOut>,
    /// How long the whole stop took on the server, ms.
    pub elapsed_ms: f64,
}

/// How long the emergency stop waits for the drivers' answers.
const DRIVER_WAIT: Duration = Duration::from_millis(250);

async fn emergency_stop(state: &AppState) -> Result<EstopOut, ApiError> {
    let sessions = state.sessions.clone();
    let stop = tokio::task::spawn_blocking(move || sessions.emergency_stop(DRIVER_WAIT)).await?;
    let out = EstopOut {
        stopped: stop
            .runs
            .iter()
            .map(|(session, run)| StoppedRunOut {
                session: session.to_string(),
                run: run_out(run),
            })
            .collect(),
        drivers: stop
            .drivers
            .iter()
            .map(|d| StoppedDriverOut {
                driver: d.url.clone(),
                acknowledged_ms: d.acknowledged_after.map(|s| s * 1000.0),
            })
            .collect(),
        elapsed_ms: stop.elapsed * 1000.0,
    };
    tracing::warn!(
        runs = out.stopped.len(),
        drivers = out.drivers.len(),
        "emergency stop"
    );
    Ok(out)
}

/// The emergency stop (the dashboard's button): as `POST /api/robot/estop`, answering the runs
/// it reached.
#[utoipa::path(post, path = "/api/runs/stop", tag = "sessions",
    responses((status = 200, description = "Every driver sent `stop`, every active run asked to stop", body = StopAllOut)))]
pub async fn stop_all_runs(
    State(state): State<AppState>,
    _: super::json::IgnoredBody,
) -> Result<Json<StopAllOut>, ApiError> {
    let out = emergency_stop(&state).await?;
    Ok(Json(StopAllOut {
        stopped: out.stopped,
    }))
}

/// The emergency stop: `stop` goes to every connected robot driver at once (each stops its arm;
/// a remote trial in progress is stored failed with the reason and its learner not told), then
/// every active run of every session is asked to stop after its current trial. A simulated
/// trial in progress runs to its end. Answers once every driver acknowledged or 250 ms passed.
#[utoipa::path(post, path = "/api/robot/estop", tag = "sessions",
    responses((status = 200, description = "Every driver sent `stop`, every active run asked to stop", body = EstopOut)))]
pub async fn estop(
    State(state): State<AppState>,
    _: super::json::IgnoredBody,
) -> Result<Json<EstopOut>, ApiError> {
    Ok(Json(emergency_stop(&state).await?))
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
