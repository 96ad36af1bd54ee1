//! A stance (four footholds) and the robot geometry the checks place the body with: the X-Gait
//! rectangle, where the base sits relative to the rectangle's centre, and the leg-clearance
//! rule.
//!
//! The body pose of a stance: x-y at the feet's centroid moved by the base's offset from the
//! rectangle centre (LLAMA: the base is 0.045 m behind it, its feet standing 0.045 m ahead of
//! their hips), yaw the node's, pitch and roll from the front-hind and left-right height
//! differences of the feet, and the base the nominal height above the feet's mean along the
//! tilted body z.

use nalgebra::{Rotation2, UnitQuaternion, Vector2, Vector3};

use cairn_robots::config::Robot;
use cairn_robots::leg_clearance::{LegClearance, LegClearanceBuildError, LegShapes};
use cairn_robots::nominal::nominal_feet_base_m;

use crate::xgait::{is_front, is_left, XGaitConfig, XGaitRectangle, LEGS};

/// Four footholds, world, by quadrant (FL, FR, HL, HR).
pub type Feet = [Vector3<f64>; LEGS];

/// The x-y centroid of `feet`.
pub fn centre_xy(feet: &Feet) -> Vector2<f64> {
    feet.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / LEGS as f64
}

/// The mean height of `feet`, m.
pub fn mean_z(feet: &Feet) -> f64 {
    feet.iter().map(|f| f.z).sum::<f64>() / LEGS as f64
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

/// Why a [`StepModel`] could not be built for a robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepModelBuildError {
    /// The robot has not four feet (or its nominal stance could not be evaluated).
    #[error("the robot has {0} feet, the planner needs 4")]
    Feet(usize),
    /// The leg-clearance rule could not be built.
    #[error(transparent)]
    Legs(#[from] LegClearanceBuildError),
}

/// The robot as the step checks see it.
#[derive(Debug, Clone)]
pub struct StepModel {
    /// The preferred stance.
    pub rectangle: XGaitRectangle,
    /// The base's position relative to the rectangle's centre on the feet's plane, body frame,
    /// m (LLAMA: -0.045, 0, 0.5942).
    pub base_from_centre_body_m: Vector3<f64>,
    /// The shin and thigh collision rule.
    pub legs: LegClearance,
}

impl StepModel {
    /// The model of `robot`: its nominal feet ([`nominal_feet_base_m`]) give the rectangle
    /// where `xgait` leaves it open, and the base offset.
    pub fn of(robot: &Robot, xgait: &XGaitConfig) -> Result<Self, StepModelBuildError> {
        let nominal = nominal_feet_base_m(robot);
        let feet: [Vector3<f64>; LEGS] = nominal.as_slice().try_into().map_err(|_| StepModelBuildError::Feet(nominal.len()))?;
        let rectangle = XGaitRectangle::of(xgait, &feet.map(|f| f.xy()));
        let centre = feet.iter().sum::<Vector3<f64>>() / LEGS as f64;
        let legs = LegClearance::new(robot, LegShapes::default())?;
        Ok(Self { rectangle, base_from_centre_body_m: -centre, legs })
    }

    /// The body pose of `feet` with body yaw `yaw_rad` (module docs): base position, world,
    /// and orientation.
    pub fn body_pose(&self, feet: &Feet, yaw_rad: f64) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let mean = |pick: fn(usize) -> bool| {
            let (sum, n) = (0..LEGS).filter(|&k| pick(k)).fold((0.0, 0.0), |(s, n), k| (s + feet[k].z, n + 1.0));
            sum / n
        };
        let front_up = mean(is_front) - mean(|k| !is_front(k));
        let left_up = mean(is_left) - mean(|k| !is_left(k));
        let pitch = -front_up.atan2(self.rectangle.length_m);
        let roll = left_up.atan2(self.rectangle.width_m);
        let orientation = UnitQuaternion::from_euler_angles(roll, pitch, yaw_rad);
        let c = centre_xy(feet);
        let base = Vector3::new(c.x, c.y, mean_z(feet)) + orientation * self.base_from_centre_body_m;
        (base, orientation)
    }

    /// Quadrant `q`'s X-Gait vertex, world x-y, for a rectangle centred at `centre` turned by
    /// `yaw_rad`.
    pub fn vertex_world(&self, centre: Vector2<f64>, yaw_rad: f64, q: usize) -> Vector2<f64> {
        centre + Rotation2::new(yaw_rad) * self.rectangle.vertex_body(q)
    }

    /// Each foot's x-y distance from its X-Gait vertex around the feet's centroid, m.
    pub fn xgait_deviation(&self, feet: &Feet, yaw_rad: f64) -> [f64; LEGS] {
        let c = centre_xy(feet);
        std::array::from_fn(|k| (feet[k].xy() - self.vertex_world(c, yaw_rad, k)).norm())
    }
}
