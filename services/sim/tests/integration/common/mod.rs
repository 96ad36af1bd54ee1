//! What the simulator's tests share: the LLAMA robot, a config, and MIT frames for its motors.
#![allow(dead_code)]

use cairn_bus_protocol::actuator::{Actuator, WireSide};
use cairn_bus_protocol::mit::{self, MitCommand, MitSpecial};
use cairn_robots::config::{load_robot, Robot};
use cairn_sim::{Course, Sim, SimConfig, SimOutput};
use shared_types::CanFrame;

pub fn llama() -> Robot {
    load_robot(&cairn_sim::config::default_robot_config(), None).expect("LLAMA loads")
}

/// The default config without the LIDAR (tests that need it turn it on).
pub fn config() -> SimConfig {
    let mut c = SimConfig::default();
    c.lidar.enabled = false;
    c
}

/// (bus, id, scale) of each motor, bus order.
pub fn motors(robot: &Robot) -> Vec<(u8, u32, mit::MitScale)> {
    Actuator::from_robot(&robot.config, WireSide::Joint).unwrap().into_iter().map(|a| (a.bus, u32::from(a.can_id), a.motor_scale)).collect()
}

pub fn enter_frames(robot: &Robot) -> Vec<CanFrame> {
    motors(robot).iter().map(|&(bus, id, _)| mit::encode_special(bus, id, MitSpecial::EnterMotorMode).unwrap()).collect()
}

/// PD command frames holding `q` (bus order) with gains kp, kd and feed-forward `ff`.
pub fn hold_frames(robot: &Robot, q: &[f64], kp: f64, kd: f64, ff: &[f64]) -> Vec<CanFrame> {
    motors(robot)
        .iter()
        .enumerate()
        .map(|(i, &(bus, id, scale))| {
            let c = MitCommand { position_rad: q[i], velocity_rad_s: 0.0, kp_nm_per_rad: kp, kd_nms_per_rad: kd, torque_nm: ff[i] };
            mit::encode_command(&scale, bus, id, &c).unwrap()
        })
        .collect()
}

pub fn nominal_q(robot: &Robot) -> Vec<f64> {
    robot.config.bus_joint_order.iter().map(|j| robot.config.nominal_stance.joint_positions_rad[j]).collect()
}

/// A simulator on flat ground with the motors entered and holding the nominal stance.
pub fn standing(config: &SimConfig) -> (Sim, Robot, Vec<CanFrame>) {
    standing_on(config, &Course::flat(0.8))
}

/// A simulator on `course` with the motors entered and holding the nominal stance.
pub fn standing_on(config: &SimConfig, course: &Course) -> (Sim, Robot, Vec<CanFrame>) {
    let robot = llama();
    let mut sim = Sim::new(config, &robot, course).expect("sim builds");
    let mut out = SimOutput::default();
    sim.step(&enter_frames(&robot), &mut out);
    let n = robot.config.bus_joint_order.len();
    let frames = hold_frames(&robot, &nominal_q(&robot), 500.0, 5.0, &vec![0.0; n]);
    (sim, robot, frames)
}
