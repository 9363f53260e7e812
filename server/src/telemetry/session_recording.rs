//! A grasp session as one Rerun recording: the scene and robot once, then every trial on a
//! `trial` timeline — the ECVDs, the planned and executed hand paths, the grasp candidates
//! coloured by merit, the merit landscape as an image, the learner's scalars — with the robot's
//! links and the objects moving over `trial_time` within it, and a blueprint laying out the
//! views. Sinks: the `.rrd` file always, a gRPC server and a viewer push as [`RecordingSinks`]
//! says. Entity paths: ARCHITECTURE.md.

use std::path::{Path, PathBuf};

use nalgebra::Point3;
use rerun::{Color, Image, LineStrips3D, Points3D, RecordingStream, Scalars, TextDocument};

use super::recording_sinks::{GrpcLease, RecordingSinks};
use super::session_blueprint::session_blueprint;
use super::trial_recording::{log_robot, log_scene, path_strip, position, transform};
use crate::motion::Plan;
use crate::robot::{RobotModel, SceneObservation, TrialOutcome};
use crate::scene::Scene;

/// The learner's view of one trial, for the scalars and the candidates.
pub struct LearnerFrame<'a> {
    /// The reward the robot returned; `None` while the trial awaits the operator's (logged by
    /// [`SessionRecording::log_entered_reward`] once entered).
    pub reward: Option<f64>,
    /// μ at the chosen grasp.
    pub mean: f64,
    /// σ at the chosen grasp.
    pub std: f64,
    /// μ / M at the chosen grasp.
    pub exploitation: f64,
    /// The merit's local maxima: grasp position in the world (m) and merit.
    pub candidates_in_world: &'a [(Point3<f64>, f64)],
    /// The merit over two grasp dimensions: grid points per axis and the values, the first
    /// dimension fastest (an image row per value of the second).
    pub merit_grid: Option<(usize, &'a [f64])>,
}

/// One trial to log.
pub struct SessionTrialFrame<'a> {
    /// The trial's number (the `trial` timeline).
    pub n: u32,
    /// What the robot saw.
    pub observation: &'a SceneObservation,
    /// The executed reactive plan.
    pub plan: &'a Plan,
    /// The approach without detractors or preshaping.
    pub unreactive_plan: Option<&'a Plan>,
    /// What happened, with the ground-truth link and object poses over time.
    pub outcome: &'a TrialOutcome,
    /// The learner's view.
    pub learner: LearnerFrame<'a>,
}

/// The open recording of one session: an `.rrd` file, and a gRPC server while it is open.
pub struct SessionRecording {
    // Dropped first: closing the stream shuts its gRPC server down before the lease gives the
    // server's place back.
    rec: RecordingStream,
    grpc: Option<GrpcLease>,
    path: PathBuf,
    object_names: Vec<String>,
}

/// The longest a trial's flush waits for its sinks (a viewer being pushed to that does not
/// answer must not hold the session up for long).
const FLUSH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// Samples of a trial's motion logged per trial: every `MOTION_STRIDE`-th, enough to watch the
/// grasp without the file growing by every physics sample.
const MOTION_STRIDE: usize = 2;

impl SessionRecording {
    /// Opens `dir/<session>.rrd` — or, when a file of that name exists from before a restart,
    /// `dir/<session>.<k>.rrd` with the first free k from 2 — with the other `sinks`, sends the
    /// blueprint and logs the scene and the robot.
    pub fn create(
        dir: &Path,
        session: &str,
        scene_name: &str,
        scene: &Scene,
        model: Option<&RobotModel>,
        sinks: &RecordingSinks,
    ) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let mut path = dir.join(format!("{session}.rrd"));
        let mut k = 2;
        while path.exists() {
            path = dir.join(format!("{session}.{k}.rrd"));
            k += 1;
        }
        let (sinks, grpc) = sinks.open(&path, session)?;
        let rec = rerun::RecordingStreamBuilder::new("grasplab")
            .recording_id(session)
            .set_sinks(sinks)?;
        session_blueprint().send(&rec, rerun::blueprint::BlueprintActivation::default())?;
        log_scene(&rec, scene)?;
        if let Some(model) = model {
            log_robot(&rec, model)?;
        }
        rec.log_static(
            "session",
            &TextDocument::new(format!("grasp session {session}, scene {scene_name}")),
        )?;
        rec.flush_with_timeout(FLUSH_TIMEOUT)?;
        Ok(Self {
            rec,
            grpc,
            path,
            object_names: scene
                .objects()
                .iter()
                .map(|o| o.name().to_owned())
                .collect(),
        })
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where viewers connect to the live stream (`rerun+http://HOST:PORT/proxy`), when served.
    pub fn grpc_url(&self) -> Option<&str> {
        self.grpc.as_ref().map(GrpcLease::url)
    }

    /// Logs the reward the operator entered for trial `n`, on the trial's place on the `trial`
    /// timeline, and flushes it.
    pub fn log_entered_reward(&self, n: u32, reward: f64) -> anyhow::Result<()> {
        let rec = &self.rec;
        rec.reset_time();
        rec.set_time_sequence("trial", i64::from(n));
        rec.log("trial/reward", &Scalars::single(reward))?;
        rec.flush_with_timeout(FLUSH_TIMEOUT)?;
        Ok(())
    }

    /// Logs one trial and flushes it to the file.
    pub fn log_trial(&self, t: &SessionTrialFrame<'_>) -> anyhow::Result<()> {
        let rec = &self.rec;
        rec.reset_time();
        rec.set_time_sequence("trial", i64::from(t.n));
        let model_count = t.observation.ecvds_in_world.len() - t.observation.observed;
        let strips = |ecvds: &[crate::perception::Ecvd]| -> Vec<[[f32; 3]; 2]> {
            ecvds
                .iter()
                .map(|e| {
                    let p = e.position().coords;
                    let d = e.direction().into_inner() * 0.004;
                    [position(&(p - d)), position(&(p + d))]
                })
                .collect()
        };
        let (model, observed) = t.observation.ecvds_in_world.split_at(model_count);
        rec.log(
            "world/ecvds/model",
            &LineStrips3D::new(strips(model))
                .with_radii([0.0008])
                .with_colors([Color::from_rgb(255, 170, 40)]),
        )?;
        rec.log(
            "world/ecvds/observed",
            &LineStrips3D::new(strips(observed))
                .with_radii([0.0006])
                .with_colors([Color::from_rgb(40, 200, 255)]),
        )?;
        rec.log(
            "world/plan/reactive",
            &LineStrips3D::new([path_strip(t.plan)])
                .with_radii([0.002])
                .with_colors([Color::from_rgb(60, 220, 90)]),
        )?;
        if let Some(plan) = t.unreactive_plan {
            rec.log(
                "world/plan/unreactive",
                &LineStrips3D::new([path_strip(plan)])
                    .with_radii([0.0015])
                    .with_colors([Color::from_rgb(230, 70, 60)]),
            )?;
        }
        let executed: Vec<[f32; 3]> = t
            .outcome
            .samples
            .iter()
            .map(|s| position(&s.world_from_hand.translation.vector))
            .collect();
        rec.log(
            "world/plan/executed",
            &LineStrips3D::new([executed])
                .with_radii([0.0015])
                .with_colors([Color::from_rgb(240, 240, 240)]),
        )?;
        let l = &t.learner;
        rec.log(
            "world/candidates",
            &Points3D::new(
                l.candidates_in_world
                    .iter()
                    .map(|(p, _)| position(&p.coords)),
            )
            .with_radii([0.006])
            .with_colors(l.candidates_in_world.iter().map(|(_, m)| merit_colour(*m))),
        )?;
        if let Some((resolution, merit)) = l.merit_grid {
            rec.log("learner/merit", &merit_image(resolution, merit))?;
        }
        if let Some(reward) = l.reward {
            rec.log("trial/reward", &Scalars::single(reward))?;
        }
        rec.log("trial/mean", &Scalars::single(l.mean))?;
        rec.log("trial/std", &Scalars::single(l.std))?;
        rec.log("trial/exploitation", &Scalars::single(l.exploitation))?;
        let outcome = t.outcome;
        for sample in outcome.samples.iter().step_by(MOTION_STRIDE) {
            rec.set_duration_secs("trial_time", sample.time);
            for (name, pose) in outcome.link_names.iter().zip(&sample.world_from_links) {
                rec.log(format!("world/robot/{name}"), &transform(pose))?;
            }
            for (name, pose) in self.object_names.iter().zip(&sample.world_from_objects) {
                rec.log(format!("world/objects/{name}"), &transform(pose))?;
            }
        }
        rec.flush_with_timeout(FLUSH_TIMEOUT)?;
        Ok(())
    }
}

/// A merit in [0, 1.75] (μ ∈ [0, 1] plus σ ≤ σ_a) on a dark-blue → yellow ramp.
fn merit_colour(merit: f64) -> Color {
    let [r, g, b] = ramp(merit / 1.75);
    Color::from_rgb(r, g, b)
}

/// A perceptual-ish ramp of `u` in [0, 1] (clamped): dark blue, teal, green, yellow.
fn ramp(u: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 4] = [
        [68.0, 1.0, 84.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = u * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (STOPS[i][c] + f * (STOPS[i + 1][c] - STOPS[i][c])).round() as u8;
    }
    out
}

/// The merit grid as an RGB image scaled from its own minimum to its maximum, the second
/// dimension growing upwards.
fn merit_image(resolution: usize, merit: &[f64]) -> Image {
    let lo = merit.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = merit.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = (hi - lo).max(1e-12);
    let mut bytes = Vec::with_capacity(resolution * resolution * 3);
    for row in (0..resolution).rev() {
        for col in 0..resolution {
            let m = merit.get(row * resolution + col).copied().unwrap_or(lo);
            bytes.extend_from_slice(&ramp((m - lo) / span));
        }
    }
    Image::from_rgb24(bytes, [resolution as u32, resolution as u32])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_runs_from_dark_blue_to_yellow_and_clamps() {
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        assert_eq!(ramp(7.0), ramp(1.0));
        assert_eq!(ramp(f64::NAN), ramp(0.0));
    }
}
