//! PNG plots of a run, drawn with `plotters` into an RGB buffer and encoded with `png`.
//!
//! [`write_plots`] writes, into a directory:
//! - `top_view.png`: footholds planned and adjusted per leg, DCM reference and estimate, CoM and
//!   the base path, from above (world frame; paper Figures 14, 15, 19);
//! - `gait_timing.png`: a bar per stance of each leg against tick time, late and early
//!   touchdowns marked (Figures 16, 18);
//! - `dcm_com_height.png`: DCM and CoM x and y, and base height, against tick time (Figure 20).
//!
//! A plot whose data is absent is not written (the list returned says which were). Series of
//! 1 kHz samples are thinned to at most [`MAX_POINTS`] points by taking every n-th sample:
//! DCM, CoM and base positions are smooth at that spacing (a 10-minute run keeps one sample
//! every 120 ms), while stances and touchdowns, which are events, are never thinned.
//!
//! Text uses DejaVu Sans, embedded (`fonts/`, Bitstream Vera licence, `fonts/LICENSE`) and
//! registered with plotters' `ab_glyph` font table, so no system font is looked up: a CI
//! machine without fonts draws the same PNGs.

mod gait_timing;
mod style;
mod time_series;
mod top_view;

use std::path::{Path, PathBuf};

use cairn_recorder::Recording;

use crate::config::ReportConfig;
use crate::data::{DataError, RunData};

pub use style::{EARLY as EARLY_COLOR, LATE as LATE_COLOR, LEG_COLORS};

/// Most points drawn per line.
pub const MAX_POINTS: usize = 5000;

/// Size of every plot, pixels.
pub const PLOT_SIZE_PX: (u32, u32) = (1200, 900);

/// Writing the plots failed.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A channel cannot be read with this build's types.
    #[error(transparent)]
    Data(#[from] DataError),
    /// The report config is invalid.
    #[error(transparent)]
    Config(#[from] crate::config::ReportConfigError),
    /// The embedded font was refused by the font rasteriser.
    #[error("the embedded DejaVu Sans font could not be registered")]
    Font,
    /// Drawing failed.
    #[error("drawing {plot}: {message}")]
    Draw {
        /// The plot.
        plot: &'static str,
        /// plotters' error.
        message: String,
    },
    /// The output directory or a file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("cannot encode {}: {source}", path.display())]
    Encode {
        /// The path.
        path: PathBuf,
        /// The encoder's error.
        source: png::EncodingError,
    },
    /// No plot has data: the recording has neither controller status nor base positions.
    #[error("nothing to plot: the recording has no controller status, estimate or ground truth")]
    NothingToPlot,
}

/// A drawing error of plot `plot`, as text (plotters' error type is generic over the backend).
fn draw_err<E: std::fmt::Display>(plot: &'static str) -> impl Fn(E) -> PlotError {
    move |e| PlotError::Draw { plot, message: e.to_string() }
}

/// Every n-th item of `items`, so that at most [`MAX_POINTS`] remain (the last one kept too).
pub(crate) fn thin<T: Copy>(items: &[T]) -> Vec<T> {
    let stride = items.len().div_ceil(MAX_POINTS).max(1);
    let mut out: Vec<T> = items.iter().step_by(stride).copied().collect();
    if let Some(&last) = items.last() {
        if !(items.len() - 1).is_multiple_of(stride) {
            out.push(last);
        }
    }
    out
}

/// Writes the plots of `rec` into `out_dir` (created if needed) with the default thresholds;
/// returns the files written.
pub fn write_plots(rec: &Recording, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let data = RunData::from_recording(rec)?;
    write_plots_of(&data, &ReportConfig::default(), out_dir)
}

/// Writes the plots of `data` into `out_dir` with `config`'s touchdown threshold.
pub fn write_plots_of(data: &RunData, config: &ReportConfig, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    config.validate()?;
    if data.status.is_empty() && data.estimate.is_empty() && data.truth.is_empty() {
        return Err(PlotError::NothingToPlot);
    }
    style::register_font()?;
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Io { path: out_dir.to_path_buf(), source })?;
    let mut written = Vec::new();
    let plots: [(&str, &DrawFn); 3] = [
        ("top_view.png", &|buf| top_view::draw(data, config, buf)),
        ("gait_timing.png", &|buf| gait_timing::draw(data, config, buf)),
        ("dcm_com_height.png", &|buf| time_series::draw(data, config, buf)),
    ];
    for (file, draw) in plots {
        let (w, h) = PLOT_SIZE_PX;
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        if draw(&mut buf)? {
            let path = out_dir.join(file);
            encode_png(&path, &buf, PLOT_SIZE_PX)?;
            written.push(path);
        }
    }
    Ok(written)
}

/// Draws one plot into an RGB8 buffer of [`PLOT_SIZE_PX`]; `false` when it has no data.
type DrawFn<'a> = dyn Fn(&mut [u8]) -> Result<bool, PlotError> + 'a;

/// Writes an RGB8 buffer as a PNG file.
fn encode_png(path: &Path, rgb: &[u8], (w, h): (u32, u32)) -> Result<(), PlotError> {
    let io = |source| PlotError::Io { path: path.to_path_buf(), source };
    let enc = |source| PlotError::Encode { path: path.to_path_buf(), source };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(enc)?;
    writer.write_image_data(rgb).map_err(enc)?;
    writer.finish().map_err(enc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends_and_at_most_the_budget() {
        let v: Vec<usize> = (0..12_345).collect();
        let t = thin(&v);
        assert!(t.len() <= MAX_POINTS + 1, "{}", t.len());
        assert_eq!((t[0], *t.last().unwrap()), (0, 12_344));
        assert_eq!(thin(&[1, 2, 3]), vec![1, 2, 3]);
        assert!(thin::<u8>(&[]).is_empty());
    }
}
