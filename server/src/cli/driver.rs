//! `grasplab driver --sim`: the reference robot driver, serving the driver protocol from the
//! built-in simulator in a process of its own, for sessions with `"backend": "remote"`.

use std::io::Write;
use std::net::TcpListener;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;

use grasplab::robot::remote::sim_driver::{DriverParams, serve};
use grasplab::robot::{SimParams, SimRobot};
use grasplab::session::load_scene;

/// Options of `grasplab driver`.
#[derive(Debug, Clone, clap::Args)]
pub struct DriverArgs {
    /// Serve the simulated robot of the scene (the only driver built in).
    #[arg(long, required = true)]
    pub sim: bool,
    /// The scene to simulate (a shipped or uploaded scene name).
    #[arg(long)]
    pub scene: String,
    /// Address to listen on; port 0 picks a free one (printed).
    #[arg(long, default_value = "127.0.0.1:9100")]
    pub bind: String,
    /// Seed of the placement before the server's first reset (each reset names its own).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Silence from the server after which the arm stops, s.
    #[arg(long, default_value_t = 0.5)]
    pub watchdog: f64,
    /// Withhold the measured reward (`reward: null` in every result): the session waits for
    /// the operator to enter it (`POST /api/sessions/{id}/trials/{n}/reward` or the dashboard).
    #[arg(long)]
    pub operator_reward: bool,
    /// Answer `observe` with the cameras' raw ECVDs only: the server estimates the object's
    /// pose against the scene's object model.
    #[arg(long)]
    pub raw_ecvds: bool,
    /// Declare and simulate the real PA-10's limits (the URDF speeds, 20 rad/s²) instead of the
    /// simulator's 100 × ones: the server then times every reach to them, as it would for the
    /// real arm (server/docs/driver-protocol.md, "Timing").
    #[arg(long)]
    pub real_limits: bool,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
    /// Data directory whose uploaded scenes are also looked up.
    #[arg(long)]
    pub data_dir: Option<PathBuf>,
}

/// Runs the driver until the process is killed. Prints
/// `grasplab driver listening on ws://HOST:PORT` once it accepts connections.
pub fn driver(args: &DriverArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.watchdog.is_finite() && args.watchdog > 0.1,
        "--watchdog must be more than 0.1 s (two heartbeat periods)"
    );
    let scene = load_scene(&args.scene, &args.scenes_dir, &args.data_dir)?;
    let urdf_path = scene
        .resolve(scene.robot_urdf())
        .with_context(|| format!("robot model {} not found", scene.robot_urdf().as_str()))?;
    let urdf = std::fs::read_to_string(&urdf_path)
        .with_context(|| format!("reading {}", urdf_path.display()))?;
    let params = SimParams::at_limits(args.real_limits);
    let robot = SimRobot::new(scene, params, args.seed)?;
    let listener =
        TcpListener::bind(&args.bind).with_context(|| format!("binding {}", args.bind))?;
    let addr = listener.local_addr()?;
    println!("grasplab driver listening on ws://{addr}");
    std::io::stdout().flush()?;
    let params = DriverParams {
        watchdog_timeout: args.watchdog,
        operator_reward: args.operator_reward,
        raw_ecvds: args.raw_ecvds,
        ..DriverParams::default()
    };
    serve(listener, Arc::new(robot), urdf, params);
    Ok(())
}
