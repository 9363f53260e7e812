//! The reward landscape of a scene: uniform random grasps in its grasp bounds, the best of them
//! re-run over several seeds, and the figures that say whether the task can be learned — the
//! share of grasps that lift, reward quantiles, the mean random reward and the best re-evaluated
//! mean reward (the oracle learning is measured against, DESIGN.md "Oracle for Figure 12"), and
//! among clutter the reactive contact and reverse-check hit rates.

use std::fmt::Write as _;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::trial_batch::{ClutterRates, TrialJob, TrialSummary, ratio};
use crate::scene::GraspSpace;

/// The quantiles every report lists.
pub const QUANTILES: [f64; 7] = [0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 1.0];

/// How a landscape is sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct LandscapeParams {
    /// Uniform random grasps (default `500`).
    pub grasps: usize,
    /// Seed of the random grasps (default `1`); random grasp `i` runs with placement seed `i + 1`.
    pub seed: u64,
    /// How many of the best random grasps are re-run, with every other one tied with the last of
    /// them (default `10`; see [`best_indices`]).
    pub reevaluate: usize,
    /// Placement seeds of each re-run, `1..=seeds` (default `10`).
    pub seeds: usize,
}

impl Default for LandscapeParams {
    fn default() -> Self {
        Self {
            grasps: 500,
            seed: 1,
            reevaluate: 10,
            seeds: 10,
        }
    }
}

/// `n` grasps drawn uniformly within the bounds of `space`, reproducibly from `seed`.
pub fn uniform_grasps(space: &GraspSpace, n: usize, seed: u64) -> Vec<[f64; 6]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (lo, hi) = (space.lo(), space.hi());
    (0..n)
        .map(|_| std::array::from_fn(|i| rng.random_range(lo[i]..=hi[i])))
        .collect()
}

/// The random-grasp jobs of `params`: grasp `i` with placement seed `i + 1`.
pub fn random_jobs(space: &GraspSpace, params: &LandscapeParams) -> Vec<TrialJob> {
    uniform_grasps(space, params.grasps, params.seed)
        .into_iter()
        .enumerate()
        .map(|(i, grasp)| TrialJob {
            grasp,
            seed: i as u64 + 1,
        })
        .collect()
}

/// Quantiles `qs` (each in [0, 1]) of `values` by linear interpolation between order statistics
/// (type 7 of Hyndman and Fan, R's default); `NaN` for an empty list.
pub fn quantiles(values: &[f64], qs: &[f64]) -> Vec<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    qs.iter()
        .map(|&q| {
            if sorted.is_empty() {
                return f64::NAN;
            }
            let h = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
            let (i, frac) = (h.floor() as usize, h - h.floor());
            let next = sorted[(i + 1).min(sorted.len() - 1)];
            sorted[i] + frac * (next - sorted[i])
        })
        .collect()
}

/// Mean and sample standard deviation (n − 1; 0 for fewer than two values).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Indices of the `k` highest rewards above zero and of every other reward equal to the k-th,
/// highest first, ties in index order: the random grasps worth re-running (a grasp that scored 0
/// once is not a candidate for the best).
///
/// The reward saturates at 1 for a grasp whose fingers hardly move while lifting, so many random
/// grasps can tie at the top: cut at k in index order, the paddle's landscape once re-ran 10 of
/// its 15 grasps at 1.000 and missed the two that score 1.0 in every seed (its oracle read 0.856
/// instead of 1.000).
pub fn best_indices(rewards: &[f64], k: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..rewards.len()).filter(|&i| rewards[i] > 0.0).collect();
    order.sort_by(|&a, &b| rewards[b].total_cmp(&rewards[a]).then(a.cmp(&b)));
    if k == 0 {
        return Vec::new();
    }
    if let Some(&last) = order.get(k - 1) {
        let cut = rewards[last];
        let tied = order[k..]
            .iter()
            .take_while(|&&i| rewards[i] == cut)
            .count();
        order.truncate(k + tied);
    }
    order
}

/// One random grasp re-run over several seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Reevaluation {
    /// Index of the grasp among the random ones.
    pub index: usize,
    /// The grasp.
    pub grasp: [f64; 6],
    /// Its reward in the random run.
    pub first_reward: f64,
    /// Its reward per re-run seed, seeds `1..=n` in order.
    pub rewards: Vec<f64>,
    /// How many of the re-runs lifted the object.
    pub lifts: usize,
    /// Mean of `rewards`.
    pub mean: f64,
    /// Sample standard deviation of `rewards`.
    pub std: f64,
}

impl Reevaluation {
    /// Gathers the re-runs of random grasp `index` (which scored `first_reward`).
    pub fn new(index: usize, first_reward: f64, reruns: &[TrialSummary]) -> Self {
        let rewards: Vec<f64> = reruns.iter().map(|t| t.reward).collect();
        let (mean, std) = mean_std(&rewards);
        Self {
            index,
            grasp: reruns.first().map(|t| t.job.grasp).unwrap_or([f64::NAN; 6]),
            first_reward,
            lifts: reruns.iter().filter(|t| t.lifted).count(),
            rewards,
            mean,
            std,
        }
    }
}

/// Orders re-evaluations by mean reward, best first (ties: lower std, then index).
pub fn rank(mut reevaluations: Vec<Reevaluation>) -> Vec<Reevaluation> {
    reevaluations.sort_by(|a, b| {
        b.mean
            .total_cmp(&a.mean)
            .then(a.std.total_cmp(&b.std))
            .then(a.index.cmp(&b.index))
    });
    reevaluations
}

/// A scene's landscape: every random trial, the ranked re-evaluations and the figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Landscape {
    /// The scene's name.
    pub scene: String,
    /// How it was sampled.
    pub params: LandscapeParams,
    /// The grasp bounds sampled, `[lo, hi]`.
    pub bounds: [[f64; 6]; 2],
    /// The random trials, in job order.
    pub trials: Vec<TrialSummary>,
    /// The re-run best random grasps, best mean first.
    pub reevaluated: Vec<Reevaluation>,
    /// Whether the scene has clutter.
    pub cluttered: bool,
}

/// The landscape's headline figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandscapeFigures {
    /// Share of random grasps that lifted the object.
    pub lift_share: f64,
    /// Share of random grasps that moved the object.
    pub moved_share: f64,
    /// Mean reward of the random grasps.
    pub mean_reward: f64,
    /// Best re-evaluated mean reward (0 when nothing was re-run).
    pub best_mean: f64,
    /// Its sample standard deviation over the re-run seeds.
    pub best_std: f64,
    /// Random grasps whose trial could not run (observation or planning failed).
    pub failed: usize,
    /// Random grasps whose reach left the arm's workspace.
    pub aborted: usize,
}

impl Landscape {
    /// The rewards of the random trials.
    pub fn rewards(&self) -> Vec<f64> {
        self.trials.iter().map(|t| t.reward).collect()
    }

    /// The headline figures.
    pub fn figures(&self) -> LandscapeFigures {
        let n = self.trials.len();
        let best = self.reevaluated.first();
        LandscapeFigures {
            lift_share: ratio(self.trials.iter().filter(|t| t.lifted).count(), n),
            moved_share: ratio(self.trials.iter().filter(|t| t.moved_object()).count(), n),
            mean_reward: mean_std(&self.rewards()).0,
            best_mean: best.map(|b| b.mean).unwrap_or(0.0),
            best_std: best.map(|b| b.std).unwrap_or(0.0),
            failed: self.trials.iter().filter(|t| t.error.is_some()).count(),
            aborted: self.trials.iter().filter(|t| t.aborted).count(),
        }
    }

    /// Clutter figures over the random trials, for cluttered scenes.
    pub fn clutter(&self) -> Option<ClutterRates> {
        self.cluttered.then(|| ClutterRates::of(&self.trials))
    }

    /// The report in Markdown.
    pub fn markdown(&self) -> String {
        let f = self.figures();
        let p = &self.params;
        let n = self.trials.len();
        let mut s = format!(
            "# Reward landscape of `{}`\n\n{} uniform random grasps in the scene's bounds (grasp seed {}, placement seed = index + 1); the best {} (and any tied with the last of them: {} in all) re-run over placement seeds 1–{}.\n\n",
            self.scene,
            n,
            p.seed,
            p.reevaluate,
            self.reevaluated.len(),
            p.seeds
        );
        let bounds = |b: &[f64; 6]| b.map(|v| format!("{v:.3}")).join(", ");
        let _ = writeln!(
            s,
            "Bounds `[x, y, z, rx, ry, rz]`: lo [{}], hi [{}].\n",
            bounds(&self.bounds[0]),
            bounds(&self.bounds[1])
        );
        s += "| figure | value |\n|---|---:|\n";
        let lifted = self.trials.iter().filter(|t| t.lifted).count();
        let moved = self.trials.iter().filter(|t| t.moved_object()).count();
        let _ = writeln!(
            s,
            "| random grasps that lift | {lifted} of {n} ({:.1} %) |",
            100.0 * f.lift_share
        );
        let _ = writeln!(
            s,
            "| random grasps that move the object | {moved} of {n} ({:.1} %) |",
            100.0 * f.moved_share
        );
        let _ = writeln!(s, "| mean random reward | {:.3} |", f.mean_reward);
        let _ = writeln!(
            s,
            "| best re-evaluated mean reward (std over {} seeds) | {:.3} ({:.3}) |",
            p.seeds, f.best_mean, f.best_std
        );
        let _ = writeln!(
            s,
            "| mean random reward / best | {:.3} |",
            if f.best_mean > 0.0 {
                f.mean_reward / f.best_mean
            } else {
                f64::NAN
            }
        );
        let _ = writeln!(
            s,
            "| trials out of reach / failed | {} / {} |",
            f.aborted, f.failed
        );
        if let Some(c) = self.clutter() {
            let _ = writeln!(
                s,
                "| reactive reach touched clutter | {} of {} ({:.1} %) |",
                c.reactive_contacts,
                c.reached,
                100.0 * c.reactive_rate()
            );
            let _ = writeln!(
                s,
                "| reverse check would hit clutter | {} of {} ({:.1} %) |",
                c.reverse_hits,
                c.checked,
                100.0 * c.reverse_rate()
            );
        }
        let q = quantiles(&self.rewards(), &QUANTILES);
        s += "\nReward quantiles of the random grasps:\n\n| ";
        s += &QUANTILES
            .iter()
            .map(|q| format!("q{:.0}", q * 100.0))
            .collect::<Vec<_>>()
            .join(" | ");
        s += " |\n|";
        s += &"---:|".repeat(QUANTILES.len());
        s += "\n| ";
        s += &q
            .iter()
            .map(|v| format!("{v:.3}"))
            .collect::<Vec<_>>()
            .join(" | ");
        s += " |\n\nRe-evaluated best random grasps:\n\n| rank | index | grasp x,y,z,rx,ry,rz | first reward | mean | std | lifts |\n|---:|---:|---|---:|---:|---:|---:|\n";
        for (rank, r) in self.reevaluated.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {} of {} |",
                rank + 1,
                r.index,
                r.grasp.map(|v| format!("{v:.3}")).join(","),
                r.first_reward,
                r.mean,
                r.std,
                r.lifts,
                r.rewards.len()
            );
        }
        s
    }
}

/// The random trials as CSV: one row per trial.
pub fn trials_csv(trials: &[TrialSummary]) -> String {
    let mut s = String::from(
        "index,seed,x,y,z,rx,ry,rz,reward,lifted,object_moved,aborted,clutter_contact,reverse_hit,trial_time,wall_time,error\n",
    );
    for (i, t) in trials.iter().enumerate() {
        let g = t.job.grasp.map(|v| format!("{v:.5}")).join(",");
        let hit = t.reverse_hit.map(|h| h.to_string()).unwrap_or_default();
        let error = t
            .error
            .as_deref()
            .map(|e| format!("\"{}\"", e.replace('"', "'")))
            .unwrap_or_default();
        let _ = writeln!(
            s,
            "{i},{},{g},{:.4},{},{:.4},{},{},{hit},{:.3},{:.3},{error}",
            t.job.seed,
            t.reward,
            t.lifted,
            t.object_moved,
            t.aborted,
            t.clutter_contact,
            t.trial_time,
            t.wall_time
        );
    }
    s
}

/// The re-evaluations as CSV: one row per re-run grasp, rewards per seed in the last columns.
pub fn reevaluations_csv(reevaluated: &[Reevaluation]) -> String {
    let seeds = reevaluated
        .iter()
        .map(|r| r.rewards.len())
        .max()
        .unwrap_or(0);
    let mut s = String::from("rank,index,x,y,z,rx,ry,rz,first_reward,mean,std,lifts");
    for k in 1..=seeds {
        let _ = write!(s, ",seed_{k}");
    }
    s.push('\n');
    for (rank, r) in reevaluated.iter().enumerate() {
        let _ = write!(
            s,
            "{},{},{},{:.4},{:.4},{:.4},{}",
            rank + 1,
            r.index,
            r.grasp.map(|v| format!("{v:.5}")).join(","),
            r.first_reward,
            r.mean,
            r.std,
            r.lifts
        );
        for v in &r.rewards {
            let _ = write!(s, ",{v:.4}");
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(grasp: [f64; 6], seed: u64, reward: f64, lifted: bool) -> TrialSummary {
        let mut t = TrialSummary::failed(TrialJob { grasp, seed }, String::new());
        t.error = None;
        t.reward = reward;
        t.lifted = lifted;
        t
    }

    #[test]
    fn quantiles_interpolate_between_order_statistics() {
        let v = [4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(quantiles(&v, &[0.0, 0.5, 1.0]), vec![1.0, 3.0, 5.0]);
        assert_eq!(quantiles(&v, &[0.25, 0.9]), vec![2.0, 4.6]);
        assert_eq!(quantiles(&[0.7], &[0.1, 0.9]), vec![0.7, 0.7]);
        assert!(quantiles(&[], &[0.5])[0].is_nan());
    }

    #[test]
    fn mean_and_sample_std() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((s - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_std(&[0.4]), (0.4, 0.0));
    }

    #[test]
    fn best_indices_skip_zeros_and_order_ties_by_index() {
        let rewards = [0.0, 0.5, 0.9, 0.5, 0.0, 0.7];
        assert_eq!(best_indices(&rewards, 2), vec![2, 5]);
        assert_eq!(best_indices(&rewards, 10), vec![2, 5, 1, 3]);
        assert!(best_indices(&[0.0, 0.0], 2).is_empty());
        assert!(best_indices(&rewards, 0).is_empty());
    }

    #[test]
    fn best_indices_keep_every_grasp_tied_with_the_last_one_kept() {
        let rewards = [0.0, 0.5, 0.9, 0.5, 0.0, 0.7, 0.5, 1.0];
        assert_eq!(best_indices(&rewards, 3), vec![7, 2, 5]);
        assert_eq!(best_indices(&rewards, 4), vec![7, 2, 5, 1, 3, 6]);
        assert_eq!(best_indices(&[1.0, 1.0, 1.0], 1), vec![0, 1, 2]);
    }

    #[test]
    fn ranking_prefers_the_best_mean_not_the_luckiest_first_trial() {
        let lucky = Reevaluation::new(
            0,
            0.95,
            &[
                trial([0.0; 6], 1, 0.9, true),
                trial([0.0; 6], 2, 0.0, false),
            ],
        );
        let steady = Reevaluation::new(
            1,
            0.6,
            &[
                trial([1.0; 6], 1, 0.6, true),
                trial([1.0; 6], 2, 0.62, true),
            ],
        );
        let ranked = rank(vec![lucky, steady]);
        assert_eq!(ranked[0].index, 1);
        assert_eq!(ranked[0].lifts, 2);
        assert!((ranked[0].mean - 0.61).abs() < 1e-12);
        assert_eq!(ranked[1].lifts, 1);
    }

    #[test]
    fn uniform_grasps_are_seeded_and_inside_the_bounds() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/wooden-box.toml");
        let scene = crate::scene::Scene::from_path(&path).unwrap().scene;
        let space = scene.grasp_space();
        let mid = 0.5 * (space.lo()[2] + space.hi()[2]);
        let a = uniform_grasps(space, 200, 7);
        assert_eq!(a, uniform_grasps(space, 200, 7));
        assert_ne!(a, uniform_grasps(space, 200, 8));
        assert!(a.iter().all(|g| space.contains(g)));
        // Uniform: about half of each coordinate below the midpoint.
        let below = a.iter().filter(|g| g[2] < mid).count();
        assert!((70..130).contains(&below), "{below}");
        let jobs = random_jobs(
            space,
            &LandscapeParams {
                grasps: 3,
                seed: 7,
                ..LandscapeParams::default()
            },
        );
        assert_eq!(jobs.iter().map(|j| j.seed).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!(jobs[0].grasp, a[0]);
    }

    #[test]
    fn csv_and_markdown_carry_every_trial_and_the_figures() {
        let trials = vec![
            trial([0.0; 6], 1, 0.8, true),
            trial([0.1; 6], 2, 0.0, false),
            trial([0.2; 6], 3, 0.2, true),
            trial([0.3; 6], 4, 0.0, false),
        ];
        let csv = trials_csv(&trials);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 5);
        assert_eq!(lines[0].split(',').count(), lines[1].split(',').count());
        assert!(lines[1].starts_with("0,1,0.00000,"), "{}", lines[1]);
        assert!(lines[1].contains(",0.8000,true,"), "{}", lines[1]);
        let reevaluated = rank(vec![Reevaluation::new(
            0,
            0.8,
            &[trial([0.0; 6], 1, 0.7, true), trial([0.0; 6], 2, 0.9, true)],
        )]);
        let re_csv = reevaluations_csv(&reevaluated);
        assert!(
            re_csv.starts_with(
                "rank,index,x,y,z,rx,ry,rz,first_reward,mean,std,lifts,seed_1,seed_2\n"
            )
        );
        assert!(re_csv.contains(",0.8000,0.8000,"), "{re_csv}");
        let landscape = Landscape {
            scene: "s".into(),
            params: LandscapeParams::default(),
            bounds: [[0.0; 6], [1.0; 6]],
            trials,
            reevaluated,
            cluttered: true,
        };
        let f = landscape.figures();
        assert_eq!(f.lift_share, 0.5);
        assert!((f.mean_reward - 0.25).abs() < 1e-12);
        assert!((f.best_mean - 0.8).abs() < 1e-12);
        let md = landscape.markdown();
        assert!(
            md.contains("| random grasps that lift | 2 of 4 (50.0 %) |"),
            "{md}"
        );
        assert!(md.contains("reverse check would hit clutter"), "{md}");
    }
}
