//! Who may change the lab: a bearer token on every mutating request and WebSocket upgrade when
//! the server is reachable beyond loopback, and cross-origin access closed unless allowed.
//!
//! The rule (README, "Access"): a server bound to a loopback address needs no token unless one
//! is given; bound to any other address it always needs one, read from `--token-file` or
//! generated at start and printed once. Read-only requests (`GET`, `HEAD`) stay open — they
//! change nothing and the dashboard's pages, the viewer and the OpenAPI document are read-only —
//! except WebSocket upgrades, which stream a session's events and so need the token too.
//! Browsers cannot set headers on a WebSocket, so an upgrade may carry the token as the
//! `access_token` query parameter (RFC 6750, section 2.3); every other request must use the
//! `Authorization: Bearer` header.

use std::net::IpAddr;
use std::path::Path;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;

/// Shortest token accepted from a file, in characters: shorter ones can be guessed.
pub const MIN_TOKEN_CHARS: usize = 16;

/// A secret that grants changing the lab. Its `Debug` never shows it.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl std::fmt::Debug for Token {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Token(<redacted>)")
    }
}

/// Why a token could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum AccessError {
    /// The token file cannot be read.
    #[error("token file {path}: {reason}")]
    Unreadable {
        /// The file.
        path: String,
        /// What the OS reported.
        reason: String,
    },
    /// The token in the file is too short or not printable ASCII.
    #[error(
        "token file {path}: the token must be at least {MIN_TOKEN_CHARS} printable ASCII characters without spaces (found {found})"
    )]
    Weak {
        /// The file.
        path: String,
        /// How many characters it held after trimming.
        found: usize,
    },
}

impl Token {
    /// 256 random bits from the operating system's generator, as 64 hex digits.
    pub fn generate() -> Self {
        let bytes: [u8; 32] = rand::random();
        Self(bytes.iter().map(|b| format!("{b:02x}")).collect())
    }

    /// The token in `path`: its content with surrounding white space removed, at least
    /// [`MIN_TOKEN_CHARS`] printable ASCII characters.
    pub fn from_file(path: &Path) -> Result<Self, AccessError> {
        let text = std::fs::read_to_string(path).map_err(|e| AccessError::Unreadable {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let token = text.trim();
        if token.chars().count() < MIN_TOKEN_CHARS || !token.chars().all(|c| c.is_ascii_graphic()) {
            return Err(AccessError::Weak {
                path: path.display().to_string(),
                found: token.chars().count(),
            });
        }
        Ok(Self(token.to_owned()))
    }

    /// The secret itself, to print once at start.
    pub fn reveal(&self) -> &str {
        &self.0
    }

    /// Whether `presented` is this token, in time that does not depend on where they differ.
    fn matches(&self, presented: &str) -> bool {
        let (a, b) = (self.0.as_bytes(), presented.as_bytes());
        a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
    }
}

/// What the server demands of its clients.
#[derive(Debug, Clone, Default)]
pub struct AccessPolicy {
    /// The token mutating requests must carry; none: the server is open (loopback only).
    pub token: Option<Token>,
    /// Origins allowed to call the API from a page they serve (CORS); empty: same origin only.
    pub allowed_origins: Vec<HeaderValue>,
}

/// Where a server's token comes from, by the rule in the module doc.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TokenSource {
    /// No token: loopback and none given.
    None,
    /// Read from the given file.
    File,
    /// Generated at start; print it.
    Generated,
}

/// The token for a server bound to `ip`: read from `token_file` when given, else generated when
/// `ip` is not loopback, else none.
pub fn token_for(
    ip: IpAddr,
    token_file: Option<&Path>,
) -> Result<(Option<Token>, TokenSource), AccessError> {
    match token_file {
        Some(path) => Ok((Some(Token::from_file(path)?), TokenSource::File)),
        None if ip.is_loopback() => Ok((None, TokenSource::None)),
        None => Ok((Some(Token::generate()), TokenSource::Generated)),
    }
}

/// Whether `req` must carry the token: anything but a plain read, and every WebSocket upgrade.
fn needs_token(req: &Request) -> bool {
    let read = matches!(*req.method(), Method::GET | Method::HEAD | Method::OPTIONS);
    !read || is_websocket_upgrade(req)
}

fn is_websocket_upgrade(req: &Request) -> bool {
    req.headers()
        .get(header::UPGRADE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.eq_ignore_ascii_case("websocket"))
}

/// The token `req` presents: the bearer header, or for a WebSocket upgrade the `access_token`
/// query parameter.
fn presented(req: &Request) -> Option<String> {
    let bearer = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| {
            let (scheme, rest) = v.split_once(' ')?;
            scheme
                .eq_ignore_ascii_case("bearer")
                .then(|| rest.trim().to_owned())
        });
    if bearer.is_some() || !is_websocket_upgrade(req) {
        return bearer;
    }
    let query =
        axum::extract::Query::<std::collections::HashMap<String, String>>::try_from_uri(req.uri());
    query.ok()?.0.remove("access_token")
}

/// Middleware: refuses a request that needs the token and lacks it (401 `unauthorized`) or
/// carries another (401 `invalid_token`), before its body is read.
pub async fn require_token(
    State(policy): State<Arc<AccessPolicy>>,
    req: Request,
    next: Next,
) -> Response {
    let Some(token) = &policy.token else {
        return next.run(req).await;
    };
    if !needs_token(&req) {
        return next.run(req).await;
    }
    let refusal = match presented(&req) {
        Some(p) if token.matches(&p) => return next.run(req).await,
        Some(_) => ApiError::new(
            StatusCode::UNAUTHORIZED,
            "invalid_token",
            "the access token is not this server's",
        ),
        None => ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            format!(
                "{} {} changes the lab and needs the server's access token \
                 (header `Authorization: Bearer TOKEN`; for a WebSocket, `?access_token=TOKEN`)",
                req.method(),
                req.uri().path()
            ),
        ),
    };
    let mut response = refusal.into_response();
    response.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static("Bearer realm=\"grasplab\""),
    );
    response
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::Ipv4Addr;

    #[test]
    fn a_token_is_needed_beyond_loopback_and_read_from_its_file() {
        let (none, source) = token_for(Ipv4Addr::LOCALHOST.into(), None).unwrap();
        assert_eq!((none, source), (None, TokenSource::None));
        let (generated, source) = token_for(Ipv4Addr::UNSPECIFIED.into(), None).unwrap();
        assert_eq!(source, TokenSource::Generated);
        let generated = generated.unwrap();
        assert_eq!(generated.reveal().len(), 64);
        assert_ne!(generated, Token::generate(), "every start draws a new one");
        assert!(!format!("{generated:?}").contains(generated.reveal()));

        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("token");
        std::fs::write(&file, "  correct-horse-battery-staple\n").unwrap();
        let (read, source) = token_for(Ipv4Addr::LOCALHOST.into(), Some(&file)).unwrap();
        assert_eq!(source, TokenSource::File);
        assert_eq!(read.unwrap().reveal(), "correct-horse-battery-staple");
        std::fs::write(&file, "short").unwrap();
        let err = token_for(Ipv4Addr::UNSPECIFIED.into(), Some(&file)).unwrap_err();
        assert!(err.to_string().contains("found 5"), "{err}");
        let missing = dir.path().join("missing");
        assert!(matches!(
            token_for(Ipv4Addr::UNSPECIFIED.into(), Some(&missing)),
            Err(AccessError::Unreadable { .. })
        ));
    }

    #[tokio::test]
    async fn with_a_token_every_change_and_upgrade_needs_it_and_reads_stay_open() {
        use crate::http::test_support::{call, request, send, test_app_with_access};
        let token = Token::generate();
        let (app, store) = test_app_with_access(AccessPolicy {
            token: Some(token.clone()),
            allowed_origins: Vec::new(),
        });
        let body = r#"{"bounds": [[0, 1]]}"#;
        let (s, v) = send(&app, "POST", "/api/learners", body).await;
        assert_eq!(s, StatusCode::UNAUTHORIZED, "{v}");
        assert_eq!(v["error"], "unauthorized");
        assert!(
            v["message"]
                .as_str()
                .unwrap()
                .contains("POST /api/learners"),
            "{v}"
        );
        let mut wrong = request("POST", "/api/learners", body);
        wrong.headers_mut().insert(
            header::AUTHORIZATION,
            HeaderValue::from_static("Bearer guess-guess-guess"),
        );
        let (s, v) = call(&app, wrong).await;
        assert_eq!(
            (s, v["error"].as_str()),
            (StatusCode::UNAUTHORIZED, Some("invalid_token"))
        );
        // A token in the query counts only for WebSocket upgrades.
        let uri = format!("/api/learners?access_token={}", token.reveal());
        let (s, _) = send(&app, "POST", &uri, body).await;
        assert_eq!(s, StatusCode::UNAUTHORIZED);
        assert!(store.learners().unwrap().is_empty(), "nothing was created");
        let mut right = request("POST", "/api/learners", body);
        let bearer = format!("Bearer {}", token.reveal());
        right.headers_mut().insert(
            header::AUTHORIZATION,
            HeaderValue::from_str(&bearer).unwrap(),
        );
        let (s, v) = call(&app, right).await;
        assert_eq!(s, StatusCode::CREATED, "{v}");
        let (s, v) = send(&app, "GET", "/api/learners", "").await;
        assert_eq!((s, v.as_array().map(Vec::len)), (StatusCode::OK, Some(1)));
        let (s, _) = send(&app, "GET", "/api/openapi.json", "").await;
        assert_eq!(s, StatusCode::OK);
        let upgrade = |uri: &str| {
            let mut r = request("GET", uri, "");
            let h = r.headers_mut();
            h.insert(header::UPGRADE, HeaderValue::from_static("websocket"));
            h.insert(header::CONNECTION, HeaderValue::from_static("upgrade"));
            r
        };
        let (s, v) = call(&app, upgrade("/api/sessions/nope/events")).await;
        assert_eq!(
            (s, v["error"].as_str()),
            (StatusCode::UNAUTHORIZED, Some("unauthorized"))
        );
        let with_token = format!("/api/sessions/nope/events?access_token={}", token.reveal());
        let (s, _) = call(&app, upgrade(&with_token)).await;
        assert_ne!(
            s,
            StatusCode::UNAUTHORIZED,
            "the query token lets the upgrade through"
        );
    }

    #[tokio::test]
    async fn a_websocket_token_with_reserved_characters_is_read_percent_decoded() {
        use crate::http::test_support::{call, request, test_app_with_access};
        let (app, _) = test_app_with_access(AccessPolicy {
            token: Some(Token("lab&secret#100%+0123".into())),
            allowed_origins: Vec::new(),
        });
        let upgrade = |query: &str| {
            let mut r = request("GET", &format!("/api/sessions/nope/events?{query}"), "");
            let h = r.headers_mut();
            h.insert(header::UPGRADE, HeaderValue::from_static("websocket"));
            h.insert(header::CONNECTION, HeaderValue::from_static("upgrade"));
            r
        };
        // As the dashboard writes it, with encodeURIComponent.
        let (s, _) = call(&app, upgrade("access_token=lab%26secret%23100%25%2B0123")).await;
        assert_ne!(s, StatusCode::UNAUTHORIZED);
        let (s, v) = call(&app, upgrade("access_token=lab")).await;
        assert_eq!(
            (s, v["error"].as_str()),
            (StatusCode::UNAUTHORIZED, Some("invalid_token"))
        );
    }

    #[tokio::test]
    async fn cors_answers_only_the_allowed_origins() {
        use crate::http::test_support::{request, test_app, test_app_with_access};
        let preflight = |origin: &'static str| {
            let mut r = request("OPTIONS", "/api/learners", "");
            let h = r.headers_mut();
            h.insert(header::ORIGIN, HeaderValue::from_static(origin));
            h.insert(
                header::ACCESS_CONTROL_REQUEST_METHOD,
                HeaderValue::from_static("POST"),
            );
            r
        };
        let allowed = |app: &axum::Router, origin: &'static str| {
            let app = app.clone();
            async move {
                let res = tower::ServiceExt::oneshot(app, preflight(origin))
                    .await
                    .unwrap();
                res.headers()
                    .get(header::ACCESS_CONTROL_ALLOW_ORIGIN)
                    .map(|v| v.to_str().unwrap().to_owned())
            }
        };
        let (closed, _) = test_app();
        assert_eq!(allowed(&closed, "https://lab.example").await, None);
        let (open, _) = test_app_with_access(AccessPolicy {
            token: None,
            allowed_origins: vec![HeaderValue::from_static("https://lab.example")],
        });
        assert_eq!(
            allowed(&open, "https://lab.example").await.as_deref(),
            Some("https://lab.example")
        );
        assert_eq!(allowed(&open, "https://evil.example").await, None);
    }

    #[test]
    fn a_token_matches_only_itself() {
        let t = Token("0123456789abcdef".into());
        assert!(t.matches("0123456789abcdef"));
        assert!(!t.matches("0123456789abcdeF"));
        assert!(!t.matches("0123456789abcde"));
        assert!(!t.matches(""));
    }
}
