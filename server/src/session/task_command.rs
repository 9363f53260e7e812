//! The `grasplab bench landscape` and `grasplab demonstrations grasps` commands: many simulated
//! trials of a scene on two worker threads behind a progress bar, their reports printed and
//! written.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use super::demonstrated_grasps::{
    self as demos, Demonstration, MeasuredDemonstration, SitesFile, demonstrations_csv,
};
use super::landscape::{
    Landscape, LandscapeParams, Reevaluation, best_indices, random_jobs, rank, reevaluations_csv,
    trials_csv,
};
use super::landscape_figures::{dimension, write_pngs};
use super::single_trial::load_scene;
use super::trial_batch::{
    BatchResources, BatchSetup, ClutterRates, PressFigures, TrialJob, TrialSummary, run_batch,
};
use crate::scene::{Scene, SceneLibrary, parse_demonstrated_grasps};

/// `a,b`: two grasp dimension names (`x`, `y`, `z`, `rx`, `ry`, `rz`).
pub fn parse_dims(text: &str) -> Result<[usize; 2], String> {
    let names: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b] = names.as_slice() else {
        return Err(format!("{text:?}: give two dimensions, e.g. x,y"));
    };
    let index = |n: &str| dimension(n).ok_or_else(|| format!("{n:?} is not one of x,y,z,rx,ry,rz"));
    let (a, b) = (index(a)?, index(b)?);
    if a == b {
        return Err("the two dimensions must differ".into());
    }
    Ok([a, b])
}

/// Options of `grasplab bench landscape`.
#[derive(Debug, Clone, clap::Args)]
pub struct LandscapeArgs {
    /// The scene (a shipped or uploaded scene name).
    #[arg(long)]
    pub scene: String,
    /// Uniform random grasps in the scene's grasp bounds.
    #[arg(long, default_value_t = 500)]
    pub grasps: usize,
    /// Placement seeds of each re-run of the best random grasps (seeds 1..=N).
    #[arg(long, default_value_t = 10)]
    pub seeds: usize,
    /// How many of the best random grasps to re-run (and every other one tied with the last of
    /// them).
    #[arg(long, default_value_t = 10)]
    pub best: usize,
    /// Seed of the random grasps.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// The two grasp dimensions of the scatter figure.
    #[arg(long, default_value = "x,y", value_parser = parse_dims)]
    pub scatter: [usize; 2],
    /// Directory for landscape.md, trials.csv, reevaluated.csv, histogram.png, scatter.png
    /// [default: bench-landscape/SCENE].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
    /// Override a detractor parameter of the reactive plans, NAME=VALUE (repeatable; names as in
    /// `DetractorParams`, e.g. `tip_gain=2`), for tuning the reactive controller.
    #[arg(long = "detractor", value_parser = parse_detractor)]
    pub detractor: Vec<(String, f64)>,
}

/// Parses `NAME=VALUE`, a detractor parameter override (`--detractor tip_gain=2`).
pub fn parse_detractor(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("{text:?}: expected NAME=VALUE"))?;
    let value: f64 = value.trim().parse().map_err(|e| format!("{text:?}: {e}"))?;
    let name = name.trim().to_owned();
    crate::motion::DetractorParams::default().set(&name, value)?;
    Ok((name, value))
}

/// A scene's batch resources, loaded once, and the progress bar its batches run behind.
struct Loaded {
    resources: BatchResources,
}

impl Loaded {
    /// Loads scene `name`; `detractor` overrides the reactive plans' detractor parameters.
    fn new(
        name: &str,
        scenes_dir: &Option<PathBuf>,
        detractor: &[(String, f64)],
    ) -> anyhow::Result<Self> {
        let scene = load_scene(name, scenes_dir, &None)?;
        let mut resources = BatchResources::for_scene(scene)?;
        resources
            .plan
            .override_detractors(detractor)
            .map_err(anyhow::Error::msg)?;
        Ok(Self { resources })
    }

    fn scene(&self) -> &Scene {
        &self.resources.scene
    }

    fn setup(&self) -> BatchSetup<'_> {
        self.resources.setup()
    }

    /// Runs `jobs` behind a progress bar labelled `what`.
    fn run(&self, jobs: &[TrialJob], threads: usize, what: &str) -> Vec<TrialSummary> {
        let bar = progress(jobs.len(), what);
        let trials = run_batch(&self.setup(), jobs, threads, &|t: &TrialSummary| {
            if t.reward > 0.0 {
                bar.set_message(format!("last reward {:.3}", t.reward));
            }
            bar.inc(1);
        });
        bar.finish_and_clear();
        trials
    }
}

fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {what} (eta {{eta}})  {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

/// Runs `grasplab bench landscape`; writes the files and returns the Markdown report.
pub fn landscape(args: &LandscapeArgs) -> anyhow::Result<String> {
    if args.grasps == 0 || args.seeds == 0 {
        bail!("--grasps and --seeds must be at least 1");
    }
    let loaded = Loaded::new(&args.scene, &args.scenes_dir, &args.detractor)?;
    let params = LandscapeParams {
        grasps: args.grasps,
        seed: args.seed,
        reevaluate: args.best,
        seeds: args.seeds,
    };
    let space = loaded.scene().grasp_space();
    let trials = loaded.run(&random_jobs(space, &params), args.threads, "random grasps");
    let rewards: Vec<f64> = trials.iter().map(|t| t.reward).collect();
    let best = best_indices(&rewards, params.reevaluate);
    let rerun_jobs: Vec<TrialJob> = best
        .iter()
        .flat_map(|&i| {
            let grasp = trials[i].job.grasp;
            (1..=params.seeds as u64).map(move |seed| TrialJob { grasp, seed })
        })
        .collect();
    let reruns = loaded.run(&rerun_jobs, args.threads, "re-runs");
    let reevaluated = rank(
        best.iter()
            .zip(reruns.chunks(params.seeds))
            .map(|(&i, runs)| Reevaluation::new(i, rewards[i], runs))
            .collect(),
    );
    let landscape = Landscape {
        scene: args.scene.clone(),
        params,
        bounds: [space.lo(), space.hi()],
        trials,
        reevaluated,
        cluttered: loaded.scene().clutter().next().is_some(),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("bench-landscape").join(&args.scene));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut report = landscape.markdown();
    write(&out.join("landscape.md"), &report)?;
    write(&out.join("trials.csv"), &trials_csv(&landscape.trials))?;
    write(
        &out.join("reevaluated.csv"),
        &reevaluations_csv(&landscape.reevaluated),
    )?;
    write_pngs(
        &landscape,
        args.scatter,
        &out.join("histogram.png"),
        &out.join("scatter.png"),
        (720, 440),
    )
    .map_err(anyhow::Error::msg)?;
    report += &format!(
        "\nWritten: {}/{{landscape.md, trials.csv, reevaluated.csv, histogram.png, scatter.png}}\n",
        out.display()
    );
    Ok(report)
}

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// Options of `grasplab demonstrations grasps`.
#[derive(Debug, Clone, clap::Args)]
pub struct DemonstratedGraspsArgs {
    /// The scene whose target is demonstrated (its clutter, if any, is in the trials).
    #[arg(long)]
    pub scene: String,
    /// Placement seeds per demonstration (seeds 1..=K); the CSV records the mean reward.
    #[arg(long, default_value_t = 5)]
    pub seeds: usize,
    /// Seed of the demonstrator's perturbations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The sites file [default: grasps/sites.toml next to the scenes].
    #[arg(long)]
    pub sites: Option<PathBuf>,
    /// Measure the scene's shipped demonstrated grasps (its `grasp.demonstrations` file) instead
    /// of drawing new ones.
    #[arg(long)]
    pub shipped: bool,
    /// Write the CSV here (without it, only the report is printed).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Directory of the shipped scenes (default: the repository's scenes/).
    #[arg(long)]
    pub scenes_dir: Option<PathBuf>,
    /// Override a detractor parameter of the reactive plans, NAME=VALUE (repeatable; names as in
    /// `DetractorParams`, e.g. `tip_gain=2`), for tuning the reactive controller.
    #[arg(long = "detractor", value_parser = parse_detractor)]
    pub detractor: Vec<(String, f64)>,
}

/// Runs `grasplab demonstrations grasps`; writes the CSV if asked and returns the report.
pub fn demonstrated_grasps(args: &DemonstratedGraspsArgs) -> anyhow::Result<String> {
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let loaded = Loaded::new(&args.scene, &args.scenes_dir, &args.detractor)?;
    let scene = loaded.scene();
    let space = scene.grasp_space();
    let object = scene.target().name().to_owned();
    let scenes_dir = SceneLibrary::dir_or_shipped(args.scenes_dir.clone());
    let sites_path = args
        .sites
        .clone()
        .unwrap_or_else(|| scenes_dir.join("grasps/sites.toml"));
    let (grasps, site_of, sites): (Vec<[f64; 6]>, Vec<Option<usize>>, Option<_>) = if args.shipped {
        let path = scene
            .resolve(scene.grasp_demonstrations())
            .context("the scene's demonstrated grasps are missing")?;
        let shipped = parse_demonstrated_grasps(&std::fs::read_to_string(&path)?)
            .with_context(|| format!("reading {}", path.display()))?;
        (
            shipped.iter().map(|g| g.params).collect(),
            vec![None; shipped.len()],
            None,
        )
    } else {
        let text = std::fs::read_to_string(&sites_path)
            .with_context(|| format!("reading {}", sites_path.display()))?;
        let file = SitesFile::parse(&text)?;
        let entry = file.object(&object, space)?.clone();
        let drawn: Vec<Demonstration> = demos::perturb(&entry, space, args.seed);
        (
            drawn.iter().map(|d| d.grasp).collect(),
            drawn.iter().map(|d| Some(d.site)).collect(),
            Some(entry),
        )
    };
    let trials = loaded.run(
        &demos::jobs(&grasps, args.seeds),
        args.threads,
        "demonstration trials",
    );
    let measured: Vec<MeasuredDemonstration> = demos::measure(&site_of, &trials, args.seeds);
    let clutter = scene
        .clutter()
        .next()
        .is_some()
        .then(|| ClutterRates::of(&trials));
    let presses = PressFigures::of(&trials);
    let mut report = demos::markdown(&args.scene, sites.as_ref(), &measured, presses, clutter);
    if let Some(out) = &args.out {
        let mut command = format!(
            "grasplab demonstrations grasps --scene {} --seeds {}",
            args.scene, args.seeds
        );
        let provenance = if let Some(entry) = &sites {
            command += &format!(" --seed {}", args.seed);
            format!(
                "Hand-chosen sites from grasps/sites.toml ({} sites), perturbed as a demonstrator\nwould: N(0, {} m) per position axis, N(0, {} rad) per rotation component\n(perturbation seed {}); each run in the simulator with placement seeds 1–{}.",
                entry.sites.len(),
                entry.position_std,
                entry.rotation_std,
                args.seed,
                args.seeds
            )
        } else {
            command += " --shipped";
            format!(
                "The scene's shipped grasps re-measured with placement seeds 1–{}.",
                args.seeds
            )
        };
        command += &format!(" --out {}", out.display());
        write(
            out,
            &demonstrations_csv(&object, &command, &provenance, &measured),
        )?;
        report += &format!("\nWritten: {}\n", out.display());
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scatter_dimensions_parse_by_name() {
        assert_eq!(parse_dims("x,rz"), Ok([0, 5]));
        assert!(parse_dims("x").is_err());
        assert!(parse_dims("x,x").is_err());
        assert!(parse_dims("x,w").is_err());
    }
}
