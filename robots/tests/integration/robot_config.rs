//! The robot TOML: LLAMA's loads and agrees with its URDF; mistakes are errors naming the key.

use cairn_robots::config::{load_robot, RobotConfig, RobotConfigLoadError, RobotLoadError};
use cairn_robots::forward_kinematics::{forward_kinematics, update_frame_placements};
use cairn_robots::Data;
use crate::common::*;

fn llama_toml() -> String {
    std::fs::read_to_string(robots_dir().join("llama/llama.toml")).unwrap()
}

fn validate(text: &str) -> Result<(), RobotConfigLoadError> {
    let cfg = RobotConfig::from_toml_str(text, "test.toml")?;
    cfg.validate(&llama())
}

#[test]
fn llama_config_loads_with_four_feet_and_twelve_actuators() {
    let robot = load_robot(&robots_dir().join("llama/llama.toml"), None).expect("llama config loads");
    assert_eq!(robot.foot_frames.len(), 4);
    assert_eq!(robot.config.actuators.len(), 12);
    assert_eq!(robot.config.bus_joint_order.len(), 12);
    assert!(robot.findings.is_empty());
}

#[test]
fn nominal_stance_puts_every_foot_base_height_below_the_base() {
    let robot = load_robot(&robots_dir().join("llama/llama.toml"), None).unwrap();
    let m = &robot.model;
    let mut q = m.neutral();
    for (joint, angle) in &robot.config.nominal_stance.joint_positions_rad {
        q[m.bodies[m.body_of_joint(joint).unwrap()].idx_q] = *angle;
    }
    let mut data = Data::new(m);
    forward_kinematics(m, &mut data, &q).unwrap();
    update_frame_placements(m, &mut data);
    for &f in &robot.foot_frames {
        let z = data.world_X_frame[f].translation.z;
        assert!((z + robot.config.nominal_stance.base_height_m).abs() < 1e-4, "foot {} at z {z}", m.frames[f].name);
    }
}

#[test]
fn a_foot_given_as_link_plus_offset_lands_where_the_foot_frame_is() {
    let text = llama_toml().replacen("frame = \"fl_foot\"\noffset_m = [0.0, 0.0, 0.0]", "link = \"fl_shank\"\noffset_m = [0.0, 0.0, -0.40]", 1);
    assert_ne!(text, llama_toml(), "the replacement must change the config");
    let dir = std::env::temp_dir().join(format!("cairn-robots-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("llama.toml"), &text).unwrap();
    let robot = load_robot(&dir.join("llama.toml"), Some(&robots_dir().join("llama/llama.urdf"))).unwrap();
    let m = &robot.model;
    let (q, _, _) = random_state(m, 4);
    let mut data = Data::new(m);
    forward_kinematics(m, &mut data, &q).unwrap();
    update_frame_placements(m, &mut data);
    let a = data.world_X_frame[m.frame_id("fl").unwrap()].translation;
    let b = data.world_X_frame[m.frame_id("fl_foot").unwrap()].translation;
    assert!((a - b).norm() < 1e-12, "{a} vs {b}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unknown_key_is_rejected_by_name() {
    let err = validate(&llama_toml().replace("gear_ratio = 9.0", "gear_ratio = 9.0\ngear_ration = 9.0")).unwrap_err();
    assert!(err.to_string().contains("gear_ration"), "{err}");
}

#[test]
fn stiction_below_coulomb_friction_is_an_error_naming_the_key() {
    let err = validate(&llama_toml().replace("stiction_nm = 1.0", "stiction_nm = 0.5")).unwrap_err();
    assert_eq!(err.to_string(), "robot config key `actuator_types.qdd_9to1.stiction_nm`: 0.5 N m is below the Coulomb friction 0.8 N m");
}

#[test]
fn a_mit_torque_range_narrower_than_the_torque_limit_is_an_error_naming_the_key() {
    let err = validate(&llama_toml().replace("torque_range_nm = [-180.0, 180.0]", "torque_range_nm = [-100.0, 100.0]")).unwrap_err();
    assert!(err.to_string().starts_with("robot config key `actuator_types.qdd_9to1.mit.torque_range_nm`"), "{err}");
}

#[test]
fn a_bus_joint_that_is_not_in_the_urdf_is_an_error_naming_its_position() {
    let err = validate(&llama_toml().replacen("\"fl_knee\",", "\"fl_kneee\",", 1)).unwrap_err();
    assert_eq!(err.to_string(), "robot config key `bus_joint_order[2]`: `fl_kneee` is not a movable joint of the URDF");
}

#[test]
fn a_nominal_stance_outside_the_joint_limits_is_an_error_naming_the_joint() {
    let err = validate(&llama_toml().replace("fl_knee = -1.2", "fl_knee = 0.5")).unwrap_err();
    assert!(err.to_string().starts_with("robot config key `nominal_stance.joint_positions_rad.fl_knee`: 0.5 rad is outside"), "{err}");
}

#[test]
fn a_torque_limit_above_the_urdf_effort_is_an_error() {
    let err = validate(&llama_toml().replace("torque_limit_nm = 160.0", "torque_limit_nm = 170.0")).unwrap_err();
    assert!(err.to_string().contains("exceeds the URDF effort limit 160 N m"), "{err}");
}

#[test]
fn a_duplicate_bus_id_is_an_error_naming_the_actuator() {
    let text = llama_toml().replacen("bus = 0\nbus_id = 2", "bus = 0\nbus_id = 1", 1);
    let err = validate(&text).unwrap_err();
    assert!(err.to_string().contains("bus 0 id 1 is used twice"), "{err}");
}

#[test]
fn a_missing_config_file_names_the_path() {
    let err = load_robot(std::path::Path::new("/nonexistent/robot.toml"), None).unwrap_err();
    assert!(matches!(err, RobotLoadError::Config(RobotConfigLoadError::Io { .. })));
    assert!(err.to_string().contains("/nonexistent/robot.toml"), "{err}");
}

#[test]
fn a_motor_direction_other_than_plus_or_minus_one_is_an_error_naming_the_key() {
    let text = llama_toml().replacen("bus = 0\nbus_id = 2\n", "bus = 0\nbus_id = 2\ndirection = 0\n", 1);
    let err = validate(&text).unwrap_err();
    assert_eq!(err.to_string(), "robot config key `actuators.fl_hip_pitch.direction`: must be 1 or -1, got 0");
}

#[test]
fn a_mirrored_motor_loads_with_direction_minus_one_and_others_default_to_plus_one() {
    let text = llama_toml().replacen("bus = 0\nbus_id = 2\n", "bus = 0\nbus_id = 2\ndirection = -1\n", 1);
    validate(&text).unwrap();
    let cfg = RobotConfig::from_toml_str(&text, "test.toml").unwrap();
    assert_eq!(cfg.actuators["fl_hip_pitch"].direction, -1);
    assert_eq!(cfg.actuators["fl_knee"].direction, 1);
}
