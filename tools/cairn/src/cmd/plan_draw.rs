//! Top views of planar regions: with a footstep plan's touchdowns over them for `cairn plan
//! --png` ([`render_plan`]), alone for `cairn segment --png` ([`render_regions`]).
//!
//! Owns the rasterising (by hand onto an RGB buffer, written with `png`); it plans nothing.
//! What it draws, world x to the right and y up:
//! - every region's convex polygons filled, shaded by the height of the region's plane at each
//!   pixel (dark low, light high, over the drawn regions' range); where regions overlap in x-y
//!   the higher one is drawn, the surface a planner projects onto; hulls outlined; no region
//!   is the near-black background (a gap);
//! - each foot's touchdowns joined in plan order and drawn as dots coloured by quadrant (FL
//!   red, FR blue, HL green, HR yellow), each numbered with its index in the plan;
//! - the start and goal poses as rings with a heading tick (start white, goal magenta).
//!
//! A plan's view covers the steps, start and goal with [`PlanDrawConfig::context_m`] of terrain
//! around them (regions beyond are cut off: a course's ground reaches metres past its
//! elements); regions alone are shown whole, with that margin. Both at [`PlanDrawConfig::pixels_per_m`], scaled down when a side would exceed
//! [`PlanDrawConfig::max_side_px`].

use std::io::BufWriter;
use std::path::Path;

use cairn_robots::model::quaternion_xyzw;
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use serde::Deserialize;
use shared_types::{PlanarRegion, PlanarRegions};

/// How a plan is drawn (`[plan_draw]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanDrawConfig {
    /// Resolution, pixels per metre. Default 150 (a 20 cm gap is 30 pixels, a 0.39 m stone
    /// wide enough for two numbered dots).
    pub pixels_per_m: f64,
    /// Largest image side, pixels; a larger view is drawn at a lower resolution. Default 3000.
    pub max_side_px: u32,
    /// Terrain shown around the steps, start and goal (around the regions when there is no
    /// plan), m. Default 0.8: a stance's half width (0.275 m on LLAMA) and a step's reach
    /// (0.5 m) around every foothold.
    pub context_m: f64,
}

impl Default for PlanDrawConfig {
    fn default() -> Self {
        Self { pixels_per_m: 150.0, max_side_px: 3000, context_m: 0.8 }
    }
}

/// Why a plan could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlanDrawError {
    /// A configuration key out of range (named).
    #[error("plan_draw.{0} must be a positive number")]
    Config(&'static str),
    /// A step, start or goal that is not finite.
    #[error("{0} is not finite")]
    NotFinite(String),
    /// The file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("{path}: {source}")]
    Encode {
        /// The file.
        path: String,
        /// The encoder's error.
        source: png::EncodingError,
    },
}

impl PlanDrawConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PlanDrawError> {
        if !(self.pixels_per_m.is_finite() && self.pixels_per_m > 0.0) {
            return Err(PlanDrawError::Config("pixels_per_m"));
        }
        if self.max_side_px < 16 {
            return Err(PlanDrawError::Config("max_side_px"));
        }
        if !(self.context_m.is_finite() && self.context_m >= 0.0) {
            return Err(PlanDrawError::Config("context_m"));
        }
        Ok(())
    }
}

/// A drawn picture: RGB rows from the top, and the map from world x-y to pixels.
#[derive(Debug, Clone)]
pub struct PlanImage {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// RGB, 3 bytes a pixel, row-major from the top-left.
    pub rgb: Vec<u8>,
    /// World x of the left edge and y of the top edge, m.
    pub top_left_world_m: [f64; 2],
    /// Pixels per metre.
    pub pixels_per_m: f64,
    /// Height of the drawn surface per pixel (NaN where no region), m.
    height_world_m: Vec<f32>,
}

/// Background: no region under the pixel.
pub const BACKGROUND: [u8; 3] = [24, 24, 28];
/// Dot colours by quadrant code (FL, FR, HL, HR).
pub const QUADRANT_COLOURS: [[u8; 3]; 4] = [[230, 50, 40], [40, 110, 240], [40, 190, 60], [240, 200, 30]];
const START_COLOUR: [u8; 3] = [255, 255, 255];
const GOAL_COLOUR: [u8; 3] = [230, 60, 230];
const OUTLINE: [u8; 3] = [60, 60, 64];

impl PlanImage {
    /// The pixel holding world (x, y), when inside the image.
    #[cfg(test)]
    pub fn pixel_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let (px, py) = self.to_pixel(x, y);
        (px >= 0.0 && py >= 0.0 && (px as usize) < self.width && (py as usize) < self.height).then_some((px as usize, py as usize))
    }

    /// The colour of pixel (px, py).
    #[cfg(test)]
    pub fn rgb_at(&self, px: usize, py: usize) -> [u8; 3] {
        let i = 3 * (py * self.width + px);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.top_left_world_m[0]) * self.pixels_per_m, (self.top_left_world_m[1] - y) * self.pixels_per_m)
    }

    fn put(&mut self, px: i64, py: i64, colour: [u8; 3]) {
        if px >= 0 && py >= 0 && (px as usize) < self.width && (py as usize) < self.height {
            let i = 3 * (py as usize * self.width + px as usize);
            self.rgb[i..i + 3].copy_from_slice(&colour);
        }
    }

    /// Writes the picture as PNG.
    pub fn write_png(&self, path: &Path) -> Result<(), PlanDrawError> {
        let name = || path.display().to_string();
        let file = std::fs::File::create(path).map_err(|source| PlanDrawError::Io { path: name(), source })?;
        let encode = |source| PlanDrawError::Encode { path: name(), source };
        let mut enc = png::Encoder::new(BufWriter::new(file), self.width as u32, self.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(encode)?;
        writer.write_image_data(&self.rgb).map_err(encode)?;
        writer.finish().map_err(encode)
    }
}

/// Draws the plan with the default [`PlanDrawConfig`] and writes it to `path` as PNG.
/// `steps` are (quadrant code, touchdown world m) in plan order; `start` and `goal` are world
/// x, y (m) and yaw (rad).
pub fn draw_plan_png(regions: &PlanarRegions, steps: &[(u8, [f64; 3])], start: [f64; 3], goal: [f64; 3], path: &Path) -> Result<(), PlanDrawError> {
    render_plan(regions, steps, start, goal, &PlanDrawConfig::default())?.write_png(path)
}

/// Draws the plan (module docs); arguments as [`draw_plan_png`].
pub fn render_plan(regions: &PlanarRegions, steps: &[(u8, [f64; 3])], start: [f64; 3], goal: [f64; 3], config: &PlanDrawConfig) -> Result<PlanImage, PlanDrawError> {
    config.validate()?;
    for (i, (_, p)) in steps.iter().enumerate() {
        if !p.iter().all(|v| v.is_finite()) {
            return Err(PlanDrawError::NotFinite(format!("step {i}")));
        }
    }
    for (what, pose) in [("start", start), ("goal", goal)] {
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(PlanDrawError::NotFinite(what.to_string()));
        }
    }
    let planes = region_planes(regions);
    let mut image = blank_image(steps, start, goal, config);
    draw_regions(&mut image, &planes);
    draw_steps(&mut image, steps);
    draw_pose(&mut image, start, START_COLOUR);
    draw_pose(&mut image, goal, GOAL_COLOUR);
    Ok(image)
}

/// Draws the regions alone (module docs), the view over all their hulls and polygons.
pub fn render_regions(regions: &PlanarRegions, config: &PlanDrawConfig) -> Result<PlanImage, PlanDrawError> {
    config.validate()?;
    let planes = region_planes(regions);
    let vertices = || planes.iter().flat_map(|p| p.hull.iter().chain(p.polygons.iter().flatten()));
    let lo = vertices().fold(Vector2::repeat(f64::INFINITY), |lo, v| lo.inf(&v.xy()));
    let hi = vertices().fold(Vector2::repeat(f64::NEG_INFINITY), |hi, v| hi.sup(&v.xy()));
    // No region to draw: a picture of the margin around the origin.
    let (lo, hi) = if lo.x <= hi.x { (lo, hi) } else { (Vector2::zeros(), Vector2::zeros()) };
    let mut image = blank_view(lo, hi, config);
    draw_regions(&mut image, &planes);
    Ok(image)
}

/// The drawable regions of `regions`.
fn region_planes(regions: &PlanarRegions) -> Vec<RegionPlane> {
    regions.regions[..(regions.len as usize).min(regions.regions.len())].iter().filter_map(RegionPlane::of).collect()
}

/// Fills the regions, shaded over their range of heights, then outlines them.
fn draw_regions(image: &mut PlanImage, planes: &[RegionPlane]) {
    let (lo, hi) = planes.iter().flat_map(|p| p.polygons.iter().flatten().map(|v| v.z)).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(z), b.max(z)));
    for plane in planes {
        fill_region(image, plane, lo, hi);
    }
    for plane in planes {
        outline_region(image, plane);
    }
}

/// A region's plane and its polygons, world frame.
struct RegionPlane {
    origin: Vector3<f64>,
    normal: Vector3<f64>,
    polygons: Vec<Vec<Vector3<f64>>>,
    hull: Vec<Vector3<f64>>,
}

impl RegionPlane {
    /// `None` for a region seen edge-on from above (nothing to draw) or with a bad pose.
    fn of(r: &PlanarRegion) -> Option<Self> {
        let pose = &r.world_pose_region;
        if !pose.position_m.iter().chain(&pose.orientation_xyzw).all(|v| v.is_finite()) {
            return None;
        }
        let rotation: UnitQuaternion<f64> = quaternion_xyzw(pose.orientation_xyzw);
        let origin = Vector3::from(pose.position_m);
        let normal = rotation * Vector3::z();
        if normal.z.abs() < 1e-3 {
            return None;
        }
        let world = |p: &[f32; 2]| origin + rotation * Vector3::new(f64::from(p[0]), f64::from(p[1]), 0.0);
        let count = (r.polygon_count as usize).min(r.polygons.len());
        let polygons = r.polygons[..count].iter().map(|p| p.vertices_region_m[..(p.len as usize).min(p.vertices_region_m.len())].iter().map(world).collect()).collect();
        let hull = r.hull_region_m[..(r.hull_len as usize).min(r.hull_region_m.len())].iter().map(world).collect();
        Some(Self { origin, normal, polygons, hull })
    }

    fn z_at(&self, x: f64, y: f64) -> f64 {
        self.origin.z - (self.normal.x * (x - self.origin.x) + self.normal.y * (y - self.origin.y)) / self.normal.z
    }
}

/// The image of the view (module docs), filled with the background.
fn blank_image(steps: &[(u8, [f64; 3])], start: [f64; 3], goal: [f64; 3], config: &PlanDrawConfig) -> PlanImage {
    let mut lo = Vector2::new(start[0].min(goal[0]), start[1].min(goal[1]));
    let mut hi = Vector2::new(start[0].max(goal[0]), start[1].max(goal[1]));
    for (_, p) in steps {
        lo = lo.inf(&Vector2::new(p[0], p[1]));
        hi = hi.sup(&Vector2::new(p[0], p[1]));
    }
    blank_view(lo, hi, config)
}

/// The image of world x-y `lo` to `hi` with the context around, filled with the background.
fn blank_view(lo: Vector2<f64>, hi: Vector2<f64>, config: &PlanDrawConfig) -> PlanImage {
    let span = hi - lo + Vector2::repeat(2.0 * config.context_m);
    let longest = span.x.max(span.y).max(1e-3);
    let pixels_per_m = config.pixels_per_m.min(f64::from(config.max_side_px - 1) / longest);
    let width = ((span.x * pixels_per_m).ceil() as usize).clamp(1, config.max_side_px as usize);
    let height = ((span.y * pixels_per_m).ceil() as usize).clamp(1, config.max_side_px as usize);
    let rgb = BACKGROUND.iter().copied().cycle().take(3 * width * height).collect();
    PlanImage { width, height, rgb, top_left_world_m: [lo.x - config.context_m, hi.y + config.context_m], pixels_per_m, height_world_m: vec![f32::NAN; width * height] }
}

/// The world x-y of pixel (px, py)'s centre.
fn pixel_centre(image: &PlanImage, px: usize, py: usize) -> (f64, f64) {
    (image.top_left_world_m[0] + (px as f64 + 0.5) / image.pixels_per_m, image.top_left_world_m[1] - (py as f64 + 0.5) / image.pixels_per_m)
}

/// Fills the region's polygons, scanline by scanline (even-odd), shading each pixel by the
/// plane's height there; a pixel already holding a higher surface keeps it.
fn fill_region(image: &mut PlanImage, plane: &RegionPlane, lo: f64, hi: f64) {
    for polygon in plane.polygons.iter().filter(|p| p.len() >= 3) {
        let ys = polygon.iter().map(|v| v.y);
        let (y_min, y_max) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
        let row = |y: f64| (image.top_left_world_m[1] - y) * image.pixels_per_m;
        let (first, last) = (row(y_max).floor().max(0.0) as usize, (row(y_min).ceil().max(0.0) as usize).min(image.height));
        for py in first..last {
            let (_, y) = pixel_centre(image, 0, py);
            let mut crossings: Vec<f64> = Vec::new();
            for (a, b) in polygon.iter().zip(polygon.iter().cycle().skip(1)) {
                if (a.y <= y) != (b.y <= y) {
                    crossings.push(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
                }
            }
            crossings.sort_by(f64::total_cmp);
            for span in crossings.chunks_exact(2) {
                let to_px = |x: f64| ((x - image.top_left_world_m[0]) * image.pixels_per_m - 0.5).max(0.0);
                let (a, b) = (to_px(span[0]).ceil() as usize, (to_px(span[1]).floor() as usize + 1).min(image.width));
                for px in a..b {
                    shade_pixel(image, plane, px, py, lo, hi);
                }
            }
        }
    }
}

fn shade_pixel(image: &mut PlanImage, plane: &RegionPlane, px: usize, py: usize, lo: f64, hi: f64) {
    let (x, y) = pixel_centre(image, px, py);
    let z = plane.z_at(x, y);
    let k = py * image.width + px;
    let held = image.height_world_m[k];
    if !held.is_nan() && f64::from(held) >= z {
        return;
    }
    image.height_world_m[k] = z as f32;
    let t = if hi > lo { ((z - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.5 };
    // Grey to sand: low dark, high light.
    let grey = |base: f64, span: f64| (base + span * t).round() as u8;
    image.put(px as i64, py as i64, [grey(80.0, 150.0), grey(80.0, 140.0), grey(84.0, 100.0)]);
}

/// Draws the hull's edges where the region is the visible surface.
fn outline_region(image: &mut PlanImage, plane: &RegionPlane) {
    let hull = &plane.hull;
    for (a, b) in hull.iter().zip(hull.iter().cycle().skip(1)) {
        let (pa, pb) = (image.to_pixel(a.x, a.y), image.to_pixel(b.x, b.y));
        let n = ((pb.0 - pa.0).hypot(pb.1 - pa.1).ceil() as usize).clamp(1, 100_000);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (px, py) = ((pa.0 + t * (pb.0 - pa.0)).floor() as i64, (pa.1 + t * (pb.1 - pa.1)).floor() as i64);
            if px < 0 || py < 0 || px as usize >= image.width || py as usize >= image.height {
                continue;
            }
            let (x, y) = pixel_centre(image, px as usize, py as usize);
            let held = image.height_world_m[py as usize * image.width + px as usize];
            if held.is_nan() || plane.z_at(x, y) >= f64::from(held) - 0.005 {
                image.put(px, py, OUTLINE);
            }
        }
    }
}

#[path = "plan_draw_marks.rs"]
mod marks;
use marks::{draw_pose, draw_steps};

#[cfg(test)]
#[path = "plan_draw_tests.rs"]
mod tests;
