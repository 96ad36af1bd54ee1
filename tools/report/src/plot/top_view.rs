//! The top view (paper Figures 14, 15, 19): per leg the planned and the adjusted touchdown of
//! every step (the values of the last swing tick before its contact transition; hollow and
//! filled markers, one shape per leg), the DCM reference and estimate and the CoM over the
//! balancing ticks, and the base path (true when recorded, else estimated). The estimator's world
//! frame (the true path moved into it by the offset at the walk's start), x and y to the same
//! scale.

use plotters::coord::Shift;
use plotters::prelude::*;
use shared_types::OperatorModeKind;

use super::style::{self, FAMILY, LEG_COLORS, LEG_NAMES};
use super::{draw_err, thin, PLOT_SIZE_PX};
use crate::config::ReportConfig;
use crate::data::RunData;
use crate::gait::touchdowns;

const PLOT: &str = "top view";

/// Planned and adjusted touchdowns per leg, world xy, m.
type Footholds = [(Vec<(f64, f64)>, Vec<(f64, f64)>); 4];

fn footholds(data: &RunData) -> Footholds {
    let mut out: Footholds = Default::default();
    for t in touchdowns(&data.status, 1) {
        let Some(swing) = t.status_index.checked_sub(1).and_then(|i| data.status.get(i)) else { continue };
        let (p, a) = (swing.sample.planned_foothold_world_m[t.leg], swing.sample.adjusted_foothold_world_m[t.leg]);
        // All zero: the controller had no planned swing for this leg (a stance-mode landing).
        if p != [0.0; 3] && p.iter().all(|v| v.is_finite()) {
            out[t.leg].0.push((p[0], p[1]));
        }
        if a != [0.0; 3] && a.iter().all(|v| v.is_finite()) {
            out[t.leg].1.push((a[0], a[1]));
        }
    }
    out
}

struct Lines {
    dcm_ref: Vec<(f64, f64)>,
    dcm_est: Vec<(f64, f64)>,
    com: Vec<(f64, f64)>,
    base: Vec<(f64, f64)>,
    base_label: &'static str,
}

fn lines(data: &RunData, config: &ReportConfig) -> Lines {
    let balancing = [OperatorModeKind::Stand.code(), OperatorModeKind::Walk.code()];
    let bal: Vec<_> = data.status.iter().filter(|s| balancing.contains(&s.sample.mode)).map(|s| s.sample).collect();
    let xy = |v: [f64; 3]| (v[0], v[1]);
    let bal = thin(&bal);
    let (base, base_label) = if !data.truth.is_empty() {
        // The other lines are in the estimator's frame: the true path is moved there as it was
        // at the walk's start, so that the estimate's drift shows as the lines parting.
        let (offset, label) = match data.truth_to_estimate_offset(config.pairing_tolerance_s) {
            Some(d) => (d, "base (true, aligned to the estimate)"),
            None => ([0.0; 3], "base (true, simulator frame)"),
        };
        (thin(&data.truth).iter().map(|s| (s.sample.base_world_m[0] + offset[0], s.sample.base_world_m[1] + offset[1])).collect(), label)
    } else {
        (thin(&data.estimate).iter().map(|s| xy(s.sample.world_pose_base.position_m)).collect(), "base (estimate)")
    };
    Lines {
        dcm_ref: bal.iter().map(|s| xy(s.dcm_reference_world_m)).collect(),
        dcm_est: bal.iter().map(|s| xy(s.dcm_estimate_world_m)).collect(),
        com: bal.iter().map(|s| xy(s.com_world_m)).collect(),
        base,
        base_label,
    }
}

/// x and y ranges of equal scale on a plot area of `area_px`.
fn equal_ranges(points: &[(f64, f64)], area_px: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let (x0, x1) = style::range(points.iter().map(|p| p.0), 0.05, 0.5)?;
    let (y0, y1) = style::range(points.iter().map(|p| p.1), 0.05, 0.5)?;
    let scale = ((x1 - x0) / area_px.0).max((y1 - y0) / area_px.1);
    let (hx, hy) = (0.5 * scale * area_px.0, 0.5 * scale * area_px.1);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    Some(((cx - hx, cx + hx), (cy - hy, cy + hy)))
}

/// The outline of leg `leg`'s marker around the origin, pixels (leg 0 is a circle).
fn outline(leg: usize) -> Vec<(i32, i32)> {
    match leg {
        1 => vec![(0, -7), (6, 5), (-6, 5)],
        2 => vec![(-5, -5), (5, -5), (5, 5), (-5, 5)],
        _ => vec![(0, -7), (7, 0), (0, 7), (-7, 0)],
    }
}

/// [`outline`], with leg 0's circle as a 12-gon of radius 6.
fn legend_outline(leg: usize) -> Vec<(i32, i32)> {
    if leg != 0 {
        return outline(leg);
    }
    (0..12).map(|k| f64::from(k) * std::f64::consts::TAU / 12.0).map(|a| ((6.0 * a.cos()).round() as i32, (6.0 * a.sin()).round() as i32)).collect()
}

/// [`outline`] closed, for a hollow marker.
fn closed(outline: Vec<(i32, i32)>) -> Vec<(i32, i32)> {
    let mut v = outline;
    if let Some(&first) = v.first() {
        v.push(first);
    }
    v
}

/// Draws the top view; `false` when there is nothing to draw.
pub fn draw(data: &RunData, config: &ReportConfig, buf: &mut [u8]) -> Result<bool, super::PlotError> {
    let feet = footholds(data);
    let l = lines(data, config);
    let mut all: Vec<(f64, f64)> = [&l.dcm_ref, &l.dcm_est, &l.com, &l.base].into_iter().flatten().copied().collect();
    feet.iter().for_each(|(p, a)| all.extend(p.iter().chain(a)));
    let (w, h) = PLOT_SIZE_PX;
    // Plot area: the canvas less the caption, label areas and margins set below.
    let Some((xr, yr)) = equal_ranges(&all, (f64::from(w) - 110.0, f64::from(h) - 120.0)) else { return Ok(false) };
    let root = BitMapBackend::with_buffer(buf, PLOT_SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err(PLOT))?;
    draw_chart(&root, &feet, &l, xr, yr)?;
    root.present().map_err(draw_err(PLOT))?;
    Ok(true)
}

fn draw_chart(root: &DrawingArea<BitMapBackend<'_>, Shift>, feet: &Footholds, l: &Lines, xr: (f64, f64), yr: (f64, f64)) -> Result<(), super::PlotError> {
    let mut chart = ChartBuilder::on(root)
        .caption("Top view: footholds, DCM, CoM and base (estimator's world frame)", (FAMILY, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(draw_err(PLOT))?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").label_style((FAMILY, 15)).draw().map_err(draw_err(PLOT))?;
    let series = [(&l.base, style::BASE, l.base_label), (&l.com, style::COM, "CoM"), (&l.dcm_ref, style::DCM_REF, "DCM reference"), (&l.dcm_est, style::DCM_EST, "DCM estimate")];
    for (pts, color, label) in series {
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(draw_err(PLOT))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    for (leg, (planned, adjusted)) in feet.iter().enumerate() {
        for (pts, filled, what) in [(planned, false, "planned"), (adjusted, true, "adjusted")] {
            if pts.is_empty() {
                continue;
            }
            // Filled (adjusted) or hollow (planned): circle, triangle, square, diamond in
            // `Quadrant` order.
            let color = LEG_COLORS[leg];
            let style = if filled { color.filled() } else { color.stroke_width(2) };
            let drawn = match (leg, filled) {
                (0, _) => chart.draw_series(pts.iter().map(|&c| Circle::new(c, 6, style))),
                (_, true) => chart.draw_series(pts.iter().map(|&c| EmptyElement::at(c) + Polygon::new(outline(leg), style))),
                (_, false) => chart.draw_series(pts.iter().map(|&c| EmptyElement::at(c) + PathElement::new(closed(outline(leg)), style))),
            }
            .map_err(draw_err(PLOT))?
            .label(format!("{} {what}", LEG_NAMES[leg]));
            // A legend entry must not borrow the backend: the same shape in pixels, the circle
            // as a 12-gon.
            let at = move |x: i32, y: i32| legend_outline(leg).into_iter().map(move |(dx, dy)| (x + 10 + dx, y + dy)).collect::<Vec<_>>();
            if filled {
                drawn.legend(move |(x, y)| Polygon::new(at(x, y), style));
            } else {
                drawn.legend(move |(x, y)| PathElement::new(closed(at(x, y)), style));
            }
        }
    }
    style::legend(&mut chart, SeriesLabelPosition::UpperLeft, 15, PLOT)
}
