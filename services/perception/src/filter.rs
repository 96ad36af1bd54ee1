//! The first stage: one sweep's points, in the sensor frame, become the world points worth
//! integrating. Dropped are returns outside the trusted range, mixed ("flying") returns at
//! depth discontinuities, and returns off the robot itself.
//!
//! Mixed returns: where a beam's footprint straddles a depth edge, the receiver reports a
//! range between the two surfaces. In a sweep whose points keep the scanner's order (beam
//! after beam along a line), such a return agrees with neither side of the line: the range
//! the two returns before it predict, and the two after it, are both off by more than the
//! jump tolerance. It is dropped. A return at an edge agrees with its own side and is kept,
//! and so is a surface seen at a grazing angle, whose range grows steadily beam to beam. Unordered clouds (files) skip this test; isolated
//! points then fail the normal stage's consensus instead.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::Deserialize;

use crate::config_check::{check_range, PerceptionConfigError};

/// The filter's settings (`[filter]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// Returns nearer than this are dropped, m. Default 0.3 (the sensor's housing and mount).
    pub range_min_m: f64,
    /// Returns farther than this are dropped, m. Default 8: beyond it the ground is seen at
    /// under 7 deg from a 1 m high sensor and a 0.25 deg beam step spaces points 3.5 cm apart,
    /// coarser than the 2 cm map.
    pub range_max_m: f64,
    /// How far a return may lie from the range its line predicts on either side before it
    /// counts as mixed, m; the larger of this and `jump_per_m` times the range. Default 0.015:
    /// one and a half sigma of the UTM-30LX's 1 cm range noise. Looser, a mixed return a few
    /// centimetres off an edge joins that surface's region and stretches it over the gap (the
    /// static course sweeps measured 4-5 cm overhangs at 0.03); a good return is dropped only
    /// when both sides disagree with it.
    pub jump_m: f64,
    /// Range-proportional part of the tolerance. Default 0.0025 (it takes over beyond 6 m,
    /// where a real scanner's noise grows).
    pub jump_per_m: f64,
    /// Two consecutive returns whose directions differ by less than this are beam
    /// neighbours, deg. Default 0.6 (a little over two 0.25 deg steps, so one dropout between
    /// them still counts).
    pub neighbour_max_angle_deg: f64,
    /// The robot's body in its base frame, dropped from every sweep: lower corner, m.
    /// Default LLAMA's body and thighs: 0.75 m behind the base to 0.7 m ahead, 0.4 m a side,
    /// 0.42 m below the base (17 cm above the ground at the nominal 0.59 m height) to 0.35 m
    /// above it.
    pub body_min_base_m: [f64; 3],
    /// Upper corner of the body box, m (see `body_min_base_m`).
    pub body_max_base_m: [f64; 3],
    /// Returns within this of an estimated foot are dropped (the foot and shin), m. Default
    /// 0.12.
    pub foot_radius_m: f64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            range_min_m: 0.3,
            range_max_m: 8.0,
            jump_m: 0.015,
            jump_per_m: 0.0025,
            neighbour_max_angle_deg: 0.6,
            body_min_base_m: [-0.75, -0.4, -0.42],
            body_max_base_m: [0.7, 0.4, 0.35],
            foot_radius_m: 0.12,
        }
    }
}

impl FilterConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("filter.range_min_m", self.range_min_m, 0.0, 100.0)?;
        check_range("filter.range_max_m", self.range_max_m, 0.1, 1000.0)?;
        if self.range_max_m <= self.range_min_m {
            return Err(PerceptionConfigError::Inconsistent { key: "filter.range_max_m", why: "must exceed range_min_m".into() });
        }
        check_range("filter.jump_m", self.jump_m, 0.001, 1.0)?;
        check_range("filter.jump_per_m", self.jump_per_m, 0.0, 1.0)?;
        check_range("filter.neighbour_max_angle_deg", self.neighbour_max_angle_deg, 0.01, 10.0)?;
        check_range("filter.foot_radius_m", self.foot_radius_m, 0.0, 1.0)?;
        for k in 0..3 {
            check_range("filter.body_min_base_m", self.body_min_base_m[k], -10.0, 10.0)?;
            check_range("filter.body_max_base_m", self.body_max_base_m[k], -10.0, 10.0)?;
            if self.body_max_base_m[k] < self.body_min_base_m[k] {
                return Err(PerceptionConfigError::Inconsistent { key: "filter.body_max_base_m", why: "must not be below body_min_base_m".into() });
            }
        }
        Ok(())
    }
}

/// Where the robot was when the sweep was taken, to drop its own returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// The base's pose in the world.
    pub world_pose_base: Isometry3<f64>,
    /// Foot positions, world frame, m.
    pub feet_world_m: [Vector3<f64>; 4],
}

/// Points each filter dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FilterCounts {
    /// Outside `[range_min_m, range_max_m]`.
    pub range: usize,
    /// Mixed returns at depth edges.
    pub mixed: usize,
    /// On the robot.
    pub body: usize,
}

/// Filters `points_sensor` (x, y, z, intensity in the sensor frame; finite: the caller has
/// validated them) taken from `world_pose_sensor`, appending the kept points in the world
/// frame to `out`. `ordered`: the points are in scan order (see the module doc).
pub fn filter_sweep(config: &FilterConfig, points_sensor: &[[f32; 4]], ordered: bool, world_pose_sensor: &Isometry3<f64>, body: Option<&Body>, out: &mut Vec<Vector3<f32>>) -> FilterCounts {
    let mut counts = FilterCounts::default();
    let cos_neighbour = config.neighbour_max_angle_deg.to_radians().cos() as f32;
    let base_from_world = body.map(|b| b.world_pose_base.inverse());
    let (lo, hi) = (Vector3::from(config.body_min_base_m), Vector3::from(config.body_max_base_m));
    let foot_r2 = config.foot_radius_m * config.foot_radius_m;
    for (i, p) in points_sensor.iter().enumerate() {
        let r = Vector3::new(p[0], p[1], p[2]).norm();
        if f64::from(r) < config.range_min_m || f64::from(r) > config.range_max_m {
            counts.range += 1;
            continue;
        }
        if ordered && is_mixed(points_sensor, i, r, config, cos_neighbour) {
            counts.mixed += 1;
            continue;
        }
        let w = world_pose_sensor * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        if let (Some(b), Some(inv)) = (body, &base_from_world) {
            let pb = inv * w;
            let inside = (0..3).all(|k| pb[k] >= lo[k] && pb[k] <= hi[k]);
            if inside || b.feet_world_m.iter().any(|f| (w.coords - f).norm_squared() <= foot_r2) {
                counts.body += 1;
                continue;
            }
        }
        out.push(w.coords.cast::<f32>());
    }
    counts
}

/// Whether return `i` (range `r`) agrees with neither side of its line: each side predicts
/// its range by extending the two returns before it (a plane seen at any angle changes range
/// almost linearly over a few beams); a mixed return sits off both. A side counts only when
/// its two returns are beam neighbours; a return with no side to judge by is kept.
fn is_mixed(points: &[[f32; 4]], i: usize, r: f32, config: &FilterConfig, cos_neighbour: f32) -> bool {
    let dir_range = |k: usize| {
        let p = points[k];
        let v = Vector3::new(p[0], p[1], p[2]);
        let n = v.norm();
        (v / n.max(1e-9), n)
    };
    let (d, _) = dir_range(i);
    let tolerance = (config.jump_m as f32).max(config.jump_per_m as f32 * r);
    // The range side `a` (next to i) and `b` (beyond it) predict for i.
    let predict = |a: Option<usize>, b: Option<usize>| {
        let (a, b) = (a.filter(|&a| a < points.len())?, b.filter(|&b| b < points.len())?);
        let ((da, ra), (db, rb)) = (dir_range(a), dir_range(b));
        (da.dot(&d) >= cos_neighbour && db.dot(&da) >= cos_neighbour).then_some(2.0 * ra - rb)
    };
    let left = predict(i.checked_sub(1), i.checked_sub(2));
    let right = predict(Some(i + 1), Some(i + 2));
    let agrees = |p: Option<f32>| p.map(|p| (p - r).abs() <= tolerance);
    match (agrees(left), agrees(right)) {
        (None, None) => false,
        (l, r) => l != Some(true) && r != Some(true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line of beams over a floor 1 m below the sensor, with a step up (a box top at z
    /// -0.7) beyond x 1 m, and one mixed return between the two at the edge.
    fn line_over_a_step() -> (Vec<[f32; 4]>, usize) {
        let mut pts = Vec::new();
        let mut mixed_at = 0;
        for k in 0..400 {
            let a = (20.0 + k as f64 * 0.25).to_radians(); // from below, forward
            let dir = Vector3::new(a.sin(), 0.0, -a.cos());
            let floor = 1.0 / a.cos();
            let top = 0.7 / a.cos();
            let r = if dir.x * top >= 1.0 { top } else { floor };
            let prev_box = k > 0 && {
                let b = (20.0 + (k - 1) as f64 * 0.25).to_radians();
                b.sin() * 0.7 / b.cos() >= 1.0
            };
            let r = if prev_box != (dir.x * top >= 1.0) && mixed_at == 0 && k > 0 {
                mixed_at = pts.len();
                0.5 * (top + floor)
            } else {
                r
            };
            // Down to 10 deg of grazing: beyond, the range's curvature over two beams passes
            // the tolerance and a plane is no longer told from a mixed return.
            if a.to_degrees() <= 80.0 {
                let p = dir * r;
                pts.push([p.x as f32, p.y as f32, p.z as f32, 1.0]);
            }
        }
        (pts, mixed_at)
    }

    #[test]
    fn a_mixed_return_at_an_edge_is_dropped_and_the_surfaces_kept() {
        let (pts, mixed_at) = line_over_a_step();
        assert!(mixed_at > 0);
        let mut out = Vec::new();
        let c = filter_sweep(&FilterConfig::default(), &pts, true, &Isometry3::identity(), None, &mut out);
        assert_eq!(c.mixed, 1, "only the mixed return, though the floor is seen down to 10 deg");
        let m = pts[mixed_at];
        assert!(!out.iter().any(|p| (p.x - m[0]).abs() < 1e-6 && (p.z - m[2]).abs() < 1e-6));
        assert!(out.iter().all(|p| (p.z + 1.0).abs() < 1e-3 || (p.z + 0.7).abs() < 1e-3), "every kept point on the floor or the top");
        // Unordered, it is kept.
        out.clear();
        let c = filter_sweep(&FilterConfig::default(), &pts, false, &Isometry3::identity(), None, &mut out);
        assert_eq!(c.mixed, 0);
    }

    #[test]
    fn range_and_body_filters_drop_their_points() {
        let cfg = FilterConfig::default();
        let pts = [[0.1, 0.0, 0.0, 1.0], [9.0, 0.0, 0.0, 1.0], [0.5, 0.0, 0.0, 1.0], [3.0, 0.0, -0.5, 1.0], [2.0, 2.0, -0.59, 1.0]];
        let body = Body { world_pose_base: Isometry3::translation(0.0, 0.0, 0.0), feet_world_m: [Vector3::new(2.0, 2.0, -0.6); 4] };
        let mut out = Vec::new();
        let c = filter_sweep(&cfg, &pts, false, &Isometry3::identity(), Some(&body), &mut out);
        assert_eq!((c.range, c.body), (2, 2), "0.1 m and 9 m out of range; (0.5, 0, 0) in the body box, (2, 2, -0.59) by a foot");
        assert_eq!(out, vec![Vector3::new(3.0, 0.0, -0.5)]);
    }

    #[test]
    fn points_are_moved_into_the_world() {
        let pose = Isometry3::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let mut out = Vec::new();
        filter_sweep(&FilterConfig::default(), &[[1.0, 0.0, 0.0, 1.0]], false, &pose, None, &mut out);
        assert!((out[0] - Vector3::new(1.0, 3.0, 3.0)).norm() < 1e-6);
    }
}
