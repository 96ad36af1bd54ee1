//! Plots of a synthetic recording: written, valid PNGs of the expected size, with what they
//! must show.

mod common;

use std::path::{Path, PathBuf};

use cairn_report::plot::{LATE_COLOR, LEG_COLORS, PLOT_SIZE_PX};
use cairn_report::{write_plots, PlotError};
use common::*;

fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cairn-report-plots").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The RGB pixels of a PNG, after checking its size.
fn pixels(path: &Path) -> Vec<[u8; 3]> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height, info.color_type), (PLOT_SIZE_PX.0, PLOT_SIZE_PX.1, png::ColorType::Rgb), "{}", path.display());
    buf[..info.buffer_size()].chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect()
}

fn count(px: &[[u8; 3]], c: [u8; 3]) -> usize {
    px.iter().filter(|p| **p == c).count()
}

#[test]
fn the_three_plots_are_written_as_pngs_showing_legs_and_late_touchdowns() {
    let dir = out_dir("walk");
    let written = write_plots(&recording(&Synthetic::default()), &dir).unwrap();
    let names: Vec<String> = written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["top_view.png", "gait_timing.png", "dcm_com_height.png"]);
    for p in &written {
        let px = pixels(p);
        let white = count(&px, [255, 255, 255]);
        assert!(white > px.len() / 3 && white < px.len(), "{}: a drawing on a white page", p.display());
        // Text: dark anti-aliased pixels of the labels exist (a missing font draws none).
        assert!(count(&px, [0, 0, 0]) > 500, "{}: no black text or axes", p.display());
    }
    let leg = |c: plotters::style::RGBColor| [c.0, c.1, c.2];
    let top = pixels(&written[0]);
    for c in LEG_COLORS {
        assert!(count(&top, leg(c)) > 50, "top view: a leg's markers missing");
    }
    let gait = pixels(&written[1]);
    for c in LEG_COLORS {
        // 4 stances of 0.25-0.3 s (plus the standing one) on a ~4 s axis, 0.6 rows high.
        assert!(count(&gait, leg(c)) > 20_000, "gait timing: a leg's stance bars missing");
    }
    assert!(count(&gait, leg(LATE_COLOR)) > 20, "the late touchdown is marked");
}

#[test]
fn without_status_only_the_top_view_is_drawn_and_without_anything_it_is_an_error() {
    let dir = out_dir("no-status");
    let written = write_plots(&recording(&Synthetic { status: false, ..Synthetic::default() }), &dir).unwrap();
    let names: Vec<String> = written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["top_view.png", "dcm_com_height.png"], "the gait needs contacts");
    let mut empty = recording(&Synthetic::default());
    empty.channels.clear();
    assert!(matches!(write_plots(&empty, &out_dir("empty")), Err(PlotError::NothingToPlot)));
}
