//! Planar regions on disk: a human-readable JSON form of one [`PlanarRegions`] sample, for
//! planning offline (`cairn plan --regions`) from a map saved off the channel (`cairn echo
//! perception/planar_regions --save`).
//!
//! Owns the format and its checks; it plans nothing. The format:
//!
//! ```json
//! {
//!   "frame": "world",
//!   "regions": [
//!     {
//!       "id": 0,
//!       "origin_world_m": [0.0, 0.0, 0.0],
//!       "orientation_world_xyzw": [0.0, 0.0, 0.0, 1.0],
//!       "hull_region_m": [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
//!       "convex_polygons_region_m": [[[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]]
//!     }
//!   ]
//! }
//! ```
//!
//! Each region's frame in the world (origin on the plane, z along its normal; the quaternion
//! stored x, y, z, w) and its hull and convex polygons as 2D points in that frame, m, exactly
//! the sample's fields. `frame` must be `world`, the only frame regions are published in.
//! Unknown keys are refused. The sample header is not stored; a loaded sample's is zeroed.
//!
//! Loading refuses, naming the file and the region: JSON that does not parse (with line and
//! column), more regions or vertices than a sample carries (with the limit), non-finite or
//! out-of-world numbers, a quaternion whose norm is off 1 by more than 1e-3 (one within is
//! normalised), and two regions with the same id (the controller finds regions by id).
//! Saving refuses a sample that fails its own `validate()`.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};
use shared_types::{PlanarRegion, PlanarRegions, Pose, SampleValidateError, Validate};
use shared_types::{MAX_CONVEX_POLYGONS, MAX_HULL_VERTICES, MAX_POLYGON_VERTICES, MAX_REGIONS, MAX_WORLD_COORD_M};

/// The only frame a regions file is in.
pub const FRAME: &str = "world";

/// Largest distance of a stored quaternion's norm from 1 that is accepted (and normalised):
/// the sample's own check.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// The file's top level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RegionsJson {
    frame: String,
    regions: Vec<RegionJson>,
}

/// One region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RegionJson {
    id: u32,
    origin_world_m: [f64; 3],
    orientation_world_xyzw: [f64; 4],
    hull_region_m: Vec<[f32; 2]>,
    convex_polygons_region_m: Vec<Vec<[f32; 2]>>,
}

/// Why a regions file could not be saved or loaded; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RegionsFileError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not JSON of this format (syntax, a wrong type, an unknown or missing key).
    #[error("{path}:{line}:{column}: {message}")]
    Json {
        /// The file.
        path: String,
        /// Line of the error, from 1.
        line: usize,
        /// Column of the error, from 1.
        column: usize,
        /// The parser's message (it names the key).
        message: String,
    },
    /// A frame other than `world`.
    #[error("{path}: frame is `{frame}`; regions files are in the `world` frame")]
    Frame {
        /// The file.
        path: String,
        /// The frame given.
        frame: String,
    },
    /// More of something than a sample carries.
    #[error("{path}: {what}{}: {count}, a sample carries at most {max}", region_label(*region))]
    TooMany {
        /// The file.
        path: String,
        /// Index of the region in the file, when the count is one region's.
        region: Option<usize>,
        /// What: regions, hull vertices, convex polygons, polygon vertices.
        what: &'static str,
        /// How many the file has.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A number that is not finite or lies outside the world.
    #[error("{path}: regions[{region}].{field} is {value}, not a finite number within {MAX_WORLD_COORD_M} m")]
    BadNumber {
        /// The file.
        path: String,
        /// Index of the region in the file.
        region: usize,
        /// The key.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// An orientation that is not a unit quaternion.
    #[error("{path}: regions[{region}].orientation_world_xyzw has norm {norm}, not a unit quaternion (within {QUATERNION_NORM_TOLERANCE})")]
    BadQuaternion {
        /// The file.
        path: String,
        /// Index of the region in the file.
        region: usize,
        /// Its norm.
        norm: f64,
    },
    /// Two regions with one id.
    #[error("{path}: regions[{region}] repeats id {id}")]
    DuplicateId {
        /// The file.
        path: String,
        /// Index of the second region with the id.
        region: usize,
        /// The id.
        id: u32,
    },
    /// A sample to save that fails its own checks.
    #[error("{path}: not saved: {source}")]
    InvalidSample {
        /// The file.
        path: String,
        /// The failed check.
        source: SampleValidateError,
    },
}

fn region_label(region: Option<usize>) -> String {
    region.map(|r| format!(" of regions[{r}]")).unwrap_or_default()
}

/// Writes `regions` to `path` in the module's JSON format.
pub fn save_json(regions: &PlanarRegions, path: &Path) -> Result<(), RegionsFileError> {
    let name = path.display().to_string();
    let text = to_json_string(regions, &name)?;
    std::fs::write(path, text).map_err(|source| RegionsFileError::Io { path: name, source })
}

/// Reads a regions file written by [`save_json`] (or by hand).
pub fn load_json(path: &Path) -> Result<Box<PlanarRegions>, RegionsFileError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| RegionsFileError::Io { path: name.clone(), source })?;
    from_json_str(&text, &name)
}

/// `regions` as the module's JSON text, one line per key of each region; `source` names the
/// file in errors.
pub fn to_json_string(regions: &PlanarRegions, source: &str) -> Result<String, RegionsFileError> {
    regions.validate().map_err(|e| RegionsFileError::InvalidSample { path: source.to_string(), source: e })?;
    let mut out = format!("{{\n  \"frame\": \"{FRAME}\",\n  \"regions\": [");
    let n = regions.len as usize;
    for (k, r) in regions.regions[..n].iter().enumerate() {
        let j = region_json(r);
        // Compact arrays, one key a line: a region reads at a glance and diffs line by line.
        let _ = write!(
            out,
            "{}\n    {{\n      \"id\": {},\n      \"origin_world_m\": {},\n      \"orientation_world_xyzw\": {},\n      \"hull_region_m\": {},\n      \"convex_polygons_region_m\": {}\n    }}",
            if k == 0 { "" } else { "," },
            j.id,
            compact(&j.origin_world_m),
            compact(&j.orientation_world_xyzw),
            compact(&j.hull_region_m),
            compact(&j.convex_polygons_region_m),
        );
    }
    out.push_str(if n == 0 { "]\n}\n" } else { "\n  ]\n}\n" });
    Ok(out)
}

/// A value's compact JSON (the region's arrays of finite numbers: cannot fail).
fn compact<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_default()
}

fn region_json(r: &PlanarRegion) -> RegionJson {
    let polygons = &r.polygons[..r.polygon_count as usize];
    RegionJson {
        id: r.id,
        origin_world_m: r.world_pose_region.position_m,
        orientation_world_xyzw: r.world_pose_region.orientation_xyzw,
        hull_region_m: r.hull_region_m[..r.hull_len as usize].to_vec(),
        convex_polygons_region_m: polygons.iter().map(|p| p.vertices_region_m[..p.len as usize].to_vec()).collect(),
    }
}

/// Parses the module's JSON text; `source` names the file in errors.
pub fn from_json_str(text: &str, source: &str) -> Result<Box<PlanarRegions>, RegionsFileError> {
    let file: RegionsJson = serde_json::from_str(text).map_err(|e| RegionsFileError::Json { path: source.to_string(), line: e.line(), column: e.column(), message: e.to_string() })?;
    if file.frame != FRAME {
        return Err(RegionsFileError::Frame { path: source.to_string(), frame: file.frame });
    }
    let too_many = |region, what, count, max| RegionsFileError::TooMany { path: source.to_string(), region, what, count, max };
    if file.regions.len() > MAX_REGIONS {
        return Err(too_many(None, "regions", file.regions.len(), MAX_REGIONS));
    }
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    for (k, r) in file.regions.iter().enumerate() {
        if file.regions[..k].iter().any(|o| o.id == r.id) {
            return Err(RegionsFileError::DuplicateId { path: source.to_string(), region: k, id: r.id });
        }
        let counts = [("hull vertices", r.hull_region_m.len(), MAX_HULL_VERTICES), ("convex polygons", r.convex_polygons_region_m.len(), MAX_CONVEX_POLYGONS)];
        let polygon_counts = r.convex_polygons_region_m.iter().map(|p| ("polygon vertices", p.len(), MAX_POLYGON_VERTICES));
        if let Some((what, count, max)) = counts.into_iter().chain(polygon_counts).find(|(_, count, max)| count > max) {
            return Err(too_many(Some(k), what, count, max));
        }
        out.regions[k] = region_of(r, k, source)?;
    }
    out.len = file.regions.len() as u32;
    // The format's checks above are the sample's; this catches any the two come to differ on.
    out.validate().map_err(|e| RegionsFileError::InvalidSample { path: source.to_string(), source: e })?;
    Ok(out)
}

/// The sample's region from the file's (counts already checked), numbers checked.
fn region_of(r: &RegionJson, k: usize, source: &str) -> Result<PlanarRegion, RegionsFileError> {
    let bad = |field, value: f64| RegionsFileError::BadNumber { path: source.to_string(), region: k, field, value };
    let in_world = |v: f64| v.is_finite() && v.abs() <= MAX_WORLD_COORD_M;
    if let Some(v) = r.origin_world_m.iter().find(|v| !in_world(**v)) {
        return Err(bad("origin_world_m", *v));
    }
    if let Some(v) = r.orientation_world_xyzw.iter().find(|v| !v.is_finite()) {
        return Err(bad("orientation_world_xyzw", *v));
    }
    let points = r.hull_region_m.iter().map(|p| ("hull_region_m", p)).chain(r.convex_polygons_region_m.iter().flatten().map(|p| ("convex_polygons_region_m", p)));
    for (field, p) in points {
        if let Some(v) = p.iter().find(|v| !in_world(f64::from(**v))) {
            return Err(bad(field, f64::from(*v)));
        }
    }
    let q = r.orientation_world_xyzw;
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    // The components are finite (checked above), so the norm is too.
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(RegionsFileError::BadQuaternion { path: source.to_string(), region: k, norm });
    }
    let mut out: PlanarRegion = bytemuck::Zeroable::zeroed();
    out.id = r.id;
    // Normalised only when off: a saved unit quaternion loads bit for bit.
    let orientation_xyzw = if (norm - 1.0).abs() > 1e-12 { q.map(|v| v / norm) } else { q };
    out.world_pose_region = Pose { position_m: r.origin_world_m, orientation_xyzw };
    out.hull_len = r.hull_region_m.len() as u32;
    out.hull_region_m[..r.hull_region_m.len()].copy_from_slice(&r.hull_region_m);
    out.polygon_count = r.convex_polygons_region_m.len() as u32;
    for (slot, p) in out.polygons.iter_mut().zip(&r.convex_polygons_region_m) {
        slot.len = p.len() as u32;
        slot.vertices_region_m[..p.len()].copy_from_slice(p);
    }
    Ok(out)
}

#[cfg(test)]
#[path = "regions_file_tests.rs"]
mod tests;
