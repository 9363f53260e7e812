//! Demonstrated grasps measured in the simulator (Section 2.6): hand-chosen grasp sites per
//! object (`scenes/grasps/sites.toml`), perturbed as a human demonstrator would place the hand,
//! each run over several placement seeds, written as the scene's demonstrated-grasps CSV with
//! the measured mean reward.
//!
//! A demonstrator aims at a site and misses it a little: each demonstration is the site plus
//! independent Gaussian offsets, `N(0, position_std)` per position axis and `N(0, rotation_std)`
//! per rotation-vector component, redrawn until it lies inside the scene's grasp bounds (the
//! learner refuses grasps outside them). The reward is not chosen: it is the mean of the
//! simulated rewards over placement seeds `1..=seeds`.

use std::fmt::Write as _;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Deserialize;

use super::landscape::mean_std;
use super::trial_batch::{
    ClutterRates, PRESS_THRESHOLD, PressFigures, TrialJob, TrialSummary, ratio,
};
use crate::scene::GraspSpace;

/// Why a sites file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum SitesError {
    /// The TOML does not parse or has the wrong shape.
    #[error("sites file: {0}")]
    Parse(String),
    /// The file has no entry for the object.
    #[error("sites file has no object named {0:?}")]
    UnknownObject(String),
    /// A value is out of range.
    #[error("sites of {object}: {reason}")]
    Invalid {
        /// The object.
        object: String,
        /// What is wrong.
        reason: String,
    },
}

/// The sites file: demonstration sites for every object.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SitesFile {
    /// One entry per object.
    pub objects: Vec<ObjectSites>,
}

/// The sites and the demonstrator's spread for one object.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSites {
    /// The scene object's name (the target of the scenes that share these demonstrations).
    pub name: String,
    /// Standard deviation of the demonstrator's position error per axis, m.
    pub position_std: f64,
    /// Standard deviation of the demonstrator's rotation error per rotation-vector component, rad.
    pub rotation_std: f64,
    /// The sites.
    pub sites: Vec<Site>,
}

/// A grasp a demonstrator aims for.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Site {
    /// What the grasp is (for people).
    pub name: String,
    /// `[x, y, z, rx, ry, rz]` in the object frame (m, rad), the scene's parametrisation.
    pub grasp: [f64; 6],
    /// Demonstrations drawn around it.
    pub count: usize,
}

impl SitesFile {
    /// Parses a sites file.
    pub fn parse(text: &str) -> Result<Self, SitesError> {
        toml::from_str(text).map_err(|e| SitesError::Parse(e.to_string()))
    }

    /// The entry for `object`, checked against `space`: positive spreads, at least one site,
    /// every site inside the bounds.
    pub fn object(&self, object: &str, space: &GraspSpace) -> Result<&ObjectSites, SitesError> {
        let entry = self
            .objects
            .iter()
            .find(|o| o.name == object)
            .ok_or_else(|| SitesError::UnknownObject(object.to_owned()))?;
        let invalid = |reason: String| SitesError::Invalid {
            object: object.to_owned(),
            reason,
        };
        if !(entry.position_std >= 0.0 && entry.rotation_std >= 0.0) {
            return Err(invalid("position_std and rotation_std must be ≥ 0".into()));
        }
        if entry.sites.iter().map(|s| s.count).sum::<usize>() == 0 {
            return Err(invalid("no demonstrations (every count is 0)".into()));
        }
        if let Some(s) = entry.sites.iter().find(|s| !space.contains(&s.grasp)) {
            return Err(invalid(format!(
                "site {:?} {:?} lies outside the grasp bounds [{:?}, {:?}]",
                s.name,
                s.grasp,
                space.lo(),
                space.hi()
            )));
        }
        Ok(entry)
    }
}

/// One demonstration before it is measured: the grasp and the site it aimed for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Demonstration {
    /// Index of the site in its object's list.
    pub site: usize,
    /// The demonstrated grasp.
    pub grasp: [f64; 6],
}

/// Draws the demonstrations of `sites` (each site `count` times, in order) from `seed`, every
/// one inside `space`.
pub fn perturb(sites: &ObjectSites, space: &GraspSpace, seed: u64) -> Vec<Demonstration> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let position = Normal::new(0.0, sites.position_std).expect("checked std ≥ 0");
    let rotation = Normal::new(0.0, sites.rotation_std).expect("checked std ≥ 0");
    let mut out = Vec::new();
    for (index, site) in sites.sites.iter().enumerate() {
        for _ in 0..site.count {
            // The site itself is inside the bounds, so a redraw succeeds quickly unless the site
            // hugs a bound; after many misses take the site (never reached with shipped sites).
            let grasp = (0..1000)
                .map(|_| -> [f64; 6] {
                    std::array::from_fn(|i| {
                        let noise = if i < 3 { &position } else { &rotation };
                        site.grasp[i] + noise.sample(&mut rng)
                    })
                })
                .find(|g| space.contains(g))
                .unwrap_or(site.grasp);
            out.push(Demonstration { site: index, grasp });
        }
    }
    out
}

/// The jobs that measure `demonstrations`: each over placement seeds `1..=seeds`, grasp-major.
pub fn jobs(demonstrations: &[[f64; 6]], seeds: usize) -> Vec<TrialJob> {
    demonstrations
        .iter()
        .flat_map(|&grasp| (1..=seeds as u64).map(move |seed| TrialJob { grasp, seed }))
        .collect()
}

/// A demonstration with its measured trials.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredDemonstration {
    /// The site it aimed for (`None` for grasps read back from a CSV).
    pub site: Option<usize>,
    /// The grasp.
    pub grasp: [f64; 6],
    /// Reward per seed.
    pub rewards: Vec<f64>,
    /// Mean of `rewards`: the reward the CSV records.
    pub mean: f64,
    /// Sample standard deviation of `rewards`.
    pub std: f64,
    /// Seeds in which the object was lifted.
    pub lifts: usize,
    /// Seeds in which the hand moved the object.
    pub moved: usize,
}

/// Groups `trials` (from [`jobs`], `seeds` per grasp) by grasp.
pub fn measure(
    sites: &[Option<usize>],
    trials: &[TrialSummary],
    seeds: usize,
) -> Vec<MeasuredDemonstration> {
    trials
        .chunks(seeds.max(1))
        .zip(sites)
        .map(|(runs, &site)| {
            let rewards: Vec<f64> = runs.iter().map(|t| t.reward).collect();
            let (mean, std) = mean_std(&rewards);
            MeasuredDemonstration {
                site,
                grasp: runs[0].job.grasp,
                rewards,
                mean,
                std,
                lifts: runs.iter().filter(|t| t.lifted).count(),
                moved: runs.iter().filter(|t| t.moved_object()).count(),
            }
        })
        .collect()
}

/// What a set of measured demonstrations comes to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemonstrationFigures {
    /// Demonstrations.
    pub count: usize,
    /// Mean of their mean rewards.
    pub mean_reward: f64,
    /// Demonstrations that lifted the object in at least one seed.
    pub lifting: usize,
    /// Demonstrations that moved the object in at least one seed.
    pub moving: usize,
}

impl DemonstrationFigures {
    /// The figures of `demos`.
    pub fn of(demos: &[MeasuredDemonstration]) -> Self {
        Self {
            count: demos.len(),
            mean_reward: mean_std(&demos.iter().map(|d| d.mean).collect::<Vec<_>>()).0,
            lifting: demos.iter().filter(|d| d.lifts > 0).count(),
            moving: demos.iter().filter(|d| d.moved > 0).count(),
        }
    }
}

/// The demonstrated-grasps CSV (format of `crate::scene::parse_demonstrated_grasps`) with a
/// header saying how it was made: `command` (the command line that writes it) and `provenance`
/// (the sites, spreads and seeds).
pub fn demonstrations_csv(
    object: &str,
    command: &str,
    provenance: &str,
    demos: &[MeasuredDemonstration],
) -> String {
    let f = DemonstrationFigures::of(demos);
    let mut s = format!(
        "# Demonstrated grasps for the {object} scenes (Section 2.6 of the paper: {} grasps).\n# Written by `{command}`; rerun it to regenerate.\n",
        demos.len()
    );
    for line in provenance.lines() {
        let _ = writeln!(s, "# {line}");
    }
    s += "# Columns: x, y, z (palm centre in the object frame, m), rx, ry, rz (rotation vector relative\n# to the nominal hand, rad), reward (mean simulated reward over the seeds).\n";
    let _ = writeln!(
        s,
        "# Measured: mean reward {:.3}; {} of {} lift the object in at least one seed, {} move it.",
        f.mean_reward, f.lifting, f.count, f.moving
    );
    s += "x,y,z,rx,ry,rz,reward\n";
    for d in demos {
        let _ = writeln!(
            s,
            "{},{:.3}",
            d.grasp.map(|v| format!("{v:.4}")).join(","),
            d.mean
        );
    }
    s
}

/// The report in Markdown: one row per demonstration, then the figures, the presses on the target
/// before the close and, among clutter, the contact rates of every trial.
pub fn markdown(
    scene: &str,
    sites: Option<&ObjectSites>,
    demos: &[MeasuredDemonstration],
    presses: PressFigures,
    clutter: Option<ClutterRates>,
) -> String {
    let f = DemonstrationFigures::of(demos);
    let seeds = demos.first().map(|d| d.rewards.len()).unwrap_or(0);
    let mut s = format!(
        "# Demonstrated grasps in `{scene}`\n\n{} demonstrations, each over placement seeds 1–{seeds}.\n\n| # | site | grasp x,y,z,rx,ry,rz | mean | std | lifts | moved |\n|---:|---|---|---:|---:|---:|---:|\n",
        demos.len()
    );
    for (i, d) in demos.iter().enumerate() {
        let site = match (sites, d.site) {
            (Some(s), Some(k)) => s.sites[k].name.clone(),
            _ => "–".into(),
        };
        let _ = writeln!(
            s,
            "| {} | {site} | {} | {:.3} | {:.3} | {} of {seeds} | {} of {seeds} |",
            i + 1,
            d.grasp.map(|v| format!("{v:.3}")).join(","),
            d.mean,
            d.std,
            d.lifts,
            d.moved
        );
    }
    let _ = writeln!(
        s,
        "\n| figure | value |\n|---|---:|\n| mean reward | {:.3} |\n| lift in at least one seed | {} of {} ({:.0} %) |\n| move the object in at least one seed | {} of {} ({:.0} %) |",
        f.mean_reward,
        f.lifting,
        f.count,
        100.0 * ratio(f.lifting, f.count),
        f.moving,
        f.count,
        100.0 * ratio(f.moving, f.count)
    );
    let _ = writeln!(
        s,
        "| pressed the target before the close (> {PRESS_THRESHOLD} N) | {} of {} trials ({:.1} %) |\n| hardest press on the target before the close | {:.0} N |",
        presses.pressed,
        presses.reached,
        100.0 * presses.rate(),
        presses.hardest
    );
    if let Some(c) = clutter {
        let _ = writeln!(
            s,
            "| reactive reach touched clutter | {} of {} trials ({:.1} %) |\n| reverse check would hit clutter | {} of {} trials ({:.1} %) |",
            c.reactive_contacts,
            c.reached,
            100.0 * c.reactive_rate(),
            c.reverse_hits,
            c.checked,
            100.0 * c.reverse_rate()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_demonstrated_grasps;

    fn box_space() -> GraspSpace {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/wooden-box.toml");
        crate::scene::Scene::from_path(&path)
            .unwrap()
            .scene
            .grasp_space()
            .clone()
    }

    fn shipped_sites() -> SitesFile {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/grasps/sites.toml");
        SitesFile::parse(&std::fs::read_to_string(path).unwrap()).unwrap()
    }

    #[test]
    fn shipped_sites_give_the_papers_counts_inside_the_bounds() {
        let sites = shipped_sites();
        for (scene, object, count) in [
            ("wooden-box", "wooden-box", 7),
            ("watering-can", "watering-can", 10),
            ("paddle", "paddle", 25),
        ] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join(format!("../scenes/{scene}.toml"));
            let scene = crate::scene::Scene::from_path(&path).unwrap().scene;
            let space = scene.grasp_space();
            let entry = sites.object(object, space).unwrap();
            let demos = perturb(entry, space, 1);
            assert_eq!(demos.len(), count, "{object}");
            assert!(demos.iter().all(|d| space.contains(&d.grasp)), "{object}");
        }
    }

    #[test]
    fn perturbation_is_seeded_and_spreads_around_the_site() {
        let space = box_space();
        let sites = ObjectSites {
            name: "wooden-box".into(),
            position_std: 0.01,
            rotation_std: 0.1,
            sites: vec![Site {
                name: "top".into(),
                grasp: [0.0, -0.025, 0.14, 0.0, 0.0, 0.0],
                count: 200,
            }],
        };
        let a = perturb(&sites, &space, 3);
        assert_eq!(a, perturb(&sites, &space, 3));
        assert_ne!(a, perturb(&sites, &space, 4));
        let xs: Vec<f64> = a.iter().map(|d| d.grasp[0]).collect();
        let (m, s) = mean_std(&xs);
        assert!(m.abs() < 0.003 && (0.007..0.013).contains(&s), "{m} {s}");
        let rz: Vec<f64> = a.iter().map(|d| d.grasp[5]).collect();
        let (_, s) = mean_std(&rz);
        assert!((0.07..0.13).contains(&s), "{s}");
    }

    #[test]
    fn unknown_objects_and_sites_outside_the_bounds_are_refused() {
        let space = box_space();
        let mut file = SitesFile {
            objects: vec![ObjectSites {
                name: "wooden-box".into(),
                position_std: 0.01,
                rotation_std: 0.1,
                sites: vec![Site {
                    name: "far".into(),
                    grasp: [5.0, 0.0, 0.14, 0.0, 0.0, 0.0],
                    count: 1,
                }],
            }],
        };
        assert!(matches!(
            file.object("paddle", &space),
            Err(SitesError::UnknownObject(_))
        ));
        assert!(matches!(
            file.object("wooden-box", &space),
            Err(SitesError::Invalid { .. })
        ));
        file.objects[0].sites[0].grasp[0] = 0.0;
        assert!(file.object("wooden-box", &space).is_ok());
        assert!(SitesFile::parse("objects = 3").is_err());
    }

    #[test]
    fn measured_csv_parses_back_with_the_mean_rewards() {
        let grasps = [
            [0.01, 0.0, 0.14, 0.0, 0.0, 0.1],
            [0.0, 0.02, 0.15, 0.1, 0.0, 0.0],
        ];
        let job_list = jobs(&grasps, 3);
        assert_eq!(job_list.len(), 6);
        assert_eq!(job_list[3].seed, 1);
        let trials: Vec<TrialSummary> = job_list
            .iter()
            .zip([0.6, 0.0, 0.3, 0.0, 0.0, 0.0])
            .map(|(job, reward)| {
                let mut t = TrialSummary::failed(*job, String::new());
                t.error = None;
                t.reward = reward;
                t.lifted = reward > 0.0;
                t.object_moved = if reward > 0.0 { 0.1 } else { 0.0 };
                t
            })
            .collect();
        let measured = measure(&[Some(0), Some(1)], &trials, 3);
        assert_eq!(measured.len(), 2);
        assert!((measured[0].mean - 0.3).abs() < 1e-12);
        assert_eq!((measured[0].lifts, measured[1].lifts), (2, 0));
        let csv = demonstrations_csv(
            "wooden-box",
            "grasplab demonstrations grasps --scene wooden-box",
            "sites: grasps/sites.toml",
            &measured,
        );
        assert!(csv.contains("# Written by `grasplab demonstrations grasps --scene wooden-box`"));
        assert!(csv.contains("1 of 2 lift the object"), "{csv}");
        let back = parse_demonstrated_grasps(&csv).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].params, grasps[0]);
        assert!((back[0].reward - 0.3).abs() < 1e-9);
        let presses = PressFigures {
            reached: 4,
            pressed: 1,
            hardest: 57.0,
        };
        let md = markdown("wooden-box", None, &measured, presses, None);
        assert!(
            md.contains("| lift in at least one seed | 1 of 2 (50 %) |"),
            "{md}"
        );
        assert!(
            md.contains(
                "| pressed the target before the close (> 20 N) | 1 of 4 trials (25.0 %) |"
            ),
            "{md}"
        );
    }
}
