//! Figures 6 and 7 of the paper, recomputed with this module's DMPs and drawn as PNG and SVG.
//!
//! The data functions are pure; [`write_all`] is the one place in the motion module that writes
//! files (the `grasplab figures dmp` command calls it).

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Unit, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::amplitude::AmplitudeRule;
use super::basis::GaussianBasis;
use super::canonical::CanonicalSystem;
use super::demonstration::smoothed_derivatives;
use super::dmp::{Dmp, DmpParams, DmpState};
use super::task_frame::TaskFrame;

/// Why the figures could not be written.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A file or directory could not be written.
    #[error("cannot write {path}: {message}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// The plotting library failed.
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The figure being drawn.
        path: PathBuf,
        /// The plotting library's reason.
        message: String,
    },
}

/// Time step of the figure rollouts, s.
const DT: f64 = 0.002;
/// Duration of the trained motions, s.
const TAU: f64 = 1.0;
/// Length of each plotted rollout in units of τ.
const HORIZON: f64 = 1.4;
/// The workspace boundary of Figure 6, m.
pub const FIGURE6_BOUNDARY: f64 = 0.075;

fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

fn bump(s: f64, a: f64, b: f64) -> f64 {
    if s <= a || s >= b {
        0.0
    } else {
        (std::f64::consts::PI * (s - a) / (b - a)).sin().powi(2)
    }
}

/// A 1-D DMP learned from samples `q` at times `k·DT`.
fn learn_1d(params: &DmpParams, basis: &GaussianBasis, q: &[f64]) -> Dmp {
    let times: Vec<f64> = (0..q.len()).map(|k| k as f64 * DT).collect();
    let tau = times[times.len() - 1];
    let clock = CanonicalSystem::new(params.alpha_x, tau);
    let phases: Vec<f64> = times.iter().map(|t| clock.phase(*t)).collect();
    let (qd, qdd) = smoothed_derivatives(&times, q);
    Dmp::learn(basis, params, tau, &phases, q, &qd, &qdd)
}

/// The curves of Figure 6: time stamps and positions, m.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure6 {
    /// Time stamps, s.
    pub times: Vec<f64>,
    /// The trained motion to 0.05 (its DMP reproduction).
    pub trained: Vec<f64>,
    /// Goal 0.1 with the standard amplitude `a = g − y0`.
    pub standard_up: Vec<f64>,
    /// Goal 0.1 with the new amplitude (η = 0.25).
    pub new_up: Vec<f64>,
    /// Goal −0.05 with the standard amplitude.
    pub standard_down: Vec<f64>,
    /// Goal −0.05 with the new amplitude.
    pub new_down: Vec<f64>,
}

/// The training motion of Figure 6 (0 → 0.05 in τ = 1 s, then at rest): it first swings out to
/// about −0.045, as a reach around an obstacle does, and overshoots its goal a little before
/// settling from above.
pub fn figure6_training() -> Vec<f64> {
    let n = (TAU / DT).round() as usize + 1;
    (0..n)
        .map(|k| {
            let s = k as f64 * DT / (0.8 * TAU);
            0.05 * min_jerk(s) - 0.06 * bump(s, 0.0, 0.6) + 0.01 * bump(s, 0.55, 1.0)
        })
        .collect()
}

/// Recomputes Figure 6.
pub fn figure6() -> Figure6 {
    let params = DmpParams::default();
    let basis = GaussianBasis::new(params.basis_count, params.alpha_x);
    let dmp = learn_1d(&params, &basis, &figure6_training());
    let steps = (HORIZON * TAU / DT).round() as usize;
    let run = |rule: AmplitudeRule, goal: f64| {
        dmp.rollout(&basis, &params, rule, TAU, 0.0, goal, DT, steps)
    };
    let robust = AmplitudeRule::Robust { eta: 0.25 };
    Figure6 {
        times: (0..=steps).map(|k| k as f64 * DT).collect(),
        trained: run(robust, 0.05),
        standard_up: run(AmplitudeRule::Standard, 0.1),
        new_up: run(robust, 0.1),
        standard_down: run(AmplitudeRule::Standard, -0.05),
        new_down: run(robust, -0.05),
    }
}

/// One reach of Figure 7: goal, approach direction and the planar path, m.
#[derive(Debug, Clone, PartialEq)]
pub struct Reach2d {
    /// The goal.
    pub goal: [f64; 2],
    /// The unit approach direction (direction of travel at the goal).
    pub approach: [f64; 2],
    /// The path from the start (the origin).
    pub path: Vec<[f64; 2]>,
}

/// Radius of Figure 7's semicircle of goals around the start, m.
pub const FIGURE7_RADIUS: f64 = 1.0;

/// Recomputes Figure 7: two synchronised DMPs trained on amplitude one — the approach DMP x_p
/// over the whole reach, the sideways DMP y_p done by 60 % of it — run in the task frame of
/// each goal on a semicircle around the start, every goal approached along world +y. The
/// approach DMP uses the new amplitude (η = 0.25), the sideways one the standard rule (as the
/// planner does by default).
pub fn figure7() -> Vec<Reach2d> {
    let params = DmpParams::default();
    let basis = GaussianBasis::new(params.basis_count, params.alpha_x);
    let n = (TAU / DT).round() as usize + 1;
    let approach_q: Vec<f64> = (0..n).map(|k| min_jerk(k as f64 * DT / TAU)).collect();
    let lateral_q: Vec<f64> = (0..n)
        .map(|k| min_jerk(k as f64 * DT / (0.6 * TAU)))
        .collect();
    let dmps = [
        learn_1d(&params, &basis, &approach_q),
        learn_1d(&params, &basis, &lateral_q),
    ];
    let rules = [AmplitudeRule::Robust { eta: 0.25 }, AmplitudeRule::Standard];
    let clock = CanonicalSystem::new(params.alpha_x, TAU);
    let factor = clock.step_factor(DT);
    let steps = (HORIZON * TAU / DT).round() as usize;
    let approach = [0.0, 1.0];
    (0..9)
        .map(|i| {
            let angle = std::f64::consts::PI * i as f64 / 8.0;
            let goal = [FIGURE7_RADIUS * angle.cos(), FIGURE7_RADIUS * angle.sin()];
            let frame = TaskFrame::new(
                Point3::origin(),
                Point3::new(goal[0], goal[1], 0.0),
                Unit::new_normalize(Vector3::new(approach[0], approach[1], 0.0)),
            );
            let g = frame.point_in_task(&Point3::new(goal[0], goal[1], 0.0));
            let g = [g.x, g.y];
            let a = [
                dmps[0].amplitude(rules[0], 0.0, g[0]),
                dmps[1].amplitude(rules[1], 0.0, g[1]),
            ];
            let mut state = [DmpState::default(); 2];
            let mut x = 1.0;
            let mut path = vec![[0.0, 0.0]];
            for _ in 0..steps {
                for d in 0..2 {
                    state[d] = dmps[d].step(&basis, &params, state[d], x, TAU, g[d], a[d], 0.0, DT);
                }
                x *= factor;
                let p = frame.point_in_world(&Vector3::new(state[0].y, state[1].y, 0.0));
                path.push([p.x, p.y]);
            }
            Reach2d {
                goal,
                approach,
                path,
            }
        })
        .collect()
}

/// Registers the embedded DejaVu Sans as the plots' sans-serif font (no system fonts needed).
fn register_fonts() {
    // Registering twice only replaces the entry, so repeated calls are harmless.
    let _ =
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
}

type DrawResult = Result<(), String>;

fn draw_figure6<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure6) -> DrawResult {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let panels = root.split_evenly((2, 1));
    let t_max = *fig.times.last().unwrap_or(&1.0);
    let series = [
        (
            "goal 0.1: standard a = g − y0 (dashed), new amplitude (solid)",
            &fig.standard_up,
            &fig.new_up,
            0.1,
        ),
        (
            "goal −0.05: standard (dashed grey), new amplitude (solid grey)",
            &fig.standard_down,
            &fig.new_down,
            -0.05,
        ),
    ];
    for (panel, (title, standard, new, goal)) in panels.iter().zip(series) {
        let colour = if goal > 0.0 {
            BLACK
        } else {
            RGBColor(120, 120, 120)
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t_max, -0.1..0.14)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("position (m)")
            .light_line_style(WHITE)
            .draw()
            .map_err(e)?;
        let pts = |v: &Vec<f64>| -> Vec<(f64, f64)> {
            fig.times.iter().copied().zip(v.iter().copied()).collect()
        };
        // Boundaries: the workspace ±0.075 and, lower right, the side from which the goal −0.05
        // must be reached.
        for b in [FIGURE6_BOUNDARY, -FIGURE6_BOUNDARY] {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, b), (t_max, b)],
                    4,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(e)?;
        }
        if goal < 0.0 {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.65 * t_max, goal), (t_max, goal)],
                    2,
                    3,
                    RED.stroke_width(1),
                ))
                .map_err(e)?;
        }
        chart
            .draw_series(DottedLineSeries::new(pts(&fig.trained), 0, 6, |c| {
                Circle::new(c, 1, BLACK.filled())
            }))
            .map_err(e)?;
        chart
            .draw_series(DashedLineSeries::new(
                pts(standard),
                6,
                4,
                colour.stroke_width(2),
            ))
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(pts(new), colour.stroke_width(2)))
            .map_err(e)?;
    }
    root.present().map_err(e)
}

fn draw_figure7<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    reaches: &[Reach2d],
) -> DrawResult {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Reaches to goals on a semicircle, approach along +y (η = 0.25)",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(-1.3..1.3, -0.6..1.3)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .light_line_style(WHITE)
        .draw()
        .map_err(e)?;
    let grey = RGBColor(190, 190, 190);
    let circle: Vec<(f64, f64)> = (0..=64)
        .map(|k| {
            let a = std::f64::consts::PI * k as f64 / 64.0;
            (FIGURE7_RADIUS * a.cos(), FIGURE7_RADIUS * a.sin())
        })
        .collect();
    chart
        .draw_series(DashedLineSeries::new(circle, 4, 4, BLACK.stroke_width(1)))
        .map_err(e)?;
    for r in reaches {
        let back = (
            r.goal[0] - 0.3 * r.approach[0],
            r.goal[1] - 0.3 * r.approach[1],
        );
        chart
            .draw_series(LineSeries::new(
                vec![back, (r.goal[0], r.goal[1])],
                grey.stroke_width(3),
            ))
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(
                r.path.iter().map(|p| (p[0], p[1])),
                BLACK.stroke_width(2),
            ))
            .map_err(e)?;
    }
    root.present().map_err(e)
}

fn draw_err(path: &Path) -> impl Fn(String) -> FigureError + '_ {
    move |message| FigureError::Draw {
        path: path.to_path_buf(),
        message,
    }
}

/// Writes `figure6.png`, `figure6.svg`, `figure7.png` and `figure7.svg` into `out_dir` (created
/// if missing); returns the paths written.
pub fn write_all(out_dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(out_dir).map_err(|err| FigureError::Io {
        path: out_dir.to_path_buf(),
        message: err.to_string(),
    })?;
    register_fonts();
    let fig6 = figure6();
    let fig7 = figure7();
    let mut written = Vec::new();
    let size6 = (800, 700);
    let size7 = (760, 560);
    let p = out_dir.join("figure6.png");
    draw_figure6(BitMapBackend::new(&p, size6).into_drawing_area(), &fig6).map_err(draw_err(&p))?;
    written.push(p);
    let p = out_dir.join("figure6.svg");
    draw_figure6(SVGBackend::new(&p, size6).into_drawing_area(), &fig6).map_err(draw_err(&p))?;
    written.push(p);
    let p = out_dir.join("figure7.png");
    draw_figure7(BitMapBackend::new(&p, size7).into_drawing_area(), &fig7).map_err(draw_err(&p))?;
    written.push(p);
    let p = out_dir.join("figure7.svg");
    draw_figure7(SVGBackend::new(&p, size7).into_drawing_area(), &fig7).map_err(draw_err(&p))?;
    written.push(p);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figure6_new_amplitude_stays_inside_the_boundary_where_the_standard_one_leaves_it() {
        let fig = figure6();
        let min = |v: &[f64]| v.iter().cloned().fold(f64::MAX, f64::min);
        // The trained motion swings out but stays inside the workspace.
        assert!(min(&fig.trained) < -0.03 && min(&fig.trained) > -FIGURE6_BOUNDARY);
        // Goal 0.1: the standard rule doubles the swing and leaves the workspace; the new one not.
        assert!(
            min(&fig.standard_up) < -FIGURE6_BOUNDARY,
            "standard {}",
            min(&fig.standard_up)
        );
        assert!(
            min(&fig.new_up) > -FIGURE6_BOUNDARY,
            "new {}",
            min(&fig.new_up)
        );
        // Goal −0.05 reached from above: the standard rule mirrors the motion and comes from
        // below the goal in the last part; the new amplitude keeps the trained side.
        let tail = fig.times.len() / 2;
        assert!(min(&fig.standard_down[tail..]) < -0.05 - 0.003);
        assert!(
            min(&fig.new_down[tail..]) > -0.05 - 5e-4,
            "new {}",
            min(&fig.new_down[tail..])
        );
        let ends = [
            (&fig.trained, 0.05),
            (&fig.standard_up, 0.1),
            (&fig.new_up, 0.1),
        ];
        for (v, goal) in ends
            .into_iter()
            .chain([(&fig.standard_down, -0.05), (&fig.new_down, -0.05)])
        {
            assert!(
                (v[v.len() - 1] - goal).abs() < 1e-3,
                "ends at {} not {goal}",
                v[v.len() - 1]
            );
        }
    }

    #[test]
    fn figure7_reaches_end_on_their_goals_along_their_approach() {
        for r in figure7() {
            let end = r.path[r.path.len() - 1];
            assert!(((end[0] - r.goal[0]).powi(2) + (end[1] - r.goal[1]).powi(2)).sqrt() < 2e-3);
            // The last 2 cm of path point along the approach direction.
            let before = r
                .path
                .iter()
                .rev()
                .find(|p| ((p[0] - end[0]).powi(2) + (p[1] - end[1]).powi(2)).sqrt() > 0.02)
                .unwrap();
            let d = [end[0] - before[0], end[1] - before[1]];
            let cos = (d[0] * r.approach[0] + d[1] * r.approach[1]) / (d[0].hypot(d[1]));
            assert!(
                cos > 15f64.to_radians().cos(),
                "goal {:?}: cos {cos}",
                r.goal
            );
        }
    }

    #[test]
    fn figures_are_written_as_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let written = write_all(dir.path()).unwrap();
        assert_eq!(written.len(), 4);
        for p in written {
            let len = std::fs::metadata(&p).unwrap().len();
            assert!(len > 1000, "{} has {len} bytes", p.display());
        }
        let svg = std::fs::read_to_string(dir.path().join("figure6.svg")).unwrap();
        assert!(svg.contains("time (s)"));
    }
}
