//! The robot's nominal stance (its config's `[nominal_stance]`) as a configuration and as foot
//! positions: the stance the X-Gait rectangle defaults to.

use nalgebra::Vector3;

use crate::config::Robot;
use crate::data::Data;
use crate::forward_kinematics::{forward_kinematics, update_frame_placements};

/// The nominal stance's configuration: base at the origin, level, `base_height_m` up; joints
/// at `joint_positions_rad` (a joint the config does not name stays at its neutral value).
pub fn nominal_q(robot: &Robot) -> Vec<f64> {
    let model = &robot.model;
    let mut q = model.neutral();
    q[2] = robot.config.nominal_stance.base_height_m;
    for (name, &value) in &robot.config.nominal_stance.joint_positions_rad {
        if let Some(body) = model.body_of_joint(name) {
            q[model.bodies[body].idx_q] = value;
        }
    }
    q
}

/// Each foot at the nominal stance relative to the base, base frame (the base level at the
/// origin), in the config's foot order.
pub fn nominal_feet_base_m(robot: &Robot) -> Vec<Vector3<f64>> {
    let q = nominal_q(robot);
    let mut data = Data::new(&robot.model);
    // The nominal stance was validated against the model when the robot loaded.
    if forward_kinematics(&robot.model, &mut data, &q).is_err() {
        return Vec::new();
    }
    update_frame_placements(&robot.model, &mut data);
    let base_height = Vector3::new(0.0, 0.0, robot.config.nominal_stance.base_height_m);
    robot.foot_frames.iter().map(|&f| data.world_X_frame[f].translation - base_height).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn llamas_feet_stand_under_their_hips_a_little_ahead() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("llama/llama.toml");
        let robot = crate::config::load_robot(&path, None).expect("llama loads");
        let feet = nominal_feet_base_m(&robot);
        assert_eq!(feet.len(), 4);
        // Hips at (+-0.52, +-0.275); the foot 0.045 m ahead of its hip, 0.5942 m below.
        let expected = [(0.565, 0.275), (0.565, -0.275), (-0.475, 0.275), (-0.475, -0.275)];
        for (f, (x, y)) in feet.iter().zip(expected) {
            assert!((f.x - x).abs() < 2e-3 && (f.y - y).abs() < 1e-6 && (f.z + 0.5942).abs() < 1e-3, "{f:?}");
        }
    }
}
