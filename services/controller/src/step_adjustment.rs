//! Step adjustment and swing speed-up (paper section 5.1.3, eqs 15-18).
//!
//! The DCM error at the end of the current step, predicted with the DCM dynamics, is
//! `e^(omega t_r) (xi - xi_d)` (eq 17); the touchdown moves by `alpha_s` times that (eq 18).
//! The adjustment is rate-limited (a swing foot cannot chase a jumping target) and may be kept
//! on the planar region the step was planned on. Swing speed-up projects the measured DCM onto
//! the plan's current DCM motion to find how far ahead in time the robot is, and lands the
//! foot that much earlier when the error passes a threshold.

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

use crate::foothold_region::{RegionQuery, Walls};
use crate::polygon::ConvexPolygon;

/// Step-adjustment parameters (`[step_adjustment]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepAdjustmentConfig {
    /// Safety factor `alpha_s` of eq 18. IHMC default 1.0.
    pub gain: f64,
    /// Fastest the adjusted touchdown may move, m/s. IHMC default 5.
    pub rate_limit_m_s: f64,
    /// Keep an adjusted touchdown on the planar region its step was planned on, when the plan
    /// names one and the controller has the regions (paper section 6.1). Cairn: on; a plan
    /// that must not move its steps at all switches step adjustment off instead.
    pub constrain_to_region: bool,
    /// Margin kept inside the step's planar region when constrained, m.
    pub region_margin_m: f64,
    /// When constrained, an adjusted touchdown keeps this far (x-y) from every wall near its
    /// step, the polygon of a region standing more than `riser_height_m` above it, or as far
    /// as the planned touchdown was when that is nearer, m. Default 0.07, the streaming
    /// planner's `riser_clearance_m`. Measured on the steps trials without it: step adjustment
    /// moved footholds planned 5-6 cm off a riser 1.8-3.3 cm towards it; a stance shin (0.03
    /// m radius, wider than the 0.025 m foot) then touched the riser's edge, or the next swing
    /// caught it.
    pub riser_clearance_m: f64,
    /// A step is held to the region it names only where a polygon of that region lies within
    /// this (x-y) of its planned touchdown, m: a region of that id farther off is another
    /// surface (a restarted perception numbers its regions afresh: measured, a plan's steps on
    /// the old map's ground, id 2, bound to the new map's region 2 a metre away toppled the
    /// trot). Default 0.05: the planners place steps inside their regions, and a new sweep
    /// moves a region's edge by centimetres.
    pub max_region_offset_m: f64,
    /// A region this much higher than a step's touchdown is a wall for it, m. Default 0.03, the
    /// streaming planner's `riser_height_m` (below it, the swing's ordinary apex clears it).
    pub riser_height_m: f64,
    /// Swing speed-up starts when the DCM error exceeds these, forward and lateral, m. IHMC
    /// defaults 0.08 and 0.06.
    pub speedup_error_threshold_m: [f64; 2],
    /// Swing speed-up never leaves less swing than this, s.
    pub min_swing_remaining_s: f64,
    /// DCM errors up to this size move no step, m; larger ones move it by the excess. Cairn:
    /// 0 (eq 18 as written). Measured in closed loop with `momentum.dcm_kp` 3: without a dead
    /// band, eq 18's `e^(omega t_r)` (about 4 at lift-off of a 0.35 s swing) turned the 2-3 cm
    /// tracking error of an unpushed in-place trot into 10-17 cm adjustments and the robot
    /// walked itself off sideways; 0.04 m stopped that. With the default gain 2 it is not
    /// needed.
    pub dead_band_m: f64,
    /// Largest distance a step is moved from its plan, m. Cairn: 0.2, a third of LLAMA's leg
    /// length. Measured in closed loop, unbounded adjustments after a large push put feet out of
    /// the legs' reach, and the robot fell where it recovered without them. Before the QP knew
    /// the joints' position limits, 0.2 fell on seed 1 of 1-5 under a 450 N x 0.1 s lateral push
    /// at 0.45 m/s (the widened stance drove a stance knee to its stop, both stance feet
    /// unloaded while taken as in contact, and leg odometry's velocity went 0.65 m/s wrong), and
    /// only 0.14-0.15 held every seed. With the braking bound of
    /// `inverse_dynamics_qp.joint_limit_braking_rad_s2`, 0.2 and 0.17 hold seeds 1-10 (peak DCM
    /// error 126-508 mm) and 0.15 falls on seed 1: the larger reach is kept.
    pub max_adjustment_m: f64,
}

impl Default for StepAdjustmentConfig {
    fn default() -> Self {
        Self { gain: 1.0, rate_limit_m_s: 5.0, constrain_to_region: true, region_margin_m: 0.02, riser_clearance_m: 0.07, max_region_offset_m: 0.05, riser_height_m: 0.03, speedup_error_threshold_m: [0.08, 0.06], min_swing_remaining_s: 0.05, dead_band_m: 0.0, max_adjustment_m: 0.2 }
    }
}

/// Eq 18: the touchdown offset for DCM `dcm` against reference `dcm_reference` with `t_remaining_s`
/// left in the swing (horizontal only).
pub fn step_offset(config: &StepAdjustmentConfig, omega: f64, t_remaining_s: f64, dcm: &Vector3<f64>, dcm_reference: &Vector3<f64>) -> Vector2<f64> {
    let e = (dcm - dcm_reference).xy();
    let n = e.norm();
    if n <= config.dead_band_m {
        return Vector2::zeros();
    }
    config.gain * (omega * t_remaining_s.max(0.0)).exp() * e * ((n - config.dead_band_m) / n)
}

/// The adjusted touchdown of one swing leg, held between ticks for the rate limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepAdjuster {
    offset: Vector2<f64>,
}

impl Default for StepAdjuster {
    fn default() -> Self {
        Self { offset: Vector2::zeros() }
    }
}

impl StepAdjuster {
    /// Starts a new swing with no adjustment.
    pub fn reset(&mut self) {
        self.offset = Vector2::zeros();
    }

    /// The adjusted touchdown after a tick of `dt_s`: the planned one moved towards the eq 18
    /// offset at most `rate_limit_m_s * dt_s`, kept inside `region` (region-frame-free: the
    /// region's convex polygon in world x, y) and off `walls` when given. The height stays the
    /// planned one.
    pub fn update(
        &mut self,
        config: &StepAdjustmentConfig,
        dt_s: f64,
        target_offset: Vector2<f64>,
        planned_world: &Vector3<f64>,
        region: Option<&ConvexPolygon>,
        walls: Option<&Walls>,
    ) -> Vector3<f64> {
        let n = target_offset.norm();
        let target_offset = if n > config.max_adjustment_m { target_offset * (config.max_adjustment_m / n) } else { target_offset };
        let step = target_offset - self.offset;
        let max = config.rate_limit_m_s * dt_s;
        let step = if step.norm() > max { step * (max / step.norm()) } else { step };
        self.offset += step;
        let mut xy = planned_world.xy() + self.offset;
        if let Some(r) = region {
            xy = r.project_inside(xy, config.region_margin_m);
        }
        if let Some(walls) = walls {
            xy = off_walls(config, walls, planned_world.xy(), xy);
        }
        self.offset = xy - planned_world.xy();
        Vector3::new(xy.x, xy.y, planned_world.z)
    }
}

/// The region query of `config`: walls within the largest adjustment plus the clearance.
pub fn region_query(config: &StepAdjustmentConfig) -> RegionQuery {
    RegionQuery { reach_m: config.max_adjustment_m + config.riser_clearance_m, rise_m: config.riser_height_m, max_region_offset_m: config.max_region_offset_m }
}

/// Bisection steps of [`off_walls`]: the kept offset to 1/1000 of its length.
const WALL_BISECTIONS: usize = 10;

/// `adjusted` pulled back towards `planned` until it is clear of every wall (each kept
/// `riser_clearance_m` off, or as far as `planned` was if nearer): the largest such fraction
/// of the adjustment, found by bisection (the planned touchdown itself is clear).
fn off_walls(config: &StepAdjustmentConfig, walls: &Walls, planned: Vector2<f64>, adjusted: Vector2<f64>) -> Vector2<f64> {
    let clear = |p: Vector2<f64>| {
        walls.iter().flatten().all(|w| -w.inner_distance(p) >= (-w.inner_distance(planned)).min(config.riser_clearance_m) - 1e-9)
    };
    if clear(adjusted) {
        return adjusted;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..WALL_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if clear(planned + (adjusted - planned) * mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    planned + (adjusted - planned) * lo
}

/// How much earlier to land, s: the time the measured DCM is ahead of the reference along the
/// reference's current motion away from `vrp_reference`, when the error (in the heading frame
/// of `heading_rad`) passes a threshold; 0 otherwise. Never more than leaves
/// `min_swing_remaining_s` of the `t_remaining_s` swing.
pub fn swing_speedup_s(
    config: &StepAdjustmentConfig,
    omega: f64,
    heading_rad: f64,
    t_remaining_s: f64,
    dcm: &Vector3<f64>,
    dcm_reference: &Vector3<f64>,
    vrp_reference: &Vector3<f64>,
) -> f64 {
    let err = (dcm - dcm_reference).xy();
    let (c, s) = (heading_rad.cos(), heading_rad.sin());
    let local = Vector2::new(c * err.x + s * err.y, -s * err.x + c * err.y);
    if local.x.abs() <= config.speedup_error_threshold_m[0] && local.y.abs() <= config.speedup_error_threshold_m[1] {
        return 0.0;
    }
    let along = (dcm_reference - vrp_reference).xy();
    let len = along.norm();
    if len < 1e-6 {
        return 0.0;
    }
    let dir = along / len;
    let measured = (dcm - vrp_reference).xy().dot(&dir);
    if measured <= len {
        return 0.0; // behind the plan: landing early would not help
    }
    let ahead_s = (measured / len).ln() / omega;
    ahead_s.min((t_remaining_s - config.min_swing_remaining_s).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: f64 = 4.04;

    #[test]
    fn the_offset_grows_with_the_time_left_as_the_dcm_dynamics_predict() {
        let cfg = StepAdjustmentConfig { dead_band_m: 0.0, ..Default::default() };
        let e = Vector3::new(0.05, -0.02, 0.0);
        let now = step_offset(&cfg, W, 0.0, &e, &Vector3::zeros());
        assert!((now - Vector2::new(0.05, -0.02)).norm() < 1e-12, "eq 15 at t_r = 0");
        let later = step_offset(&cfg, W, 0.2, &e, &Vector3::zeros());
        assert!((later - Vector2::new(0.05, -0.02) * (W * 0.2f64).exp()).norm() < 1e-12);
        let banded = StepAdjustmentConfig { dead_band_m: 0.04, ..cfg };
        assert_eq!(step_offset(&banded, W, 0.2, &Vector3::new(0.03, 0.0, 0.0), &Vector3::zeros()), Vector2::zeros(), "inside the dead band");
        let out = step_offset(&banded, W, 0.0, &Vector3::new(0.1, 0.0, 0.0), &Vector3::zeros());
        assert!((out - Vector2::new(0.06, 0.0)).norm() < 1e-12, "the excess over the band: {out}");
    }

    #[test]
    fn the_adjustment_is_rate_limited_and_kept_on_its_region() {
        let cfg = StepAdjustmentConfig::default();
        let mut adj = StepAdjuster::default();
        let planned = Vector3::new(1.0, 0.0, 0.1);
        let p = adj.update(&cfg, 0.001, Vector2::new(0.1, 0.0), &planned, None, None);
        assert!((p - Vector3::new(1.005, 0.0, 0.1)).norm() < 1e-12, "5 m/s for 1 ms: 5 mm");
        for _ in 0..100 {
            adj.update(&cfg, 0.001, Vector2::new(0.1, 0.0), &planned, None, None);
        }
        let region = ConvexPolygon::hull(&[Vector2::new(0.9, -0.1), Vector2::new(1.05, -0.1), Vector2::new(1.05, 0.1), Vector2::new(0.9, 0.1)]);
        let p = adj.update(&cfg, 0.001, Vector2::new(0.1, 0.0), &planned, Some(&region), None);
        assert!((p.x - 1.03).abs() < 1e-12, "kept 2 cm inside the block: {p}");
    }

    #[test]
    fn an_adjustment_keeps_off_a_wall_as_far_as_the_clearance_or_the_plan() {
        let cfg = StepAdjustmentConfig::default();
        // A step up 8 cm ahead of the planned touchdown, across the whole way.
        let wall = ConvexPolygon::hull(&[Vector2::new(1.08, -1.0), Vector2::new(2.0, -1.0), Vector2::new(2.0, 1.0), Vector2::new(1.08, 1.0)]);
        let walls = [Some(wall), None];
        let planned = Vector3::new(1.0, 0.0, 0.0);
        let mut adj = StepAdjuster::default();
        let mut p = planned;
        for _ in 0..200 {
            p = adj.update(&cfg, 0.001, Vector2::new(0.1, 0.05), &planned, None, Some(&walls));
        }
        // Towards the wall only to 7 cm from it, along the adjustment's own direction.
        assert!((p.x - (1.08 - cfg.riser_clearance_m)).abs() < 1e-3, "{p}");
        assert!((p.y - 0.5 * (p.x - 1.0)).abs() < 1e-9, "pulled back along the offset: {p}");
        // Away from it the adjustment is free.
        let mut adj = StepAdjuster::default();
        for _ in 0..200 {
            p = adj.update(&cfg, 0.001, Vector2::new(-0.1, 0.0), &planned, None, Some(&walls));
        }
        assert!((p.x - 0.9).abs() < 1e-12, "{p}");
        // A touchdown planned nearer than the clearance keeps its own distance.
        let near = Vector3::new(1.05, 0.0, 0.0);
        let mut adj = StepAdjuster::default();
        for _ in 0..200 {
            p = adj.update(&cfg, 0.001, Vector2::new(0.1, 0.0), &near, None, Some(&walls));
        }
        assert!((p.x - 1.05).abs() < 1e-3, "{p}");
    }

    #[test]
    fn the_swing_speeds_up_only_when_the_dcm_runs_ahead_past_the_threshold() {
        let cfg = StepAdjustmentConfig::default();
        let vrp = Vector3::zeros();
        let reference = Vector3::new(0.1, 0.0, 0.0);
        let small = swing_speedup_s(&cfg, W, 0.0, 0.3, &Vector3::new(0.15, 0.0, 0.0), &reference, &vrp);
        assert_eq!(small, 0.0, "5 cm error is under the 8 cm threshold");
        let far = swing_speedup_s(&cfg, W, 0.0, 0.3, &Vector3::new(0.2, 0.0, 0.0), &reference, &vrp);
        assert!((far - 2f64.ln() / W).abs() < 1e-12, "twice as far from the VRP: ln 2 / omega ahead");
        let behind = swing_speedup_s(&cfg, W, 0.0, 0.3, &Vector3::new(-0.1, 0.0, 0.0), &reference, &vrp);
        assert_eq!(behind, 0.0);
        let capped = swing_speedup_s(&cfg, W, 0.0, 0.1, &Vector3::new(1.0, 0.0, 0.0), &reference, &vrp);
        assert!((capped - 0.05).abs() < 1e-12);
    }
}
