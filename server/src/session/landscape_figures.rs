//! The landscape's two figures: a histogram of the random grasps' rewards and their rewards over
//! two grasp dimensions, drawn with plotters and the embedded font.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::landscape::Landscape;

/// Names of the grasp dimensions, as the scene format writes them.
pub const DIMENSION_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// The index of a grasp dimension by name (`x`, `y`, `z`, `rx`, `ry`, `rz`).
pub fn dimension(name: &str) -> Option<usize> {
    DIMENSION_NAMES.iter().position(|n| *n == name)
}

/// Width of a histogram bin, reward units.
const BIN: f64 = 0.05;

/// Counts per bar: bar 0 holds the rewards of exactly 0 (no lift), bar `k ≥ 1` the rewards in
/// `((k − 1) · BIN, k · BIN]`.
pub fn histogram_counts(rewards: &[f64]) -> Vec<usize> {
    let bins = (1.0 / BIN).round() as usize;
    let mut counts = vec![0; bins + 1];
    for &r in rewards {
        let k = if r <= 0.0 {
            0
        } else {
            ((r / BIN).ceil() as usize).clamp(1, bins)
        };
        counts[k] += 1;
    }
    counts
}

/// Draws the reward histogram of `landscape`'s random grasps on `area`.
///
/// # Errors
/// If the backend fails to draw.
pub fn draw_histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    landscape: &Landscape,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&WHITE)?;
    let counts = histogram_counts(&landscape.rewards());
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.08;
    let f = landscape.figures();
    let caption = format!(
        "{}: rewards of {} random grasps ({:.1} % lift)",
        landscape.scene,
        landscape.trials.len(),
        100.0 * f.lift_share
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(56)
        .build_cartesian_2d(-BIN..1.0f64, 0f64..top)?;
    chart
        .configure_mesh()
        .x_desc("Reward (the first bar: exactly 0, no lift)")
        .y_desc("Grasps")
        .x_label_formatter(&|x| format!("{x:.1}"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()?;
    let zero = RGBColor(150, 150, 150);
    let bar = RGBColor(30, 90, 200);
    chart.draw_series(counts.iter().enumerate().map(|(k, &c)| {
        let x0 = (k as f64 - 1.0) * BIN;
        let colour = if k == 0 { zero } else { bar };
        Rectangle::new(
            [(x0 + 0.002, 0.0), (x0 + BIN - 0.002, c as f64)],
            colour.filled(),
        )
    }))?;
    let mut lines = vec![(
        f.mean_reward,
        RGBColor(230, 140, 0),
        format!("mean random reward {:.3}", f.mean_reward),
    )];
    if f.best_mean > 0.0 {
        lines.push((
            f.best_mean,
            RGBColor(200, 30, 30),
            format!(
                "best re-evaluated mean {:.3} ± {:.3}",
                f.best_mean, f.best_std
            ),
        ));
    }
    for (x, colour, label) in lines {
        chart
            .draw_series(DashedLineSeries::new(
                [(x, 0.0), (x, top)],
                6,
                4,
                colour.stroke_width(2),
            ))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    draw_legend(&mut chart)?;
    area.present()?;
    Ok(())
}

/// The series labels of either figure, in the upper right corner.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 14))
        .draw()
}

/// A colour for a reward in (0, 1]: from light blue through orange to dark red.
fn reward_colour(r: f64) -> RGBColor {
    let r = r.clamp(0.0, 1.0);
    let lerp = |a: u8, b: u8, s: f64| (a as f64 + (b as f64 - a as f64) * s).round() as u8;
    let (a, b, s) = if r < 0.5 {
        ((90, 160, 230), (240, 150, 30), r / 0.5)
    } else {
        ((240, 150, 30), (150, 0, 20), (r - 0.5) / 0.5)
    };
    RGBColor(lerp(a.0, b.0, s), lerp(a.1, b.1, s), lerp(a.2, b.2, s))
}

/// Draws the random grasps' rewards over grasp dimensions `dims` on `area`: grasps that earned
/// nothing as small grey dots, the others coloured and sized by reward (with a colour key), the
/// re-evaluated best grasp as a black cross.
///
/// # Errors
/// If the backend fails to draw.
pub fn draw_scatter<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    landscape: &Landscape,
    dims: [usize; 2],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&WHITE)?;
    let [a, b] = dims;
    let [lo, hi] = landscape.bounds;
    let unit = |d: usize| if d < 3 { "m" } else { "rad" };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!(
                "{}: reward over {} and {}",
                landscape.scene, DIMENSION_NAMES[a], DIMENSION_NAMES[b]
            ),
            ("sans-serif", 20),
        )
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(lo[a]..hi[a], lo[b]..hi[b])?;
    chart
        .configure_mesh()
        .x_desc(format!("{} ({})", DIMENSION_NAMES[a], unit(a)))
        .y_desc(format!("{} ({})", DIMENSION_NAMES[b], unit(b)))
        .x_label_formatter(&|x| format!("{x:.2}"))
        .y_label_formatter(&|y| format!("{y:.2}"))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .bold_line_style(RGBColor(235, 235, 235))
        .light_line_style(WHITE)
        .draw()?;
    let point = |t: &super::trial_batch::TrialSummary| (t.job.grasp[a], t.job.grasp[b]);
    chart.draw_series(
        landscape
            .trials
            .iter()
            .filter(|t| t.reward <= 0.0)
            .map(|t| Circle::new(point(t), 2, RGBColor(190, 190, 190).filled())),
    )?;
    let mut scored: Vec<_> = landscape.trials.iter().filter(|t| t.reward > 0.0).collect();
    // The best on top.
    scored.sort_by(|x, y| x.reward.total_cmp(&y.reward));
    chart.draw_series(scored.iter().map(|t| {
        Circle::new(
            point(t),
            3 + (t.reward * 4.0).round() as i32,
            reward_colour(t.reward).filled(),
        )
    }))?;
    // The colour key: no series draws these points, only their legend entries.
    for (r, label) in [
        (0.0, "reward 0"),
        (0.25, "0.25"),
        (0.5, "0.5"),
        (0.75, "0.75"),
        (1.0, "1"),
    ] {
        let style = if r <= 0.0 {
            RGBColor(190, 190, 190).filled()
        } else {
            reward_colour(r).filled()
        };
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, style));
    }
    if let Some(best) = landscape.reevaluated.first() {
        chart
            .draw_series(std::iter::once(Cross::new(
                (best.grasp[a], best.grasp[b]),
                8,
                BLACK.stroke_width(3),
            )))?
            .label(format!("best re-evaluated ({:.3})", best.mean))
            .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(2)));
    }
    draw_legend(&mut chart)?;
    area.present()?;
    Ok(())
}

/// Writes both figures as PNG files (`width` × `height` pixels each).
///
/// # Errors
/// If a figure cannot be drawn or written.
pub fn write_pngs(
    landscape: &Landscape,
    dims: [usize; 2],
    histogram: &std::path::Path,
    scatter: &std::path::Path,
    size: (u32, u32),
) -> Result<(), String> {
    crate::bandit::figure::register_embedded_font()?;
    {
        let area = BitMapBackend::new(histogram, size).into_drawing_area();
        draw_histogram(&area, landscape).map_err(|e| format!("{}: {e}", histogram.display()))?;
    }
    let area = BitMapBackend::new(scatter, size).into_drawing_area();
    draw_scatter(&area, landscape, dims).map_err(|e| format!("{}: {e}", scatter.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_puts_zero_rewards_in_their_own_bar() {
        let counts = histogram_counts(&[0.0, 0.0, 0.01, 0.05, 0.051, 1.0, 0.999]);
        assert_eq!(counts.len(), 21);
        assert_eq!(counts[0], 2);
        assert_eq!(counts[1], 2, "0.01 and 0.05 in (0, 0.05]");
        assert_eq!(counts[2], 1);
        assert_eq!(counts[20], 2);
        assert_eq!(counts.iter().sum::<usize>(), 7);
    }

    #[test]
    fn dimension_names_round_trip() {
        assert_eq!(dimension("rz"), Some(5));
        assert_eq!(dimension("q"), None);
    }
}
