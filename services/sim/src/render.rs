//! Top-view pictures of courses, for a person to check a course against the paper's
//! description (`cairn sim show COURSE`).
//!
//! Each pixel is a vertical ray cast against the same terrain colliders the simulator builds, so
//! the picture shows what the robot will meet, not a second drawing of the file. Height is
//! coloured from dark blue (lowest) through green and yellow to red (highest), with darker
//! shading on steep faces; the floor is grey; a 1 m grid, the start (green ring and heading) and
//! the goal (red ring) are drawn over it. Owns no state and opens no channel.

use std::io::BufWriter;
use std::path::Path;

use rapier3d_f64::math::Vector;
use rapier3d_f64::prelude::*;

use crate::course::Course;
use crate::world::{self, WorldBuildError};

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TopViewRenderError {
    /// The course's terrain could not be built.
    #[error(transparent)]
    World(#[from] WorldBuildError),
    /// The picture would be too large.
    #[error("a {width} x {height} picture is too large (at most 8000 px a side)")]
    TooLarge {
        /// Pixels across.
        width: usize,
        /// Pixels down.
        height: usize,
    },
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("cannot encode PNG: {0}")]
    Encode(#[from] png::EncodingError),
}

/// An RGB picture, rows from +y (top) to -y, columns from -x to +x.
#[derive(Clone, Debug, PartialEq)]
pub struct TopView {
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
    /// World x, y of the top-left pixel's centre, m.
    pub origin_xy_m: [f64; 2],
    /// Pixel size, m.
    pub pixel_m: f64,
    /// Terrain height at each pixel, m (NaN where nothing is hit), row-major.
    pub heights_m: Vec<f64>,
    /// RGB bytes, row-major.
    pub rgb: Vec<u8>,
}

impl TopView {
    /// The pixel (column, row) of world point (x, y), if inside.
    pub fn pixel_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let c = ((x - self.origin_xy_m[0]) / self.pixel_m).round();
        let r = ((self.origin_xy_m[1] - y) / self.pixel_m).round();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.width && (r as usize) < self.height).then_some((c as usize, r as usize))
    }

    /// The height at world point (x, y), as rendered.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        self.pixel_of(x, y).map(|(c, r)| self.heights_m[r * self.width + c]).filter(|h| !h.is_nan())
    }
}

fn ramp_colour(t: f64) -> [f64; 3] {
    // Dark blue, cyan, green, yellow, red.
    let stops = [[0.1, 0.1, 0.5], [0.0, 0.6, 0.9], [0.1, 0.7, 0.2], [0.95, 0.85, 0.1], [0.85, 0.1, 0.1]];
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (t.floor() as usize).min(stops.len() - 2);
    let f = t - i as f64;
    [0, 1, 2].map(|k| stops[i][k] * (1.0 - f) + stops[i + 1][k] * f)
}

/// Renders `course` from above at `pixels_per_m`, with a margin of 0.5 m around its elements.
pub fn top_view(course: &Course, pixels_per_m: f64) -> Result<TopView, TopViewRenderError> {
    let mut w = PhysicsWorld::new();
    world::add_terrain(&mut w, course)?;
    w.integration_parameters.dt = 0.0;
    w.step();
    let [x0, y0, x1, y1] = course.extent_xy();
    let margin = 0.5;
    let pixel_m = 1.0 / pixels_per_m;
    let width = ((x1 - x0 + 2.0 * margin) / pixel_m).ceil() as usize + 1;
    let height = ((y1 - y0 + 2.0 * margin) / pixel_m).ceil() as usize + 1;
    if width > 8000 || height > 8000 {
        return Err(TopViewRenderError::TooLarge { width, height });
    }
    let origin_xy_m = [x0 - margin, y1 + margin];
    let floor = course.ground.as_ref().map(|g| g.height_m);
    let query = w.query_pipeline_with_filter(world::terrain_only());
    let mut heights_m = vec![f64::NAN; width * height];
    let mut slope = vec![0.0; width * height];
    let top = 100.0;
    for r in 0..height {
        for c in 0..width {
            let (x, y) = (origin_xy_m[0] + c as f64 * pixel_m, origin_xy_m[1] - r as f64 * pixel_m);
            let ray = Ray::new(Vector::new(x, y, top), Vector::new(0.0, 0.0, -1.0));
            if let Some((_, hit)) = query.cast_ray_and_get_normal(&ray, 1.0e3, true) {
                heights_m[r * width + c] = top - hit.time_of_impact;
                slope[r * width + c] = hit.normal.z.clamp(0.0, 1.0);
            }
        }
    }
    let above_floor = |h: f64| floor.is_none_or(|f| h > f + 1e-4);
    let (lo, hi) = heights_m.iter().filter(|h| !h.is_nan() && above_floor(**h)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| (a.min(h), b.max(h)));
    let span = (hi - lo).max(0.05);
    let mut rgb = vec![0u8; width * height * 3];
    for (i, &h) in heights_m.iter().enumerate() {
        let col = if h.is_nan() {
            [0.0, 0.0, 0.0]
        } else if !above_floor(h) {
            [0.75, 0.75, 0.75]
        } else {
            let shade = 0.55 + 0.45 * slope[i];
            ramp_colour((h - lo) / span).map(|v| v * shade)
        };
        for k in 0..3 {
            rgb[3 * i + k] = (col[k] * 255.0).round() as u8;
        }
    }
    let mut view = TopView { width, height, origin_xy_m, pixel_m, heights_m, rgb };
    draw_overlays(&mut view, course);
    Ok(view)
}

fn draw_overlays(v: &mut TopView, course: &Course) {
    let put = |v: &mut TopView, x: f64, y: f64, c: [u8; 3]| {
        if let Some((col, row)) = v.pixel_of(x, y) {
            let i = 3 * (row * v.width + col);
            v.rgb[i..i + 3].copy_from_slice(&c);
        }
    };
    // A 1 m grid, dotted so the terrain stays readable.
    let (w, h, p) = (v.width as f64, v.height as f64, v.pixel_m);
    let [ox, oy] = v.origin_xy_m;
    let mut gx = ox.ceil();
    while gx < ox + w * p {
        let mut y = oy;
        while y > oy - h * p {
            put(v, gx, y, [255, 255, 255]);
            y -= 3.0 * p;
        }
        gx += 1.0;
    }
    let mut gy = (oy - h * p).ceil();
    while gy < oy {
        let mut x = ox;
        while x < ox + w * p {
            put(v, x, gy, [255, 255, 255]);
            x += 3.0 * p;
        }
        gy += 1.0;
    }
    for (pose, colour) in [(course.start, [0, 200, 0]), (course.goal, [230, 0, 0])] {
        let [x, y] = pose.xy_m;
        for k in 0..720 {
            let a = k as f64 * std::f64::consts::TAU / 720.0;
            for r in [0.15, 0.15 + p, 0.15 + 2.0 * p] {
                put(v, x + r * a.cos(), y + r * a.sin(), colour);
            }
        }
        let (s, c) = pose.yaw_rad.sin_cos();
        let mut d = 0.0;
        while d < 0.3 {
            put(v, x + d * c, y + d * s, colour);
            d += p / 2.0;
        }
    }
}

/// Renders `course` at 100 pixels per metre and writes it to `path` as PNG.
pub fn top_view_png(course: &Course, path: &Path) -> Result<TopView, TopViewRenderError> {
    let view = top_view(course, 100.0)?;
    let io = |source| TopViewRenderError::Io { path: path.display().to_string(), source };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut enc = png::Encoder::new(BufWriter::new(file), view.width as u32, view.height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    writer.write_image_data(&view.rgb)?;
    writer.finish()?;
    Ok(view)
}
