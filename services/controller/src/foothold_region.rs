//! The planar region a footstep was planned on, as the polygon step adjustment must keep the
//! adjusted touchdown in (paper section 6.1: "step adjustment can be constrained to be within
//! the planar region the step was planned over").
//!
//! A region is a plane with a convex decomposition of its hull, in the region's own frame. The
//! controller adjusts touchdowns horizontally, so the polygon that matters is the convex piece
//! under the planned touchdown, its vertices taken to world and projected on the ground plane
//! (a convex polygon stays convex under that affine map). Resolved once per plan, not per tick.
//!
//! Also the walls near a footstep: the convex pieces of other regions standing a riser's
//! height above it, which an adjusted touchdown must keep off (a shin is wider than the foot,
//! and a swing that starts against a wall catches its edge). The terrain's regions overlap
//! where a surface runs on under a higher one (the ground under a box), so a riser need not
//! be an edge of the step's own region: the wall is the higher region's polygon.

use cairn_robots::model::quaternion_xyzw;
use nalgebra::{Vector2, Vector3};
use shared_types::{PlanarRegion, PlanarRegions, MAX_REGIONS};

use crate::polygon::{ConvexPolygon, MAX_VERTICES};

/// The world-x-y convex polygon of region `region_id` that holds `touchdown_world` (the one
/// nearest it when the touchdown lies in none, as a planner's rounding can leave it a hair
/// outside); `None` when `regions` has no such region, it has no polygon, or none lies within
/// `max_offset_m` of the touchdown: a region of that id so far off is another surface than
/// the one the step was planned on (a restarted perception numbers its regions afresh), and
/// holding the step to it would drag the foothold there.
pub fn region_polygon_world(regions: &PlanarRegions, region_id: u32, touchdown_world: &Vector3<f64>, max_offset_m: f64) -> Option<ConvexPolygon> {
    let region = live(regions).iter().find(|r| r.id == region_id)?;
    let target = touchdown_world.xy();
    let mut best: Option<(f64, ConvexPolygon)> = None;
    for world in world_polygons(region) {
        // Inside a polygon of area the inner distance is positive; a degenerate one only
        // counts as its distance to the target.
        let score = if world.area() > 0.0 { world.inner_distance(target) } else { -(world.project_inside(target, 0.0) - target).norm() };
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, world));
        }
    }
    best.filter(|(score, _)| *score >= -max_offset_m).map(|(_, p)| p)
}

/// The most walls a step keeps ([`walls_near`]).
pub const MAX_WALLS: usize = 2;

/// A step's walls, nearest first.
pub type Walls = [Option<ConvexPolygon>; MAX_WALLS];

/// No walls.
pub const NO_WALLS: Walls = [None; MAX_WALLS];

/// How a step's regions are looked up. Its own: the polygon of the region it names within
/// `max_region_offset_m` of its touchdown ([`region_polygon_world`]). Its walls: those within
/// `reach_m` of its touchdown (in x-y, the polygon's edge lines: a little nearer than the true
/// distance at a corner) whose plane stands more than `rise_m` above it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionQuery {
    /// How far from the touchdown a wall may be, m.
    pub reach_m: f64,
    /// How much higher than the touchdown a surface must be to be a wall, m.
    pub rise_m: f64,
    /// How far (x-y) from the touchdown the step's own region may lie, m.
    pub max_region_offset_m: f64,
}

/// Each region's plane and the radius of its polygons about its origin, found once for all
/// the steps of a plan: [`walls_near`] then passes over the regions too far or too low for a
/// step without transforming a vertex (a plan's 64 steps against 256 regions, in the tick that
/// takes the plan).
pub struct RegionBounds {
    bounds: [RegionBound; MAX_REGIONS],
    len: usize,
}

#[derive(Debug, Clone, Copy)]
struct RegionBound {
    index: usize,
    id: u32,
    origin_world_m: Vector3<f64>,
    normal_world: Vector3<f64>,
    radius_m: f64,
}

impl RegionBounds {
    /// The bounds of every region of `regions` that faces up (a normal within 84 deg of +z).
    pub fn of(regions: &PlanarRegions) -> Self {
        let empty = RegionBound { index: 0, id: 0, origin_world_m: Vector3::zeros(), normal_world: Vector3::z(), radius_m: 0.0 };
        let mut out = Self { bounds: [empty; MAX_REGIONS], len: 0 };
        for (index, region) in live(regions).iter().enumerate() {
            let normal_world = quaternion_xyzw(region.world_pose_region.orientation_xyzw) * Vector3::z();
            if normal_world.z < 0.1 {
                continue;
            }
            let count = (region.polygon_count as usize).min(region.polygons.len());
            let radius_m = region.polygons[..count]
                .iter()
                .flat_map(|p| &p.vertices_region_m[..(p.len as usize).min(p.vertices_region_m.len())])
                .map(|v| f64::from(v[0]).hypot(f64::from(v[1])))
                .fold(0.0, f64::max);
            out.bounds[out.len] = RegionBound { index, id: region.id, origin_world_m: Vector3::from(region.world_pose_region.position_m), normal_world, radius_m };
            out.len += 1;
        }
        out
    }
}

/// The world-x-y convex pieces of the regions other than `region_id` that are walls for a
/// touchdown at `touchdown_world` (`query`), the nearest [`MAX_WALLS`] of them; `bounds` are
/// `regions`' ([`RegionBounds::of`]). A piece over the touchdown is none (the planner put the
/// foot under it: the regions disagree, and the step's own region decides).
pub fn walls_near(regions: &PlanarRegions, bounds: &RegionBounds, region_id: u32, touchdown_world: &Vector3<f64>, query: &RegionQuery) -> Walls {
    let target = touchdown_world.xy();
    let mut walls = NO_WALLS;
    let mut distances = [f64::INFINITY; MAX_WALLS];
    for b in bounds.bounds[..bounds.len].iter().filter(|b| b.id != region_id) {
        // The plane's height over the touchdown (level tops: the same all over).
        let (o, n) = (&b.origin_world_m, &b.normal_world);
        let height = o.z - (n.x * (target.x - o.x) + n.y * (target.y - o.y)) / n.z;
        if height <= touchdown_world.z + query.rise_m || (o.xy() - target).norm() - b.radius_m > query.reach_m {
            continue;
        }
        for world in world_polygons(&regions.regions[b.index]) {
            let d = -world.inner_distance(target);
            if world.area() <= 0.0 || d <= 0.0 || d > query.reach_m {
                continue;
            }
            if let Some(k) = distances.iter().position(|&e| d < e) {
                distances.copy_within(k..MAX_WALLS - 1, k + 1);
                walls.copy_within(k..MAX_WALLS - 1, k + 1);
                distances[k] = d;
                walls[k] = Some(world);
            }
        }
    }
    walls
}

/// The regions `regions` holds.
fn live(regions: &PlanarRegions) -> &[PlanarRegion] {
    &regions.regions[..(regions.len as usize).min(regions.regions.len())]
}

/// Each convex polygon of `region` with a vertex, in world x-y.
fn world_polygons(region: &PlanarRegion) -> impl Iterator<Item = ConvexPolygon> + '_ {
    let pose = &region.world_pose_region;
    let rotation = quaternion_xyzw(pose.orientation_xyzw);
    let origin = Vector3::from(pose.position_m);
    let count = (region.polygon_count as usize).min(region.polygons.len());
    region.polygons[..count].iter().filter(|p| p.len > 0).map(move |polygon| {
        let n = (polygon.len as usize).min(polygon.vertices_region_m.len()).min(MAX_VERTICES);
        let mut points = [Vector2::zeros(); MAX_VERTICES];
        for (p, v) in points.iter_mut().zip(&polygon.vertices_region_m[..n]) {
            *p = (origin + rotation * Vector3::new(f64::from(v[0]), f64::from(v[1]), 0.0)).xy();
        }
        ConvexPolygon::hull(&points[..n])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::Zeroable;
    use shared_types::{Pose, PlanarRegion};

    /// Two unit squares side by side in the region frame, the region turned 90 degrees about
    /// world z and lifted to (1, 2, 0.3).
    fn regions() -> Box<PlanarRegions> {
        let mut all: Box<PlanarRegions> = bytemuck::zeroed_box();
        let mut region = PlanarRegion::zeroed();
        region.id = 7;
        let half = std::f64::consts::FRAC_PI_4;
        region.world_pose_region = Pose { position_m: [1.0, 2.0, 0.3], orientation_xyzw: [0.0, 0.0, half.sin(), half.cos()] };
        region.polygon_count = 2;
        for (k, x0) in [0.0f32, 1.0].into_iter().enumerate() {
            region.polygons[k].len = 4;
            region.polygons[k].vertices_region_m[..4].copy_from_slice(&[[x0, 0.0], [x0 + 1.0, 0.0], [x0 + 1.0, 1.0], [x0, 1.0]]);
        }
        all.regions[0] = region;
        all.len = 1;
        all
    }

    #[test]
    fn the_polygon_under_the_touchdown_comes_back_in_world_x_y() {
        let r = regions();
        // Region point (1.5, 0.5) is world (1 - 0.5, 2 + 1.5): inside the second square.
        let p = region_polygon_world(&r, 7, &Vector3::new(0.5, 3.5, 0.3), 0.05).expect("region 7");
        assert!((p.area() - 1.0).abs() < 1e-9);
        let mut xs: Vec<f64> = p.vertices().iter().map(|v| v.x).collect();
        let mut ys: Vec<f64> = p.vertices().iter().map(|v| v.y).collect();
        xs.sort_by(f64::total_cmp);
        ys.sort_by(f64::total_cmp);
        assert!((xs[0] - 0.0).abs() < 1e-6 && (xs[3] - 1.0).abs() < 1e-6, "{xs:?}");
        assert!((ys[0] - 3.0).abs() < 1e-6 && (ys[3] - 4.0).abs() < 1e-6, "{ys:?}");
        // Region point (0.5, 0.5), world (0.5, 2.5): the first square.
        let q = region_polygon_world(&r, 7, &Vector3::new(0.5, 2.5, 0.3), 0.05).unwrap();
        assert!(q.inner_distance(Vector2::new(0.5, 2.5)) > 0.4);
    }

    #[test]
    fn a_touchdown_just_outside_gets_the_nearest_polygon_and_an_unknown_region_none() {
        let r = regions();
        let p = region_polygon_world(&r, 7, &Vector3::new(0.5, 4.01, 0.3), 0.05).unwrap();
        assert!(p.inner_distance(Vector2::new(0.5, 3.9)) > 0.0, "the second square, nearest the point");
        assert!(region_polygon_world(&r, 8, &Vector3::new(0.5, 3.5, 0.3), 0.05).is_none());
    }

    #[test]
    fn a_region_of_the_steps_id_far_from_its_touchdown_is_not_its_region() {
        let r = regions();
        // The squares span world y 2..4: 0.1 m beyond the far edge is another surface.
        assert!(region_polygon_world(&r, 7, &Vector3::new(0.5, 4.1, 0.3), 0.05).is_none());
        assert!(region_polygon_world(&r, 7, &Vector3::new(0.5, 4.1, 0.3), 0.15).is_some());
    }

    #[test]
    fn the_walls_of_a_step_are_the_higher_regions_within_reach_nearest_first() {
        let mut r = regions();
        // Region 7 is 0.3 m high; add the ground under it (id 1, 0 m) and a ledge 0.32 m high
        // (id 9), each a square of 1 m from (x0, y0) in world x-y.
        let square = |id: u32, x0: f32, y0: f32, z: f64| {
            let mut region = PlanarRegion::zeroed();
            region.id = id;
            region.world_pose_region = Pose { position_m: [0.0, 0.0, z], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
            region.polygon_count = 1;
            region.polygons[0].len = 4;
            region.polygons[0].vertices_region_m[..4].copy_from_slice(&[[x0, y0], [x0 + 1.0, y0], [x0 + 1.0, y0 + 1.0], [x0, y0 + 1.0]]);
            region
        };
        r.regions[1] = square(1, -3.0, -3.0, 0.0);
        r.regions[2] = square(9, 1.05, 3.0, 0.32);
        r.len = 3;
        let query = RegionQuery { reach_m: 0.27, rise_m: 0.03, max_region_offset_m: 0.05 };
        // On the ground 5 cm short of region 7's second square (world x from 0 to 1, y 3 to
        // 4; the first square y 2 to 3, 0.2 m off by its edge lines): both of its squares are
        // walls, nearest first; the ledge 1.1 m off is out of reach, the ground is lower.
        let ground = Vector3::new(-0.05, 3.2, 0.0);
        let bounds = RegionBounds::of(&r);
        let walls = walls_near(&r, &bounds, 1, &ground, &query);
        let d: Vec<f64> = walls.iter().map(|w| -w.as_ref().expect("two walls").inner_distance(ground.xy())).collect();
        assert!((d[0] - 0.05).abs() < 1e-6 && (d[1] - 0.2).abs() < 1e-6, "{d:?}");
        // On region 7 itself nothing near is higher by a riser: the ledge stands 2 cm above it.
        let top = Vector3::new(-0.5, 3.5, 0.3);
        assert_eq!(walls_near(&r, &bounds, 7, &top, &query), NO_WALLS);
        let low = RegionQuery { rise_m: 0.01, reach_m: 2.0, max_region_offset_m: 0.05 };
        assert!(walls_near(&r, &bounds, 7, &top, &low)[0].is_some(), "a lower riser height makes the ledge one");
    }
}
