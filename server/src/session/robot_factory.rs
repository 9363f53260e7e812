//! Where a session's robot comes from: a factory that builds a fresh robot of a backend for a
//! scene, so that no two sessions ever share one.

use crate::robot::{Robot, RobotError, SimParams, SimRobot};
use crate::scene::Scene;

/// The robot backends a session can run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The rapier simulation of the scene.
    Sim,
}

impl Backend {
    /// The backend's name as written in requests and records.
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
        }
    }

    /// The backend called `name`, if there is one.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "sim" => Some(Backend::Sim),
            _ => None,
        }
    }
}

/// Builds a session's robot: scene → robot of the backend, objects placed for `seed`.
pub trait RobotFactory: Send + Sync {
    /// A new robot, owned by the caller alone.
    fn build(
        &self,
        backend: Backend,
        scene: &Scene,
        seed: u64,
    ) -> Result<Box<dyn Robot>, RobotError>;
}

/// The factory of real backends: the simulator with `params`.
#[derive(Debug, Clone, Default)]
pub struct BackendFactory {
    /// Settings of every simulated robot it builds (default: [`SimParams::default`]).
    pub sim: SimParams,
}

impl RobotFactory for BackendFactory {
    fn build(
        &self,
        backend: Backend,
        scene: &Scene,
        seed: u64,
    ) -> Result<Box<dyn Robot>, RobotError> {
        match backend {
            Backend::Sim => Ok(Box::new(SimRobot::new(
                scene.clone(),
                self.sim.clone(),
                seed,
            )?)),
        }
    }
}
