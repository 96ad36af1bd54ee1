//! The sphere each foot touches the ground with, as the robot describes it.
//!
//! Owns the choice, per foot, in this order: the robot TOML's `collision.foot_radius_m` (a
//! sphere whose lowest point, along the direction from the foot's body origin to the foot
//! frame, is the foot frame), else the URDF sphere on the foot's body that holds the foot frame
//! (inside or on its surface; the nearest centre if several do), else none. The simulator gives
//! a foot without one its own default sphere; the controller's leg odometry uses the sphere to
//! account for the foot rolling on the ground while it stands.

use nalgebra::Vector3;

use crate::collision::CollisionGeometry;
use crate::config::Robot;

/// Relative slack on "the foot frame lies in the sphere": the frame is usually on its surface.
const ON_SURFACE_TOLERANCE: f64 = 1e-9;

/// A foot's sphere on the body that carries the foot frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootSphere {
    /// Centre in the body frame, m.
    pub centre_body_m: Vector3<f64>,
    /// Radius, m.
    pub radius_m: f64,
}

/// The sphere of `radius_m` whose lowest point is the foot frame at `foot_body_m` (in its
/// body's frame), "down" being from the body origin (the knee, on a shin) to the foot; straight
/// up the body's z when the foot frame is the body origin.
pub fn sphere_below_frame(foot_body_m: &Vector3<f64>, radius_m: f64) -> FootSphere {
    let length = foot_body_m.norm();
    // Written as a multiplication by the reciprocal, as the simulator's vector type normalises,
    // so both place the same sphere to the last bit.
    let up = if length > 0.0 { -(foot_body_m * (1.0 / length)) } else { Vector3::z() };
    FootSphere { centre_body_m: foot_body_m + up * radius_m, radius_m }
}

/// The sphere of foot `k` (in the robot config's foot order), or `None` when neither the robot
/// TOML nor the URDF gives one (or `k` is not a foot).
pub fn foot_sphere(robot: &Robot, k: usize) -> Option<FootSphere> {
    let frame = &robot.model.frames[*robot.foot_frames.get(k)?];
    let at = frame.body_X_frame.translation;
    if let Some(r) = robot.config.collision.foot_radius_m {
        return Some(sphere_below_frame(&at, r));
    }
    robot
        .collisions
        .iter()
        .filter(|s| s.body == frame.body)
        .filter_map(|s| match s.geometry {
            CollisionGeometry::Sphere { radius_m } => Some(FootSphere { centre_body_m: s.body_X_shape.translation, radius_m }),
            _ => None,
        })
        .map(|f| ((f.centre_body_m - at).norm(), f))
        .filter(|(d, f)| *d <= f.radius_m * (1.0 + ON_SURFACE_TOLERANCE))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, f)| f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load_robot;

    fn load(name: &str) -> Robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("{name}/{name}.toml"));
        load_robot(&path, None).unwrap_or_else(|e| panic!("{name} loads: {e}"))
    }

    #[test]
    fn a_sphere_below_a_frame_has_its_lowest_point_there() {
        let s = sphere_below_frame(&Vector3::new(0.0, 0.0, -0.4), 0.025);
        assert_eq!(s.centre_body_m, Vector3::new(0.0, 0.0, -0.375));
        assert_eq!(sphere_below_frame(&Vector3::zeros(), 0.02).centre_body_m, Vector3::new(0.0, 0.0, 0.02));
    }

    #[test]
    fn llama_gives_its_foot_radius_and_anymal_its_urdf_spheres() {
        let llama = load("llama");
        for k in 0..4 {
            let s = foot_sphere(&llama, k).expect("llama's feet are spheres");
            assert_eq!(s.radius_m, 0.025);
        }
        let anymal = load("anymal_c");
        for k in 0..4 {
            let s = foot_sphere(&anymal, k).expect("anymal's URDF has foot spheres");
            let at = anymal.model.frames[anymal.foot_frames[k]].body_X_frame.translation;
            assert_eq!(s.radius_m, 0.03);
            assert!(((s.centre_body_m - at).norm() - 0.03).abs() < 1e-12);
        }
        assert_eq!(foot_sphere(&anymal, 4), None);
    }

    #[test]
    fn a_urdf_sphere_that_does_not_hold_the_foot_frame_is_not_the_foot() {
        let mut anymal = load("anymal_c");
        let f = anymal.foot_frames[0];
        anymal.model.frames[f].body_X_frame.translation -= Vector3::new(0.0, 0.0, 0.1);
        assert_eq!(foot_sphere(&anymal, 0), None);
    }
}
