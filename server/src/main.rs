//! The `grasplab` command: runs the lab server, benchmarks and figure generators.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};

/// GraspLab: learning robot grasps with an active learner and a reactive controller.
#[derive(Parser)]
#[command(name = "grasplab", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
}

#[derive(Subcommand)]
enum FigureCommand {
    /// Figures 6 and 7: DMP amplitude generalisation and reaches to goals on a semicircle.
    Dmp {
        /// Directory to write figure6/figure7 .png and .svg into.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum DemonstrationCommand {
    /// Write the synthetic reach-to-grasp demonstration (the one in scenes/demonstrations/) as CSV.
    Generate {
        /// The CSV file to write.
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Figures {
            figure: FigureCommand::Dmp { out },
        } => {
            let written = grasplab::motion::figures::write_all(&out)
                .with_context(|| format!("writing the DMP figures into {}", out.display()))?;
            for path in written {
                println!("{}", path.display());
            }
        }
        Command::Demonstrations {
            command: DemonstrationCommand::Generate { out },
        } => {
            let csv = grasplab::motion::generator::reach_to_grasp_csv();
            std::fs::write(&out, csv).with_context(|| format!("writing {}", out.display()))?;
            println!("{}", out.display());
        }
    }
    Ok(())
}
