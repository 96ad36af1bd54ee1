//! Rock fields: seeded layouts of irregular rocks, each the convex hull of random points, for
//! the courses' broken concrete (the paper's Camp Lejeune rock field, 13-18 cm, and the lab's
//! blind rocks, 8-15 cm).
//!
//! Owns the `[[rock_fields]]` course element ([`RockField`]), its validation, and the rocks'
//! geometry ([`Rock`]: hull vertices, triangles and planar faces, world frame). The physics
//! ([`crate::world`]), the LIDAR and the pictures (which ray cast that physics) and the terrain
//! truth ([`crate::course_regions`]) all build from [`RockField::rocks`], so they see the same
//! rocks. It builds no collider itself.
//!
//! **Layout.** Dart throwing: rock after rock, its shape drawn (below), then its centre drawn
//! uniformly where its footprint (the x-y hull of its points) lies inside the area, until the
//! footprint keeps `min_gap_m` from every rock placed before (at most [`PLACEMENT_TRIES`]
//! draws; a field where a rock finds no room is refused, naming `count`). Rocks never overlap,
//! and no row or lane lines up as on a grid: the robot meets them as the paper's scattered
//! pieces.
//!
//! **A rock** (its own frame: base centre, z up, x along its long side, turned by a random
//! yaw): a length and a width drawn from `footprint_range_m`, a height from `height_range_m`.
//! Its points are three rings around an ellipse of that length and width: the base at z = 0
//! (radii 0.85-1 of the ellipse), the top on a plane tilted up to `top_tilt_max_deg` in a random
//! direction (radii 0.8-1 of `top_fraction` of the ellipse; the highest top point at the drawn
//! height), and the rest between them (radii between the top's and the base's, heights
//! 0.3-0.9 of the lowest top point and of the top plane there), which bevel the sides. The
//! top points are coplanar, so the hull has a flat top face, as a slab of broken concrete has;
//! the hull's triangles on one plane are merged into one face. Every draw comes
//! from one ChaCha8 stream seeded with `seed`, in a fixed order, so the field is a function of
//! its values.

mod hull;
mod layout;

use nalgebra::{Rotation3, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

pub use hull::{HullError, RockFace};

/// Most rocks in one field (a bound on the work of a mistyped count; the terrain truth carries
/// 256 regions in all).
pub const MAX_ROCKS: usize = 128;

/// Centres drawn for one rock before the field is refused as too crowded.
pub const PLACEMENT_TRIES: usize = 2000;

/// Fewest and most points per rock: four make a tetrahedron with a one-point top; eight give
/// each ring at least two; forty keep the top ring within a region polygon's 16 vertices.
pub const POINTS_RANGE: [usize; 2] = [8, 40];

/// Steepest top plane, deg: past it the top is a side.
pub const MAX_TOP_TILT_DEG: f64 = 30.0;

/// A field of rocks (`[[rock_fields]]`); module docs for the layout and the shapes.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RockField {
    /// The area's corner with the smallest x and y, m.
    pub area_min_m: [f64; 2],
    /// Its corner with the largest x and y, m.
    pub area_max_m: [f64; 2],
    /// Height of the rocks' bases, m. Default 0 (on the ground).
    #[serde(default)]
    pub base_z_m: f64,
    /// How many rocks.
    pub count: usize,
    /// Smallest gap between two rocks' footprint circles (module docs), m. Default 0: pieces
    /// may touch, as in Figure 22.
    #[serde(default)]
    pub min_gap_m: f64,
    /// Rock heights, m, `[min, max]`. Default 0.13-0.18 (the paper's Camp Lejeune pieces).
    #[serde(default = "default_height_range")]
    pub height_range_m: [f64; 2],
    /// Length and width of a rock's footprint, m, `[min, max]`. Default 0.30-0.45 (the old
    /// course's blocks, 0.30-0.50 m).
    #[serde(default = "default_footprint_range")]
    pub footprint_range_m: [f64; 2],
    /// Points whose hull is a rock. Default 16 (6 on top, 4 at the base, 6 on the sides).
    #[serde(default = "default_points")]
    pub points: usize,
    /// Size of the flat top against the footprint, 0-1. Default 0.85: concrete pieces whose
    /// broken edges bevel the last few centimetres around a cast or fractured face. The
    /// terrain truth leaves the steep bevels out (`course_regions`), so a narrow bevel keeps
    /// what the planners see close to the rock; at 0.7 on the rock field the A* walks' shins
    /// met the bevels at the first rocks in all five seeds.
    #[serde(default = "default_top_fraction")]
    pub top_fraction: f64,
    /// Largest tilt of a rock's top, deg. Default 5 (the old blocks' roll and pitch reached 4).
    #[serde(default = "default_top_tilt")]
    pub top_tilt_max_deg: f64,
    /// Seed of the layout and the shapes. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Friction coefficient. Default 0.8.
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Whether the randomiser redraws it (a new seed). Default true.
    #[serde(default = "yes")]
    pub randomized: bool,
}

fn default_height_range() -> [f64; 2] {
    [0.13, 0.18]
}
fn default_footprint_range() -> [f64; 2] {
    [0.30, 0.45]
}
fn default_points() -> usize {
    16
}
fn default_top_fraction() -> f64 {
    0.85
}
fn default_top_tilt() -> f64 {
    5.0
}
fn default_friction() -> f64 {
    0.8
}
fn yes() -> bool {
    true
}

/// Why a rock field was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RockFieldError {
    /// A value out of its range; `key` is the field's own key (`height_range_m`, ...).
    #[error("`{key}`: {message}")]
    Invalid {
        /// The key.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
    /// A rock's points gave no usable hull (numerically degenerate).
    #[error("rock {index}: {source}")]
    Hull {
        /// The rock's index in the field.
        index: usize,
        /// Why.
        source: HullError,
    },
}

/// One rock: a convex polyhedron, world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Rock {
    /// Centre of its base, m.
    pub base_center_m: Vector3<f64>,
    /// Its drawn height (its highest point above the base), m.
    pub height_m: f64,
    /// Its drawn length and width (along its own x and y), m.
    pub footprint_m: [f64; 2],
    /// Heading of its own x about z, rad.
    pub yaw_rad: f64,
    /// Hull vertices, m.
    pub vertices_m: Vec<Vector3<f64>>,
    /// Hull triangles (indices into `vertices_m`, counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
    /// Hull faces: the triangles on one plane merged.
    pub faces: Vec<RockFace>,
}

fn invalid(key: &'static str, message: &str) -> RockFieldError {
    RockFieldError::Invalid { key, message: message.to_string() }
}

fn range_ok(r: [f64; 2]) -> bool {
    r.iter().all(|v| v.is_finite() && *v > 0.0) && r[0] <= r[1]
}

impl RockField {
    /// Checks every value (the key named).
    pub fn validate(&self) -> Result<(), RockFieldError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.area_min_m) || !finite(&self.area_max_m) {
            return Err(invalid("area_min_m", "the area's corners must be finite"));
        }
        if !self.base_z_m.is_finite() {
            return Err(invalid("base_z_m", "must be finite"));
        }
        if !range_ok(self.height_range_m) {
            return Err(invalid("height_range_m", "needs 0 < min <= max"));
        }
        if !range_ok(self.footprint_range_m) {
            return Err(invalid("footprint_range_m", "needs 0 < min <= max"));
        }
        let size = Vector2::from(self.area_max_m) - Vector2::from(self.area_min_m);
        if size.min() < self.footprint_range_m[1] {
            return Err(invalid("area_max_m", "the area must be at least the largest footprint (footprint_range_m's max) across in x and in y"));
        }
        if self.count > MAX_ROCKS {
            return Err(RockFieldError::Invalid { key: "count", message: format!("{} rocks, at most {MAX_ROCKS}", self.count) });
        }
        if !(self.min_gap_m.is_finite() && self.min_gap_m >= 0.0) {
            return Err(invalid("min_gap_m", "must be zero or positive"));
        }
        if !(POINTS_RANGE[0]..=POINTS_RANGE[1]).contains(&self.points) {
            return Err(RockFieldError::Invalid { key: "points", message: format!("must be {} to {}", POINTS_RANGE[0], POINTS_RANGE[1]) });
        }
        if !(self.top_fraction.is_finite() && self.top_fraction > 0.0 && self.top_fraction <= 1.0) {
            return Err(invalid("top_fraction", "must be in (0, 1]"));
        }
        if !(self.top_tilt_max_deg.is_finite() && (0.0..=MAX_TOP_TILT_DEG).contains(&self.top_tilt_max_deg)) {
            return Err(RockFieldError::Invalid { key: "top_tilt_max_deg", message: format!("must be 0 to {MAX_TOP_TILT_DEG}") });
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(invalid("friction", "must be zero or positive"));
        }
        Ok(())
    }

    /// The field's rocks (module docs); refused as [`Self::validate`] refuses, and when a rock
    /// finds no room (`count`).
    pub fn rocks(&self) -> Result<Vec<Rock>, RockFieldError> {
        self.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut out: Vec<Rock> = Vec::with_capacity(self.count);
        let mut placed: Vec<Vec<Vector2<f64>>> = Vec::with_capacity(self.count);
        for index in 0..self.count {
            let shape = self.shape(&mut rng);
            let outline = layout::footprint(&shape.points_m);
            let (lo, hi) = outline.iter().fold((Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
            // Centres that keep the whole footprint inside the area.
            let span = |k: usize| [self.area_min_m[k] - lo[k], self.area_max_m[k] - hi[k]];
            let fits = |c: &Vector2<f64>| {
                let moved: Vec<Vector2<f64>> = outline.iter().map(|p| p + c).collect();
                placed.iter().all(|other| layout::separation_m(&moved, other) >= self.min_gap_m)
            };
            let centre = (0..PLACEMENT_TRIES).map(|_| Vector2::new(draw(&mut rng, span(0)), draw(&mut rng, span(1)))).find(fits);
            let Some(centre) = centre else {
                return Err(RockFieldError::Invalid { key: "count", message: format!("rock {index} of {} finds no room in the area after {PLACEMENT_TRIES} tries: fewer rocks, smaller footprints or a larger area", self.count) });
            };
            placed.push(outline.iter().map(|p| p + centre).collect());
            let base_center_m = Vector3::new(centre.x, centre.y, self.base_z_m);
            let world: Vec<Vector3<f64>> = shape.points_m.iter().map(|p| base_center_m + p).collect();
            let h = hull::hull(&world).map_err(|source| RockFieldError::Hull { index, source })?;
            out.push(Rock { base_center_m, height_m: shape.height_m, footprint_m: shape.footprint_m, yaw_rad: shape.yaw_rad, vertices_m: h.vertices_m, triangles: h.triangles, faces: h.faces });
        }
        Ok(out)
    }

    /// One rock's size, heading and points about its base centre, turned by its yaw (module
    /// docs).
    fn shape(&self, rng: &mut ChaCha8Rng) -> Shape {
        let (a, b) = (draw(rng, self.footprint_range_m), draw(rng, self.footprint_range_m));
        let footprint_m = [a.max(b), a.min(b)];
        let height_m = draw(rng, self.height_range_m);
        let yaw_rad = rng.random_range(0.0..std::f64::consts::PI);
        let tilt = draw(rng, [0.0, self.top_tilt_max_deg]).to_radians().tan();
        let tilt_dir = rng.random_range(0.0..std::f64::consts::TAU);
        let local = rock_points(rng, self, footprint_m, height_m, Vector2::new(tilt_dir.cos(), tilt_dir.sin()) * tilt);
        let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw_rad);
        Shape { footprint_m, height_m, yaw_rad, points_m: local.iter().map(|p| rotation * p).collect() }
    }

    /// The field's x-y extent, `[min_x, min_y, max_x, max_y]`: its area.
    pub fn extent_xy(&self) -> [f64; 4] {
        [self.area_min_m[0], self.area_min_m[1], self.area_max_m[0], self.area_max_m[1]]
    }
}

/// A rock before it is placed: its points about its base centre.
struct Shape {
    footprint_m: [f64; 2],
    height_m: f64,
    yaw_rad: f64,
    points_m: Vec<Vector3<f64>>,
}

/// A uniform draw in `[r0, r1]` (`r0` when the range is empty).
fn draw(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.random_range(r[0]..=r[1])
    } else {
        r[0]
    }
}

/// `k` points around the ellipse of half axes `half`, evenly spaced in angle with a jitter of
/// a third of the spacing, each at a radius `radius` (drawn) of the ellipse.
fn ring(rng: &mut ChaCha8Rng, k: usize, half: Vector2<f64>, radius: [f64; 2]) -> Vec<Vector2<f64>> {
    let phase = rng.random_range(0.0..std::f64::consts::TAU);
    let step = std::f64::consts::TAU / k as f64;
    (0..k)
        .map(|i| {
            let angle = phase + step * (i as f64 + rng.random_range(-0.33..=0.33));
            let r = rng.random_range(radius[0]..=radius[1]);
            Vector2::new(half.x * angle.cos(), half.y * angle.sin()) * r
        })
        .collect()
}

/// A rock's points in its own frame (module docs): top ring, base ring, side points.
fn rock_points(rng: &mut ChaCha8Rng, field: &RockField, footprint_m: [f64; 2], height_m: f64, slope: Vector2<f64>) -> Vec<Vector3<f64>> {
    let n = field.points;
    let n_top = (2 * n / 5).max(3);
    let n_base = (3 * n / 10).max(3);
    let n_side = n - n_top - n_base;
    let half = Vector2::new(footprint_m[0], footprint_m[1]) * 0.5;
    let f = field.top_fraction;
    let top = ring(rng, n_top, half * f, [0.8, 1.0]);
    // The top plane through the highest top point at the rock's height.
    let rise = top.iter().map(|p| slope.dot(p)).fold(f64::NEG_INFINITY, f64::max);
    let plane_z = |p: &Vector2<f64>| height_m - rise + slope.dot(p);
    let lowest_top = top.iter().map(plane_z).fold(f64::INFINITY, f64::min);
    let mut out: Vec<Vector3<f64>> = top.iter().map(|p| Vector3::new(p.x, p.y, plane_z(p))).collect();
    out.extend(ring(rng, n_base, half, [0.85, 1.0]).iter().map(|p| Vector3::new(p.x, p.y, 0.0)));
    for p in &ring(rng, n_side, half, [f.min(0.95), 1.0]) {
        let cap = plane_z(p).min(lowest_top).max(0.0);
        out.push(Vector3::new(p.x, p.y, cap * rng.random_range(0.3..=0.9)));
    }
    out
}

#[cfg(test)]
mod tests;
