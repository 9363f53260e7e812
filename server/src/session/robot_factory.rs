//! Where a session's robot comes from: a factory that builds a fresh robot of a backend for a
//! scene, so that no two sessions ever share one.

use std::sync::Arc;
use std::time::Duration;

use crate::robot::remote::{Drivers, RemoteParams, StopReport};
use crate::robot::{RemoteRobot, Robot, RobotError, SimParams, SimRobot};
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

/// Builds a session's robot: scene → robot of the backend, objects placed for `seed`.
pub trait RobotFactory: Send + Sync {
    /// A new robot, owned by the caller alone; `driver` is the URL of a remote robot's driver.
    fn build(
        &self,
        backend: Backend,
        driver: Option<&str>,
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
    /// Settings of every simulated robot it builds (default: [`SimParams::default`]).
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
        driver: Option<&str>,
        scene: &Scene,
        seed: u64,
    ) -> Result<Box<dyn Robot>, RobotError> {
        match backend {
            Backend::Sim => Ok(Box::new(SimRobot::new(
                scene.clone(),
                self.sim.clone(),
                seed,
            )?)),
            Backend::Remote => {
                let url = driver.ok_or_else(|| {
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
