//! The ground plane under the robot, estimated from its footholds (paper section 6: on the
//! slope "the ground plane is estimated from the feet"), and the body orientation and height
//! rate that follow it.
//!
//! Each tick the least-squares plane `z = h + s_x x + s_y y` through the four footholds (a
//! stance foot where it stands, a swinging foot where it will land) gives the terrain's slope;
//! a first-order filter smooths it, since a foothold jumps from where the foot stood to where
//! it will land at every lift-off. The body's orientation target is the heading tilted by
//! `body_tilt_fraction` of that slope: on a ramp the legs then keep their nominal lengths
//! instead of the front legs folding and the hind legs straightening. The slope also gives the
//! rate at which the ground under a moving CoM rises, the body-height rate to track, and the
//! plane's height under the CoM, the support the body height is measured from.
//!
//! **Why the plane and not the stance feet.** The plane runs through the swinging feet's
//! landings, so the body starts to descend at the lift-off of a foot stepping down, not after
//! its touchdown. Measured on the steps trials (`cairn trial steps-trot-0.15-a/b/c`, seeds
//! 1-5) with the height over the mean of the stance feet: a hind leg stepping down 14 cm, the
//! front feet already down, found the body still 3-4 cm above its reference (which had only
//! dropped at the front feet's touchdowns), reached straight, and hung 3-4 cm over the lower
//! level past its touchdown time; 4 runs of 15 fell. With the plane, 15 of 15 hold.

use nalgebra::{UnitQuaternion, Vector2, Vector3};
use serde::Deserialize;

use crate::contact::LEGS;

/// Ground-plane estimation (`[ground_plane]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundPlaneConfig {
    /// Time constant of the slope filter, s. Cairn: 0.4: half a trot cycle, so the jump of a
    /// foothold at each lift-off turns the body over a few steps instead of jerking it.
    pub time_constant_s: f64,
    /// Fraction of the ground's slope the body's pitch and roll follow, 0 to 1. Cairn: 1
    /// (IHMC's quadruped pitches its body with the estimated ground plane). Measured on the
    /// 8 deg slope (trotting up at 0.25 m/s) with 0, a level target: the body ended pitched
    /// 7 deg nose-down against the rise, the front hip pitch joints reached their 1.22 rad
    /// limit, and the impact of the stop threw the robot.
    pub body_tilt_fraction: f64,
}

impl Default for GroundPlaneConfig {
    fn default() -> Self {
        Self { time_constant_s: 0.4, body_tilt_fraction: 1.0 }
    }
}

/// The slope `(dz/dx, dz/dy)` of the least-squares plane through `points`, world; `None` when
/// they do not span a plane.
pub fn fit_slope(points: &[Vector3<f64>; LEGS]) -> Option<Vector2<f64>> {
    cairn_robots::ground_fit::fit_plane(points).map(|(_, slope)| slope)
}

/// The filtered ground slope, and the footholds' centre of the last update.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundPlane {
    slope: Vector2<f64>,
    centre_world_m: Vector3<f64>,
}

impl GroundPlane {
    /// Level ground (entering balance).
    pub fn reset(&mut self) {
        self.slope = Vector2::zeros();
    }

    /// The filtered slope, `(dz/dx, dz/dy)`, world.
    pub fn slope(&self) -> Vector2<f64> {
        self.slope
    }

    /// One tick of `dt_s` towards the plane through `footholds` (the slope kept when they span
    /// none); their centre is taken as it is.
    pub fn update(&mut self, config: &GroundPlaneConfig, dt_s: f64, footholds: &[Vector3<f64>; LEGS]) {
        self.centre_world_m = footholds.iter().sum::<Vector3<f64>>() / LEGS as f64;
        if let Some(s) = fit_slope(footholds) {
            let gain = 1.0 - (-dt_s / config.time_constant_s.max(1e-9)).exp();
            self.slope += (s - self.slope) * gain;
        }
    }

    /// The body orientation target: `heading_rad` about world z, pitched and rolled by
    /// `body_tilt_fraction` of the slope read in the heading frame (nose up where the ground
    /// rises ahead).
    pub fn body_orientation(&self, config: &GroundPlaneConfig, heading_rad: f64) -> UnitQuaternion<f64> {
        let (sin, cos) = heading_rad.sin_cos();
        let ahead = cos * self.slope.x + sin * self.slope.y;
        let left = -sin * self.slope.x + cos * self.slope.y;
        let k = config.body_tilt_fraction;
        // Rz(yaw) Ry(pitch) Rx(roll): a negative pitch lifts the body's x axis.
        UnitQuaternion::from_euler_angles((k * left).atan(), -(k * ahead).atan(), heading_rad)
    }

    /// The height under `point_world` of the plane through the last update's footholds' centre
    /// with the filtered slope, world.
    pub fn height_under_m(&self, point_world: &Vector3<f64>) -> f64 {
        let c = &self.centre_world_m;
        c.z + self.slope.dot(&(point_world.xy() - c.xy()))
    }

    /// How fast the ground under a point moving at `velocity_world` rises, m/s.
    pub fn rise_rate_m_s(&self, velocity_world: &Vector3<f64>) -> f64 {
        self.slope.dot(&velocity_world.xy())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stance_on(slope_x: f64, slope_y: f64) -> [Vector3<f64>; LEGS] {
        [(0.45, 0.27), (0.45, -0.27), (-0.6, 0.27), (-0.6, -0.27)].map(|(x, y)| Vector3::new(x + 2.0, y, 0.3 + slope_x * (x + 2.0) + slope_y * y))
    }

    #[test]
    fn the_plane_through_four_feet_on_a_ramp_has_the_ramps_slope() {
        let tan8 = 8f64.to_radians().tan();
        let s = fit_slope(&stance_on(tan8, -0.05)).expect("a plane");
        assert!((s - Vector2::new(tan8, -0.05)).norm() < 1e-12, "{s}");
        let line = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.1), Vector3::new(2.0, 0.0, 0.2), Vector3::new(3.0, 0.0, 0.3)];
        assert_eq!(fit_slope(&line), None, "feet on a line span no plane");
    }

    #[test]
    fn the_body_pitches_nose_up_on_a_rising_ramp_over_the_filter_time() {
        let config = GroundPlaneConfig::default();
        let mut g = GroundPlane::default();
        let tan8 = 8f64.to_radians().tan();
        for _ in 0..400 {
            g.update(&config, 0.001, &stance_on(tan8, 0.0));
        }
        assert!((g.slope().x - tan8 * (1.0 - (-1.0f64).exp())).abs() < 1e-6, "one time constant: {}", g.slope());
        for _ in 0..4000 {
            g.update(&config, 0.001, &stance_on(tan8, 0.0));
        }
        let body_x = g.body_orientation(&config, 0.0) * Vector3::x();
        assert!((body_x.z.atan2(body_x.x) - 8f64.to_radians()).abs() < 1e-4, "the nose rises with the ramp: {body_x}");
        // Walking across the ramp at heading 90 deg, the ground rises to the body's right.
        let body_y = g.body_orientation(&config, std::f64::consts::FRAC_PI_2) * Vector3::y();
        assert!((body_y.z + 8f64.to_radians().sin()).abs() < 1e-4 && body_y.x < -0.9, "right side up: {body_y}");
        assert!((g.rise_rate_m_s(&Vector3::new(0.25, 0.0, 0.0)) - 0.25 * tan8).abs() < 1e-4);
    }

    #[test]
    fn the_support_under_the_com_drops_with_a_landing_below_the_stance() {
        let config = GroundPlaneConfig::default();
        let mut g = GroundPlane::default();
        let mut feet = stance_on(0.0, 0.0);
        g.update(&config, 0.001, &feet);
        let com = Vector3::new(1.9, 0.0, 1.0);
        assert!((g.height_under_m(&com) - 0.3).abs() < 1e-12);
        // A hind foot's landing 14 cm down lowers the support by a quarter of it at once (no
        // time passing, the slope stays level).
        feet[3].z -= 0.14;
        g.update(&config, 0.0, &feet);
        assert!((g.height_under_m(&com) - (0.3 - 0.035)).abs() < 1e-12);
        // On a ramp the support follows the slope to under the CoM, ahead of the feet's mean.
        let tan8 = 8f64.to_radians().tan();
        for _ in 0..10_000 {
            g.update(&config, 0.001, &stance_on(tan8, 0.0));
        }
        let under = 0.3 + tan8 * com.x;
        assert!((g.height_under_m(&com) - under).abs() < 1e-9, "{} against {under}", g.height_under_m(&com));
    }

    #[test]
    fn on_level_ground_the_target_is_the_heading_alone() {
        let config = GroundPlaneConfig::default();
        let mut g = GroundPlane::default();
        g.update(&config, 0.001, &stance_on(0.0, 0.0));
        let q = g.body_orientation(&config, 0.3);
        assert!(q.angle_to(&UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3)) < 1e-12);
    }
}
