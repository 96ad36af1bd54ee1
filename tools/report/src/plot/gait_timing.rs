//! Gait timing (paper Figures 16, 18): per leg a bar for each stance (detected contact) against
//! tick time, touchdowns later than the threshold marked red above their bar, earlier ones
//! blue. From a second before the first walking tick (the first status sample when it never
//! walked) to the end.

use plotters::prelude::*;

use super::style::{self, FAMILY, LEG_COLORS, LEG_NAMES};
use super::{draw_err, PLOT_SIZE_PX};
use crate::config::ReportConfig;
use crate::data::RunData;
use crate::gait::{stances, touchdowns};

const PLOT: &str = "gait timing";

/// Row of leg `leg`: FL on top.
fn row(leg: usize) -> f64 {
    3.0 - leg as f64
}

/// Draws the gait timing; `false` without controller status.
pub fn draw(data: &RunData, config: &ReportConfig, buf: &mut [u8]) -> Result<bool, super::PlotError> {
    let (Some(first), Some(last)) = (data.status.first(), data.status.last()) else { return Ok(false) };
    let t0 = data.first_walking().map_or(first.t_s, |w| (w.t_s - 1.0).max(first.t_s));
    let t1 = last.t_s.max(t0 + 0.1);
    let bars: Vec<_> = stances(&data.status).into_iter().filter(|s| s.end_s >= t0).collect();
    let threshold = config.late_touchdown_threshold_s;
    let marks: Vec<(usize, f64, bool)> = touchdowns(&data.status, config.touchdown_error_window_ticks)
        .into_iter()
        .filter(|t| t.t_s >= t0)
        .filter_map(|t| t.error_s.filter(|e| e.abs() > threshold).map(|e| (t.leg, t.t_s, e > 0.0)))
        .collect();
    let root = BitMapBackend::with_buffer(buf, PLOT_SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err(PLOT))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Gait timing: stance per leg (controller contacts)", (FAMILY, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, -0.6..4.3)
        .map_err(draw_err(PLOT))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(0)
        .x_desc("tick time (s)")
        .y_desc("leg")
        .label_style((FAMILY, 15))
        .draw()
        .map_err(draw_err(PLOT))?;
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(t0, row(leg)));
        root.draw(&Text::new(*name, (px - 38, py - 9), (FAMILY, 18))).map_err(draw_err(PLOT))?;
    }
    for (leg, color) in LEG_COLORS.iter().enumerate() {
        let style = color.filled();
        let mine = bars.iter().filter(|b| b.leg == leg).map(|b| Rectangle::new([(b.start_s.max(t0), row(leg) - 0.3), (b.end_s, row(leg) + 0.3)], style));
        let drawn = chart.draw_series(mine).map_err(draw_err(PLOT))?;
        if leg == 0 {
            drawn.label("stance").legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style::BASE.filled()));
        }
    }
    for (late, color, label) in [(true, style::LATE, format!("late touchdown (> {threshold:.3} s)")), (false, style::EARLY, format!("early touchdown (< -{threshold:.3} s)"))] {
        let pts: Vec<(f64, f64)> = marks.iter().filter(|m| m.2 == late).map(|m| (m.1, row(m.0) + 0.42)).collect();
        chart
            .draw_series(pts.iter().map(|&p| EmptyElement::at(p) + Polygon::new(vec![(-6, -8), (6, -8), (0, 2)], color.filled())))
            .map_err(draw_err(PLOT))?
            .label(label)
            .legend(move |(x, y)| EmptyElement::at((x + 10, y)) + Polygon::new(vec![(-6, -5), (6, -5), (0, 5)], color.filled()));
    }
    style::legend(&mut chart, SeriesLabelPosition::UpperRight, 15, PLOT)?;
    root.present().map_err(draw_err(PLOT))?;
    Ok(true)
}
