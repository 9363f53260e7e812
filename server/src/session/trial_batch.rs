//! Many simulated trials of one scene on a few worker threads: each (grasp, seed) job runs the
//! `grasplab grasp` path (observe → plan → execute) on a fresh robot and is reduced to the
//! figures the landscape and demonstration reports count.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Context;

use crate::motion::{GraspSkill, PlanParams};
use crate::robot::{RobotModel, SimParams, SimRobot, TrialOutcome};
use crate::scene::Scene;

use super::attempt::load_scene_skill;
use super::single_trial::run_trial;

/// An object that moved less than this during a trial was not moved by it, m (the settled
/// object jitters by well under a millimetre).
pub const MOVED_THRESHOLD: f64 = 0.005;

/// One trial to run: a grasp in the scene's parametrisation and the placement/sensor seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialJob {
    /// `[x, y, z, rx, ry, rz]` in the object frame (m, rad).
    pub grasp: [f64; 6],
    /// Seed of the object placement and the sensor noise.
    pub seed: u64,
}

/// What one trial came to.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSummary {
    /// The job.
    pub job: TrialJob,
    /// Reward in [0, 1] (0 for a trial that could not run).
    pub reward: f64,
    /// Whether the object rose and was held at the end ([`crate::robot::LiftMeasurement::lifted`]).
    pub lifted: bool,
    /// Largest distance of the target's origin from where it stood when the reach began, m.
    pub object_moved: f64,
    /// Whether the reach stopped before grasping (a planned sample out of the arm's reach).
    pub aborted: bool,
    /// Whether the robot touched clutter during the reactive reach.
    pub clutter_contact: bool,
    /// Hardest press of the robot on the target during the reach, before the close, N
    /// (`ReachTouch::peak_force` of [`crate::robot::trial`]).
    pub target_press: f64,
    /// Whether the unreactive approach would have hit clutter (`None` when not checked).
    pub reverse_hit: Option<bool>,
    /// Simulated trial time, s.
    pub trial_time: f64,
    /// Wall time of the trial's execution, s.
    pub wall_time: f64,
    /// Why the trial could not run (observation or planning failed), if it could not.
    pub error: Option<String>,
}

impl TrialSummary {
    /// Whether the hand touched and moved the object (by at least [`MOVED_THRESHOLD`]).
    pub fn moved_object(&self) -> bool {
        self.object_moved >= MOVED_THRESHOLD
    }

    /// Whether the reactive reach ran (the trial neither failed nor aborted).
    pub fn reached(&self) -> bool {
        self.error.is_none() && !self.aborted
    }

    /// The summary of a trial's outcome.
    pub fn of(job: TrialJob, outcome: &TrialOutcome, sim: &SimParams) -> Self {
        let reach_start = outcome
            .samples
            .iter()
            .find(|s| s.phase != crate::robot::Phase::Settle)
            .or(outcome.samples.first());
        let object_moved = reach_start
            .map(|start| {
                let origin = start.world_from_object.translation.vector;
                outcome
                    .samples
                    .iter()
                    .map(|s| (s.world_from_object.translation.vector - origin).norm())
                    .fold(0.0, f64::max)
            })
            .unwrap_or(0.0);
        Self {
            job,
            reward: outcome.reward,
            lifted: outcome.lift.lifted(&sim.reward),
            object_moved,
            aborted: outcome.abort.is_some(),
            clutter_contact: !outcome.clutter_contacts.is_empty(),
            target_press: outcome.reach_touch.peak_force,
            reverse_hit: outcome.reverse_check.as_ref().map(|r| r.would_hit),
            trial_time: outcome.trial_time,
            wall_time: outcome.wall_time,
            error: None,
        }
    }

    /// A trial that could not run.
    pub fn failed(job: TrialJob, error: String) -> Self {
        Self {
            job,
            reward: 0.0,
            lifted: false,
            object_moved: 0.0,
            aborted: false,
            clutter_contact: false,
            target_press: 0.0,
            reverse_hit: None,
            trial_time: 0.0,
            wall_time: 0.0,
            error: Some(error),
        }
    }
}

/// What every trial of a batch shares.
pub struct BatchSetup<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its robot.
    pub model: &'a RobotModel,
    /// The scene's reach-to-grasp skill.
    pub skill: &'a GraspSkill,
    /// Simulation settings.
    pub sim: &'a SimParams,
    /// Reactive planning settings.
    pub plan: &'a PlanParams,
}

/// Everything the batches of one scene run on, loaded once: the scene, its robot model and
/// demonstrated skill, and the default simulation and planning settings.
pub struct BatchResources {
    /// The scene.
    pub scene: Scene,
    /// Its robot.
    pub model: RobotModel,
    /// The reach-to-grasp skill learned from the scene's demonstration.
    pub skill: GraspSkill,
    /// Simulation settings.
    pub sim: SimParams,
    /// Reactive planning settings.
    pub plan: PlanParams,
}

impl BatchResources {
    /// Loads the robot model and skill that `scene` names.
    pub fn for_scene(scene: Scene) -> anyhow::Result<Self> {
        let skill = load_scene_skill(&scene)?;
        let urdf = scene
            .resolve(scene.robot_urdf())
            .with_context(|| format!("robot model {} not found", scene.robot_urdf().as_str()))?;
        let model = RobotModel::from_file(&urdf)?;
        Ok(Self {
            scene,
            model,
            skill,
            sim: SimParams::default(),
            plan: PlanParams::default(),
        })
    }

    /// The batch setup that borrows these resources.
    pub fn setup(&self) -> BatchSetup<'_> {
        BatchSetup {
            scene: &self.scene,
            model: &self.model,
            skill: &self.skill,
            sim: &self.sim,
            plan: &self.plan,
        }
    }
}

/// Runs one job on a fresh simulated robot.
pub fn run_job(setup: &BatchSetup<'_>, job: TrialJob) -> TrialSummary {
    let robot = SimRobot::with_model(
        setup.scene.clone(),
        setup.model.clone(),
        setup.sim.clone(),
        job.seed,
    );
    match run_trial(robot, setup.skill, &job.grasp, setup.plan) {
        Ok(trial) => TrialSummary::of(job, &trial.outcome, setup.sim),
        Err(e) => TrialSummary::failed(job, format!("{e:#}")),
    }
}

/// Runs `jobs` on `threads` worker threads (at least one); the summaries come back in job order
/// whatever the threads, so a batch is as deterministic as its trials. `on_done` is called after
/// each trial (for a progress bar).
pub fn run_batch(
    setup: &BatchSetup<'_>,
    jobs: &[TrialJob],
    threads: usize,
    on_done: &(dyn Fn(&TrialSummary) + Sync),
) -> Vec<TrialSummary> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<TrialSummary>>> = Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(i) else { break };
                    let summary = run_job(setup, *job);
                    on_done(&summary);
                    results.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(summary);
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|s| s.expect("every job ran"))
        .collect()
}

/// Contact figures of the trials among clutter (Section 4.2.2: 8.3 % reactive against 85.4 %
/// unreactive in the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClutterRates {
    /// Trials whose reactive reach ran.
    pub reached: usize,
    /// Of those, how many touched clutter during the reach.
    pub reactive_contacts: usize,
    /// Trials with a reverse check.
    pub checked: usize,
    /// Of those, how many would have hit clutter without detractors and preshaping.
    pub reverse_hits: usize,
}

impl ClutterRates {
    /// Counts over `trials`.
    pub fn of(trials: &[TrialSummary]) -> Self {
        let reached: Vec<_> = trials.iter().filter(|t| t.reached()).collect();
        let checked: Vec<_> = trials.iter().filter_map(|t| t.reverse_hit).collect();
        Self {
            reached: reached.len(),
            reactive_contacts: reached.iter().filter(|t| t.clutter_contact).count(),
            checked: checked.len(),
            reverse_hits: checked.iter().filter(|h| **h).count(),
        }
    }

    /// Share of reached trials that touched clutter (0 when none reached).
    pub fn reactive_rate(&self) -> f64 {
        ratio(self.reactive_contacts, self.reached)
    }

    /// Share of checked trials whose unreactive approach would have hit clutter.
    pub fn reverse_rate(&self) -> f64 {
        ratio(self.reverse_hits, self.checked)
    }
}

/// A press of the robot on the target before the close harder than this counts as ploughing into
/// it, N: the fingers meant to reach their goals beside the object (Sec. 3.3, "the fingers always
/// opened sufficiently to accept the object without colliding with it"); brushing it is a few N.
pub const PRESS_THRESHOLD: f64 = 20.0;

/// How hard the reaches pressed on the target before the close.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressFigures {
    /// Trials whose reach ran.
    pub reached: usize,
    /// Of those, how many pressed the target harder than [`PRESS_THRESHOLD`].
    pub pressed: usize,
    /// The hardest press of them all, N.
    pub hardest: f64,
}

impl PressFigures {
    /// Counts over `trials`.
    pub fn of(trials: &[TrialSummary]) -> Self {
        let reached: Vec<_> = trials.iter().filter(|t| t.reached()).collect();
        Self {
            reached: reached.len(),
            pressed: reached
                .iter()
                .filter(|t| t.target_press > PRESS_THRESHOLD)
                .count(),
            hardest: reached.iter().map(|t| t.target_press).fold(0.0, f64::max),
        }
    }

    /// Share of reached trials that pressed the target (0 when none reached).
    pub fn rate(&self) -> f64 {
        ratio(self.pressed, self.reached)
    }
}

/// `a / b`, 0 when `b` is 0.
pub fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(reached: bool, contact: bool, hit: Option<bool>) -> TrialSummary {
        let job = TrialJob {
            grasp: [0.0; 6],
            seed: 1,
        };
        let mut s = TrialSummary::failed(job, "x".into());
        if reached {
            s.error = None;
        }
        s.clutter_contact = contact;
        s.reverse_hit = hit;
        s
    }

    #[test]
    fn presses_count_reached_trials_above_the_threshold_only() {
        let mut trials = [
            summary(true, false, None),
            summary(true, false, None),
            summary(true, false, None),
            summary(false, false, None),
        ];
        for (t, f) in trials.iter_mut().zip([3.0, 20.5, 250.0, 900.0]) {
            t.target_press = f;
        }
        let p = PressFigures::of(&trials);
        assert_eq!((p.reached, p.pressed), (3, 2));
        assert_eq!(p.hardest, 250.0);
        assert!((p.rate() - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn clutter_rates_count_reached_and_checked_trials_only() {
        let trials = [
            summary(true, true, Some(true)),
            summary(true, false, Some(true)),
            summary(true, false, Some(false)),
            summary(false, false, Some(true)),
            summary(false, false, None),
        ];
        let r = ClutterRates::of(&trials);
        assert_eq!(
            r,
            ClutterRates {
                reached: 3,
                reactive_contacts: 1,
                checked: 4,
                reverse_hits: 3
            }
        );
        assert!((r.reactive_rate() - 1.0 / 3.0).abs() < 1e-12);
        assert!((r.reverse_rate() - 0.75).abs() < 1e-12);
        assert_eq!(ClutterRates::of(&[]).reverse_rate(), 0.0);
    }
}
