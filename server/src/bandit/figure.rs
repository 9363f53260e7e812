//! Figure 8: mean expected reward against pull number on a log axis, for every policy.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::harness::BenchmarkResult;
use super::policy_kind::PolicyKind;

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` font, so that bitmap text
/// renders without any system font (plotters' `ab_glyph` backend has no fonts of its own).
/// Registering twice is harmless.
pub fn register_embedded_font() -> Result<(), String> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "the embedded DejaVu Sans font did not parse".to_string())
}

/// A line colour per policy, CGB the most prominent.
fn colour(kind: PolicyKind) -> RGBColor {
    match kind {
        PolicyKind::Cgb => RGBColor(200, 30, 30),
        PolicyKind::GpUcb => RGBColor(230, 140, 0),
        PolicyKind::Ucbc => RGBColor(30, 90, 200),
        PolicyKind::Cab1 => RGBColor(40, 150, 60),
        PolicyKind::Zooming => RGBColor(140, 60, 170),
        PolicyKind::Random => RGBColor(120, 120, 120),
    }
}

/// Half-width of the display filter at pull `t`, as a fraction of `t`.
const SMOOTHING: f64 = 0.05;

/// The curve as drawn: each point averaged with its neighbours within ±5 % of its pull number
/// (so the first 19 pulls are drawn as measured). On a log axis this is a window of constant
/// width; it keeps the phase restarts of CAB1 and Zooming visible but not the pull-to-pull
/// noise. The paper's Figure 8 is "filtered for clarity" too; the CSV and JSON are unfiltered.
pub fn smoothed(curve: &[f64]) -> Vec<f64> {
    (0..curve.len())
        .map(|i| {
            let half = (SMOOTHING * (i + 1) as f64).floor() as usize;
            let lo = i.saturating_sub(half);
            let hi = (i + half).min(curve.len() - 1);
            curve[lo..=hi].iter().sum::<f64>() / (hi - lo + 1) as f64
        })
        .collect()
}

/// Draws Figure 8 on `area`: one mean curve per policy over its whole horizon (smoothed for
/// display by [`smoothed`]), the x axis logarithmic, and the maximum expected reward as a
/// dashed line.
///
/// # Errors
/// If the backend fails to draw.
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    result: &BenchmarkResult,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.fill(&WHITE)?;
    let horizon = result
        .policies
        .iter()
        .map(|p| p.horizon)
        .max()
        .unwrap_or(1)
        .max(2);
    let p = &result.params;
    let caption = format!(
        "Expected reward per pull, mean of {} reward functions ({} D)",
        p.functions, p.dims
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d((1f64..horizon as f64).log_scale(), 0f64..1.05f64)?;
    chart
        .configure_mesh()
        .x_desc("Pull (log scale)")
        .y_desc("Expected reward")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.1}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()?;
    let max = result.max_expected;
    chart
        .draw_series(DashedLineSeries::new(
            [(1.0, max), (horizon as f64, max)],
            8,
            6,
            BLACK.stroke_width(2),
        ))?
        .label(format!("Maximum expected reward ({max:.4})"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    for runs in &result.policies {
        let c = colour(runs.policy);
        let curve = smoothed(&runs.mean_curve());
        let width = if runs.policy == PolicyKind::Cgb { 3 } else { 2 };
        chart
            .draw_series(LineSeries::new(
                curve.iter().enumerate().map(|(i, &v)| ((i + 1) as f64, v)),
                c.stroke_width(width),
            ))?
            .label(runs.policy.label())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(width))
            });
    }
    chart
        .configure_series_labels()
        // In 1-D the lower right is empty (every policy has learnt something by then); in 6-D
        // only the upper left is, before CGB's first model-driven pull.
        .position(if p.dims == 1 {
            SeriesLabelPosition::LowerRight
        } else {
            SeriesLabelPosition::UpperLeft
        })
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 15))
        .draw()?;
    area.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bandit::harness::{BenchmarkParams, run};

    #[test]
    fn smoothing_keeps_early_pulls_and_averages_late_ones() {
        let curve: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { 0.0 } else { 1.0 })
            .collect();
        let s = smoothed(&curve);
        assert_eq!(&s[..19], &curve[..19]);
        assert!((s[90] - 0.5).abs() < 0.1);
    }

    #[test]
    fn figure_draws_with_the_embedded_font() {
        let params = BenchmarkParams {
            functions: 1,
            trials: 10,
            long_trials: 20,
            table_pulls: 10,
            policies: vec![PolicyKind::Ucbc, PolicyKind::Random],
            ..BenchmarkParams::one_dimensional()
        };
        let result = run(&params, &mut |_, _| {}).unwrap();
        register_embedded_font().unwrap();
        let (w, h) = (400u32, 300u32);
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            draw(&area, &result).unwrap();
        }
        let dark = pixels
            .chunks(3)
            .filter(|p| p.iter().all(|&c| c < 80))
            .count();
        // Axis, labels and the dashed line leave dark pixels; a blank figure has none.
        assert!(dark > 500, "{dark} dark pixels");
    }
}
