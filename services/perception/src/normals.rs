//! The second stage: a normal per occupied cell, from the cells around it (IHMC REA: search
//! radius 0.08 m, least squares with consensus, 0.02 m from the plane).
//!
//! Cells weigh their hits (a mean of n returns has 1/n of one's noise variance). A plane is
//! fitted by least squares (the covariance's smallest eigenvector) to the
//! neighbours within a third of the radius, then refitted twice to the neighbours within the radius
//! that lie within `max_distance_m` of the last plane: near an edge the first fit is the
//! cell's own face, and the consensus keeps the other face out. A cell's normal is usable when
//! enough neighbours agree and the cell itself lies on the plane; isolated returns (flying
//! points, dust) have too few neighbours and never get one. Only cells that moved, and their
//! neighbours still without a normal, are refitted. A plane the line of sight to the sensor meets at under 4 deg is
//! refused: one scan line's points, spread along its beams by range noise, span the scan
//! plane, which passes through the sensor. Inside a face, where every neighbour lies within the band of the
//! plane of them all, that plane is the normal. A last fit within three times the inliers' median distance keeps out
//! the strip of a perpendicular face that the consensus band still admits.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

use crate::cell_map::CellMap;
use crate::config_check::{check_range, PerceptionConfigError};

/// The normal stage's settings (`[normals]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NormalConfig {
    /// Neighbours within this of a cell fit its plane, m. Default 0.08 (IHMC REA).
    pub radius_m: f64,
    /// Neighbours within this of the plane agree with it, m. Default 0.02 (IHMC REA).
    pub max_distance_m: f64,
    /// Fewest agreeing neighbours (the cell included) for a usable normal. Default 8: a
    /// fifth of the about 50 cells of a full 8 cm disc of 2 cm cells.
    pub min_neighbours: usize,
    /// Smallest share of the neighbours that must agree. Default 0.5: a cell on an edge
    /// has its own face on one side only.
    pub min_inlier_fraction: f64,
}

impl Default for NormalConfig {
    fn default() -> Self {
        Self { radius_m: 0.08, max_distance_m: 0.02, min_neighbours: 8, min_inlier_fraction: 0.5 }
    }
}

impl NormalConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("normals.radius_m", self.radius_m, 0.01, 1.0)?;
        check_range("normals.max_distance_m", self.max_distance_m, 0.001, 0.5)?;
        check_range("normals.min_neighbours", self.min_neighbours as f64, 3.0, 10_000.0)?;
        check_range("normals.min_inlier_fraction", self.min_inlier_fraction, 0.0, 1.0)
    }
}

/// A plane through `centroid` with unit `normal`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point of the plane, m.
    pub centroid: Vector3<f64>,
    /// Unit normal (sign arbitrary).
    pub normal: Vector3<f64>,
    /// Standard deviation of the fitted points along the plane's narrower in-plane axis, m:
    /// how wide the point set is (a single scan line is a few millimetres wide).
    pub width_std_m: f64,
}

impl Plane {
    /// Signed distance of `p` from the plane, m.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        (p - self.centroid).dot(&self.normal)
    }
}

/// Running weighted sums of points, enough for a least-squares plane.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    n: usize,
    weight: f64,
    sum: Vector3<f64>,
    outer: Matrix3<f64>,
}

impl Moments {
    fn add(&mut self, p: &Vector3<f64>, w: f64) {
        self.n += 1;
        self.weight += w;
        self.sum += p * w;
        self.outer += p * p.transpose() * w;
    }

    fn plane(&self) -> Option<Plane> {
        if self.n < 3 || self.weight <= 0.0 {
            return None;
        }
        let centroid = self.sum / self.weight;
        let cov = self.outer / self.weight - centroid * centroid.transpose();
        smallest_eigenvector(&cov).map(|(normal, middle)| Plane { centroid, normal, width_std_m: middle.max(0.0).sqrt() })
    }
}

/// Least-squares plane of `points`; `None` for fewer than 3 or a degenerate (collinear or
/// coincident) set.
pub fn fit_plane(points: impl Iterator<Item = Vector3<f64>>) -> Option<Plane> {
    fit_plane_weighted(points.map(|p| (p, 1.0)))
}

/// Weighted least-squares plane of `(point, weight)` pairs (a cell's mean weighs its hits: its
/// noise variance falls as one over them).
pub fn fit_plane_weighted(points: impl Iterator<Item = (Vector3<f64>, f64)>) -> Option<Plane> {
    let mut m = Moments::default();
    for (p, w) in points {
        m.add(&p, w);
    }
    m.plane()
}

/// `medians` times the median of `dist` (reordered), at least `min`: an inlier band from the
/// points' own spread (the median, not the rms: outliers inside a wider band would widen an
/// rms band to admit them). `None` for no distances.
pub fn median_band(dist: &mut [f64], medians: f64, min: f64) -> Option<f64> {
    if dist.is_empty() {
        return None;
    }
    let mid = dist.len() / 2;
    Some((medians * *dist.select_nth_unstable_by(mid, f64::total_cmp).1).max(min))
}

/// The unit eigenvector of the smallest eigenvalue of the symmetric `a`: the eigenvalues in
/// closed form (the trigonometric solution of the characteristic cubic), the vector as the
/// largest cross product of two rows of `a - lambda I`; with the middle eigenvalue. `None` for
/// points on a line or at a
/// point, and for a line with noise across it (the middle spread under `PLANARITY` times the
/// smallest).
fn smallest_eigenvector(a: &Matrix3<f64>) -> Option<(Vector3<f64>, f64)> {
    let p1 = a[(0, 1)].powi(2) + a[(0, 2)].powi(2) + a[(1, 2)].powi(2);
    let q = a.trace() / 3.0;
    let p2 = (a[(0, 0)] - q).powi(2) + (a[(1, 1)] - q).powi(2) + (a[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 1e-300 {
        return None;
    }
    let b = (a - Matrix3::identity() * q) / p;
    let phi = (b.determinant() / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let middle = 3.0 * q - largest - smallest;
    // The closed form loses about half the digits near a double root: a relative 1e-6 is
    // zero. And the plane must stand out: a middle spread no larger than a few times the
    // smallest is a line with noise across it (one scan line alone), whose normal could point
    // anywhere around it.
    if !(middle > 1e-6 * largest.abs() && middle > PLANARITY * smallest.max(0.0)) {
        return None;
    }
    let m = a - Matrix3::identity() * smallest;
    let (r0, r1, r2) = (m.row(0).transpose(), m.row(1).transpose(), m.row(2).transpose());
    let candidates = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = candidates.iter().max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let n = best.norm();
    (n > 0.0).then(|| (best / n, middle))
}

/// Counts of one normal update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NormalCounts {
    /// Cells refitted.
    pub fitted: usize,
    /// Of those, with a usable normal.
    pub usable: usize,
}

/// Fits the cells in `changed` and those within the radius of them that have no usable normal
/// yet, orienting normals to face `sensor_world_m`. Returns the fitted cells (sorted) in
/// `refitted`. A cell with a normal is refitted only when it moved itself: a neighbour coming
/// or going changes a consensus fit of dozens of cells by little, and refitting every cell
/// next to a new one would refit the whole far field every sweep (range noise there keeps
/// finding new cells).
pub fn update_normals(map: &mut CellMap, changed: &[u32], sensor_world_m: &Vector3<f64>, config: &NormalConfig, refitted: &mut Vec<u32>) -> NormalCounts {
    let r = config.radius_m as f32;
    let mut around = Vec::new();
    let (mut buf, mut dist) = (Vec::new(), Vec::new());
    refitted.clear();
    if changed.len() * 2 >= map.len() {
        // Most cells changed (the first sweeps): refit them all, without the gathering.
        refitted.extend(map.live_cells());
    } else {
        for &i in changed {
            let p = map.cell(i).mean_world_m;
            map.neighbours(&p, r, &mut around);
            refitted.push(i);
            refitted.extend(around.iter().copied().filter(|&j| !map.cell(j).normal_ok));
        }
        refitted.sort_unstable();
        refitted.dedup();
    }
    let mut counts = NormalCounts { fitted: refitted.len(), usable: 0 };
    for &i in refitted.iter() {
        let p = map.cell(i).mean_world_m;
        map.neighbours(&p, r, &mut around);
        let fit = fit_cell(map, &p.cast(), &around, config, &mut buf, &mut dist);
        let c = map.cell_mut(i);
        c.fitted_at_m = c.mean_world_m;
        c.normal_ok = false;
        let to_sensor = (sensor_world_m - p.cast::<f64>()).normalize();
        // A plane through the sensor is what one scan line's range noise spans (its points lie
        // in the scan plane), not a surface: a real one seen that edge-on returns nothing.
        if let Some(mut n) = fit.filter(|n| n.dot(&to_sensor).abs() >= MIN_INCIDENCE_DEG.to_radians().sin()) {
            if n.dot(&to_sensor) < 0.0 {
                n = -n;
            }
            c.normal_world = n.cast();
            c.normal_ok = true;
            counts.usable += 1;
        }
    }
    counts
}

/// The first plane is fitted within this fraction of the radius: near enough that a cell 3 cm
/// from an edge sees none of the other face, far enough for a dozen 2 cm cells.
const INITIAL_FRACTION: f64 = 0.35;
/// A fitted plane the line of sight meets at less than this is the scan plane itself, deg
/// (the ground 8 m away from a sensor 0.8 m up is seen at 5.7 deg).
const MIN_INCIDENCE_DEG: f64 = 4.0;
/// How many times the smallest spread the middle one must be for a plane (see
/// `smallest_eigenvector`).
const PLANARITY: f64 = 4.0;
/// Refits to the consensus inliers before the last, tight one.
const CONSENSUS_ROUNDS: usize = 2;
/// The narrowest band of the last fit, m: a few millimetres of averaged range noise.
const MIN_TIGHT_BAND_M: f64 = 0.004;
/// The last fit's band in medians of the inliers' distances (about two standard deviations
/// of Gaussian noise).
const TIGHT_BAND_MEDIANS: f64 = 3.0;

/// The consensus normal of the cell at `p` among `around` (its neighbours within the radius);
/// `buf` is scratch for their points, relative to `p`.
fn fit_cell(map: &CellMap, p: &Vector3<f64>, around: &[u32], config: &NormalConfig, buf: &mut Vec<(Vector3<f64>, f64)>, dist: &mut Vec<f64>) -> Option<Vector3<f64>> {
    if around.len() < config.min_neighbours {
        return None;
    }
    buf.clear();
    buf.extend(around.iter().map(|&j| {
        let c = map.cell(j);
        (c.mean_world_m.cast::<f64>() - p, f64::from(c.hits))
    }));
    let within = |plane: &Plane, band: f64| {
        let mut m = Moments::default();
        for (q, w) in buf.iter().filter(|(q, _)| plane.distance(q).abs() <= band) {
            m.add(q, *w);
        }
        m
    };
    let band = config.max_distance_m;
    // Inside a face (most cells) every neighbour is on the plane of them all: done.
    let all = fit_plane_weighted(buf.iter().copied())?;
    if buf.iter().all(|(q, _)| all.distance(q).abs() <= band) {
        return (buf.len() >= config.min_neighbours).then_some(all.normal);
    }
    let near2 = (config.radius_m * INITIAL_FRACTION).powi(2);
    let mut first = Moments::default();
    for (q, w) in buf.iter().filter(|(q, _)| q.norm_squared() <= near2) {
        first.add(q, *w);
    }
    let mut plane = first.plane().unwrap_or(all);
    for _ in 0..CONSENSUS_ROUNDS {
        plane = within(&plane, band).plane()?;
    }
    // A last fit within a band of the inliers' own spread: the strip of a perpendicular face
    // that lies within the consensus band of the plane would tilt it by a few degrees.
    dist.clear();
    dist.extend(buf.iter().map(|(q, _)| plane.distance(q).abs()).filter(|d| *d <= band));
    let tight = median_band(dist, TIGHT_BAND_MEDIANS, MIN_TIGHT_BAND_M).map_or(band, |b| b.min(band));
    plane = within(&plane, tight).plane().unwrap_or(plane);
    let inliers = within(&plane, band).n;
    let agree = inliers >= config.min_neighbours && inliers as f64 >= config.min_inlier_fraction * around.len() as f64;
    (agree && plane.distance(&Vector3::zeros()).abs() <= band).then_some(plane.normal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell_map::MapConfig;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A 0.6 m box top at z 0.3 over a floor, 1 cm sampling with 3 mm noise.
    fn box_on_floor(rng: &mut ChaCha8Rng) -> Vec<Vector3<f32>> {
        let mut pts = Vec::new();
        for i in 0..200 {
            for j in 0..200 {
                let (x, y) = (i as f32 * 0.01 - 1.0, j as f32 * 0.01 - 1.0);
                let on_box = x.abs() < 0.3 && y.abs() < 0.3;
                let z = if on_box { 0.3 } else { 0.0 };
                pts.push(Vector3::new(x, y, z + rng.random_range(-0.003..0.003)));
            }
        }
        for k in 0..60 {
            for h in 0..30 {
                // The box's -x side face.
                pts.push(Vector3::new(-0.3, k as f32 * 0.01 - 0.3, h as f32 * 0.01));
            }
        }
        pts
    }

    #[test]
    fn normals_are_found_on_faces_and_kept_out_of_edges() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut map = CellMap::new(&MapConfig::default());
        let sensor = Vector3::new(-2.0, 0.0, 1.0);
        map.integrate(&box_on_floor(&mut rng), &sensor);
        let changed = map.take_changed();
        let mut refitted = Vec::new();
        let c = update_normals(&mut map, &changed, &sensor, &NormalConfig::default(), &mut refitted);
        assert_eq!(c.fitted, map.len());
        let mut worst_top = 0.0f64;
        for i in map.live_cells() {
            let cell = map.cell(i);
            let m = cell.mean_world_m;
            let inner_top = m.x.abs() < 0.27 && m.y.abs() < 0.27 && m.z > 0.2;
            if inner_top {
                assert!(cell.normal_ok, "top cell at {m:?}");
                let a = cell.normal_world.cast::<f64>().angle(&Vector3::z()).to_degrees();
                worst_top = worst_top.max(a);
            }
            if cell.normal_ok && (m.x + 0.3).abs() < 0.005 && m.z > 0.05 && m.z < 0.25 && m.y.abs() < 0.25 {
                assert!(cell.normal_world.x < -0.95, "the side face's normal points to the sensor: {:?}", cell.normal_world);
            }
        }
        assert!(worst_top < 2.0, "top normals within {worst_top} deg");
    }

    #[test]
    fn isolated_points_get_no_normal_and_refits_stay_local() {
        let mut map = CellMap::new(&MapConfig::default());
        let mut pts: Vec<Vector3<f32>> = (0..20).map(|k| Vector3::new(k as f32 * 0.1, 0.0, k as f32 * 0.05)).collect();
        pts.extend((0..50 * 50).map(|k| Vector3::new(5.0 + (k % 50) as f32 * 0.01, (k / 50) as f32 * 0.01, 0.0)));
        let s = Vector3::new(0.0, 0.0, 2.0);
        map.integrate(&pts, &s);
        let changed = map.take_changed();
        let mut refitted = Vec::new();
        update_normals(&mut map, &changed, &s, &NormalConfig::default(), &mut refitted);
        for i in map.live_cells() {
            let c = map.cell(i);
            assert_eq!(c.normal_ok, c.mean_world_m.x >= 4.99, "at {:?}", c.mean_world_m);
        }
        // One new point on the patch refits only the cells around it.
        map.integrate(&[Vector3::new(5.505, 0.255, 0.001)], &s);
        let changed = map.take_changed();
        let c = update_normals(&mut map, &changed, &s, &NormalConfig::default(), &mut refitted);
        assert!(c.fitted > 0 && c.fitted < 60, "{} refitted", c.fitted);
    }

    #[test]
    fn degenerate_sets_fit_no_plane() {
        assert!(fit_plane([Vector3::zeros(); 5].into_iter()).is_none());
        let line = fit_plane((0..5).map(|k| Vector3::new(k as f64, 0.0, 0.0)));
        assert!(line.is_none(), "{line:?}");
        assert!(fit_plane([Vector3::zeros(), Vector3::x()].into_iter()).is_none());
        // A tilted plane's normal, against nalgebra's iterative eigensolver.
        let n = Vector3::new(0.3, -0.2, 0.9).normalize();
        let (u, v) = (n.cross(&Vector3::x()).normalize(), n.cross(&n.cross(&Vector3::x())).normalize());
        let pts: Vec<Vector3<f64>> = (0..50).map(|k| u * (k % 7) as f64 * 0.01 + v * (k / 7) as f64 * 0.01 + n * 0.001 * ((k * 37 % 11) as f64 - 5.0)).collect();
        let plane = fit_plane(pts.iter().copied()).unwrap();
        let c = pts.iter().map(|p| (p - plane.centroid) * (p - plane.centroid).transpose()).sum::<Matrix3<f64>>();
        let eig = nalgebra::SymmetricEigen::new(c);
        let reference = eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned();
        assert!(plane.normal.dot(&reference).abs() > 1.0 - 1e-9, "{:?} vs {reference:?}", plane.normal);
    }
}
