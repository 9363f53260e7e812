//! The command's files: every curve as CSV and JSON, Figure 8 as PNG and SVG.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::figure;
use super::harness::BenchmarkResult;
use super::summary::PolicySummary;

/// Size of Figure 8, in pixels.
const FIGURE_SIZE: (u32, u32) = (1000, 620);

/// Why the output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// The figure could not be drawn.
    #[error("drawing {path}: {message}")]
    Figure {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The JSON could not be encoded.
    #[error("encoding JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// The files written, in order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// Paths of the files written.
    pub paths: Vec<PathBuf>,
}

/// Writes `pulls.csv` (one row per pull of every run), `mean_curves.csv`, `curves.json`
/// (parameters, summary, mean and per-function curves), `table.md`, and Figure 8 as
/// `bandits-{dims}d.png` and `.svg`, all in `dir` (created if missing).
///
/// # Errors
/// If a file cannot be written or the figure cannot be drawn.
pub fn write_all(
    dir: &Path,
    result: &BenchmarkResult,
    summary: &[PolicySummary],
    table: &str,
) -> Result<Written, OutputError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut paths = Vec::new();

    let path = dir.join("pulls.csv");
    write_with(&path, |w| write_pulls_csv(w, result))?;
    paths.push(path);

    let path = dir.join("mean_curves.csv");
    write_with(&path, |w| {
        writeln!(
            w,
            "policy,horizon,pull,mean_expected_reward,max_expected_reward"
        )?;
        for runs in &result.policies {
            for (i, v) in runs.mean_curve().iter().enumerate() {
                writeln!(
                    w,
                    "{},{},{},{v:.6},{:.6}",
                    runs.policy.label(),
                    runs.horizon,
                    i + 1,
                    result.max_expected
                )?;
            }
        }
        Ok(())
    })?;
    paths.push(path);

    let path = dir.join("curves.json");
    let json = curves_json(result, summary)?;
    write_with(&path, |w| w.write_all(json.as_bytes()))?;
    paths.push(path);

    let path = dir.join("table.md");
    write_with(&path, |w| w.write_all(table.as_bytes()))?;
    paths.push(path);

    let stem = format!("bandits-{}d", result.params.dims);
    let path = dir.join(format!("{stem}.png"));
    figure::register_embedded_font().map_err(|message| OutputError::Figure {
        path: path.clone(),
        message,
    })?;
    {
        let area = BitMapBackend::new(&path, FIGURE_SIZE).into_drawing_area();
        figure::draw(&area, result).map_err(|e| OutputError::Figure {
            path: path.clone(),
            message: e.to_string(),
        })?;
    }
    paths.push(path);

    let path = dir.join(format!("{stem}.svg"));
    {
        let area = SVGBackend::new(&path, FIGURE_SIZE).into_drawing_area();
        figure::draw(&area, result).map_err(|e| OutputError::Figure {
            path: path.clone(),
            message: e.to_string(),
        })?;
    }
    paths.push(path);
    Ok(Written { paths })
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_with(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    let mut w = BufWriter::new(File::create(path).map_err(io(path))?);
    body(&mut w).map_err(io(path))?;
    w.flush().map_err(io(path))
}

fn write_pulls_csv(w: &mut impl Write, result: &BenchmarkResult) -> std::io::Result<()> {
    let dims = result.params.dims;
    write!(w, "policy,horizon,function,pull")?;
    for j in 0..dims {
        write!(w, ",x{j}")?;
    }
    writeln!(
        w,
        ",reward,expected_reward,compute_seconds,exploitation,converged"
    )?;
    for runs in &result.policies {
        for r in &runs.runs {
            for t in 0..runs.horizon {
                write!(
                    w,
                    "{},{},{},{}",
                    runs.policy.label(),
                    runs.horizon,
                    r.function,
                    t + 1
                )?;
                for xi in &r.arms[t] {
                    write!(w, ",{xi:.6}")?;
                }
                write!(
                    w,
                    ",{:.6},{:.6},{:.3e}",
                    r.rewards[t], r.expected[t], r.compute_seconds[t]
                )?;
                match r.convergence[t] {
                    Some(c) => writeln!(w, ",{:.6},{}", c.exploitation, c.converged)?,
                    None => writeln!(w, ",,")?,
                }
            }
        }
    }
    Ok(())
}

/// The JSON document: parameters, summary rows, and per policy the mean curve and the expected
/// reward of every pull of every run.
fn curves_json(
    result: &BenchmarkResult,
    summary: &[PolicySummary],
) -> Result<String, serde_json::Error> {
    let policies: Vec<serde_json::Value> = result
        .policies
        .iter()
        .map(|runs| {
            serde_json::json!({
                "policy": runs.policy.label(),
                "horizon": runs.horizon,
                "mean_expected_reward": runs.mean_curve(),
                "expected_reward_per_function": runs.runs.iter().map(|r| &r.expected).collect::<Vec<_>>(),
            })
        })
        .collect();
    serde_json::to_string(&serde_json::json!({
        "params": result.params,
        "max_expected_reward": result.max_expected,
        "summary": summary,
        "curves": policies,
    }))
}
