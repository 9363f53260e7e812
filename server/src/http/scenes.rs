//! The scene routes: list, inspect and upload scenes; extract and upload ECVD clouds.

use super::AppState;
use super::error::{ApiError, ErrorBody};
use super::json::{ApiJson, ApiQuery};
use crate::perception::{
    EcvdCloud, PlyFormat, PoseEstimate, extract, locate_target, read_ply, write_ply,
};
use crate::scene::{
    FieldIssue, LibraryError, SceneError, SceneGeometry, SceneName, ValidatedScene,
};
use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

impl From<LibraryError> for ApiError {
    fn from(e: LibraryError) -> Self {
        match e {
            LibraryError::NotFound { .. } => {
                Self::new(StatusCode::NOT_FOUND, "not_found", e.to_string())
            }
            LibraryError::AlreadyExists { .. } => {
                Self::new(StatusCode::CONFLICT, "conflict", e.to_string())
            }
            LibraryError::Invalid(inner) => scene_invalid(&inner),
            LibraryError::NoDataDir | LibraryError::Io { .. } => Self::internal(&e),
        }
    }
}

fn scene_invalid(e: &SceneError) -> ApiError {
    ApiError::invalid(e.to_string())
}

fn scene_name(field: &str, name: &str) -> Result<SceneName, ApiError> {
    SceneName::new(name).map_err(|e| ApiError::invalid(format!("{field}: {e}")))
}

/// A camera the scene does not have is not found, like an unknown scene: the query names a
/// part of the scene that does not exist.
pub(super) fn camera_error(camera: &str, e: crate::perception::ExtractError) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "not_found",
        format!("camera: {camera:?}: {e}"),
    )
}

/// The formats of an ECVD download (the schema of `format=`; the handler reads the text).
#[derive(Debug, ToSchema)]
#[allow(dead_code)]
pub enum EcvdFormat {
    /// JSON ([`CloudOut`]), the default.
    #[schema(rename = "json")]
    Json,
    /// Binary little-endian PLY.
    #[schema(rename = "ply")]
    Ply,
    /// ASCII PLY.
    #[schema(rename = "ply-ascii")]
    PlyAscii,
}

/// One scene of the list.
#[derive(Debug, Serialize, ToSchema)]
pub struct SceneListItem {
    /// Name, `[a-z0-9-]{1,64}`.
    pub name: String,
    /// Description (empty when the scene does not validate).
    pub description: String,
    /// `builtin` (shipped) or `uploaded`.
    pub source: String,
    /// Why the scene does not validate, if it does not.
    pub error: Option<String>,
}

/// A validation finding naming its field.
#[derive(Debug, Serialize, ToSchema)]
pub struct FieldIssueOut {
    /// Path of the field, e.g. `objects[2].mass`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl From<&FieldIssue> for FieldIssueOut {
    fn from(i: &FieldIssue) -> Self {
        Self {
            field: i.field.clone(),
            message: i.message.clone(),
        }
    }
}

/// A scene in full.
#[derive(Debug, Serialize, ToSchema)]
pub struct SceneDetail {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// The target object's name.
    pub target: String,
    /// Camera names, usable as `camera=` of the ECVD route.
    pub cameras: Vec<String>,
    /// Grasp parameter lower bounds `[x, y, z, rx, ry, rz]` (object frame; see scenes/README.md).
    pub grasp_lo: [f64; 6],
    /// Grasp parameter upper bounds.
    pub grasp_hi: [f64; 6],
    /// Problems that do not prevent using the scene (e.g. a referenced file not shipped yet).
    pub warnings: Vec<FieldIssueOut>,
    /// The scene file with every default spelled out.
    pub toml: String,
    /// Every shape posed in the world at the nominal placement, for display.
    #[schema(value_type = Object)]
    pub geometry: serde_json::Value,
}

fn detail(name: &SceneName, v: &ValidatedScene) -> Result<SceneDetail, ApiError> {
    let scene = &v.scene;
    let geometry = SceneGeometry::new(scene, &scene.nominal_instance());
    Ok(SceneDetail {
        name: name.to_string(),
        description: scene.file().description.clone(),
        target: scene.target().name().to_owned(),
        cameras: scene
            .cameras()
            .iter()
            .map(|c| c.name().to_owned())
            .collect(),
        grasp_lo: scene.grasp_space().lo(),
        grasp_hi: scene.grasp_space().hi(),
        warnings: v.warnings.iter().map(FieldIssueOut::from).collect(),
        toml: scene.to_toml(),
        geometry: serde_json::to_value(geometry).map_err(|e| ApiError::internal(&e))?,
    })
}

/// Every scene, shipped ones first.
#[utoipa::path(get, path = "/api/scenes", tag = "scenes",
    responses((status = 200, description = "Every scene", body = Vec<SceneListItem>)))]
pub async fn list_scenes(
    State(state): State<AppState>,
) -> Result<Json<Vec<SceneListItem>>, ApiError> {
    let scenes = state.scenes.clone();
    let list = tokio::task::spawn_blocking(move || scenes.list()).await?;
    Ok(Json(
        list.into_iter()
            .map(|s| SceneListItem {
                name: s.name,
                description: s.description,
                source: serde_json::to_value(s.source)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_owned))
                    .unwrap_or_default(),
                error: s.error,
            })
            .collect(),
    ))
}

/// One scene with its geometry.
#[utoipa::path(get, path = "/api/scenes/{name}", tag = "scenes",
    params(("name" = String, Path, description = "Scene name, [a-z0-9-]{1,64}", pattern = "^[a-z0-9-]{1,64}$")),
    responses((status = 200, body = SceneDetail), (status = 404, body = ErrorBody),
              (status = 422, description = "Bad name, or the stored scene does not validate", body = ErrorBody)))]
pub async fn get_scene(
    State(state): State<AppState>,
    Path(name): Path<String>,
) -> Result<Json<SceneDetail>, ApiError> {
    let name = scene_name("name", &name)?;
    let scenes = state.scenes.clone();
    let n = name.clone();
    let loaded = tokio::task::spawn_blocking(move || scenes.load(&n)).await??;
    Ok(Json(detail(&name, &loaded)?))
}

/// Body of `POST /api/scenes`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateSceneRequest {
    /// Name of the new scene, `[a-z0-9-]{1,64}`, not yet taken.
    #[schema(pattern = "^[a-z0-9-]{1,64}$")]
    pub name: String,
    /// The scene file (TOML, format in scenes/README.md); one that does not validate is
    /// refused with 422 naming the field.
    pub toml: String,
}

/// Upload a scene: validated, then stored under the data directory.
#[utoipa::path(post, path = "/api/scenes", tag = "scenes", request_body = CreateSceneRequest,
    responses((status = 201, description = "Stored", body = SceneDetail),
              (status = 400, description = "Unreadable body", body = ErrorBody),
              (status = 409, description = "The name is taken", body = ErrorBody),
              (status = 422, description = "Bad name or invalid scene; the message names the field", body = ErrorBody)))]
pub async fn create_scene(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<CreateSceneRequest>,
) -> Result<(StatusCode, Json<SceneDetail>), ApiError> {
    let name = scene_name("name", &req.name)?;
    let scenes = state.scenes.clone();
    let n = name.clone();
    let stored = tokio::task::spawn_blocking(move || scenes.store(&n, &req.toml)).await??;
    Ok((StatusCode::CREATED, Json(detail(&name, &stored)?)))
}

/// Query of `GET /api/scenes/{name}/ecvd`.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct EcvdQuery {
    /// Camera name, one of the scene's `cameras` (default: the scene's first camera); another
    /// is not found.
    pub camera: Option<String>,
    /// Seed of the placement and the noise (default 0).
    #[param(minimum = 0, maximum = 18446744073709551615_u64)]
    pub seed: Option<u64>,
    /// `json` (default), `ply` (binary little-endian) or `ply-ascii`.
    #[param(inline, value_type = Option<EcvdFormat>)]
    pub format: Option<String>,
}

/// A cloud as JSON.
#[derive(Debug, Serialize, ToSchema)]
pub struct CloudOut {
    /// Frame of the positions.
    pub frame: String,
    /// Number of descriptors.
    pub count: usize,
    /// The descriptors: `position` (m), unit `direction`, optional `colour`, `confidence`.
    #[schema(value_type = Vec<Object>)]
    pub ecvds: serde_json::Value,
}

fn cloud_out(cloud: &EcvdCloud) -> Result<CloudOut, ApiError> {
    let view = cloud.to_view("world");
    Ok(CloudOut {
        frame: view.frame,
        count: view.ecvds.len(),
        ecvds: serde_json::to_value(view.ecvds).map_err(|e| ApiError::internal(&e))?,
    })
}

/// The ECVD cloud a camera reports of the scene placed with `seed`, in the world frame.
#[utoipa::path(get, path = "/api/scenes/{name}/ecvd", tag = "scenes",
    params(("name" = String, Path, description = "Scene name", pattern = "^[a-z0-9-]{1,64}$"), EcvdQuery),
    responses((status = 200, description = "The cloud as JSON, or as a PLY file with format=ply or ply-ascii",
               content((CloudOut = "application/json"), (PlyFile = "application/octet-stream"))),
              (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn get_ecvd(
    State(state): State<AppState>,
    Path(name): Path<String>,
    ApiQuery(query): ApiQuery<EcvdQuery>,
) -> Result<Response, ApiError> {
    let name = scene_name("name", &name)?;
    let format = ecvd_format(query.format.as_deref())?;
    let scenes = state.scenes.clone();
    let seed = query.seed.unwrap_or(0);
    let cloud = tokio::task::spawn_blocking(move || -> Result<EcvdCloud, ApiError> {
        let scene = scenes.load(&name)?.scene;
        let camera = match query.camera {
            Some(c) => c,
            None => scene.cameras()[0].name().to_owned(),
        };
        extract(&scene, &camera, seed).map_err(|e| camera_error(&camera, e))
    })
    .await??;
    cloud_response(&cloud, format, seed)
}

/// The `format` of an ECVD download: None for JSON (the default), else the PLY flavour.
pub(super) fn ecvd_format(format: Option<&str>) -> Result<Option<PlyFormat>, ApiError> {
    match format.unwrap_or("json") {
        "json" => Ok(None),
        "ply" => Ok(Some(PlyFormat::BinaryLittleEndian)),
        "ply-ascii" => Ok(Some(PlyFormat::Ascii)),
        other => Err(ApiError::invalid(format!(
            "format: {other:?} is not one of json, ply, ply-ascii"
        ))),
    }
}

/// A world-frame cloud extracted with `seed` as JSON ([`CloudOut`]) or as a PLY file.
pub(super) fn cloud_response(
    cloud: &EcvdCloud,
    format: Option<PlyFormat>,
    seed: u64,
) -> Result<Response, ApiError> {
    Ok(match format {
        None => Json(cloud_out(cloud)?).into_response(),
        Some(f) => {
            let bytes = write_ply(
                cloud,
                f,
                &format!("GraspLab ECVD cloud, world frame, seed {seed}"),
            );
            ([(header::CONTENT_TYPE, "application/octet-stream")], bytes).into_response()
        }
    })
}

/// The body of an ECVD upload: a PLY file's bytes.
#[derive(ToSchema)]
#[schema(value_type = String, format = Binary)]
#[allow(dead_code)]
pub struct PlyFile(Vec<u8>);

/// The answer to an ECVD upload.
#[derive(Debug, Serialize, ToSchema)]
pub struct EcvdUploadResponse {
    /// Id of the stored file.
    pub id: String,
    /// Number of descriptors read.
    pub count: usize,
    /// The target's pose registered to the uploaded cloud from its nominal placement, if the
    /// registration succeeded.
    pub pose: Option<PoseOut>,
    /// Why the registration failed, if it did.
    pub pose_error: Option<String>,
}

/// An estimated pose.
#[derive(Debug, Serialize, ToSchema)]
pub struct PoseOut {
    /// Position of the object frame in the world, m.
    pub position: [f64; 3],
    /// Orientation as a unit quaternion `[x, y, z, w]`.
    pub quaternion: [f64; 4],
    /// RMS point-to-line residual of the matches, m.
    pub residual: f64,
    /// Number of matched descriptors.
    pub inliers: usize,
}

/// Upload an ECVD cloud (PLY, world frame), e.g. from a real vision system: it is stored under
/// the data directory and the target's pose is estimated from it.
impl From<&PoseEstimate> for PoseOut {
    fn from(estimate: &PoseEstimate) -> Self {
        let t = estimate.world_from_object.translation.vector;
        let q = estimate.world_from_object.rotation.coords;
        PoseOut {
            position: [t.x, t.y, t.z],
            quaternion: [q.x, q.y, q.z, q.w],
            residual: estimate.residual,
            inliers: estimate.inliers,
        }
    }
}

#[utoipa::path(post, path = "/api/scenes/{name}/ecvd", tag = "scenes",
    params(("name" = String, Path, description = "Scene name", pattern = "^[a-z0-9-]{1,64}$")),
    request_body(content = PlyFile, content_type = "application/octet-stream",
                 description = "A PLY file with x y z and dx dy dz (or nx ny nz) vertex properties"),
    responses((status = 201, body = EcvdUploadResponse), (status = 404, body = ErrorBody),
              (status = 422, description = "Bad name, or not a readable PLY cloud; nothing stored", body = ErrorBody)))]
pub async fn upload_ecvd(
    State(state): State<AppState>,
    Path(name): Path<String>,
    super::json::ApiBytes(body): super::json::ApiBytes,
) -> Result<(StatusCode, Json<EcvdUploadResponse>), ApiError> {
    let name = scene_name("name", &name)?;
    let scenes = state.scenes.clone();
    let answer = tokio::task::spawn_blocking(move || -> Result<EcvdUploadResponse, ApiError> {
        let scene = scenes.load(&name)?.scene;
        let cloud = read_ply(&body).map_err(|e| ApiError::invalid(format!("body: {e}")))?;
        let id = scenes.store_observation(&name, "ply", &body)?;
        let (pose, pose_error) = match locate_target(&scene, &cloud) {
            Ok(found) => (Some(PoseOut::from(&found.estimate)), None),
            Err(e) => (None, Some(e.to_string())),
        };
        Ok(EcvdUploadResponse {
            id,
            count: cloud.len(),
            pose,
            pose_error,
        })
    })
    .await??;
    Ok((StatusCode::CREATED, Json(answer)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::http::test_support::{call_raw, json, request, test_app_with_data};
    use crate::scene::SceneLibrary;
    use axum::Router;

    async fn send(app: &Router, method: &str, uri: &str, body: Vec<u8>) -> (StatusCode, Vec<u8>) {
        call_raw(app, request(method, uri, body)).await
    }

    #[tokio::test]
    async fn scenes_are_listed_shown_uploaded_and_bad_uploads_named() {
        let data = tempfile::tempdir().unwrap();
        let (app, _) = test_app_with_data(data.path());
        let (s, b) = send(&app, "GET", "/api/scenes", vec![]).await;
        assert_eq!(s, StatusCode::OK);
        let names: Vec<String> = json(&b)
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v["name"].as_str().unwrap().to_owned())
            .collect();
        assert!(names.contains(&"paddle-clutter".to_owned()), "{names:?}");

        let (s, b) = send(&app, "GET", "/api/scenes/paddle", vec![]).await;
        assert_eq!(s, StatusCode::OK);
        let v = json(&b);
        assert_eq!(v["target"], "paddle");
        assert_eq!(
            v["geometry"]["objects"][0]["parts"][0]["shape"]["kind"],
            "cylinder"
        );
        let toml = v["toml"].as_str().unwrap().to_owned();

        let (s, b) = send(&app, "GET", "/api/scenes/..%2Fsecret", vec![]).await;
        assert_eq!(
            s,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{}",
            String::from_utf8_lossy(&b)
        );
        let (s, _) = send(&app, "GET", "/api/scenes/nothing-here", vec![]).await;
        assert_eq!(s, StatusCode::NOT_FOUND);

        let upload = |name: &str, toml: &str| {
            serde_json::to_vec(&serde_json::json!({"name": name, "toml": toml})).unwrap()
        };
        let broken = toml.replace("mass = 0.09", "mass = -1.0");
        let (s, b) = send(&app, "POST", "/api/scenes", upload("mine", &broken)).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
        assert!(
            json(&b)["message"]
                .as_str()
                .unwrap()
                .contains("objects[0].mass: must be > 0"),
            "{}",
            String::from_utf8_lossy(&b)
        );
        let (s, b) = send(&app, "POST", "/api/scenes", upload("../mine", &toml)).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
        assert!(json(&b)["message"].as_str().unwrap().starts_with("name: "));
        assert_eq!(
            std::fs::read_dir(data.path())
                .map(|d| d.count())
                .unwrap_or(0),
            0,
            "nothing stored"
        );
        let (s, _) = send(&app, "POST", "/api/scenes", upload("mine", &toml)).await;
        assert_eq!(s, StatusCode::CREATED);
        let (s, _) = send(&app, "POST", "/api/scenes", upload("mine", &toml)).await;
        assert_eq!(s, StatusCode::CONFLICT);
        let (_, b) = send(&app, "GET", "/api/scenes", vec![]).await;
        assert!(
            json(&b)
                .as_array()
                .unwrap()
                .iter()
                .any(|v| v["name"] == "mine" && v["source"] == "uploaded")
        );
    }

    #[tokio::test]
    async fn ecvd_clouds_come_as_json_or_ply_and_uploads_are_registered() {
        let data = tempfile::tempdir().unwrap();
        let (app, _) = test_app_with_data(data.path());
        let (s, b) = send(
            &app,
            "GET",
            "/api/scenes/paddle-clutter/ecvd?camera=front&seed=3",
            vec![],
        )
        .await;
        assert_eq!(s, StatusCode::OK);
        let v = json(&b);
        assert_eq!(v["frame"], "world");
        assert!(v["count"].as_u64().unwrap() > 100);
        let (s, ply) = send(
            &app,
            "GET",
            "/api/scenes/paddle-clutter/ecvd?camera=front&seed=3&format=ply",
            vec![],
        )
        .await;
        assert_eq!(s, StatusCode::OK);
        assert_eq!(
            read_ply(&ply).unwrap().len() as u64,
            v["count"].as_u64().unwrap()
        );
        let (s, _) = send(
            &app,
            "GET",
            "/api/scenes/paddle-clutter/ecvd?camera=nope",
            vec![],
        )
        .await;
        assert_eq!(
            s,
            StatusCode::NOT_FOUND,
            "a camera the scene lacks is not found"
        );
        let (s, _) = send(
            &app,
            "GET",
            "/api/scenes/paddle-clutter/ecvd?format=xml",
            vec![],
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);

        // Upload the extracted cloud back: the pose found is the placement of seed 3.
        let (s, b) = send(&app, "POST", "/api/scenes/paddle-clutter/ecvd", ply).await;
        assert_eq!(s, StatusCode::CREATED, "{}", String::from_utf8_lossy(&b));
        let v = json(&b);
        let scene = SceneLibrary::shipped()
            .load(&SceneName::new("paddle-clutter").unwrap())
            .unwrap()
            .scene;
        let truth = scene.instance(3).world_from_target().translation.vector;
        let p = &v["pose"]["position"];
        let found = nalgebra::Vector3::new(
            p[0].as_f64().unwrap(),
            p[1].as_f64().unwrap(),
            p[2].as_f64().unwrap(),
        );
        assert!((found - truth).norm() < 0.005, "{v}");
        let (s, _) = send(
            &app,
            "POST",
            "/api/scenes/paddle-clutter/ecvd",
            b"not a ply".to_vec(),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
        let stored = std::fs::read_dir(data.path().join("observations/paddle-clutter"))
            .unwrap()
            .count();
        assert_eq!(stored, 1, "only the valid upload is stored");
    }

    #[test]
    fn openapi_lists_the_scene_routes() {
        let api = super::super::openapi();
        for p in [
            "/api/scenes",
            "/api/scenes/{name}",
            "/api/scenes/{name}/ecvd",
        ] {
            assert!(api.paths.paths.contains_key(p), "missing {p}");
        }
    }
}
