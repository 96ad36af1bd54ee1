//! The planar regions as the planners query them: vertical projection of a world x-y point onto
//! the highest region under it (the paper's `doProjection`, section 4.2, Figure 9), an inward
//! shift to keep a foothold away from a region's edge, and the terrain height field the
//! leg-clearance rule samples.
//!
//! Owns [`RegionMap`], built once per [`PlanarRegions`] sample: per usable region its id, world
//! pose, plane (unit normal, z > 0, and offset) and its convex polygons transformed to world x-y
//! (the concave hull as a fallback when a region has no convex polygon). A uniform grid over
//! the map's x-y extent lists the polygons touching each cell, so a query looks at a handful of
//! polygons whatever the number of regions.
//!
//! Skipped, without panicking, and counted in [`RegionMap::skipped`]: regions with a non-finite
//! number or a quaternion further than 1e-3 from unit norm, polygons with fewer than 3 vertices
//! or no area, and regions whose normal is within about 84 deg of horizontal or points down
//! (walls and undersides: nothing stands on them from above).
//!
//! Point-in-polygon and distance-to-edge are written here: the workspace's `parry3d-f64` is 3D
//! and has no 2D polygon query (that is `parry2d`), and the crossing-number test and the
//! segment distances are a few lines.

use nalgebra::{Quaternion, UnitQuaternion, Vector2, Vector3};
use shared_types::{PlanarRegion, PlanarRegions, MAX_CONVEX_POLYGONS, MAX_HULL_VERTICES, MAX_POLYGON_VERTICES, MAX_REGIONS};

/// Smallest world-z component of a usable region's normal: below it the plane is within 84 deg
/// of vertical, and a vertical projection onto it is ill-conditioned.
pub const MIN_NORMAL_Z: f64 = 0.1;

/// Grid cell edge of the polygon index, m: a foothold query touches one cell.
const GRID_CELL_M: f64 = 0.25;
/// Most grid cells per side; a larger map gets larger cells.
const GRID_MAX_CELLS: usize = 512;
/// Inward-shift iterations (alternating projections onto the inset edges' half-planes).
const SHIFT_ITERATIONS: usize = 24;

/// A vertical projection onto the highest region under a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// The projected point, world, m.
    pub point_world_m: Vector3<f64>,
    /// The region's unit normal, world, z > 0.
    pub normal_world: Vector3<f64>,
    /// The region's id ([`PlanarRegion::id`]).
    pub region_id: u32,
    /// Distance in x-y from the point to the edge of the polygon containing it, m.
    pub distance_inside_m: f64,
}

/// One usable region's plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionPlane {
    /// Region id.
    pub id: u32,
    /// Region frame origin, world, m.
    pub origin_world_m: Vector3<f64>,
    /// Region frame orientation in the world.
    pub orientation_world: UnitQuaternion<f64>,
    /// Unit normal, world, z > [`MIN_NORMAL_Z`].
    pub normal_world: Vector3<f64>,
    /// Plane offset: points `p` on the plane have `normal . p = offset_m`.
    pub offset_m: f64,
}

impl RegionPlane {
    /// The plane's height at world `xy`, m.
    pub fn height_at(&self, xy: Vector2<f64>) -> f64 {
        let n = &self.normal_world;
        (self.offset_m - n.x * xy.x - n.y * xy.y) / n.z
    }
}

/// A polygon in world x-y, counter-clockwise.
#[derive(Debug, Clone, PartialEq)]
struct Polygon {
    /// Index into [`RegionMap::planes`].
    plane: usize,
    vertices: Vec<Vector2<f64>>,
    min: Vector2<f64>,
    max: Vector2<f64>,
}

impl Polygon {
    fn new(plane: usize, mut vertices: Vec<Vector2<f64>>) -> Option<Self> {
        if vertices.len() > 1 && (vertices[0] - vertices[vertices.len() - 1]).norm() < 1e-9 {
            vertices.pop();
        }
        if vertices.len() < 3 || vertices.iter().any(|v| !(v.x.is_finite() && v.y.is_finite())) {
            return None;
        }
        let area = signed_area(&vertices);
        if area.abs() < 1e-8 {
            return None;
        }
        if area < 0.0 {
            vertices.reverse();
        }
        let mut min = vertices[0];
        let mut max = vertices[0];
        for v in &vertices {
            min = min.inf(v);
            max = max.sup(v);
        }
        Some(Self { plane, vertices, min, max })
    }

    fn edges(&self) -> impl Iterator<Item = (Vector2<f64>, Vector2<f64>)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// Crossing-number containment (any simple polygon).
    fn contains(&self, p: Vector2<f64>) -> bool {
        if p.x < self.min.x || p.x > self.max.x || p.y < self.min.y || p.y > self.max.y {
            return false;
        }
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance from `p` to the polygon's boundary, m.
    fn distance_to_edge(&self, p: Vector2<f64>) -> f64 {
        self.edges().map(|(a, b)| segment_distance(p, a, b)).fold(f64::INFINITY, f64::min)
    }

    /// Signed distance: positive inside.
    fn signed_distance(&self, p: Vector2<f64>) -> f64 {
        let d = self.distance_to_edge(p);
        if self.contains(p) {
            d
        } else {
            -d
        }
    }

    /// `p` moved the least it takes (approximately: alternating projections onto the edges
    /// moved inward by `margin_m`) to lie `margin_m` inside; exact for a point near one edge
    /// or a right-angled corner. None when no such point is found (too narrow a polygon).
    fn shift_inside(&self, p: Vector2<f64>, margin_m: f64) -> Option<Vector2<f64>> {
        let mut q = p;
        for _ in 0..SHIFT_ITERATIONS {
            let mut worst: Option<(f64, Vector2<f64>)> = None;
            for (a, b) in self.edges() {
                let e = b - a;
                let len = e.norm();
                if len < 1e-12 {
                    continue;
                }
                let inward = Vector2::new(-e.y, e.x) / len;
                let s = (q - a).dot(&inward);
                if worst.is_none_or(|(w, _)| s < w) {
                    worst = Some((s, inward));
                }
            }
            let (s, inward) = worst?;
            if s >= margin_m - 1e-9 {
                break;
            }
            q += inward * (margin_m - s + 1e-7);
        }
        (self.signed_distance(q) >= margin_m - 1e-6).then_some(q)
    }
}

fn signed_area(v: &[Vector2<f64>]) -> f64 {
    let n = v.len();
    0.5 * (0..n).map(|i| v[i].perp(&v[(i + 1) % n])).sum::<f64>()
}

fn segment_distance(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    (p - closest_on_segment(p, a, b)).norm()
}

fn closest_on_segment(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> Vector2<f64> {
    let e = b - a;
    let l2 = e.norm_squared();
    let t = if l2 > 0.0 { ((p - a).dot(&e) / l2).clamp(0.0, 1.0) } else { 0.0 };
    a + e * t
}

/// The polygon index: a uniform x-y grid listing the polygons whose bounding box touches each
/// cell.
#[derive(Debug, Clone, PartialEq)]
struct Grid {
    origin: Vector2<f64>,
    cell_m: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl Grid {
    fn new(polygons: &[Polygon]) -> Self {
        let Some(first) = polygons.first() else {
            return Self { origin: Vector2::zeros(), cell_m: GRID_CELL_M, nx: 0, ny: 0, cells: Vec::new() };
        };
        let (mut min, mut max) = (first.min, first.max);
        for p in polygons {
            min = min.inf(&p.min);
            max = max.sup(&p.max);
        }
        let extent = (max - min).max();
        let cell_m = GRID_CELL_M.max(extent / GRID_MAX_CELLS as f64);
        let nx = (((max.x - min.x) / cell_m).floor() as usize + 1).min(GRID_MAX_CELLS);
        let ny = (((max.y - min.y) / cell_m).floor() as usize + 1).min(GRID_MAX_CELLS);
        let mut grid = Self { origin: min, cell_m, nx, ny, cells: vec![Vec::new(); nx * ny] };
        for (i, p) in polygons.iter().enumerate() {
            let (x0, y0) = grid.cell_clamped(p.min);
            let (x1, y1) = grid.cell_clamped(p.max);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    grid.cells[y * nx + x].push(i as u32);
                }
            }
        }
        grid
    }

    fn cell_clamped(&self, p: Vector2<f64>) -> (usize, usize) {
        let c = (p - self.origin) / self.cell_m;
        let x = c.x.floor().clamp(0.0, (self.nx.max(1) - 1) as f64) as usize;
        let y = c.y.floor().clamp(0.0, (self.ny.max(1) - 1) as f64) as usize;
        (x, y)
    }

    /// The polygons that may contain `p`.
    fn at(&self, p: Vector2<f64>) -> &[u32] {
        let c = (p - self.origin) / self.cell_m;
        if !(c.x >= 0.0 && c.y >= 0.0 && c.x < self.nx as f64 && c.y < self.ny as f64) {
            return &[];
        }
        &self.cells[c.y as usize * self.nx + c.x as usize]
    }

    /// The polygons that may touch the box `min`..`max` (each once).
    fn in_box(&self, min: Vector2<f64>, max: Vector2<f64>, out: &mut Vec<u32>) {
        out.clear();
        if self.cells.is_empty() {
            return;
        }
        let (x0, y0) = self.cell_clamped(min);
        let (x1, y1) = self.cell_clamped(max);
        for y in y0..=y1 {
            for x in x0..=x1 {
                out.extend_from_slice(&self.cells[y * self.nx + x]);
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// Which surfaces are risers to a step and how far it keeps off them
/// ([`RegionMap::away_from_risers`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Risers {
    /// Distance a step keeps from a riser's top edge, x-y, m.
    pub clearance_m: f64,
    /// A region this much higher than the step is a riser to it, m.
    pub height_m: f64,
    /// Largest move off the risers, m; a step that would need more stays.
    pub max_shift_m: f64,
}

/// The planar regions, ready for vertical projection (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RegionMap {
    planes: Vec<RegionPlane>,
    polygons: Vec<Polygon>,
    grid: Grid,
    skipped: usize,
}

impl Default for RegionMap {
    fn default() -> Self {
        Self::empty()
    }
}

impl RegionMap {
    /// A map with no region: every projection fails.
    pub fn empty() -> Self {
        Self { planes: Vec::new(), polygons: Vec::new(), grid: Grid::new(&[]), skipped: 0 }
    }

    /// The usable regions of `regions` (module docs: what is skipped).
    pub fn new(regions: &PlanarRegions) -> Self {
        let n = (regions.len as usize).min(MAX_REGIONS);
        Self::from_regions(&regions.regions[..n])
    }

    /// The usable regions among `regions`.
    pub fn from_regions(regions: &[PlanarRegion]) -> Self {
        let mut map = Self::empty();
        for r in regions {
            if !map.add(r) {
                map.skipped += 1;
            }
        }
        map.grid = Grid::new(&map.polygons);
        map
    }

    /// Adds region `r`'s plane and polygons; false when it is skipped.
    fn add(&mut self, r: &PlanarRegion) -> bool {
        let Some(plane) = plane_of(r) else {
            return false;
        };
        let index = self.planes.len();
        let to_world = |v: &[f32; 2]| {
            let p = plane.origin_world_m + plane.orientation_world * Vector3::new(f64::from(v[0]), f64::from(v[1]), 0.0);
            Vector2::new(p.x, p.y)
        };
        let count = (r.polygon_count as usize).min(MAX_CONVEX_POLYGONS);
        let mut polygons: Vec<Polygon> = r.polygons[..count]
            .iter()
            .filter_map(|c| Polygon::new(index, c.vertices_region_m[..(c.len as usize).min(MAX_POLYGON_VERTICES)].iter().map(to_world).collect()))
            .collect();
        if polygons.is_empty() {
            let hull = &r.hull_region_m[..(r.hull_len as usize).min(MAX_HULL_VERTICES)];
            polygons.extend(Polygon::new(index, hull.iter().map(to_world).collect()));
        }
        if polygons.is_empty() {
            return false;
        }
        self.planes.push(plane);
        self.polygons.extend(polygons);
        true
    }

    /// Whether no region is usable.
    pub fn is_empty(&self) -> bool {
        self.planes.is_empty()
    }

    /// The usable regions' planes.
    pub fn planes(&self) -> &[RegionPlane] {
        &self.planes
    }

    /// How many regions of the sample were skipped (module docs).
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// The highest polygon containing `xy`: (polygon index, height), the deeper inside of two
    /// polygons at the same height when `tie_break` (the height field does not need it).
    fn highest(&self, xy: Vector2<f64>, tie_break: bool) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        let mut tied = false;
        for &i in self.grid.at(xy) {
            let p = &self.polygons[i as usize];
            if !p.contains(xy) {
                continue;
            }
            let h = self.planes[p.plane].height_at(xy);
            match best {
                Some((_, bh)) if h < bh - 1e-9 => {}
                Some((_, bh)) if h <= bh + 1e-9 => tied = true,
                _ => {
                    tied = false;
                    best = Some((i as usize, h));
                }
            }
        }
        if !(tie_break && tied) {
            return best;
        }
        let (_, top) = best?;
        self.grid
            .at(xy)
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| self.polygons[i].contains(xy) && (self.planes[self.polygons[i].plane].height_at(xy) - top).abs() <= 1e-9)
            .map(|i| (i, self.polygons[i].distance_to_edge(xy)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| (i, top))
    }

    fn projection(&self, polygon: usize, xy: Vector2<f64>) -> Projection {
        let p = &self.polygons[polygon];
        let plane = &self.planes[p.plane];
        Projection { point_world_m: Vector3::new(xy.x, xy.y, plane.height_at(xy)), normal_world: plane.normal_world, region_id: plane.id, distance_inside_m: p.distance_to_edge(xy) }
    }

    /// The vertical projection of `xy_world` onto the highest region whose polygon contains it
    /// (`doProjection`); None over no region or for a non-finite point.
    pub fn project(&self, xy_world: Vector2<f64>) -> Option<Projection> {
        if !(xy_world.x.is_finite() && xy_world.y.is_finite()) {
            return None;
        }
        self.highest(xy_world, true).map(|(i, _)| self.projection(i, xy_world))
    }

    /// As [`Self::project`], but a point less than `min_inside_m` inside its polygon's edge, or
    /// outside every polygon but within `max_shift_m` of one, is moved inward (by at most
    /// `max_shift_m`) until it is `min_inside_m` inside a polygon that is the highest at the
    /// moved point. Polygons are tried highest first at the point's own x-y. None when no
    /// polygon allows it.
    pub fn project_inside(&self, xy_world: Vector2<f64>, min_inside_m: f64, max_shift_m: f64) -> Option<Projection> {
        let direct = self.project(xy_world);
        if let Some(p) = direct.filter(|p| p.distance_inside_m >= min_inside_m) {
            return Some(p);
        }
        if !(min_inside_m.is_finite() && max_shift_m.is_finite() && max_shift_m >= 0.0) {
            return None;
        }
        let r = Vector2::repeat(max_shift_m);
        let mut near = Vec::new();
        self.grid.in_box(xy_world - r, xy_world + r, &mut near);
        let mut candidates: Vec<(usize, f64)> = near
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| self.polygons[i].signed_distance(xy_world) >= -max_shift_m)
            .map(|i| (i, self.planes[self.polygons[i].plane].height_at(xy_world)))
            .collect();
        candidates.sort_by(|a, b| b.1.total_cmp(&a.1));
        for (i, _) in candidates {
            let Some(q) = self.polygons[i].shift_inside(xy_world, min_inside_m) else {
                continue;
            };
            if (q - xy_world).norm() > max_shift_m + 1e-6 {
                continue;
            }
            let plane = self.polygons[i].plane;
            if let Some(top) = self.project(q).filter(|t| t.distance_inside_m >= min_inside_m - 1e-6) {
                // The moved point must not have ended under a higher region.
                if (top.point_world_m.z - self.planes[plane].height_at(q)).abs() < 1e-6 {
                    return Some(top);
                }
            }
        }
        None
    }

    /// `p` moved horizontally away from every riser near it, a polygon not containing it whose
    /// plane stands more than `risers.height_m` above it, until it is `risers.clearance_m`
    /// from each (the leg's width and a margin off the riser's wall), then projected again; `p`
    /// itself when no riser is that near or the move would take more than
    /// `risers.max_shift_m` or leave its surface.
    pub fn away_from_risers(&self, p: Projection, risers: &Risers) -> Projection {
        let Risers { clearance_m, height_m: rise_m, max_shift_m } = *risers;
        let start = p.point_world_m.xy();
        let mut xy = start;
        let mut near = Vec::new();
        for _ in 0..SHIFT_ITERATIONS {
            near.clear();
            let r = Vector2::repeat(clearance_m);
            self.grid.in_box(xy - r, xy + r, &mut near);
            let mut pushed = false;
            for &i in &near {
                let poly = &self.polygons[i as usize];
                if poly.contains(xy) {
                    continue;
                }
                let Some(c) = poly.edges().map(|(a, b)| closest_on_segment(xy, a, b)).min_by(|a, b| (a - xy).norm_squared().total_cmp(&(b - xy).norm_squared())) else { continue };
                let d = (xy - c).norm();
                // The riser's top where it is nearest, not its plane over the step.
                if d < clearance_m && d > 1e-9 && self.planes[poly.plane].height_at(c) > p.point_world_m.z + rise_m {
                    xy += (xy - c) / d * (clearance_m - d + 1e-7);
                    pushed = true;
                }
            }
            if !pushed {
                break;
            }
        }
        if (xy - start).norm() <= 1e-12 || (xy - start).norm() > max_shift_m {
            return p;
        }
        match self.project(xy) {
            Some(q) if (q.point_world_m.z - p.point_world_m.z).abs() <= rise_m => q,
            _ => p,
        }
    }

    /// The height of the highest region at `xy`, m (the terrain height field).
    pub fn height_at(&self, xy: Vector2<f64>) -> Option<f64> {
        if !(xy.x.is_finite() && xy.y.is_finite()) {
            return None;
        }
        self.highest(xy, false).map(|(_, h)| h)
    }

    /// An upper bound on the terrain height over the x-y box `min`..`max` (None: no region
    /// touches it): each polygon whose bounding box overlaps the box contributes its plane's
    /// highest point over the overlap of the two boxes. Conservative (a bounding box, not the
    /// polygon) and cheap: what a collision pre-check needs.
    pub fn max_height_in_box(&self, min: Vector2<f64>, max: Vector2<f64>) -> Option<f64> {
        let mut near = Vec::new();
        self.grid.in_box(min, max, &mut near);
        let mut best: Option<f64> = None;
        for &i in &near {
            let p = &self.polygons[i as usize];
            let (lo, hi) = (p.min.sup(&min), p.max.inf(&max));
            if lo.x > hi.x || lo.y > hi.y {
                continue;
            }
            let plane = &self.planes[p.plane];
            for c in [lo, hi, Vector2::new(lo.x, hi.y), Vector2::new(hi.x, lo.y)] {
                let h = plane.height_at(c);
                best = Some(best.map_or(h, |b| b.max(h)));
            }
        }
        best
    }
}

/// Region `r`'s plane, or None when its pose is not finite and unit or its normal is not
/// usable (module docs).
fn plane_of(r: &PlanarRegion) -> Option<RegionPlane> {
    let pose = &r.world_pose_region;
    if pose.position_m.iter().chain(&pose.orientation_xyzw).any(|v| !v.is_finite()) {
        return None;
    }
    let [x, y, z, w] = pose.orientation_xyzw;
    let q = Quaternion::new(w, x, y, z);
    if (q.norm() - 1.0).abs() > 1e-3 {
        return None;
    }
    let orientation_world = UnitQuaternion::from_quaternion(q);
    let normal_world = orientation_world * Vector3::z();
    if normal_world.z <= MIN_NORMAL_Z {
        return None;
    }
    let origin_world_m = Vector3::from(pose.position_m);
    Some(RegionPlane { id: r.id, origin_world_m, orientation_world, normal_world, offset_m: normal_world.dot(&origin_world_m) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::{box_top, TerrainBuilder};

    fn two_levels() -> RegionMap {
        // Ground 4 x 4 m at z = 0 and a 1 x 1 m block, 0.2 m high, centred at (1, 0).
        let t = TerrainBuilder::new().with(box_top(1, [0.0, 0.0, -0.05], [4.0, 4.0, 0.1], [0.0; 3])).with(box_top(2, [1.0, 0.0, 0.1], [1.0, 1.0, 0.2], [0.0; 3]));
        RegionMap::new(&t.build())
    }

    #[test]
    fn projection_takes_the_highest_region_and_measures_the_edge_distance() {
        let map = two_levels();
        assert_eq!(map.planes().len(), 2);
        let p = map.project(Vector2::new(1.3, 0.1)).expect("on the block");
        assert_eq!(p.region_id, 2);
        assert!((p.point_world_m.z - 0.2).abs() < 1e-6 && (p.normal_world.z - 1.0).abs() < 1e-9);
        assert!((p.distance_inside_m - 0.2).abs() < 1e-6, "{}", p.distance_inside_m);
        let g = map.project(Vector2::new(0.0, 0.0)).expect("on the ground");
        assert_eq!(g.region_id, 1);
        assert!(g.point_world_m.z.abs() < 1e-6);
        assert!(map.project(Vector2::new(3.0, 0.0)).is_none(), "beyond the ground");
        assert!(map.project(Vector2::new(f64::NAN, 0.0)).is_none());
        assert_eq!(map.height_at(Vector2::new(0.9, -0.4)), Some(0.2));
    }

    #[test]
    fn a_point_near_an_edge_is_shifted_inside_by_the_margin() {
        let map = two_levels();
        // 0.005 m inside the block's +x edge (x = 1.5): moved to 0.02 inside.
        let p = map.project_inside(Vector2::new(1.495, 0.0), 0.02, 0.03).expect("shifted");
        assert_eq!(p.region_id, 2);
        assert!((p.point_world_m.x - 1.48).abs() < 1e-5 && p.point_world_m.y.abs() < 1e-9, "{:?}", p.point_world_m);
        // Near the block's corner, both coordinates move.
        let c = map.project_inside(Vector2::new(1.49, 0.495), 0.02, 0.03).expect("corner");
        assert!((c.point_world_m.x - 1.48).abs() < 1e-5 && (c.point_world_m.y - 0.48).abs() < 1e-5, "{:?}", c.point_world_m);
        // Just outside the ground's edge: shifted back onto it.
        let g = map.project_inside(Vector2::new(2.01, 0.0), 0.02, 0.03).expect("back on the ground");
        assert!((g.point_world_m.x - 1.98).abs() < 1e-5);
        // Too far out to shift.
        assert!(map.project_inside(Vector2::new(2.05, 0.0), 0.02, 0.03).is_none());
        // Deep inside: untouched.
        assert_eq!(map.project_inside(Vector2::new(1.0, 0.0), 0.02, 0.03), map.project(Vector2::new(1.0, 0.0)));
    }

    #[test]
    fn a_step_beside_a_riser_is_moved_off_its_wall() {
        let map = two_levels();
        // On the ground 0.0025 m short of the block's -x wall (x = 0.5): moved back to 0.05.
        let p = map.project(Vector2::new(0.4975, 0.0)).expect("on the ground");
        let risers = |clearance_m, height_m, max_shift_m| Risers { clearance_m, height_m, max_shift_m };
        let q = map.away_from_risers(p, &risers(0.05, 0.03, 0.1));
        assert_eq!(q.region_id, 1);
        assert!((q.point_world_m.x - 0.45).abs() < 1e-5 && q.point_world_m.y.abs() < 1e-9, "{:?}", q.point_world_m);
        // Far from the wall, on the block itself, or needing more than the largest move: kept.
        let far = map.project(Vector2::new(0.3, 0.0)).expect("ground");
        assert_eq!(map.away_from_risers(far, &risers(0.05, 0.03, 0.1)), far);
        let top = map.project(Vector2::new(0.51, 0.0)).expect("block");
        assert_eq!(map.away_from_risers(top, &risers(0.05, 0.03, 0.1)), top);
        assert_eq!(map.away_from_risers(p, &risers(0.05, 0.03, 0.01)), p);
        // A rise below the riser height is no riser.
        assert_eq!(map.away_from_risers(p, &risers(0.05, 0.3, 0.1)), p);
    }

    #[test]
    fn a_shift_never_ends_under_a_higher_region() {
        // On the ground 0.005 m from the ground's edge at y = -2 and away from the block: fine.
        let map = two_levels();
        assert!(map.project_inside(Vector2::new(0.0, -1.995), 0.02, 0.03).is_some());
        // A narrow strip (0.03 m wide) cannot give 0.02 m on both sides.
        let strip = RegionMap::new(&TerrainBuilder::new().with(box_top(5, [0.0, 0.0, 0.0], [1.0, 0.03, 0.0], [0.0; 3])).build());
        assert!(strip.project_inside(Vector2::new(0.0, 0.0), 0.02, 0.03).is_none());
    }

    #[test]
    fn tilted_regions_project_onto_their_plane() {
        // A 0.4 m square tilted 0.2 rad about y around (0, 0, 0.1).
        let map = RegionMap::new(&TerrainBuilder::new().with(box_top(7, [0.0, 0.0, 0.0], [0.4, 0.4, 0.2], [0.0, 0.2, 0.0])).build());
        let p = map.project(Vector2::new(0.05, 0.0)).expect("on it");
        let n = p.normal_world;
        assert!((n - Vector3::new(0.2f64.sin(), 0.0, 0.2f64.cos())).norm() < 1e-9);
        let on_plane = (p.point_world_m - map.planes()[0].origin_world_m).dot(&n);
        assert!(on_plane.abs() < 1e-9);
        assert!(map.max_height_in_box(Vector2::new(-0.3, -0.3), Vector2::new(0.3, 0.3)).expect("touches") >= p.point_world_m.z);
    }

    #[test]
    fn degenerate_regions_are_skipped_without_panicking() {
        let good = box_top(1, [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0; 3]);
        let mut nan = good;
        nan.world_pose_region.position_m[2] = f64::NAN;
        let mut not_unit = good;
        not_unit.world_pose_region.orientation_xyzw = [0.0, 0.0, 0.0, 2.0];
        let mut two_points = good;
        two_points.polygon_count = 1;
        two_points.polygons[0].len = 2;
        two_points.hull_len = 2;
        let mut nan_vertex = good;
        nan_vertex.polygons[0].vertices_region_m[1] = [f32::NAN, 0.0];
        nan_vertex.hull_len = 0;
        // A wall: normal along +x.
        let wall = box_top(9, [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0]);
        let map = RegionMap::from_regions(&[nan, not_unit, two_points, nan_vertex, wall, good]);
        assert_eq!((map.planes().len(), map.skipped()), (1, 5));
        assert!(RegionMap::empty().is_empty() && RegionMap::empty().project(Vector2::zeros()).is_none());
        assert!(RegionMap::empty().max_height_in_box(Vector2::zeros(), Vector2::repeat(1.0)).is_none());
    }

    #[test]
    fn the_hull_stands_in_for_missing_convex_polygons() {
        let mut r = box_top(3, [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0; 3]);
        r.polygon_count = 0;
        let map = RegionMap::from_regions(&[r]);
        assert_eq!(map.project(Vector2::new(0.4, 0.0)).map(|p| p.region_id), Some(3));
        // Clockwise input (IHMC stores its polygons so) is turned counter-clockwise.
        let mut cw = box_top(4, [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0; 3]);
        cw.polygons[0].vertices_region_m[..4].reverse();
        let p = RegionMap::from_regions(&[cw]).project_inside(Vector2::new(0.495, 0.0), 0.02, 0.03).expect("shifted");
        assert!((p.point_world_m.x - 0.48).abs() < 1e-5);
    }
}
