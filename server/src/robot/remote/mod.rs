//! The remote backend and the driver protocol: [`RemoteRobot`] drives a robot behind a driver
//! over a WebSocket of JSON messages ([`protocol`], specified in `server/docs/driver-protocol.md`),
//! [`Drivers`] reaches every connected driver for an emergency stop, and [`sim_driver`] is the
//! reference driver serving the protocol from the simulator.

mod drivers;
mod link;
pub mod protocol;
mod remote_robot;
pub mod sim_driver;

pub use drivers::{Drivers, StopReport};
pub use link::LinkParams;
pub use remote_robot::{RemoteParams, RemoteRobot, check_url as check_driver_url};
