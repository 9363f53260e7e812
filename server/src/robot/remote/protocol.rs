//! The driver protocol's messages (version [`PROTOCOL_VERSION`]): JSON text frames over one
//! WebSocket, each an object whose `"type"` names it. `server/docs/driver-protocol.md` is the
//! specification; this file is its one implementation, shared by the server and the reference
//! driver.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::perception::{Ecvd, EcvdCloud, EcvdView};
use crate::robot::interface::SceneObservation;
use crate::robot::safety::JointSafety;
use crate::robot::trial::TrialOutcome;

/// The protocol version this build speaks; a driver's hello must name exactly it.
pub const PROTOCOL_VERSION: u32 = 1;

/// A pose as `{"position": [x, y, z] (m), "orientation": [w, x, y, z]}` (a unit quaternion).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseMsg {
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation, unit quaternion `[w, x, y, z]`.
    pub orientation: [f64; 4],
}

impl PoseMsg {
    /// The message form of `pose`.
    pub fn of(pose: &Isometry3<f64>) -> Self {
        let t = pose.translation.vector;
        let q = pose.rotation.quaternion();
        Self {
            position: [t.x, t.y, t.z],
            orientation: [q.w, q.i, q.j, q.k],
        }
    }

    /// The pose, orientation renormalised; an error for non-finite values or a zero quaternion.
    pub fn pose(&self) -> Result<Isometry3<f64>, ProtocolError> {
        let [w, x, y, z] = self.orientation;
        let q = Quaternion::new(w, x, y, z);
        let finite = self
            .position
            .iter()
            .chain(&self.orientation)
            .all(|v| v.is_finite());
        if !finite || q.norm() < 1e-9 {
            return Err(ProtocolError::Invalid(
                "a pose needs finite values and a non-zero quaternion".into(),
            ));
        }
        let [px, py, pz] = self.position;
        Ok(Isometry3::from_parts(
            Translation3::new(px, py, pz),
            UnitQuaternion::from_quaternion(q),
        ))
    }
}

/// One arm joint as the driver declares it: its range and the rates it allows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointLimitsMsg {
    /// The URDF joint name.
    pub name: String,
    /// Lowest position, rad.
    pub lower: f64,
    /// Highest position, rad.
    pub upper: f64,
    /// Largest speed, rad/s.
    pub velocity: f64,
    /// Largest acceleration, rad/s².
    pub acceleration: f64,
}

impl From<&JointSafety> for JointLimitsMsg {
    fn from(j: &JointSafety) -> Self {
        Self {
            name: j.name.clone(),
            lower: j.lower,
            upper: j.upper,
            velocity: j.velocity,
            acceleration: j.acceleration,
        }
    }
}

impl From<&JointLimitsMsg> for JointSafety {
    fn from(j: &JointLimitsMsg) -> Self {
        Self {
            name: j.name.clone(),
            lower: j.lower,
            upper: j.upper,
            velocity: j.velocity,
            acceleration: j.acceleration,
        }
    }
}

/// The driver's first message: who it is and what it allows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// The protocol version the driver speaks ([`PROTOCOL_VERSION`]).
    pub protocol: u32,
    /// The robot's name (the URDF's `<robot name>`).
    pub robot: String,
    /// The robot and hand model, URDF text.
    pub urdf: String,
    /// The arm's joints from base to palm, with their limits.
    pub arm_joints: Vec<JointLimitsMsg>,
    /// The hand's joint names (spread, then the proximal joints of fingers 1–3).
    pub hand_joints: Vec<String>,
    /// The arm's rest posture, rad: where every reach starts and `reset` returns.
    pub home: Vec<f64>,
    /// The rate of the set-point stream the driver wants, Hz.
    pub setpoint_rate: f64,
    /// How often the driver sends heartbeats, s; the server sends its own at this period too.
    pub heartbeat_period: f64,
    /// How long the driver waits without hearing from the server before it stops the arm, s.
    pub watchdog_timeout: f64,
    /// How high the driver lifts the object after closing the hand, m.
    pub lift_height: f64,
}

/// An observation, world frame: the estimated object pose with the ECVDs (the object model at
/// the pose, then what the cameras saw, flagged), or — `world_from_object` null or absent — only
/// the raw ECVDs the cameras saw, for the server to estimate the pose from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObservationMsg {
    /// The estimated pose of the target object in the world; none for raw ECVDs.
    #[serde(default)]
    pub world_from_object: Option<PoseMsg>,
    /// The descriptors, world frame: with a pose, the object model at the estimated pose, then
    /// what the cameras saw; without one, what the cameras saw.
    pub ecvds: Vec<EcvdView>,
    /// How many of `ecvds` (the last ones) were observed; with a pose only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub observed: Option<usize>,
    /// Per descriptor: whether it is clutter; with a pose only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clutter: Option<Vec<bool>>,
    /// Support of the pose estimate (≥ 0); with a pose only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub support: Option<f64>,
}

/// What a driver's observation says, checked.
#[derive(Debug, Clone, PartialEq)]
pub enum Observed {
    /// The driver estimated the pose.
    Estimated(SceneObservation),
    /// Raw ECVDs, world frame: the server estimates the pose.
    Raw(EcvdCloud),
}

impl ObservationMsg {
    /// The message form of `o`.
    pub fn of(o: &SceneObservation) -> Self {
        Self {
            world_from_object: Some(PoseMsg::of(&o.world_from_object)),
            ecvds: o.ecvds_in_world.iter().map(EcvdView::from).collect(),
            observed: Some(o.observed),
            clutter: Some(o.clutter.clone()),
            support: Some(o.support),
        }
    }

    /// The message of raw ECVDs (world frame) for the server to estimate the pose from.
    pub fn raw(cloud_in_world: &EcvdCloud) -> Self {
        Self {
            world_from_object: None,
            ecvds: cloud_in_world.ecvds().iter().map(EcvdView::from).collect(),
            observed: None,
            clutter: None,
            support: None,
        }
    }

    /// The observation, checked: finite values; with a pose, one clutter flag per descriptor,
    /// `observed` and `support`; without one, none of them and at least one descriptor.
    pub fn observation(&self) -> Result<Observed, ProtocolError> {
        let ecvds_in_world = self
            .ecvds
            .iter()
            .enumerate()
            .map(|(i, v)| {
                Ecvd::try_from(v).map_err(|e| ProtocolError::Invalid(format!("ecvds[{i}]: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let Some(pose) = &self.world_from_object else {
            if self.observed.is_some() || self.clutter.is_some() || self.support.is_some() {
                return Err(ProtocolError::Invalid(
                    "raw ECVDs (no world_from_object) come without observed, clutter and support: \
                     the server estimates them"
                        .into(),
                ));
            }
            if ecvds_in_world.is_empty() {
                return Err(ProtocolError::Invalid(
                    "raw ECVDs: none to estimate the pose from".into(),
                ));
            }
            return Ok(Observed::Raw(EcvdCloud::new(ecvds_in_world)));
        };
        let (Some(observed), Some(clutter), Some(support)) =
            (self.observed, self.clutter.as_ref(), self.support)
        else {
            return Err(ProtocolError::Invalid(
                "an observation with world_from_object needs observed, clutter and support".into(),
            ));
        };
        if clutter.len() != ecvds_in_world.len() || observed > ecvds_in_world.len() {
            return Err(ProtocolError::Invalid(format!(
                "{} ECVDs with {} clutter flags and {} observed",
                ecvds_in_world.len(),
                clutter.len(),
                observed
            )));
        }
        if !(support.is_finite() && support >= 0.0) {
            return Err(ProtocolError::Invalid(format!(
                "support {support} is not a finite number ≥ 0"
            )));
        }
        Ok(Observed::Estimated(SceneObservation {
            world_from_object: pose.pose()?,
            ecvds_in_world,
            observed,
            clutter: clutter.clone(),
            support,
        }))
    }
}

/// A hand path in the world frame (the unreactive approach a driver may reverse-check).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandPathMsg {
    /// Times, s.
    pub times: Vec<f64>,
    /// Palm poses, world frame.
    pub world_from_hand: Vec<PoseMsg>,
    /// Proximal finger angles per sample, rad.
    pub fingers: Vec<[f64; 3]>,
    /// Spread angle, rad.
    pub spread: f64,
}

/// The start of a motion: the stream of [`Setpoint`]s that follows in chunks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExecuteMsg {
    /// The trial's number on this connection (from 1).
    pub trial: u64,
    /// The stream's rate, Hz (the hello's `setpoint_rate`).
    pub rate: f64,
    /// How many set-points the stream holds.
    pub count: usize,
    /// The same approach planned without detractors or preshaping, for a driver that can check
    /// whether it would have hit clutter (the reference driver does); `null` to skip.
    pub unreactive: Option<HandPathMsg>,
}

/// One time-stamped set-point of the reach.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setpoint {
    /// Time since the stream's start, s (`k / rate` for the k-th set-point).
    pub t: f64,
    /// Arm joint angles, rad, in the hello's `arm_joints` order.
    pub arm: Vec<f64>,
    /// Hand: spread, then the proximal angles of fingers 1–3, rad.
    pub hand: [f64; 4],
}

/// What the server sends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// Arrange the scene for a new trial and bring the arm to its rest posture; `seed` draws
    /// the placement where the driver can (a simulator), a hint otherwise. Clears a stop.
    Reset {
        /// The trial's seed.
        seed: u64,
    },
    /// Look at the scene and answer with an `observation`.
    Observe,
    /// A motion follows: `count` set-points in `setpoints` chunks.
    Execute(ExecuteMsg),
    /// A chunk of the stream; the driver answers every chunk with an `ack`.
    Setpoints {
        /// The trial.
        trial: u64,
        /// The chunk's number, from 0.
        seq: u64,
        /// Its set-points, in time order.
        points: Vec<Setpoint>,
        /// Whether it is the stream's last chunk.
        last: bool,
    },
    /// The server is alive (every `heartbeat_period`).
    Heartbeat {
        /// Seconds since the connection opened, server clock.
        time: f64,
    },
    /// Stop the arm now; refuse motion until the next `reset`.
    Stop {
        /// Why (e.g. "emergency stop").
        reason: String,
    },
}

/// What the driver sends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum DriverMessage {
    /// The first message of every connection.
    Hello(Hello),
    /// The scene is arranged and the arm at rest (answers `reset`).
    Ready {
        /// The seed of the reset.
        seed: u64,
    },
    /// What the cameras and pose estimation report (answers `observe`).
    Observation(ObservationMsg),
    /// A chunk of set-points was received and accepted.
    Ack {
        /// The trial.
        trial: u64,
        /// The chunk's number.
        seq: u64,
    },
    /// The trial's measured outcome (after the reach, close, lift and hold).
    Result {
        /// The trial.
        trial: u64,
        /// What happened: reward in [0, 1] and its measurements, the record
        /// `grasplab grasp --json` writes. `reward: null` asks the operator for the reward
        /// (the outcome's `awaits_operator`); the measurements stay what the driver measured.
        #[serde(with = "operator_reward")]
        outcome: Box<TrialOutcome>,
    },
    /// The driver is alive (every `heartbeat_period`).
    Heartbeat {
        /// Seconds since the connection opened, driver clock.
        time: f64,
    },
    /// The arm was stopped (answers `stop`, or the driver's own watchdog or fault).
    Stopped {
        /// Why.
        reason: String,
    },
    /// A request failed; with `trial` set, that trial is over.
    Error {
        /// What went wrong, for people.
        message: String,
        /// The trial it ends, if any.
        trial: Option<u64>,
    },
}

/// The wire form of a result's outcome: a [`TrialOutcome`] whose `awaits_operator` is written
/// as `reward: null` (and read back from it), so that a driver states "no measured reward, ask
/// the operator" in the field it would otherwise fill.
mod operator_reward {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::robot::trial::TrialOutcome;

    pub fn serialize<S: Serializer>(o: &TrialOutcome, s: S) -> Result<S::Ok, S::Error> {
        let mut value = serde_json::to_value(o).map_err(serde::ser::Error::custom)?;
        if let Some(fields) = value.as_object_mut()
            && fields.remove("awaits_operator").is_some()
        {
            fields.insert("reward".into(), serde_json::Value::Null);
        }
        value.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Box<TrialOutcome>, D::Error> {
        let mut value = serde_json::Value::deserialize(d)?;
        let awaits = value.get("reward").is_some_and(serde_json::Value::is_null);
        if let Some(fields) = value.as_object_mut() {
            // Only `reward: null` asks the operator; the field itself is not the driver's to set.
            fields.remove("awaits_operator");
            if awaits {
                fields.insert("reward".into(), 0.0.into());
            }
        }
        let mut outcome: TrialOutcome =
            serde_json::from_value(value).map_err(serde::de::Error::custom)?;
        outcome.awaits_operator = awaits;
        Ok(Box::new(outcome))
    }
}

/// A message that breaks the protocol.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProtocolError {
    /// Not a JSON message of this protocol.
    #[error("not a message of the driver protocol: {0}")]
    Json(String),
    /// A hello of another version.
    #[error("the driver speaks protocol version {got}; this server speaks version {supported}")]
    Version {
        /// The version the hello named.
        got: u64,
        /// [`PROTOCOL_VERSION`].
        supported: u32,
    },
    /// A well-formed message with values the protocol does not allow.
    #[error("invalid message: {0}")]
    Invalid(String),
}

impl DriverMessage {
    /// Parses one text frame.
    pub fn parse(text: &str) -> Result<Self, ProtocolError> {
        serde_json::from_str(text).map_err(|e| ProtocolError::Json(e.to_string()))
    }

    /// Parses the first frame of a connection, which must be a hello of [`PROTOCOL_VERSION`].
    /// The version is read before the rest, so that a hello of another version is refused as
    /// such even when its fields differ.
    pub fn parse_hello(text: &str) -> Result<Hello, ProtocolError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ProtocolError::Json(e.to_string()))?;
        if value.get("type").and_then(|t| t.as_str()) != Some("hello") {
            return Err(ProtocolError::Invalid(format!(
                "the first message must be a hello, not {}",
                value.get("type").unwrap_or(&serde_json::Value::Null)
            )));
        }
        match value.get("protocol").and_then(|p| p.as_u64()) {
            Some(v) if v == u64::from(PROTOCOL_VERSION) => {}
            Some(got) => {
                return Err(ProtocolError::Version {
                    got,
                    supported: PROTOCOL_VERSION,
                });
            }
            None => {
                return Err(ProtocolError::Invalid(
                    "the hello has no protocol version".into(),
                ));
            }
        }
        match serde_json::from_value(value) {
            Ok(DriverMessage::Hello(h)) => Ok(h),
            Ok(_) => unreachable!("the type was checked"),
            Err(e) => Err(ProtocolError::Json(e.to_string())),
        }
    }

    /// The frame's text.
    pub fn to_text(&self) -> String {
        serde_json::to_string(self).expect("plain data serialises")
    }
}

impl ServerMessage {
    /// Parses one text frame.
    pub fn parse(text: &str) -> Result<Self, ProtocolError> {
        serde_json::from_str(text).map_err(|e| ProtocolError::Json(e.to_string()))
    }

    /// The frame's text.
    pub fn to_text(&self) -> String {
        serde_json::to_string(self).expect("plain data serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hello() -> Hello {
        Hello {
            protocol: PROTOCOL_VERSION,
            robot: "pa10-barrett".into(),
            urdf: "<robot name=\"pa10-barrett\"/>".into(),
            arm_joints: vec![JointLimitsMsg {
                name: "j1".into(),
                lower: -3.0,
                upper: 3.0,
                velocity: 1.0,
                acceleration: 20.0,
            }],
            hand_joints: vec!["spread".into()],
            home: vec![0.0],
            setpoint_rate: 100.0,
            heartbeat_period: 0.1,
            watchdog_timeout: 0.5,
            lift_height: 0.12,
        }
    }

    #[test]
    fn every_message_survives_a_round_trip_through_its_text() {
        let server = [
            ServerMessage::Reset { seed: 7 },
            ServerMessage::Observe,
            ServerMessage::Execute(ExecuteMsg {
                trial: 1,
                rate: 100.0,
                count: 2,
                unreactive: Some(HandPathMsg {
                    times: vec![0.0],
                    world_from_hand: vec![PoseMsg::of(&Isometry3::identity())],
                    fingers: vec![[0.1, 0.2, 0.3]],
                    spread: 0.0,
                }),
            }),
            ServerMessage::Setpoints {
                trial: 1,
                seq: 0,
                points: vec![Setpoint {
                    t: 0.01,
                    arm: vec![0.1, -0.2],
                    hand: [0.0, 0.5, 0.5, 0.5],
                }],
                last: true,
            },
            ServerMessage::Heartbeat { time: 1.5 },
            ServerMessage::Stop {
                reason: "emergency stop".into(),
            },
        ];
        for m in server {
            assert_eq!(ServerMessage::parse(&m.to_text()).unwrap(), m);
        }
        let driver = [
            DriverMessage::Hello(hello()),
            DriverMessage::Ready { seed: 3 },
            DriverMessage::Ack { trial: 1, seq: 4 },
            DriverMessage::Heartbeat { time: 0.2 },
            DriverMessage::Stopped {
                reason: "watchdog".into(),
            },
            DriverMessage::Error {
                message: "no".into(),
                trial: Some(1),
            },
        ];
        for m in driver {
            assert_eq!(DriverMessage::parse(&m.to_text()).unwrap(), m);
        }
    }

    #[test]
    fn messages_carry_their_type_in_snake_case() {
        let text = ServerMessage::Observe.to_text();
        assert_eq!(text, r#"{"type":"observe"}"#);
        let text = DriverMessage::Ready { seed: 1 }.to_text();
        assert_eq!(text, r#"{"type":"ready","seed":1}"#);
    }

    #[test]
    fn a_hello_of_another_version_is_refused_with_both_versions() {
        let mut value = serde_json::to_value(DriverMessage::Hello(hello())).unwrap();
        value["protocol"] = 2.into();
        // Fields of a future version do not matter: the version is read first.
        value.as_object_mut().unwrap().remove("urdf");
        let err = DriverMessage::parse_hello(&value.to_string()).unwrap_err();
        assert_eq!(
            err,
            ProtocolError::Version {
                got: 2,
                supported: PROTOCOL_VERSION
            }
        );
        assert!(err.to_string().contains("version 2"), "{err}");
    }

    #[test]
    fn a_first_message_that_is_not_a_hello_is_refused() {
        let ready = DriverMessage::Ready { seed: 1 }.to_text();
        assert!(matches!(
            DriverMessage::parse_hello(&ready),
            Err(ProtocolError::Invalid(_))
        ));
        assert!(matches!(
            DriverMessage::parse_hello("{nope"),
            Err(ProtocolError::Json(_))
        ));
        let good = DriverMessage::Hello(hello()).to_text();
        assert_eq!(DriverMessage::parse_hello(&good).unwrap(), hello());
    }

    #[test]
    fn a_result_without_a_measured_reward_says_reward_null_and_awaits_the_operator() {
        let mut outcome = crate::robot::reach::unreachable_outcome(
            0.12,
            0.02,
            crate::robot::reach::PathError::OutOfReach {
                sample: 0,
                position_error: 1.0,
            },
            None,
            std::time::Instant::now(),
        );
        outcome.abort = None;
        outcome.lift.object_rise = 0.05;
        let measured = DriverMessage::Result {
            trial: 2,
            outcome: Box::new(outcome.clone()),
        };
        let text = measured.to_text();
        assert!(text.contains(r#""reward":0.0"#), "{text}");
        assert!(!text.contains("awaits_operator"), "{text}");
        assert_eq!(DriverMessage::parse(&text).unwrap(), measured);

        outcome.awaits_operator = true;
        let asking = DriverMessage::Result {
            trial: 2,
            outcome: Box::new(outcome),
        };
        let text = asking.to_text();
        assert!(text.contains(r#""reward":null"#), "{text}");
        assert!(!text.contains("awaits_operator"), "{text}");
        let back = DriverMessage::parse(&text).unwrap();
        assert_eq!(back, asking);
        let DriverMessage::Result { outcome, .. } = back else {
            unreachable!()
        };
        assert_eq!(outcome.lift.object_rise, 0.05, "the measurements stay");

        // A driver cannot claim a pending reward while sending a number.
        let forged = text.replace(r#""reward":null"#, r#""reward":0.5,"awaits_operator":true"#);
        let DriverMessage::Result { outcome, .. } = DriverMessage::parse(&forged).unwrap() else {
            unreachable!()
        };
        assert!(!outcome.awaits_operator);
        assert_eq!(outcome.reward, 0.5);
    }

    #[test]
    fn an_observation_with_mismatched_clutter_flags_is_invalid() {
        let msg = ObservationMsg {
            world_from_object: Some(PoseMsg::of(&Isometry3::identity())),
            ecvds: vec![EcvdView {
                position: [0.0; 3],
                direction: [1.0, 0.0, 0.0],
                colour: None,
                confidence: 1.0,
            }],
            observed: Some(1),
            clutter: Some(vec![]),
            support: Some(1.0),
        };
        assert!(matches!(msg.observation(), Err(ProtocolError::Invalid(_))));
    }

    #[test]
    fn an_observation_without_a_pose_is_raw_ecvds_and_carries_nothing_estimated() {
        let ecvd = Ecvd::new(
            nalgebra::Point3::new(0.1, 0.2, 0.3),
            nalgebra::Vector3::new(0.0, 0.0, 1.0),
        )
        .unwrap();
        let raw = ObservationMsg::raw(&EcvdCloud::new(vec![ecvd]));
        let text = DriverMessage::Observation(raw.clone()).to_text();
        assert_eq!(
            text,
            r#"{"type":"observation","world_from_object":null,"ecvds":[{"position":[0.1,0.2,0.3],"direction":[0.0,0.0,1.0],"confidence":1.0}]}"#
        );
        assert_eq!(
            raw.observation().unwrap(),
            Observed::Raw(EcvdCloud::new(vec![ecvd]))
        );
        // The same without the null: an absent pose is raw too.
        let absent = r#"{"type":"observation","ecvds":[{"position":[0.1,0.2,0.3],"direction":[0.0,0.0,1.0],"confidence":1.0}]}"#;
        assert_eq!(
            DriverMessage::parse(absent).unwrap(),
            DriverMessage::Observation(raw.clone())
        );
        // Raw ECVDs with estimated fields, or none at all, are invalid.
        let mut flagged = raw.clone();
        flagged.clutter = Some(vec![false]);
        assert!(matches!(
            flagged.observation(),
            Err(ProtocolError::Invalid(_))
        ));
        assert!(matches!(
            ObservationMsg::raw(&EcvdCloud::default()).observation(),
            Err(ProtocolError::Invalid(_))
        ));
        // A pose without the estimated fields is invalid.
        let mut half = raw;
        half.world_from_object = Some(PoseMsg::of(&Isometry3::identity()));
        assert!(matches!(half.observation(), Err(ProtocolError::Invalid(_))));
    }
}
