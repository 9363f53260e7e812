//! The `grasplab` command: runs the lab server, benchmarks and figure generators.

mod cli;

use anyhow::Context;
use clap::{Parser, Subcommand};
use grasplab::http::{AppState, app};
use grasplab::scene::SceneLibrary;
use grasplab::store::Store;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

/// GraspLab: a robot learns to grasp novel objects by trial and error.
#[derive(Debug, Parser)]
#[command(name = "grasplab", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Who may change the lab (README, "Access").
#[derive(Debug, clap::Args)]
struct AccessArgs {
    /// File holding the access token that mutating requests and WebSocket upgrades must carry
    /// (`Authorization: Bearer TOKEN`). Without it, a server bound beyond loopback generates a
    /// token and prints it once; one bound to loopback is open.
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// An origin (`https://lab.example:8443`) whose pages may call the API (CORS); repeat for
    /// more. Default: none, the dashboard is same-origin.
    #[arg(long = "allow-origin", value_name = "ORIGIN")]
    allow_origins: Vec<String>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the lab server (REST API under /api, the Rerun web viewer under /viewer/).
    Serve {
        /// Address to listen on; the default is loopback only.
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: SocketAddr,
        /// Directory of the SQLite database and uploads.
        #[arg(long, default_value = "./lab-data")]
        data_dir: PathBuf,
        /// Directory of the shipped scenes (default: the repository's scenes/).
        #[arg(long)]
        scenes_dir: Option<PathBuf>,
        /// Directory of `bench landscape` reports (`<dir>/<scene>/reevaluated.csv`), where the
        /// shipped scenes' oracles shown beside a session's rewards are read (default: the
        /// repository's server/docs/landscapes/).
        #[arg(long)]
        oracle_dir: Option<PathBuf>,
        #[command(flatten)]
        access: AccessArgs,
        #[command(flatten)]
        rerun: cli::rerun_sinks::RerunSinkArgs,
    },
    /// Reproduce figures of the paper.
    Figures {
        #[command(subcommand)]
        figure: FigureCommand,
    },
    /// Work with grasp demonstrations.
    Demonstrations {
        #[command(subcommand)]
        command: DemonstrationCommand,
    },
    /// Run one simulated grasp trial and print its result.
    Grasp(cli::grasp::GraspArgs),
    /// Run a headless grasp session: the learner picks grasps, the simulated robot tries them.
    Run(cli::run::RunArgs),
    /// Serve the robot driver protocol (server/docs/driver-protocol.md) from the simulator,
    /// for sessions with `"backend": "remote"`.
    Driver(cli::driver::DriverArgs),
    /// Print the OpenAPI document of every route (the dashboard's committed copy is
    /// `web/src/api/openapi.json`: `grasplab openapi > web/src/api/openapi.json`).
    Openapi,
    /// Run a benchmark.
    Bench {
        #[command(subcommand)]
        which: Bench,
    },
}

#[derive(Debug, Subcommand)]
enum FigureCommand {
    /// Figures 6 and 7: DMP amplitude generalisation and reaches to goals on a semicircle.
    Dmp {
        /// Directory to write figure6/figure7 .png and .svg into.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Debug, Subcommand)]
enum DemonstrationCommand {
    /// Write the synthetic reach-to-grasp demonstration (the one in scenes/demonstrations/) as CSV.
    Generate {
        /// The CSV file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Measure demonstrated grasps in the simulator: hand-chosen sites perturbed as a
    /// demonstrator would, each run over several seeds; writes the scene's grasps CSV.
    Grasps(grasplab::session::task_command::DemonstratedGraspsArgs),
}

#[derive(Debug, Subcommand)]
enum Bench {
    /// The continuum-armed bandit benchmark of Section 4.1 (Table 1 and Figure 8).
    Bandits(cli::bench_bandits::BanditBenchArgs),
    /// Simulated trials of a scene's demonstrated grasps: simulated against wall time.
    Sim(cli::bench_sim::SimBenchArgs),
    /// A scene's reward landscape: uniform random grasps, the best re-run over seeds.
    Landscape(grasplab::session::task_command::LandscapeArgs),
    /// Section 4.2 / Figure 12: grasp sessions per object in the cluttered scenes.
    Grasp(cli::bench_grasp::GraspBenchArgs),
    /// The planned reaches' joint speeds and accelerations against the robot's real limits.
    Reach(cli::bench_reach::ReachBenchArgs),
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,tower_http=warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Serve {
            addr,
            data_dir,
            scenes_dir,
            oracle_dir,
            access,
            rerun,
        } => serve(
            addr,
            data_dir,
            scenes_dir,
            oracle_dir,
            &access,
            rerun.sinks(addr.ip()),
        ),
        Command::Figures {
            figure: FigureCommand::Dmp { out },
        } => {
            let written = grasplab::motion::figures::write_all(&out)
                .with_context(|| format!("writing the DMP figures into {}", out.display()))?;
            for path in written {
                println!("{}", path.display());
            }
            Ok(())
        }
        Command::Demonstrations {
            command: DemonstrationCommand::Generate { out },
        } => {
            let csv = grasplab::motion::generator::reach_to_grasp_csv();
            std::fs::write(&out, csv).with_context(|| format!("writing {}", out.display()))?;
            println!("{}", out.display());
            Ok(())
        }
        Command::Demonstrations {
            command: DemonstrationCommand::Grasps(args),
        } => {
            print!(
                "{}",
                grasplab::session::task_command::demonstrated_grasps(&args)?
            );
            Ok(())
        }
        Command::Bench {
            which: Bench::Landscape(args),
        } => {
            print!("{}", grasplab::session::task_command::landscape(&args)?);
            Ok(())
        }
        Command::Bench {
            which: Bench::Bandits(args),
        } => {
            print!("{}", cli::bench_bandits::run(&args)?);
            Ok(())
        }
        Command::Bench {
            which: Bench::Grasp(args),
        } => {
            print!("{}", cli::bench_grasp::run(&args)?);
            Ok(())
        }
        Command::Bench {
            which: Bench::Reach(args),
        } => {
            print!("{}", cli::bench_reach::run(&args)?);
            Ok(())
        }
        Command::Bench {
            which: Bench::Sim(args),
        } => {
            print!("{}", cli::bench_sim::bench(&args)?);
            Ok(())
        }
        Command::Grasp(args) => {
            print!("{}", cli::grasp::grasp(&args)?);
            Ok(())
        }
        Command::Openapi => {
            println!(
                "{}",
                serde_json::to_string_pretty(&grasplab::http::openapi())
                    .context("serialising the OpenAPI document")?
            );
            Ok(())
        }
        Command::Run(args) => {
            print!("{}", cli::run::run(&args)?);
            Ok(())
        }
        Command::Driver(args) => cli::driver::driver(&args),
    }
}

fn serve(
    addr: SocketAddr,
    data_dir: PathBuf,
    scenes_dir: Option<PathBuf>,
    oracle_dir: Option<PathBuf>,
    access: &AccessArgs,
    sinks: grasplab::telemetry::RecordingSinks,
) -> anyhow::Result<()> {
    let (token, token_source) = grasplab::http::token_for(addr.ip(), access.token_file.as_deref())?;
    let allowed_origins = access
        .allow_origins
        .iter()
        .map(|o| {
            let ok = (o.starts_with("http://") || o.starts_with("https://"))
                && !o.trim_end_matches('/').contains(['?', '#', ' '])
                && o.matches('/').count() == 2;
            anyhow::ensure!(
                ok,
                "--allow-origin {o:?}: an origin is scheme://host[:port], without a path"
            );
            o.parse::<axum::http::HeaderValue>()
                .with_context(|| format!("--allow-origin {o:?}"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let store = Store::open(&data_dir)
        .with_context(|| format!("opening the database in {}", data_dir.display()))?;
    let scenes_dir = SceneLibrary::dir_or_shipped(scenes_dir);
    let state = AppState::load_with_sinks(
        Arc::new(store),
        SceneLibrary::new(scenes_dir, Some(&data_dir))
            .with_oracle_dir(oracle_dir.unwrap_or_else(SceneLibrary::shipped_oracle_dir)),
        Arc::new(grasplab::session::BackendFactory::default()),
        sinks,
    )
    .map_err(|e| anyhow::anyhow!("loading the stored learners and demonstrations: {e}"))?;
    let mut state = state;
    state.access = Arc::new(grasplab::http::AccessPolicy {
        token: token.clone(),
        allowed_origins,
    });
    tracing::info!(
        learners = state.learners.len(),
        sessions = state.sessions.len(),
        data_dir = %data_dir.display(),
        "state loaded"
    );
    let runtime = tokio::runtime::Runtime::new().context("starting the async runtime")?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("binding {addr}"))?;
        let local = listener.local_addr()?;
        // Scripts and the api-tests read this line to learn the port when --addr has port 0.
        println!("grasplab listening on http://{local}");
        // Printed once, on the line after, for the operator (and scripts) to pass on.
        if let (Some(token), grasplab::http::TokenSource::Generated) = (&token, &token_source) {
            println!("grasplab access token: {}", token.reveal());
        }
        match (&token, &token_source) {
            (None, _) => tracing::info!("open: no access token (loopback only)"),
            (Some(_), source) => tracing::info!(?source, "mutating requests need the access token"),
        }
        tracing::info!(%local, "listening");
        axum::serve(listener, app(state))
            .with_graceful_shutdown(shutdown_signal())
            .await
            .context("serving")?;
        tracing::info!("shut down cleanly");
        Ok(())
    })
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        if let Ok(mut s) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        {
            s.recv().await;
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
