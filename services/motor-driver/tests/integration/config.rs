//! `driver.toml`: the shipped file spells out the built-in defaults, and every mistake is an
//! error naming its key.

use cairn_bus_protocol::actuator::WireSide;
use cairn_motor_driver::config::{Backend, DriverConfig};
use crate::common::*;

fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cairn-driver-config-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn err(tag: &str, extra: &str) -> String {
    setup_with(&scratch(tag), extra).unwrap_err().to_string()
}

#[test]
fn the_shipped_driver_toml_equals_the_built_in_defaults() {
    let shipped = llama_setup().config;
    let text = "";
    let defaults: DriverConfig = cairn_runtime::config::parse(text, std::path::Path::new("empty.toml")).unwrap();
    assert_eq!(shipped, defaults);
    assert_eq!((shipped.backend, shipped.frame_side), (Backend::Sim, WireSide::Joint));
    assert_eq!((shipped.control_rate_hz, shipped.command_timeout_periods), (1000.0, 2));
}

#[test]
fn the_llama_setup_takes_its_limits_from_the_urdf_and_the_actuator_type() {
    let s = llama_setup();
    assert_eq!(s.period_ns, 1_000_000);
    let knee = s.params.limits[2];
    assert_eq!(knee.position_rad, [-2.09, 0.0]);
    assert_eq!((knee.velocity_rad_s, knee.torque_nm, knee.kp_max_nm_per_rad, knee.kd_max_nms_per_rad), (20.0, 160.0, 500.0, 5.0));
    assert_eq!(s.params.critical, vec![true; 12]);
}

#[test]
fn tighter_limits_and_critical_joints_are_taken_by_joint_name() {
    let s = setup_with(&scratch("ok"), "critical_joints = [\"hr_knee\"]\n[limits.fl_knee]\nposition_rad = [-2.0, -0.1]\ntorque_nm = 100.0\n").unwrap();
    assert_eq!(s.params.limits[2].position_rad, [-2.0, -0.1]);
    assert_eq!(s.params.limits[2].torque_nm, 100.0);
    assert_eq!(s.params.limits[2].velocity_rad_s, 20.0);
    assert_eq!(s.params.critical.iter().filter(|c| **c).count(), 1);
    assert!(s.params.critical[11]);
}

#[test]
fn an_unknown_key_is_refused_by_name() {
    let e = err("unknown", "command_timeout = 3");
    assert!(e.contains("unknown field `command_timeout`"), "{e}");
}

#[test]
fn a_bad_value_names_its_key() {
    assert!(err("rate", "control_rate_hz = -5.0").contains("`control_rate_hz`: must be in (0, 10000] Hz, got -5"));
    assert!(err("timeout", "command_timeout_periods = 0").contains("`command_timeout_periods`: must be at least 1"));
    assert!(err("kd", "damping_kd_nms_per_rad = 7.0").contains("`damping_kd_nms_per_rad`: 7 N m s/rad exceeds the MIT kd range"));
    let e = err("type", "backend = \"ethercat\"");
    assert!(e.contains("key `backend`") && e.contains("unknown variant `ethercat`"), "{e}");
}

#[test]
fn limits_wider_than_the_robot_allows_are_refused_naming_the_key() {
    let e = err("wide", "[limits.fl_knee]\nposition_rad = [-2.5, 0.0]\n");
    assert!(e.contains("`limits.fl_knee.position_rad`: [-2.5, 0.0] rad is wider than the joint limits [-2.09, 0.0]"), "{e}");
    let e = err("torque", "[limits.fr_knee]\ntorque_nm = 200.0\n");
    assert!(e.contains("`limits.fr_knee.torque_nm`: 200 N m exceeds the actuator's 160 N m"), "{e}");
    let e = err("joint", "[limits.tail]\ntorque_nm = 1.0\n");
    assert!(e.contains("`limits.tail`: `tail` is not a joint of the robot"), "{e}");
}

#[test]
fn an_unknown_critical_joint_and_a_missing_interface_are_refused_naming_the_key() {
    let e = err("critical", "critical_joints = [\"fl_knee\", \"fl_kne\"]");
    assert!(e.contains("`critical_joints[1]`: `fl_kne` is not a joint of the robot"), "{e}");
    let e = err("iface", "backend = \"socketcan\"\ninterfaces = [\"can0\"]");
    assert!(e.contains("`interfaces`: the robot uses bus 1 but only 1 interface(s) are configured"), "{e}");
}
