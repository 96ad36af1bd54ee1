//! A planar region as geometry the evaluation can query: its plane in the world, its convex
//! polygons (counter-clockwise) in its frame, the surface height under a world x-y, and grid
//! samples of its area.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use shared_types::{PlanarRegion, PlanarRegions};

/// Below this |normal z| a region is taken as vertical: it has no height under an x-y.
const VERTICAL_NZ: f64 = 1e-6;

/// One region, ready for queries.
#[derive(Clone, Debug)]
pub(crate) struct RegionGeom {
    /// The region's id.
    pub id: u32,
    /// World pose of the region frame.
    pub world_pose_region: Isometry3<f64>,
    /// Plane normal in the world (the frame's z).
    pub normal_world: Vector3<f64>,
    /// Convex polygons in the region frame, counter-clockwise, each at least a triangle.
    pub polygons_region: Vec<Vec<[f64; 2]>>,
    /// World x-y bound of the polygons: min x, min y, max x, max y.
    bound_xy: [f64; 4],
}

/// One grid sample of a region's area.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sample {
    /// Grid cell in the region frame.
    pub cell: (i64, i64),
    /// The sample's point in the world.
    pub world: Point3<f64>,
}

impl RegionGeom {
    /// The valid regions of `regions` (already checked by `Validate`: finite, unit quaternions).
    pub fn all(regions: &PlanarRegions) -> Vec<RegionGeom> {
        let n = (regions.len as usize).min(regions.regions.len());
        regions.regions[..n].iter().map(RegionGeom::new).collect()
    }

    fn new(r: &PlanarRegion) -> RegionGeom {
        let p = &r.world_pose_region;
        let [x, y, z, w] = p.orientation_xyzw;
        let rotation = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let world_pose_region = Isometry3::from_parts(Translation3::from(Vector3::from(p.position_m)), rotation);
        let count = (r.polygon_count as usize).min(r.polygons.len());
        let polygons_region: Vec<Vec<[f64; 2]>> = r.polygons[..count]
            .iter()
            .filter_map(|poly| {
                let len = (poly.len as usize).min(poly.vertices_region_m.len());
                let mut v: Vec<[f64; 2]> = poly.vertices_region_m[..len].iter().map(|q| [f64::from(q[0]), f64::from(q[1])]).collect();
                let area = signed_area(&v);
                if area < 0.0 {
                    v.reverse();
                }
                (v.len() >= 3 && area.abs() > 0.0).then_some(v)
            })
            .collect();
        let mut bound_xy = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for q in polygons_region.iter().flatten() {
            let pw = world_pose_region * Point3::new(q[0], q[1], 0.0);
            bound_xy = [bound_xy[0].min(pw.x), bound_xy[1].min(pw.y), bound_xy[2].max(pw.x), bound_xy[3].max(pw.y)];
        }
        let normal_world = rotation * Vector3::z();
        RegionGeom { id: r.id, world_pose_region, normal_world, polygons_region, bound_xy }
    }

    /// Height of the region's plane under world (x, y) (the plane is unbounded); `None` for a
    /// vertical region.
    pub fn plane_z(&self, x: f64, y: f64) -> Option<f64> {
        let n = &self.normal_world;
        if n.z.abs() < VERTICAL_NZ {
            return None;
        }
        let o = self.world_pose_region.translation.vector;
        Some(o.z - (n.x * (x - o.x) + n.y * (y - o.y)) / n.z)
    }

    /// Height of the region's surface under world (x, y), projecting vertically: `None` when
    /// that point of the plane lies outside every polygon, or the region is vertical.
    pub fn surface_z(&self, x: f64, y: f64) -> Option<f64> {
        self.grown_surface_z(x, y, 0.0)
    }

    /// [`Self::surface_z`] with every polygon grown by `grow_m` (its edges moved out).
    pub fn grown_surface_z(&self, x: f64, y: f64, grow_m: f64) -> Option<f64> {
        let b = &self.bound_xy;
        // The bound in x-y is of the ungrown polygons: growing in the plane moves x-y by at
        // most grow_m.
        let slack = grow_m + 1e-9;
        if x < b[0] - slack || x > b[2] + slack || y < b[1] - slack || y > b[3] + slack {
            return None;
        }
        let z = self.plane_z(x, y)?;
        let q = self.world_pose_region.inverse_transform_point(&Point3::new(x, y, z));
        self.polygons_region.iter().any(|poly| inside(poly, [q.x, q.y], -grow_m)).then_some(z)
    }

    /// The smallest width of its largest polygon, m: a rectangle's shorter side.
    pub fn min_side_m(&self) -> f64 {
        self.polygons_region.iter().max_by(|a, b| signed_area(a).total_cmp(&signed_area(b))).map_or(0.0, |p| width(p))
    }

    /// Samples on a grid of `step_m` in the region frame (cell centres), over the union of
    /// its polygons each inset by `inset_m`; the step grows so that at most `max_samples`
    /// are taken (returned with the samples).
    pub fn samples(&self, step_m: f64, inset_m: f64, max_samples: usize) -> (Vec<Sample>, f64) {
        let area: f64 = self.polygons_region.iter().map(|p| signed_area(p)).sum();
        let step = step_m.max((area / max_samples.max(1) as f64).sqrt());
        let mut cells: HashMap<(i64, i64), Point3<f64>> = HashMap::new();
        for poly in &self.polygons_region {
            let (lo, hi) = poly.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), v| ([lo[0].min(v[0]), lo[1].min(v[1])], [hi[0].max(v[0]), hi[1].max(v[1])]));
            let (i0, i1) = ((lo[0] / step).floor() as i64, (hi[0] / step).ceil() as i64);
            let (j0, j1) = ((lo[1] / step).floor() as i64, (hi[1] / step).ceil() as i64);
            for i in i0..i1 {
                for j in j0..j1 {
                    let c = [(i as f64 + 0.5) * step, (j as f64 + 0.5) * step];
                    if inside(poly, c, inset_m) {
                        cells.entry((i, j)).or_insert_with(|| self.world_pose_region * Point3::new(c[0], c[1], 0.0));
                    }
                }
            }
        }
        let mut out: Vec<Sample> = cells.into_iter().map(|(cell, world)| Sample { cell, world }).collect();
        // HashMap order is random: sort for a deterministic report.
        out.sort_by_key(|s| s.cell);
        (out, step)
    }

    /// Angle between the two regions' normals, deg.
    pub fn angle_to_deg(&self, other: &RegionGeom) -> f64 {
        self.normal_world.dot(&other.normal_world).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Angle of the normal from the world's vertical, deg.
    pub fn tilt_deg(&self) -> f64 {
        self.normal_world.z.clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// The signed area of a polygon, positive counter-clockwise.
pub(crate) fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n).map(|i| {
        let (a, b) = (p[i], p[(i + 1) % n]);
        a[0] * b[1] - b[0] * a[1]
    }).sum::<f64>() / 2.0
}

/// True when `q` lies in the counter-clockwise convex polygon `p` at least `margin` from
/// every edge.
pub(crate) fn inside(p: &[[f64; 2]], q: [f64; 2], margin: f64) -> bool {
    let n = p.len();
    (0..n).all(|i| {
        let (a, b) = (p[i], p[(i + 1) % n]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = ex.hypot(ey);
        // A repeated vertex bounds nothing.
        len == 0.0 || (ex * (q[1] - a[1]) - ey * (q[0] - a[0])) / len >= margin
    })
}

/// The width of a convex polygon: the smallest, over its edges, of the farthest vertex's
/// distance from the edge's line.
fn width(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .filter_map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = ex.hypot(ey);
            (len > 0.0).then(|| p.iter().map(|v| ((ex * (v[1] - a[1]) - ey * (v[0] - a[0])) / len).abs()).fold(0.0, f64::max))
        })
        .fold(f64::INFINITY, f64::min)
}
