//! JSON body and query extractors whose rejections are [`ApiError`]s naming the problem, and
//! the readers of what serde alone would read more loosely than the OpenAPI document says.

use super::MAX_BODY_BYTES;
use super::error::ApiError;
use axum::extract::rejection::{JsonRejection, QueryRejection};
use axum::extract::{FromRequest, FromRequestParts, Request};
use axum::http::StatusCode;
use axum::http::request::Parts;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer};

/// Like `axum::Json`, but a body that is not valid JSON of the expected shape gets a 4xx
/// `ApiError` with serde's message (line, column and field path).
pub struct ApiJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequest<S> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        match axum::Json::<T>::from_request(req, state).await {
            Ok(axum::Json(v)) => Ok(Self(v)),
            Err(rejection) => Err(json_rejection(rejection)),
        }
    }
}

fn json_rejection(r: JsonRejection) -> ApiError {
    let status = r.status();
    let code = match &r {
        JsonRejection::JsonDataError(_) => "invalid_json_shape",
        JsonRejection::JsonSyntaxError(_) => "malformed_json",
        JsonRejection::MissingJsonContentType(_) => "unsupported_media_type",
        _ if status == StatusCode::PAYLOAD_TOO_LARGE => return too_large(),
        _ => "unreadable_body",
    };
    ApiError::new(status, code, r.body_text())
}

/// 413 naming the limit, for a body cut off while read (one without a declared length).
pub fn too_large() -> ApiError {
    ApiError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        "payload_too_large",
        format!("the request body exceeds the limit of {MAX_BODY_BYTES} bytes (8 MiB)"),
    )
}

/// A body that may be left out: an empty body reads as `T::default()`; any other must be
/// JSON (`Content-Type: application/json`, else 415) of `T`'s shape (else 400).
pub struct OptionalJson<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned + Default> FromRequest<S> for OptionalJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let json = req
            .headers()
            .get(axum::http::header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(is_json);
        let ApiBytes(bytes) = ApiBytes::from_request(req, state).await?;
        if bytes.is_empty() {
            return Ok(Self(T::default()));
        }
        if !json {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "unsupported_media_type",
                "a body must be sent with `Content-Type: application/json` (or left out)",
            ));
        }
        // An object, as the schema says: serde would also read a struct from `[]`.
        let value: serde_json::Value = serde_json::from_slice(&bytes)
            .map_err(|e| ApiError::bad_request("malformed_json", format!("body: {e}")))?;
        if !value.is_object() {
            return Err(ApiError::bad_request(
                "invalid_json_shape",
                "body: expected a JSON object",
            ));
        }
        serde_json::from_value(value)
            .map(Self)
            .map_err(|e| ApiError::bad_request("invalid_json_shape", format!("body: {e}")))
    }
}

/// The raw body, read under the body limit: one cut off there is refused with 413 naming it.
pub struct ApiBytes(pub axum::body::Bytes);

impl<S: Send + Sync> FromRequest<S> for ApiBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        axum::body::Bytes::from_request(req, state)
            .await
            .map(Self)
            .map_err(|r| match r.status() {
                StatusCode::PAYLOAD_TOO_LARGE => too_large(),
                status => ApiError::new(status, "unreadable_body", r.body_text()),
            })
    }
}

/// A body the route does not take: read under the limit and dropped, so that an oversized one
/// is refused (413) before the route acts, as on every other route.
pub struct IgnoredBody;

impl<S: Send + Sync> FromRequest<S> for IgnoredBody {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        ApiBytes::from_request(req, state).await.map(|_| Self)
    }
}

/// Whether a Content-Type is JSON (`application/json`, or `application/*+json`).
pub fn is_json(content_type: &str) -> bool {
    let essence = content_type.split(';').next().unwrap_or("").trim();
    essence.eq_ignore_ascii_case("application/json")
        || (essence.len() > 17
            && essence[..12].eq_ignore_ascii_case("application/")
            && essence[essence.len() - 5..].eq_ignore_ascii_case("+json"))
}

/// A JSON number that is a whole number, as JSON Schema's `integer` counts them: `459` and
/// `459.0` alike (clients and generators write either), in `0..=max`.
fn whole_number<'de, D: Deserializer<'de>>(d: D, max: u64) -> Result<u64, D::Error> {
    use serde::de::Error;
    let n = serde_json::Number::deserialize(d)?;
    let whole = n.as_u64().or_else(|| {
        n.as_f64()
            .filter(|f| f.fract() == 0.0 && *f >= 0.0 && *f <= max as f64)
            .map(|f| f as u64)
    });
    match whole {
        Some(v) if v <= max => Ok(v),
        _ => Err(D::Error::custom(format!(
            "{n} is not a whole number between 0 and {max}"
        ))),
    }
}

/// `deserialize_with` of a `u32` field: see [`whole_number`].
pub fn whole_u32<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    whole_number(d, u32::MAX as u64).map(|v| v as u32)
}

/// `deserialize_with` of an `Option<u64>` field of at most 2^63 − 1 (a seed stored as SQLite's
/// signed integer): see [`whole_number`].
pub fn whole_i63<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u64>, D::Error> {
    Option::<serde_json::Number>::deserialize(d)?
        .map(|n| whole_number(n, i64::MAX as u64).map_err(serde::de::Error::custom))
        .transpose()
}

/// Splits a comma-separated query list whose every item must match `item` (no spaces, no
/// empty items), so the server refuses exactly what the documented pattern refuses.
pub fn strict_list<'a>(
    field: &str,
    text: &'a str,
    item: fn(&str) -> bool,
    what: &str,
) -> Result<Vec<&'a str>, ApiError> {
    text.split(',')
        .map(|p| {
            if item(p) {
                Ok(p)
            } else {
                Err(ApiError::bad_request(
                    "invalid_query",
                    format!("{field}: {p:?} is not {what}"),
                ))
            }
        })
        .collect()
}

/// Whether `s` is 1 to 4 decimal digits.
pub fn is_index(s: &str) -> bool {
    (1..=4).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_digit())
}

/// Whether `s` is a decimal number as the OpenAPI document's pattern states
/// (`-?[0-9]+(\\.[0-9]+)?([eE][-+]?[0-9]+)?`): an optional minus, digits, an optional
/// fraction and an optional exponent.
pub fn is_decimal(s: &str) -> bool {
    fn digits(s: &str) -> (usize, &str) {
        let n = s.bytes().take_while(u8::is_ascii_digit).count();
        (n, &s[n..])
    }
    let s = s.strip_prefix('-').unwrap_or(s);
    let (n, mut rest) = digits(s);
    if n == 0 {
        return false;
    }
    if let Some(r) = rest.strip_prefix('.') {
        let (n, r) = digits(r);
        if n == 0 {
            return false;
        }
        rest = r;
    }
    if let Some(r) = rest.strip_prefix(['e', 'E']) {
        let r = r.strip_prefix(['+', '-']).unwrap_or(r);
        let (n, r) = digits(r);
        if n == 0 {
            return false;
        }
        rest = r;
    }
    rest.is_empty()
}

/// Like `axum::extract::Query`, with rejections as `ApiError`s.
pub struct ApiQuery<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for ApiQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        match axum::extract::Query::<T>::from_request_parts(parts, state).await {
            Ok(axum::extract::Query(v)) => Ok(Self(v)),
            Err(r) => Err(query_rejection(r)),
        }
    }
}

fn query_rejection(r: QueryRejection) -> ApiError {
    ApiError::bad_request("invalid_query", r.body_text())
}
