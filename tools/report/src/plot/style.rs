//! What the plots share: the embedded font, colours per leg and per series, axis ranges.

use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::{draw_err, PlotError};

/// DejaVu Sans (Bitstream Vera licence, `fonts/LICENSE`).
static FONT: &[u8] = include_bytes!("../../fonts/DejaVuSans.ttf");

/// The family name text styles use.
pub const FAMILY: &str = "sans-serif";

/// Registers the embedded font once per process.
pub fn register_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Leg names in `Quadrant` order.
pub const LEG_NAMES: [&str; 4] = ["FL", "FR", "HL", "HR"];
/// Leg colours (colour-blind safe: Okabe-Ito).
pub const LEG_COLORS: [RGBColor; 4] = [RGBColor(213, 94, 0), RGBColor(0, 114, 178), RGBColor(0, 158, 115), RGBColor(204, 121, 167)];
/// DCM reference.
pub const DCM_REF: RGBColor = RGBColor(0, 0, 0);
/// DCM estimate.
pub const DCM_EST: RGBColor = RGBColor(230, 159, 0);
/// Centre of mass.
pub const COM: RGBColor = RGBColor(86, 180, 233);
/// Base path.
pub const BASE: RGBColor = RGBColor(120, 120, 120);
/// Late touchdowns.
pub const LATE: RGBColor = RGBColor(200, 0, 0);
/// Early touchdowns.
pub const EARLY: RGBColor = RGBColor(0, 0, 200);

/// Draws the legend of `chart`'s labelled series at `position`, in text of `size` px.
pub fn legend<'a, DB: DrawingBackend + 'a>(chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, position: SeriesLabelPosition, size: u32, plot: &'static str) -> Result<(), PlotError> {
    chart.configure_series_labels().position(position).background_style(WHITE.mix(0.85)).border_style(BLACK).label_font((FAMILY, size)).draw().map_err(draw_err(plot))
}

/// `[min, max]` of `values` padded by `pad` of the span (at least `min_span` wide); `None`
/// when there is no finite value.
pub fn range(values: impl IntoIterator<Item = f64>, pad: f64, min_span: f64) -> Option<(f64, f64)> {
    let (lo, hi) = values.into_iter().filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return None;
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * (1.0 + 2.0 * pad)).max(0.5 * min_span);
    Some((mid - half, mid + half))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_pad_and_never_collapse() {
        assert_eq!(range([0.0, 10.0], 0.1, 0.0), Some((-1.0, 11.0)));
        assert_eq!(range([2.0, f64::NAN], 0.1, 1.0), Some((1.5, 2.5)));
        assert_eq!(range([], 0.1, 1.0), None);
    }
}
