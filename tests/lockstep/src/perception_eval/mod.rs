//! Perceived planar regions measured against terrain truth: the measuring side of issue 15's
//! first acceptance item (every top face over 10 x 10 cm found with normal error under 2 deg,
//! height error under 1 cm, 90 % of its area covered; no region spanning a gap between
//! blocks; no region made of flying points).
//!
//! Owns the comparison only; it runs no perception. [`evaluate_regions`] takes the perceived
//! regions, the truth (`cairn_sim::course_planar_regions`, one region per top face, ramp face
//! and the ground) and the caller's idea of what the scanner could see ([`visible_from`] ray
//! casts it from sensor positions over the same terrain the simulator scans), and gives an
//! [`EvalReport`]:
//!
//! - **per truth face** (those whose smaller side is at least [`EvalConfig::min_face_side_m`];
//!   the ground, [`EvalConfig::ground_id`], reported as such): the face sampled on a grid
//!   ([`EvalConfig::grid_m`], the ground on [`EvalConfig::ground_grid_m`]) inset
//!   [`EvalConfig::inset_m`] from its edges, leaving out samples under another truth face (the
//!   ground under the boxes, a block's end inside a pallet) or within the inset of one. The matched perceived region is the
//!   one whose surface lies within [`EvalConfig::match_distance_m`] (vertically) over most
//!   samples. Its normal error; its height error at the face's centroid (the mean of the
//!   vertical plane-to-plane difference over the samples, so tilt and offset are told apart)
//!   and the largest over the samples; coverage: the fraction of samples on the matched
//!   region's polygons within the match distance, and on any region within
//!   [`EvalConfig::any_region_distance_m`]; both again over the samples `observed` says were
//!   visible;
//! - **per perceived region**: its polygons sampled on the same grid; a sample lies on a truth
//!   face when one lies within the match distance vertically of it (faces grown by half of
//!   [`EvalConfig::unresolved_gap_m`], so narrower gaps close), else "over a gap". The
//!   faces it touches (at least [`EvalConfig::touch_area_m2`] of it on each); its area over
//!   gaps, and over gaps *between* two touched faces (walking the region's grid both ways
//!   along x, y and the diagonals from the gap sample meets two different faces within
//!   [`EvalConfig::gap_search_m`]); it spans a gap when that area passes
//!   [`EvalConfig::max_gap_area_m2`]. It is spurious when more than
//!   [`EvalConfig::spurious_fraction`] of it lies on no face (a curtain of flying points).
//!
//! [`EvalReport::failures`] lists what violates [`Criteria`]; `Display` prints the tables.
//! A vertical side of a box perceived as a region counts as spurious: the truth has only the
//! walkable faces.

mod faces;
mod geometry;
mod regions;
mod report;

pub use report::{Criteria, CriteriaError, EvalReport, FaceMatch, FaceRow, RegionRow};

use cairn_sim::scan::{ScanError, TerrainScene};
use cairn_sim::Course;
use serde::Deserialize;
use shared_types::{PlanarRegions, SampleValidateError, Validate};

use geometry::RegionGeom;

/// How close a ray from a sensor must come to a point for [`visible_from`] to count it seen,
/// m (the brief's 1 cm: half the sample inset, well under a block's height).
pub const VISIBILITY_TOLERANCE_M: f64 = 0.01;

/// How the comparison samples and classifies (`[perception_eval]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Faces whose smaller side is below this are not judged, m. Default 0.10 (issue 15:
    /// "every top face larger than 10 x 10 cm").
    pub min_face_side_m: f64,
    /// Sample grid on faces and regions, m. Default 0.01: a tenth of the smallest face judged.
    pub grid_m: f64,
    /// Sample grid on the ground face, m. Default 0.05: the ground spans the course plus 3 m
    /// each side (about 80 m^2) and coarser samples tell its coverage as well.
    pub ground_grid_m: f64,
    /// Face samples are taken this far inside the face's edges, m. Default 0.02: twice the
    /// LIDAR's range noise, so edge noise does not count against a region.
    pub inset_m: f64,
    /// A surface within this vertical distance of a sample lies on it, m (matching, gap and
    /// spurious samples). Default 0.03: three times the LIDAR's 1 cm range noise, under the
    /// smallest height step between the courses' faces (8 cm).
    pub match_distance_m: f64,
    /// A face sample with another truth face more than this above it (at it, or within the
    /// inset of it) is inside a solid or at its foot and is left out, m. Default 0.005: over
    /// the f32 rounding of region vertices, under any step between faces; the gym course's
    /// tilted blocks run 10 cm into the first pallet, 1 to 6 cm under its top.
    pub buried_above_m: f64,
    /// "Covered by any region" counts regions within this vertical distance, m. Default 0.02.
    pub any_region_distance_m: f64,
    /// Gaps between faces narrower than this are not gaps, m: truth faces are grown by half
    /// of it when a region's samples are told on a face or over a gap. Default 0.02: twice
    /// the LIDAR's range noise; the gym course's rows of cinder blocks stand 1 cm apart, which
    /// no scan with 1 cm noise resolves (and a 2.5 cm foot cannot fall into). It also keeps a
    /// region's 1 cm of edge noise beyond a face from counting as over a gap.
    pub unresolved_gap_m: f64,
    /// A region touches a face with at least this much of its area on it, m^2. Default 0.001
    /// (10 samples of 1 cm).
    pub touch_area_m2: f64,
    /// How far from a gap sample to look for the faces on either side, m. Default 0.5: more
    /// than the widest gap between blocks on the courses (about 0.23 m).
    pub gap_search_m: f64,
    /// A region spans a gap with more than this area over gaps between faces it touches,
    /// m^2. Default 0.002 (the brief's figure: 20 samples, a 1 cm gap along 20 cm).
    pub max_gap_area_m2: f64,
    /// A region with more than this fraction of its area on no face is spurious. Default 0.5.
    pub spurious_fraction: f64,
    /// Id of the truth region that is the ground, reported as such. Default 0 (the id
    /// `course_planar_regions` gives the ground).
    pub ground_id: Option<u32>,
    /// At most this many samples per face or region: a larger one is sampled more coarsely.
    /// Default 2 000 000 (a 14 x 14 m region at 1 cm).
    pub max_samples: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            min_face_side_m: 0.10,
            grid_m: 0.01,
            ground_grid_m: 0.05,
            inset_m: 0.02,
            match_distance_m: 0.03,
            buried_above_m: 0.005,
            any_region_distance_m: 0.02,
            unresolved_gap_m: 0.02,
            touch_area_m2: 0.001,
            gap_search_m: 0.5,
            max_gap_area_m2: 0.002,
            spurious_fraction: 0.5,
            ground_id: Some(0),
            max_samples: 2_000_000,
        }
    }
}

/// Why an [`EvalConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum EvalConfigError {
    /// A value that must be finite and positive is not.
    #[error("perception_eval.{0} must be a finite positive number")]
    NotPositive(&'static str),
    /// A value that must be finite, zero or positive is not.
    #[error("perception_eval.{0} must be a finite number, zero or positive")]
    Negative(&'static str),
    /// `spurious_fraction` outside [0, 1].
    #[error("perception_eval.spurious_fraction must lie in [0, 1]")]
    SpuriousFraction,
    /// `max_samples` is zero.
    #[error("perception_eval.max_samples must be at least 1")]
    MaxSamples,
}

impl EvalConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), EvalConfigError> {
        let positive = [("grid_m", self.grid_m), ("ground_grid_m", self.ground_grid_m), ("match_distance_m", self.match_distance_m), ("any_region_distance_m", self.any_region_distance_m)];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(EvalConfigError::NotPositive(key));
            }
        }
        let non_negative = [("min_face_side_m", self.min_face_side_m), ("inset_m", self.inset_m), ("buried_above_m", self.buried_above_m), ("unresolved_gap_m", self.unresolved_gap_m), ("touch_area_m2", self.touch_area_m2), ("gap_search_m", self.gap_search_m), ("max_gap_area_m2", self.max_gap_area_m2)];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EvalConfigError::Negative(key));
            }
        }
        if !(0.0..=1.0).contains(&self.spurious_fraction) {
            return Err(EvalConfigError::SpuriousFraction);
        }
        if self.max_samples == 0 {
            return Err(EvalConfigError::MaxSamples);
        }
        Ok(())
    }
}

/// Why an evaluation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] EvalConfigError),
    /// The perceived regions fail the sample's checks (non-finite, not unit quaternions).
    #[error("perceived regions: {0}")]
    Perceived(SampleValidateError),
    /// The truth regions fail the sample's checks.
    #[error("truth regions: {0}")]
    Truth(SampleValidateError),
}

/// Compares `perceived` with `truth` (module docs). `observed(p)` says whether the scanner
/// could have seen the world point `p` of a face (`|_| true` to judge every face whole).
pub fn evaluate_regions(perceived: &PlanarRegions, truth: &PlanarRegions, observed: &dyn Fn([f64; 3]) -> bool, config: &EvalConfig) -> Result<EvalReport, EvalError> {
    config.validate()?;
    perceived.validate().map_err(EvalError::Perceived)?;
    truth.validate().map_err(EvalError::Truth)?;
    let (perceived, truth) = (RegionGeom::all(perceived), RegionGeom::all(truth));
    let (faces, small_faces) = faces::evaluate_faces(&perceived, &truth, observed, config);
    let regions = perceived.iter().enumerate().map(|(index, r)| regions::evaluate_region(index, r, &truth, config)).collect();
    Ok(EvalReport { faces, regions, small_faces })
}

/// What a set of sensors at `sensors` (world positions) could see of `course`: a point is
/// observed when it lies within `range_m` of a sensor and a straight ray from that sensor
/// reaches within [`VISIBILITY_TOLERANCE_M`] of it (the terrain the simulator scans, built
/// once). It knows nothing of the scanner's field of view or beam spacing.
pub fn visible_from(course: &Course, sensors: &[[f64; 3]], range_m: f64) -> Result<impl Fn([f64; 3]) -> bool, ScanError> {
    if !(range_m.is_finite() && range_m > 0.0) {
        return Err(ScanError::BadArgument { what: "range_m", value: range_m });
    }
    let scene = TerrainScene::new(course)?;
    let sensors = sensors.to_vec();
    Ok(move |p: [f64; 3]| {
        sensors.iter().any(|s| {
            let d = ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2) + (p[2] - s[2]).powi(2)).sqrt();
            d <= range_m && scene.reaches(*s, p, VISIBILITY_TOLERANCE_M)
        })
    })
}

#[cfg(test)]
mod tests;

/// A return this close (horizontally) to a point counts as hitting it for [`returns_near`], m.
pub const HIT_RADIUS_M: f64 = 0.05;
/// And this close vertically, m.
pub const HIT_HEIGHT_M: f64 = 0.03;

/// Whether a LIDAR return lies near a point (within [`HIT_RADIUS_M`] horizontally and
/// [`HIT_HEIGHT_M`] vertically): what a scanner saw, as `observed` for [`evaluate_regions`].
/// The points are binned on a grid of the hit radius.
pub fn returns_near(points_world: &[[f64; 3]]) -> impl Fn([f64; 3]) -> bool {
    use std::collections::HashMap;
    let key = |x: f64, y: f64| ((x / HIT_RADIUS_M).floor() as i64, (y / HIT_RADIUS_M).floor() as i64);
    let mut bins: HashMap<(i64, i64), Vec<[f64; 3]>> = HashMap::new();
    for p in points_world {
        bins.entry(key(p[0], p[1])).or_default().push(*p);
    }
    move |q: [f64; 3]| {
        let (i, j) = key(q[0], q[1]);
        (i - 1..=i + 1).any(|a| {
            (j - 1..=j + 1).any(|b| bins.get(&(a, b)).is_some_and(|v| v.iter().any(|p| (p[0] - q[0]).hypot(p[1] - q[1]) <= HIT_RADIUS_M && (p[2] - q[2]).abs() <= HIT_HEIGHT_M)))
        })
    }
}

/// A static sweep's points in the world frame (none for an unusable pose).
pub fn world_points(s: &cairn_sim::scan::Sweep) -> Vec<[f64; 3]> {
    use nalgebra::Point3;
    let Ok(pose) = cairn_perception::pipeline::isometry_of(&s.world_pose_sensor) else { return Vec::new() };
    s.points_sensor.iter().map(|p| (pose * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))).coords.into()).collect()
}
