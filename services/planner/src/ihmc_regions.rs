//! A loader for IHMC's planar-region scenes (ihmc-open-robotics-software's
//! `PlanarRegionFileTools` format, as in /work/shared/data/terrain/ihmc and the copy in
//! `tests/data/`): recorded terrain to test the planners on.
//!
//! Format: `<..>_PlanarRegion/header.txt`, one line per region, `regionId: ID, index: K,
//! origin: ox, oy, oz, normal: nx, ny, nz, concave hull size: H, number of convex polygons: P,
//! [s1, ..., sP]`; file `regionID_K` holds H + s1 + ... + sP lines `x, y` in the region frame:
//! the hull, then each convex polygon. The region frame's rotation is the smallest taking +z to
//! the normal. Optional `VizGraphsInputs.txt` beside the folder: `<Start,x,y,z,Start>` and
//! `<Goal,x,y,z,Goal>`.
//!
//! What does not fit a [`PlanarRegions`] sample is dropped and counted: regions beyond
//! [`MAX_REGIONS`], convex polygons beyond [`MAX_CONVEX_POLYGONS`] or with more than
//! [`MAX_POLYGON_VERTICES`] vertices, and a hull longer than [`MAX_HULL_VERTICES`] (the hull
//! is then left empty: the convex polygons carry the region). Degenerate regions are kept as
//! recorded; [`crate::regions::RegionMap`] skips them.

use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use shared_types::{PlanarRegion, PlanarRegions, Pose, MAX_CONVEX_POLYGONS, MAX_HULL_VERTICES, MAX_POLYGON_VERTICES, MAX_REGIONS};

/// A loaded scene.
#[derive(Debug, Clone)]
pub struct IhmcScene {
    /// The regions (region ids are IHMC's `ID * 100 + K`, unique where `K < 100`).
    pub regions: Box<PlanarRegions>,
    /// Regions, polygons or hulls dropped (module docs).
    pub dropped: usize,
    /// The scene's start, world, m, when given.
    pub start_world_m: Option<Vector3<f64>>,
    /// The scene's goal, world, m, when given.
    pub goal_world_m: Option<Vector3<f64>>,
}

/// Why a scene could not be loaded: the file, the line (1-based, 0 for the whole file) and
/// what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}:{line}: {reason}", file.display())]
pub struct IhmcLoadError {
    /// The file.
    pub file: PathBuf,
    /// The line, 1-based; 0 when the file as a whole is at fault.
    pub line: usize,
    /// What was wrong.
    pub reason: String,
}

fn err(file: &Path, line: usize, reason: impl Into<String>) -> IhmcLoadError {
    IhmcLoadError { file: file.to_path_buf(), line, reason: reason.into() }
}

/// One header line.
struct HeaderLine {
    id: u32,
    index: u32,
    origin: Vector3<f64>,
    normal: Vector3<f64>,
    hull: usize,
    polygons: Vec<usize>,
}

/// Loads the scene in `path`: the scene folder (holding `*_PlanarRegion/`) or the
/// `*_PlanarRegion` folder itself.
pub fn load_ihmc_dir(path: &Path) -> Result<IhmcScene, IhmcLoadError> {
    let regions_dir = find_regions_dir(path)?;
    let header_path = regions_dir.join("header.txt");
    let header = std::fs::read_to_string(&header_path).map_err(|e| err(&header_path, 0, e.to_string()))?;
    let mut all: Box<PlanarRegions> = bytemuck::allocation::zeroed_box();
    let mut dropped = 0;
    let mut n = 0;
    for (i, text) in header.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let h = parse_header_line(text).map_err(|reason| err(&header_path, i + 1, reason))?;
        if n == MAX_REGIONS {
            dropped += 1;
            continue;
        }
        let file = regions_dir.join(format!("region{}_{}", h.id, h.index));
        dropped += read_region(&file, &h, &mut all.regions[n])?;
        n += 1;
    }
    all.len = n as u32;
    let (start_world_m, goal_world_m) = read_inputs(regions_dir.parent().unwrap_or(path))?;
    Ok(IhmcScene { regions: all, dropped, start_world_m, goal_world_m })
}

fn find_regions_dir(path: &Path) -> Result<PathBuf, IhmcLoadError> {
    if path.join("header.txt").is_file() {
        return Ok(path.to_path_buf());
    }
    let entries = std::fs::read_dir(path).map_err(|e| err(path, 0, e.to_string()))?;
    entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.is_dir() && p.join("header.txt").is_file())
        .ok_or_else(|| err(path, 0, "no header.txt here nor in a subfolder"))
}

fn numbers(text: &str) -> Result<Vec<f64>, String> {
    text.split(',').map(|t| t.trim()).filter(|t| !t.is_empty()).map(|t| t.parse::<f64>().map_err(|_| format!("`{t}` is not a number"))).collect()
}

/// The text of `line` between `key:` and the next key (or the end).
fn field<'a>(line: &'a str, key: &str, next: Option<&str>) -> Result<&'a str, String> {
    let at = line.find(key).ok_or_else(|| format!("no `{key}`"))? + key.len();
    let rest = &line[at..];
    let end = next.and_then(|n| rest.find(n)).unwrap_or(rest.len());
    Ok(rest[..end].trim().trim_end_matches(','))
}

fn parse_header_line(line: &str) -> Result<HeaderLine, String> {
    let int = |key: &str, next: Option<&str>| field(line, key, next)?.parse::<u64>().map_err(|_| format!("`{key}` is not a count"));
    let id = int("regionId:", Some(","))? as u32;
    let index = int("index:", Some(","))? as u32;
    let vec3 = |key: &str, next: &str| -> Result<Vector3<f64>, String> {
        let v = numbers(field(line, key, Some(next))?)?;
        (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| Vector3::new(v[0], v[1], v[2])).ok_or_else(|| format!("`{key}` needs three finite numbers"))
    };
    let origin = vec3("origin:", "normal:")?;
    let normal = vec3("normal:", "concave hull size:")?;
    let hull = int("concave hull size:", Some(","))? as usize;
    let count = int("number of convex polygons:", Some(","))? as usize;
    let list = line.rfind('[').zip(line.rfind(']')).filter(|(a, b)| a < b).map(|(a, b)| &line[a + 1..b]).ok_or("no polygon size list `[..]`")?;
    let polygons: Vec<usize> = numbers(list)?.into_iter().map(|v| v as usize).collect();
    if polygons.len() != count {
        return Err(format!("{count} convex polygons announced, {} sizes listed", polygons.len()));
    }
    if normal.norm() < 1e-9 {
        return Err("zero normal".into());
    }
    Ok(HeaderLine { id, index, origin, normal: normal.normalize(), hull, polygons })
}

/// Fills `region` from `file`; the number of polygons and hulls dropped.
fn read_region(file: &Path, h: &HeaderLine, region: &mut PlanarRegion) -> Result<usize, IhmcLoadError> {
    let text = std::fs::read_to_string(file).map_err(|e| err(file, 0, e.to_string()))?;
    let mut points = Vec::new();
    for (i, l) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v = numbers(l).map_err(|r| err(file, i + 1, r))?;
        if v.len() != 2 {
            return Err(err(file, i + 1, "expected `x, y`"));
        }
        points.push([v[0] as f32, v[1] as f32]);
    }
    let needed = h.hull + h.polygons.iter().sum::<usize>();
    if points.len() < needed {
        return Err(err(file, points.len(), format!("{needed} points announced, {} found", points.len())));
    }
    let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &h.normal).unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let q = rotation.quaternion().coords;
    region.id = h.id.saturating_mul(100).saturating_add(h.index);
    region.world_pose_region = Pose { position_m: h.origin.into(), orientation_xyzw: [q.x, q.y, q.z, q.w] };
    let mut dropped = 0;
    if h.hull <= MAX_HULL_VERTICES {
        region.hull_region_m[..h.hull].copy_from_slice(&points[..h.hull]);
        region.hull_len = h.hull as u32;
    } else {
        dropped += 1;
    }
    let mut at = h.hull;
    let mut kept = 0;
    for &size in &h.polygons {
        if kept < MAX_CONVEX_POLYGONS && size <= MAX_POLYGON_VERTICES {
            let p = &mut region.polygons[kept];
            p.len = size as u32;
            p.vertices_region_m[..size].copy_from_slice(&points[at..at + size]);
            kept += 1;
        } else {
            dropped += 1;
        }
        at += size;
    }
    region.polygon_count = kept as u32;
    Ok(dropped)
}

type Point = Vector3<f64>;

/// Start and goal from `VizGraphsInputs.txt` in `dir`, when present.
fn read_inputs(dir: &Path) -> Result<(Option<Point>, Option<Point>), IhmcLoadError> {
    let file = dir.join("VizGraphsInputs.txt");
    let Ok(text) = std::fs::read_to_string(&file) else {
        return Ok((None, None));
    };
    let (mut start, mut goal) = (None, None);
    for (i, l) in text.lines().enumerate() {
        let l = l.trim().trim_start_matches('<').trim_end_matches('>');
        let parts: Vec<&str> = l.split(',').collect();
        if parts.len() != 5 {
            continue;
        }
        let v = numbers(&parts[1..4].join(",")).map_err(|r| err(&file, i + 1, r))?;
        let p = Some(Vector3::new(v[0], v[1], v[2]));
        match parts[0].trim() {
            "Start" => start = p,
            "Goal" => goal = p,
            _ => {}
        }
    }
    Ok((start, goal))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::regions::RegionMap;
    use nalgebra::Vector2;

    fn stairs_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ihmc/20171215_220208_SimpleStairs")
    }

    #[test]
    fn the_simple_stairs_load_with_their_start_and_goal() {
        let scene = load_ihmc_dir(&stairs_dir()).expect("loads");
        assert_eq!((scene.regions.len, scene.dropped), (31, 0));
        assert!((scene.goal_world_m.expect("goal") - Vector3::new(1.984, 0.039, 0.5)).norm() < 1e-9);
        let map = RegionMap::new(&scene.regions);
        // Ground and five treads face up; risers, sides and undersides are skipped.
        assert_eq!(map.planes().len(), 6);
        for (x, z) in [(0.0, 0.001), (0.4, 0.1), (0.8, 0.2), (1.2, 0.3), (1.6, 0.4), (2.0, 0.5)] {
            let h = map.height_at(Vector2::new(x, 0.1)).expect("a tread");
            assert!((h - z).abs() < 1e-6, "x {x}: {h}");
        }
        assert_eq!(map.project(Vector2::new(2.0, 0.0)).map(|p| p.region_id), Some(2501));
    }

    #[test]
    fn a_bad_line_is_named_with_its_file_and_line() {
        let dir = std::env::temp_dir().join(format!("cairn-ihmc-{}", std::process::id()));
        let regions = dir.join("x_PlanarRegion");
        std::fs::create_dir_all(&regions).expect("temp dir");
        std::fs::write(regions.join("header.txt"), "regionId: 1, index: 1, origin: 0, 0, 0, normal: 0, 0, 1, concave hull size: 3, number of convex polygons: 0, []\nregionId: 2, index: 1, origin: 0, zero, 0, normal: 0, 0, 1, concave hull size: 3, number of convex polygons: 0, []\n").expect("write");
        std::fs::write(regions.join("region1_1"), "0, 0\n1, 0\n0, 1\n").expect("write");
        let e = load_ihmc_dir(&dir).expect_err("line 2 is bad");
        assert_eq!((e.file.file_name().and_then(|f| f.to_str()), e.line), (Some("header.txt"), 2), "{e}");
        std::fs::write(regions.join("header.txt"), "regionId: 1, index: 1, origin: 0, 0, 0, normal: 0, 0, 1, concave hull size: 4, number of convex polygons: 0, []\n").expect("write");
        let e = load_ihmc_dir(&dir).expect_err("too few points");
        assert_eq!(e.file.file_name().and_then(|f| f.to_str()), Some("region1_1"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
