//! The motion-planning route: a grasp pose from the learner in, the hand and finger trajectory
//! out.

use super::AppState;
use super::demonstrations::{TrajectoryOut, trajectory};
use super::error::{ApiError, ErrorBody};
use super::json::ApiJson;
use crate::lab::DemonstrationId;
use crate::motion::{AmplitudeRule, BarrettHand, DetractorParams, PlanParams, PlanRequest, plan};
use crate::perception::Ecvd;
use axum::Json;
use axum::extract::State;
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A hand pose in the world frame.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PoseIn {
    /// Palm centre, m.
    #[schema(min_items = 3, max_items = 3)]
    pub position: [f64; 3],
    /// world_from_hand as `[w, x, y, z]` (normalised on read, so not all zero); hand z is the
    /// approach direction.
    #[schema(min_items = 4, max_items = 4)]
    pub orientation: [f64; 4],
}

/// An edge descriptor in the world frame.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EcvdIn {
    /// Centre of the edge segment, m.
    #[schema(min_items = 3, max_items = 3)]
    pub position: [f64; 3],
    /// Direction of the edge (any non-zero length).
    #[schema(min_items = 3, max_items = 3)]
    pub direction: [f64; 3],
}

/// Optional planning settings; each unset one keeps the planner's default.
#[derive(Debug, Default, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanParamsIn {
    /// η of the amplitude rule of the approach axis and fingers, in [0, 1] (default 0.25).
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub eta: Option<f64>,
    /// η for the sideways axes, in [0, 1]; absent = the standard rule a = g − y0.
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub lateral_eta: Option<f64>,
    /// Duration τ, s, in (0.05, 60) (default: the demonstration's).
    #[schema(exclusive_minimum = 0.05, exclusive_maximum = 60.0)]
    pub duration: Option<f64>,
    /// Integration step, s, in (0, 0.05] (default 0.01).
    #[schema(exclusive_minimum = 0.0, maximum = 0.05)]
    pub dt: Option<f64>,
    /// Plan length in units of τ, in [1, 5] (default 1.5).
    #[schema(minimum = 1.0, maximum = 5.0)]
    pub horizon: Option<f64>,
    /// Spread angle of the hand, rad (default 0).
    pub spread: Option<f64>,
    /// Use the ECVD detractor fields (default true).
    pub detractors: Option<bool>,
    /// Finger goals overriding the preshape, rad.
    pub finger_goals: Option<Vec<f64>>,
    /// Finger angles at the start, rad (default: the demonstration's).
    pub finger_start: Option<Vec<f64>>,
}

/// Body of `POST /api/motions/plan`.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanMotionRequest {
    /// Id of the demonstration whose skill to use (unknown: 404).
    #[schema(pattern = "^[A-Za-z0-9_-]{1,64}$")]
    pub demonstration: String,
    /// The hand pose at the start.
    pub start: PoseIn,
    /// The grasp pose.
    pub grasp: PoseIn,
    /// The scene's ECVDs (object and clutter), world frame.
    pub ecvds: Option<Vec<EcvdIn>>,
    /// Planning settings.
    pub params: Option<PlanParamsIn>,
}

/// A planned grasp.
#[derive(Debug, Serialize, ToSchema)]
pub struct PlanMotionResponse {
    /// The trajectory, every 10 ms.
    #[serde(flatten)]
    pub trajectory: TrajectoryOut,
    /// Preshape goal of every finger, rad.
    pub finger_goals: Vec<f64>,
    /// Spread angle, rad.
    pub spread: f64,
    /// Duration τ used, s.
    pub duration: f64,
}

fn pose(p: &PoseIn, field: &str) -> Result<Isometry3<f64>, ApiError> {
    let [w, x, y, z] = p.orientation;
    let q = Quaternion::new(w, x, y, z);
    let norm = q.norm();
    if !(norm.is_finite() && norm > 1e-9) {
        return Err(ApiError::invalid(format!(
            "{field}.orientation must be a non-zero quaternion"
        )));
    }
    if !p.position.iter().all(|c| c.is_finite()) {
        return Err(ApiError::invalid(format!(
            "{field}.position must be finite"
        )));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

fn eta_rule(eta: f64, field: &str) -> Result<AmplitudeRule, ApiError> {
    if (0.0..=1.0).contains(&eta) {
        Ok(AmplitudeRule::Robust { eta })
    } else {
        Err(ApiError::invalid(format!(
            "params.{field} = {eta} is outside [0, 1]"
        )))
    }
}

/// Plan a grasp: the demonstration's DMPs run from `start` to `grasp` in the grasp's task
/// frame, with the amplitude rule, the ECVD detractor fields and finger preshaping.
#[utoipa::path(post, path = "/api/motions/plan", tag = "motion", request_body = PlanMotionRequest,
    responses((status = 200, body = PlanMotionResponse),
              (status = 400, description = "Unreadable body", body = ErrorBody),
              (status = 404, description = "Unknown demonstration", body = ErrorBody),
              (status = 422, description = "A value is not acceptable (also: a zero quaternion, \
               a zero edge direction, finger lists of another length than the hand's fingers)", body = ErrorBody)))]
pub async fn plan_motion(
    State(state): State<AppState>,
    ApiJson(req): ApiJson<PlanMotionRequest>,
) -> Result<Json<PlanMotionResponse>, ApiError> {
    let view = state
        .demonstrations
        .view(&DemonstrationId::parse(&req.demonstration)?)?;
    let start = pose(&req.start, "start")?;
    let grasp = pose(&req.grasp, "grasp")?;
    let ecvds = req
        .ecvds
        .unwrap_or_default()
        .iter()
        .enumerate()
        .map(|(i, e)| {
            Ecvd::new(Point3::from(e.position), Vector3::from(e.direction))
                .map_err(|err| ApiError::invalid(format!("ecvds[{i}]: {err}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let p = req.params.unwrap_or_default();
    let mut params = PlanParams::default();
    if let Some(eta) = p.eta {
        params.amplitude = eta_rule(eta, "eta")?;
    }
    if let Some(eta) = p.lateral_eta {
        params.lateral_amplitude = eta_rule(eta, "lateral_eta")?;
    }
    params.duration = p.duration;
    params.dt = p.dt.unwrap_or(params.dt);
    params.horizon = p.horizon.unwrap_or(params.horizon);
    params.spread = p.spread.unwrap_or(params.spread);
    if p.detractors == Some(false) {
        params.detractors = None;
    } else {
        params.detractors = Some(DetractorParams::default());
    }
    params.finger_goals = p.finger_goals;
    let finger_start = p.finger_start;
    let skill = view.skill.clone();
    let planned = tokio::task::spawn_blocking(move || {
        let request = PlanRequest {
            world_from_hand_start: start,
            world_from_hand_grasp: grasp,
            ecvds_in_world: &ecvds,
            clutter: &[],
            finger_start: finger_start.as_deref(),
        };
        plan(&skill, &request, &params, &BarrettHand::default())
    })
    .await?
    .map_err(|e| ApiError::invalid(e.to_string()))?;
    Ok(Json(PlanMotionResponse {
        trajectory: trajectory(&planned),
        finger_goals: planned.finger_goals.clone(),
        spread: planned.spread,
        duration: planned.duration,
    }))
}

#[cfg(test)]
mod tests {
    use crate::http::test_support::{call, request, test_app};
    use axum::body::Body;
    use axum::http::{Request, StatusCode};
    use serde_json::{Value, json};

    fn upload(file_name: &str, content: &str) -> Request<Body> {
        let body = format!(
            "--XBOUNDARY\r\nContent-Disposition: form-data; name=\"file\"; filename=\"{file_name}\"\r\n\
             Content-Type: application/octet-stream\r\n\r\n{content}\r\n--XBOUNDARY--\r\n"
        );
        Request::post("/api/demonstrations")
            .header("content-type", "multipart/form-data; boundary=XBOUNDARY")
            .body(Body::from(body))
            .unwrap()
    }

    fn get(uri: &str) -> Request<Body> {
        request("GET", uri, Body::empty())
    }

    fn post_json(uri: &str, v: &Value) -> Request<Body> {
        request("POST", uri, v.to_string())
    }

    #[tokio::test]
    async fn broken_upload_names_line_column_field_and_stores_nothing() {
        let (app, store) = test_app();
        let (s, v) = call(
            &app,
            upload("reach.csv", "t,px,py,pz\n0,0,0,0\n0.1,0,zero,0\n"),
        )
        .await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
        assert_eq!(v["error"], "invalid_demonstration");
        let msg = v["message"].as_str().unwrap();
        assert!(
            msg.contains("line 3") && msg.contains("column 3") && msg.contains("`py`"),
            "{msg}"
        );
        let (s, _) = call(&app, upload("reach.txt", "hello")).await;
        assert_eq!(s, StatusCode::UNSUPPORTED_MEDIA_TYPE);
        assert!(store.demonstrations().unwrap().is_empty());
        let (_, list) = call(&app, get("/api/demonstrations")).await;
        assert_eq!(list, json!([]));
    }

    #[tokio::test]
    async fn uploaded_demonstration_is_learned_listed_and_plans_a_grasp() {
        let (app, _) = test_app();
        let csv = crate::motion::generator::reach_to_grasp_csv();
        let (s, v) = call(&app, upload("reach-to-grasp.csv", &csv)).await;
        assert_eq!(s, StatusCode::CREATED, "{v}");
        let id = v["id"].as_str().unwrap().to_owned();
        assert!(v["fit"]["position_rmse"].as_f64().unwrap() < 5e-3);
        let (_, list) = call(&app, get("/api/demonstrations")).await;
        assert_eq!(list.as_array().unwrap().len(), 1);
        let (s, detail) = call(&app, get(&format!("/api/demonstrations/{id}"))).await;
        assert_eq!(s, StatusCode::OK);
        assert_eq!(detail["dmp"]["reach_weights"].as_array().unwrap().len(), 3);
        assert!(detail["reproduced"]["times"].as_array().unwrap().len() > 100);

        let half = std::f64::consts::FRAC_1_SQRT_2;
        let body = json!({
            "demonstration": id,
            "start": {"position": [0.25, -0.3, 0.4], "orientation": [1, 0, 0, 0]},
            "grasp": {"position": [0.5, 0.1, 0.2], "orientation": [half, 0, half, 0]},
            "ecvds": [{"position": [0.58, 0.1, 0.2], "direction": [0, 0, 1]}],
            "params": {"eta": 0.3}
        });
        let (s, plan) = call(&app, post_json("/api/motions/plan", &body)).await;
        assert_eq!(s, StatusCode::OK, "{plan}");
        let last = plan["positions"]
            .as_array()
            .unwrap()
            .last()
            .unwrap()
            .clone();
        let err: f64 = [0.5, 0.1, 0.2]
            .iter()
            .zip(last.as_array().unwrap())
            .map(|(a, b)| (a - b.as_f64().unwrap()).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(err < 1e-3, "ends {err} m from the grasp");
        assert_eq!(plan["finger_goals"].as_array().unwrap().len(), 3);

        let mut bad = body.clone();
        bad["grasp"]["orientation"] = json!([0, 0, 0, 0]);
        let (s, v) = call(&app, post_json("/api/motions/plan", &bad)).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
        assert!(v["message"].as_str().unwrap().contains("grasp.orientation"));
        let mut unknown = body.clone();
        unknown["demonstration"] = json!("nope");
        let (s, _) = call(&app, post_json("/api/motions/plan", &unknown)).await;
        assert_eq!(s, StatusCode::NOT_FOUND);
        let (_, api) = call(&app, get("/api/openapi.json")).await;
        for p in [
            "/api/demonstrations",
            "/api/demonstrations/{id}",
            "/api/motions/plan",
        ] {
            assert!(api["paths"].get(p).is_some(), "missing {p}");
        }
    }
}
