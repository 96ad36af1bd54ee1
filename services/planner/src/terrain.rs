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

/// The simulator's `stepping-stones` course (services/sim/courses/stepping-stones.toml,
/// without its random jitter and without the floor: the gaps are voids): a 1.6 x 1.0 m start
/// platform 0.19 m high centred at the origin, eight pairs of 0.19 x 0.39 m cinder blocks at
/// y = +-0.275 with gaps of 18-23 cm, and the end platform centred at x = 4.93.
pub fn stepping_stones_course() -> TerrainBuilder {
    let stones = [(1.095, 0.190), (1.505, 0.186), (1.875, 0.193), (2.275, 0.188), (2.655, 0.191), (3.075, 0.195), (3.465, 0.187), (3.835, 0.192)];
    let mut t = TerrainBuilder::new().with(box_top(1, [0.0, 0.0, 0.095], [1.6, 1.0, 0.19], [0.0; 3]));
    for (k, (x, h)) in stones.iter().enumerate() {
        for (s, y) in [-0.275, 0.275].iter().enumerate() {
            t.push(box_top(10 + 2 * k as u32 + s as u32, [*x, *y, 0.5 * h], [0.19, 0.39, *h], [0.0; 3]));
        }
    }
    t.with(box_top(2, [4.93, 0.0, 0.095], [1.6, 1.0, 0.19], [0.0; 3]))
}

/// Synthetic stepping stones: the course's platforms with `count` pairs of blocks (0.19 m
/// deep, 0.19 m high) every `pitch_m` from x = 1.0 (the first gap `pitch_m - 0.19 + 0.005`),
/// the end platform starting a gap after the last pair. Returns the terrain and the end
/// platform's centre x.
pub fn stepping_stones(pitch_m: f64, count: usize) -> (TerrainBuilder, f64) {
    let mut t = TerrainBuilder::new().with(box_top(1, [0.0, 0.0, 0.095], [1.6, 1.0, 0.19], [0.0; 3]));
    let first = 0.8 + pitch_m - 0.19 + 0.095;
    for k in 0..count {
        let x = first + k as f64 * pitch_m;
        for (s, y) in [-0.275, 0.275].iter().enumerate() {
            t.push(box_top(10 + 2 * k as u32 + s as u32, [x, *y, 0.095], [0.19, 0.39, 0.19], [0.0; 3]));
        }
    }
    let end = first + count.saturating_sub(1) as f64 * pitch_m + 0.095 + (pitch_m - 0.19) + 0.8;
    (t.with(box_top(2, [end, 0.0, 0.095], [1.6, 1.0, 0.19], [0.0; 3])), end)
}

/// The steps of the simulator's `gym-platform` course: the floor up to x = 1.7, a pallet
/// 0.14 m high from 1.7 to 2.7, then two pallets (0.28 m) to 3.7, 1.6 m wide.
pub fn gym_steps() -> TerrainBuilder {
    TerrainBuilder::new()
        .with(box_top(1, [0.1, 0.0, -0.05], [3.2, 2.0, 0.1], [0.0; 3]))
        .with(box_top(2, [2.2, 0.0, 0.07], [1.0, 1.6, 0.14], [0.0; 3]))
        .with(box_top(3, [3.2, 0.0, 0.14], [1.0, 1.6, 0.28], [0.0; 3]))
}

/// The simulator's `rock-field` course as it was built of boxes (services/sim/courses/
/// rock-field.toml until its rocks became seeded convex hulls, `[[rock_fields]]`; this crate
/// reads no course files): ten turned and tilted concrete pieces 13-18 cm high on the floor, a
/// 15 cm curb 0.3 m deep at x = 2.75, then an 8 deg slope rising from x = 2.9.
pub fn rock_field() -> TerrainBuilder {
    let rocks: [([f64; 3], [f64; 3], [f64; 3]); 10] = [
        ([0.900, -0.350, 0.065], [0.450, 0.350, 0.130], [0.0349, -0.0524, 0.1745]),
        ([0.950, 0.300, 0.075], [0.400, 0.400, 0.150], [-0.0524, 0.0349, -0.3491]),
        ([1.350, -0.050, 0.090], [0.500, 0.300, 0.180], [0.0698, 0.0175, 0.6109]),
        ([1.450, 0.550, 0.070], [0.350, 0.300, 0.140], [0.0000, 0.0698, 0.0873]),
        ([1.500, -0.600, 0.080], [0.400, 0.350, 0.160], [-0.0349, -0.0349, -0.2618]),
        ([1.850, 0.250, 0.085], [0.450, 0.400, 0.170], [0.0524, -0.0698, 0.4363]),
        ([1.900, -0.350, 0.065], [0.400, 0.300, 0.130], [0.0349, 0.0524, -std::f64::consts::FRAC_PI_6]),
        ([2.250, -0.050, 0.075], [0.350, 0.350, 0.150], [-0.0698, 0.0000, 0.8727]),
        ([2.300, 0.550, 0.090], [0.400, 0.300, 0.180], [0.0000, -0.0524, -0.0873]),
        ([2.300, -0.600, 0.070], [0.300, 0.300, 0.140], [0.0524, 0.0349, 0.3491]),
    ];
    let mut t = TerrainBuilder::new().with(box_top(1, [0.5, 0.0, -0.05], [4.8, 4.0, 0.1], [0.0; 3]));
    for (k, (c, s, rpy)) in rocks.iter().enumerate() {
        t.push(box_top(10 + k as u32, *c, *s, *rpy));
    }
    t.with(box_top(2, [2.75, 0.0, 0.075], [0.3, 4.0, 0.15], [0.0; 3])).with(ramp_top(3, [2.9, 0.0, 0.15], 3.0, 4.0, 8.0))
}
