//! The OpenAPI document made exact: the error answers every route can give by its shape, and
//! the schemas of the constraints serde types cannot state (fixed-length number lists).
//!
//! Each route's own annotation lists the answers particular to it (201, 409, ...); the answers
//! that follow from what a route takes are added here for every route alike, so that none is
//! forgotten: a path parameter can name nothing (404), a query can be unreadable (400), a body
//! can be unreadable (400), too large (413), of another media type (415) or unacceptable (422),
//! and a change needs the access token when the server has one (401).
//!
//! The routes' annotations state the patterns as literals (an attribute takes no constant):
//! a hosted id (learner, session, run, demonstration) is `^[A-Za-z0-9_-]{1,64}$` as
//! `lab::id::is_valid_id` checks it, a scene name `^[a-z0-9-]{1,64}$` as `scene::SceneName`.

use utoipa::openapi::path::{Operation, ParameterIn};
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, Schema, SchemaType, Type};
use utoipa::openapi::{
    ContentBuilder, OpenApi, Ref, RefOr, Required, ResponseBuilder, response::Response,
};

use super::MAX_BODY_BYTES;

/// Adds the shape-given error answers to every operation of `api`.
pub fn complete(api: &mut OpenApi) {
    for item in api.paths.paths.values_mut() {
        let ops = [
            (false, item.get.as_mut()),
            (true, item.post.as_mut()),
            (true, item.delete.as_mut()),
            (true, item.put.as_mut()),
        ];
        for (changes, op) in ops {
            if let Some(op) = op {
                complete_operation(op, changes);
            }
        }
    }
}

fn complete_operation(op: &mut Operation, changes: bool) {
    let params = op.parameters.as_deref().unwrap_or_default();
    let has_in = |place: ParameterIn| {
        params.iter().any(|p| match p {
            RefOr::T(p) => {
                std::mem::discriminant(&p.parameter_in) == std::mem::discriminant(&place)
            }
            RefOr::Ref(_) => false,
        })
    };
    let (path, query, header) = (
        has_in(ParameterIn::Path),
        has_in(ParameterIn::Query),
        has_in(ParameterIn::Header),
    );
    let body = op.request_body.is_some();
    let mut add = |status: &str, description: String| {
        op.responses
            .responses
            .entry(status.to_owned())
            .or_insert_with(|| RefOr::T(error_response(description)));
    };
    if query || body || header {
        add(
            "400",
            "The query, the headers or the body cannot be read (malformed JSON, a value of \
             the wrong type, a parameter that is not allowed)"
                .into(),
        );
    }
    if changes || header {
        add(
            "401",
            "The server has an access token (README, \"Access\") and the request does not carry \
             it"
            .into(),
        );
    }
    if path {
        add(
            "404",
            "The id or name in the path names nothing (a malformed one cannot name anything)"
                .into(),
        );
    }
    if body {
        add(
            "413",
            format!(
                "The body exceeds the limit of {MAX_BODY_BYTES} bytes (8 MiB); nothing changed"
            ),
        );
        add(
            "415",
            "The body's Content-Type is not one the route takes".into(),
        );
        add(
            "422",
            "A value is not acceptable; the message names the field and nothing changed".into(),
        );
    }
}

fn error_response(description: String) -> Response {
    ResponseBuilder::new()
        .description(description)
        .content(
            "application/json",
            ContentBuilder::new()
                .schema(Some(Ref::from_schema_name("ErrorBody")))
                .build(),
        )
        .build()
}

/// Marks the request body of `POST path` optional: the route takes no body as well as the
/// documented one.
pub fn make_body_optional(api: &mut OpenApi, path: &str) {
    let Some(op) = api.paths.paths.get_mut(path).and_then(|i| i.post.as_mut()) else {
        return;
    };
    if let Some(RefOr::T(body)) = op.request_body.as_mut() {
        body.required = Some(Required::False);
    }
}

fn number(min: Option<f64>, max: Option<f64>) -> ObjectBuilder {
    ObjectBuilder::new()
        .schema_type(SchemaType::new(Type::Number))
        .format(Some(utoipa::openapi::SchemaFormat::KnownFormat(
            utoipa::openapi::KnownFormat::Double,
        )))
        .minimum(min)
        .maximum(max)
}

fn numbers(n: usize) -> ArrayBuilder {
    ArrayBuilder::new()
        .items(number(None, None))
        .min_items(Some(n))
        .max_items(Some(n))
}

/// `bounds` of a learner: at least one `[lo, hi]` pair (lo < hi, which a schema cannot state).
pub fn bounds_schema() -> Schema {
    ArrayBuilder::new()
        .items(numbers(2))
        .min_items(Some(1))
        .description(Some("One `[lo, hi]` per dimension, finite, lo < hi."))
        .into()
}

/// `kernel_widths` of a learner: null, or at least one width in [1e-9, 1e9] (as many as the
/// bounds have dimensions, which a schema cannot state).
pub fn kernel_widths_schema() -> Schema {
    ArrayBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Array, Type::Null]))
        .items(number(Some(1e-9), Some(1e9)))
        .min_items(Some(1))
        .description(Some(
            "Kernel width per dimension, in that dimension's units, each in [1e-9, 1e9]; as many \
             as `bounds` has (default 15 % of each range).",
        ))
        .into()
}

/// `kernel_widths` of a session's learner: null, or one width in [1e-9, 1e9] per grasp
/// parameter.
pub fn grasp_kernel_widths_schema() -> Schema {
    ArrayBuilder::new()
        .schema_type(SchemaType::from_iter([Type::Array, Type::Null]))
        .items(number(Some(1e-9), Some(1e9)))
        .min_items(Some(6))
        .max_items(Some(6))
        .description(Some(
            "Kernel width per grasp parameter `[x, y, z, rx, ry, rz]`, m and rad, each in \
             [1e-9, 1e9] (default: fitted to the demonstrated grasps by marginal likelihood, or \
             15 % of each range without them).",
        ))
        .into()
}
