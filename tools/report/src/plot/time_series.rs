//! DCM, CoM and base height against tick time (paper Figure 20): three panels, x and y of the
//! DCM reference, DCM estimate and CoM over the balancing ticks (world frame), and the base
//! height (estimated, and true moved into the estimator's frame at the walk's start).

use plotters::coord::Shift;
use plotters::prelude::*;
use shared_types::OperatorModeKind;

use super::style::{self, FAMILY};
use super::{draw_err, thin, PLOT_SIZE_PX};
use crate::config::ReportConfig;
use crate::data::RunData;

const PLOT: &str = "dcm, com and height";

/// A line: points, colour, label.
type Line = (Vec<(f64, f64)>, RGBColor, &'static str);

fn panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, title: &str, y_desc: &str, t: (f64, f64), lines: &[Line], last: bool) -> Result<(), super::PlotError> {
    let Some((y0, y1)) = style::range(lines.iter().flat_map(|l| l.0.iter().map(|p| p.1)), 0.08, 0.02) else { return Ok(()) };
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 20))
        .margin(10)
        .x_label_area_size(if last { 40 } else { 25 })
        .y_label_area_size(70)
        .build_cartesian_2d(t.0..t.1, y0..y1)
        .map_err(draw_err(PLOT))?;
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(y_desc).label_style((FAMILY, 14));
    if last {
        mesh.x_desc("tick time (s)");
    }
    mesh.draw().map_err(draw_err(PLOT))?;
    for (pts, color, label) in lines {
        if pts.is_empty() {
            continue;
        }
        let color = *color;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(draw_err(PLOT))?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    style::legend(&mut chart, SeriesLabelPosition::UpperRight, 14, PLOT)
}

/// Draws the three panels; `false` without status or base positions.
pub fn draw(data: &RunData, config: &ReportConfig, buf: &mut [u8]) -> Result<bool, super::PlotError> {
    let balancing = [OperatorModeKind::Stand.code(), OperatorModeKind::Walk.code()];
    let bal: Vec<_> = data.status.iter().filter(|s| balancing.contains(&s.sample.mode)).copied().collect();
    let bal = thin(&bal);
    let truth = thin(&data.truth);
    let est = thin(&data.estimate);
    let times = bal.iter().map(|s| s.t_s).chain(truth.iter().map(|s| s.t_s)).chain(est.iter().map(|s| s.t_s));
    let Some(t) = style::range(times, 0.0, 0.1) else { return Ok(false) };
    let axis = |k: usize| -> [Line; 3] {
        [
            (bal.iter().map(|s| (s.t_s, s.sample.dcm_reference_world_m[k])).collect(), style::DCM_REF, "DCM reference"),
            (bal.iter().map(|s| (s.t_s, s.sample.dcm_estimate_world_m[k])).collect(), style::DCM_EST, "DCM estimate"),
            (bal.iter().map(|s| (s.t_s, s.sample.com_world_m[k])).collect(), style::COM, "CoM"),
        ]
    };
    // The true height moved into the estimator's frame as at the walk's start: vertical drift
    // shows as the two lines parting.
    let (dz, true_label) = match data.truth_to_estimate_offset(config.pairing_tolerance_s) {
        Some(d) => (d[2], "base z (true, aligned to the estimate)"),
        None => (0.0, "base z (true, simulator frame)"),
    };
    let height: [Line; 2] = [
        (truth.iter().map(|s| (s.t_s, s.sample.base_world_m[2] + dz)).collect(), style::BASE, true_label),
        (est.iter().map(|s| (s.t_s, s.sample.world_pose_base.position_m[2])).collect(), style::DCM_EST, "base z (estimate)"),
    ];
    let root = BitMapBackend::with_buffer(buf, PLOT_SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err(PLOT))?;
    let panels = root.split_evenly((3, 1));
    panel(&panels[0], "DCM and CoM, x (world frame)", "x (m)", t, &axis(0), false)?;
    panel(&panels[1], "DCM and CoM, y (world frame)", "y (m)", t, &axis(1), false)?;
    panel(&panels[2], "Base height (world frame)", "z (m)", t, &height, true)?;
    root.present().map_err(draw_err(PLOT))?;
    Ok(true)
}
