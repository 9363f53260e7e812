//! Where a session's robot comes from: a factory that builds a fresh robot of a backend for a
//! scene, so that no two sessions ever share one.

use std::sync::Arc;
use std::time::Duration;

use super::spec::SessionSettings;
use crate::robot::remote::{Drivers, RemoteParams, StopReport};
use crate::robot::{RemoteRobot, Robot, RobotError, SafetyParams, SimParams, SimRobot};
use crate::scene::Scene;

/// The robot backends a session can run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The rapier simulation of the scene.
    Sim,
    /// A robot behind a driver (`server/docs/driver-protocol.md`) at the session's `driver` URL.
    Remote,
}

impl Backend {
    /// The backend's name as written in requests and records.
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
            Backend::Remote => "remote",
        }
    }

    /// The backend called `name`, if there is one.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "sim" => Some(Backend::Sim),
            "remote" => Some(Backend::Remote),
            _ => None,
        }
    }
}

/// The joint speed and acceleration limits a simulated arm is timed to and checked against. A
/// remote robot's are always the ones its driver declares in its hello.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmLimits {
    /// The simulator's own ([`SafetyParams::simulated`]: 100 × the URDF speeds, 10⁴ rad/s²):
    /// reaches run as planned, the setting every learned figure of the README was measured in.
    #[default]
    Simulator,
    /// The real PA-10's ([`SafetyParams::default`]: the URDF speeds, 20 rad/s²): every reach
    /// is slowed to them as a real arm's would be (`server/docs/driver-protocol.md`, "Safety"),
    /// about 2.5 × the reach time on the box and the can and 7 × on the paddle, to rehearse on
    /// the simulator what the lab's arm will do.
    Real,
}

impl ArmLimits {
    /// The limits' name as written in requests and records.
    pub fn as_str(self) -> &'static str {
        match self {
            ArmLimits::Simulator => "simulator",
            ArmLimits::Real => "real",
        }
    }

    /// The limits called `name`, if there are such.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "simulator" => Some(ArmLimits::Simulator),
            "real" => Some(ArmLimits::Real),
            _ => None,
        }
    }

    /// Whether these are the simulator's own (the default, left out of stored settings).
    pub fn is_simulator(&self) -> bool {
        *self == ArmLimits::Simulator
    }
}

/// Builds a session's robot: scene → robot of the backend, objects placed for `seed`.
pub trait RobotFactory: Send + Sync {
    /// A new robot, owned by the caller alone, as `settings` ask for it (a remote robot's
    /// driver URL, a simulated arm's limits).
    fn build(
        &self,
        backend: Backend,
        settings: &SessionSettings,
        scene: &Scene,
        seed: u64,
    ) -> Result<Box<dyn Robot>, RobotError>;

    /// Sends `stop` to every driver the factory's robots are connected to and waits up to
    /// `wait` for their answers (nothing for backends without drivers).
    fn emergency_stop(&self, _reason: &str, _wait: Duration) -> Vec<StopReport> {
        Vec::new()
    }
}

/// The factory of real backends: the simulator with `sim`, remote robots with `remote`.
#[derive(Clone, Default)]
pub struct BackendFactory {
    /// Settings of every simulated robot it builds (default: [`SimParams::default`]); a session
    /// with [`ArmLimits::Real`] gets them with the real arm's limits.
    pub sim: SimParams,
    /// Settings of every remote robot it builds (default: [`RemoteParams::default`]).
    pub remote: RemoteParams,
    /// The connections of its remote robots, for the emergency stop.
    pub drivers: Arc<Drivers>,
}

impl RobotFactory for BackendFactory {
    fn build(
        &self,
        backend: Backend,
        settings: &SessionSettings,
        scene: &Scene,
        seed: u64,
    ) -> Result<Box<dyn Robot>, RobotError> {
        match backend {
            Backend::Sim => {
                let mut params = self.sim.clone();
                if settings.limits == ArmLimits::Real {
                    params.safety = SafetyParams::default();
                }
                Ok(Box::new(SimRobot::new(scene.clone(), params, seed)?))
            }
            Backend::Remote => {
                let url = settings.driver.as_deref().ok_or_else(|| {
                    RobotError::Backend("a remote robot needs a driver URL".into())
                })?;
                Ok(Box::new(RemoteRobot::new(
                    url,
                    scene.clone(),
                    self.remote.clone(),
                    self.drivers.clone(),
                )?))
            }
        }
    }

    fn emergency_stop(&self, reason: &str, wait: Duration) -> Vec<StopReport> {
        self.drivers.stop_all(reason, wait)
    }
}
