//! The one API error type: a status and a stable JSON body `{"error": code, "message": ...}`.

use crate::lab::LabError;
use crate::session::SessionError;
use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// An error answer. Client errors name the field or the problem; server errors say only that
/// the server failed (the details go to the log, once).
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    code: &'static str,
    message: String,
}

/// The JSON body of every error answer.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    /// Stable machine-readable code, e.g. `invalid_input`, `not_found`, `malformed_json`.
    pub error: String,
    /// Human-readable explanation naming the field or value at fault.
    pub message: String,
}

impl ApiError {
    /// An error with this status, code and message.
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
        }
    }

    /// 400: the request could not be read.
    pub fn bad_request(code: &'static str, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    /// 422: the request was read but a value is not acceptable.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_input", message)
    }

    /// 404 for an unknown route.
    pub fn no_route(path: &str) -> Self {
        Self::new(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("no route {path}"),
        )
    }

    /// 500 for a failure the client cannot fix. Logs the cause.
    pub fn internal(cause: &dyn std::fmt::Display) -> Self {
        tracing::error!("internal error: {cause}");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal_error",
            "the server failed to complete the request; nothing was acknowledged",
        )
    }

    /// The status of this error.
    pub fn status(&self) -> StatusCode {
        self.status
    }
}

impl From<LabError> for ApiError {
    fn from(e: LabError) -> Self {
        match e {
            LabError::NotFound(_) => Self::new(StatusCode::NOT_FOUND, "not_found", e.to_string()),
            LabError::Invalid(inner) => Self::invalid(inner.to_string()),
            LabError::Store(inner) => Self::internal(&inner),
        }
    }
}

impl From<SessionError> for ApiError {
    fn from(e: SessionError) -> Self {
        match e {
            SessionError::NotFound(m) => Self::new(StatusCode::NOT_FOUND, "not_found", m),
            SessionError::Invalid(m) => Self::invalid(m),
            SessionError::Busy(m) | SessionError::Conflict(m) => {
                Self::new(StatusCode::CONFLICT, "conflict", m)
            }
            SessionError::Trial(m) => Self::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "trial_failed",
                format!("the trial could not run, nothing was committed: {m}"),
            ),
            SessionError::Lab(inner) => inner.into(),
            SessionError::Store(inner) => Self::internal(&inner),
            SessionError::Setup(m) => Self::internal(&m),
        }
    }
}

impl From<tokio::task::JoinError> for ApiError {
    fn from(e: tokio::task::JoinError) -> Self {
        Self::internal(&e)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = ErrorBody {
            error: self.code.to_owned(),
            message: self.message,
        };
        (self.status, Json(body)).into_response()
    }
}
