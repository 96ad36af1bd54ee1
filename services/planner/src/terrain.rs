//! Synthetic planar regions for tests and benchmarks: the top faces of boxes and ramps, the way
//! the simulator's courses (services/sim/courses) describe terrain, as a [`PlanarRegions`]
//! sample. No perception: each top face is one region with one rectangular convex polygon.

use nalgebra::{UnitQuaternion, Vector3};
use shared_types::{ConvexPolygon, PlanarRegion, PlanarRegions, Pose, MAX_REGIONS};

/// The top face of a box centred at `center_m` with edges `size_m` (x, y, z), turned by
/// `rpy_rad` (roll about x, then pitch about y, then yaw about z, fixed axes) as one region.
pub fn box_top(id: u32, center_m: [f64; 3], size_m: [f64; 3], rpy_rad: [f64; 3]) -> PlanarRegion {
    let r = UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2]);
    let top = Vector3::from(center_m) + r * Vector3::new(0.0, 0.0, 0.5 * size_m[2]);
    rectangle(id, top, r, 0.5 * size_m[0], 0.5 * size_m[1])
}

/// The surface of a ramp rising along +x at `angle_deg` from its lower edge's centre
/// `bottom_center_m`, `length_m` along the slope and `width_m` across (the simulator's
/// `[[ramps]]`).
pub fn ramp_top(id: u32, bottom_center_m: [f64; 3], length_m: f64, width_m: f64, angle_deg: f64) -> PlanarRegion {
    let r = UnitQuaternion::from_euler_angles(0.0, -angle_deg.to_radians(), 0.0);
    let centre = Vector3::from(bottom_center_m) + r * Vector3::new(0.5 * length_m, 0.0, 0.0);
    rectangle(id, centre, r, 0.5 * length_m, 0.5 * width_m)
}

fn rectangle(id: u32, origin: Vector3<f64>, r: UnitQuaternion<f64>, hx: f64, hy: f64) -> PlanarRegion {
    let mut region: PlanarRegion = bytemuck::Zeroable::zeroed();
    region.id = id;
    let q = r.quaternion().coords;
    region.world_pose_region = Pose { position_m: origin.into(), orientation_xyzw: [q.x, q.y, q.z, q.w] };
    let corners = [[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]].map(|[x, y]| [x as f32, y as f32]);
    region.hull_len = 4;
    region.hull_region_m[..4].copy_from_slice(&corners);
    let mut polygon: ConvexPolygon = bytemuck::Zeroable::zeroed();
    polygon.len = 4;
    polygon.vertices_region_m[..4].copy_from_slice(&corners);
    region.polygon_count = 1;
    region.polygons[0] = polygon;
    region
}

/// Collects regions into a sample (at most [`MAX_REGIONS`]; the rest are dropped).
#[derive(Debug, Clone, Default)]
pub struct TerrainBuilder {
    regions: Vec<PlanarRegion>,
}

impl TerrainBuilder {
    /// No region.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `region`.
    pub fn with(mut self, region: PlanarRegion) -> Self {
        self.regions.push(region);
        self
    }

    /// Adds `region` in place.
    pub fn push(&mut self, region: PlanarRegion) {
        self.regions.push(region);
    }

    /// The sample (boxed: it is about 2 MB).
    pub fn build(&self) -> Box<PlanarRegions> {
        let mut all: Box<PlanarRegions> = bytemuck::allocation::zeroed_box();
        let n = self.regions.len().min(MAX_REGIONS);
        all.regions[..n].copy_from_slice(&self.regions[..n]);
        all.len = n as u32;
        all
    }
}
