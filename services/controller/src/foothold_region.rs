//! The planar region a footstep was planned on, as the polygon step adjustment must keep the
//! adjusted touchdown in (paper section 6.1: "step adjustment can be constrained to be within
//! the planar region the step was planned over").
//!
//! A region is a plane with a convex decomposition of its hull, in the region's own frame. The
//! controller adjusts touchdowns horizontally, so the polygon that matters is the convex piece
//! under the planned touchdown, its vertices taken to world and projected on the ground plane
//! (a convex polygon stays convex under that affine map). Resolved once per plan, not per tick.

use cairn_robots::model::quaternion_xyzw;
use nalgebra::{Vector2, Vector3};
use shared_types::PlanarRegions;

use crate::polygon::{ConvexPolygon, MAX_VERTICES};

/// The world-x-y convex polygon of region `region_id` that holds `touchdown_world` (the one
/// nearest it when the touchdown lies in none, as a planner's rounding can leave it a hair
/// outside); `None` when `regions` has no such region or it has no polygon.
pub fn region_polygon_world(regions: &PlanarRegions, region_id: u32, touchdown_world: &Vector3<f64>) -> Option<ConvexPolygon> {
    let region = regions.regions[..(regions.len as usize).min(regions.regions.len())].iter().find(|r| r.id == region_id)?;
    let pose = &region.world_pose_region;
    let rotation = quaternion_xyzw(pose.orientation_xyzw);
    let origin = Vector3::from(pose.position_m);
    let target = touchdown_world.xy();
    let count = (region.polygon_count as usize).min(region.polygons.len());
    let mut best: Option<(f64, ConvexPolygon)> = None;
    for polygon in &region.polygons[..count] {
        let n = (polygon.len as usize).min(polygon.vertices_region_m.len()).min(MAX_VERTICES);
        if n == 0 {
            continue;
        }
        let mut points = [Vector2::zeros(); MAX_VERTICES];
        for (p, v) in points.iter_mut().zip(&polygon.vertices_region_m[..n]) {
            *p = (origin + rotation * Vector3::new(f64::from(v[0]), f64::from(v[1]), 0.0)).xy();
        }
        let world = ConvexPolygon::hull(&points[..n]);
        // Inside a polygon of area the inner distance is positive; a degenerate one only
        // counts as its distance to the target.
        let score = if world.area() > 0.0 { world.inner_distance(target) } else { -(world.project_inside(target, 0.0) - target).norm() };
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, world));
        }
    }
    best.map(|(_, p)| p)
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
        let p = region_polygon_world(&r, 7, &Vector3::new(0.5, 3.5, 0.3)).expect("region 7");
        assert!((p.area() - 1.0).abs() < 1e-9);
        let mut xs: Vec<f64> = p.vertices().iter().map(|v| v.x).collect();
        let mut ys: Vec<f64> = p.vertices().iter().map(|v| v.y).collect();
        xs.sort_by(f64::total_cmp);
        ys.sort_by(f64::total_cmp);
        assert!((xs[0] - 0.0).abs() < 1e-6 && (xs[3] - 1.0).abs() < 1e-6, "{xs:?}");
        assert!((ys[0] - 3.0).abs() < 1e-6 && (ys[3] - 4.0).abs() < 1e-6, "{ys:?}");
        // Region point (0.5, 0.5), world (0.5, 2.5): the first square.
        let q = region_polygon_world(&r, 7, &Vector3::new(0.5, 2.5, 0.3)).unwrap();
        assert!(q.inner_distance(Vector2::new(0.5, 2.5)) > 0.4);
    }

    #[test]
    fn a_touchdown_just_outside_gets_the_nearest_polygon_and_an_unknown_region_none() {
        let r = regions();
        let p = region_polygon_world(&r, 7, &Vector3::new(0.5, 4.01, 0.3)).unwrap();
        assert!(p.inner_distance(Vector2::new(0.5, 3.9)) > 0.0, "the second square, nearest the point");
        assert!(region_polygon_world(&r, 8, &Vector3::new(0.5, 3.5, 0.3)).is_none());
    }
}
