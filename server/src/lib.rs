//! GraspLab: a lab server in which a robot learns to grasp novel objects by trial and error.
//!
//! The upper level is the Continuum Gaussian Bandits learner ([`learner`]); the lower level,
//! the world and the server are described in `ARCHITECTURE.md` at the repository root.

pub mod bandit;
pub mod http;
pub mod lab;
pub mod learner;
pub mod motion;
pub mod numeric;
pub mod perception;
pub mod robot;
pub mod scene;
pub mod session;
pub mod store;
pub mod telemetry;
