//! Helpers shared by the driver's tests: LLAMA's driver setup, commands, simulated motor replies
//! and decoding of the frames the driver sends.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use bytemuck::Zeroable;
use cairn_motor_driver::actuator::{Actuator, JointReading};
use cairn_motor_driver::config::DriverSetup;
use cairn_motor_driver::mit::{decode_command, encode_reply, MitCommand, MitFrame};
use cairn_motor_driver::Frames;
use shared_types::{CanFrame, JointCommand, JointMode};

/// This package's directory.
pub fn package_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped `driver.toml`, resolved against LLAMA.
pub fn llama_setup() -> DriverSetup {
    DriverSetup::load(&package_dir().join("driver.toml")).expect("driver.toml loads")
}

/// Writes a driver config into `dir` (pointing at LLAMA) with `extra` keys, and loads it.
pub fn setup_with(dir: &Path, extra: &str) -> Result<DriverSetup, cairn_motor_driver::config::DriverConfigLoadError> {
    let robot = package_dir().join("../../robots/llama/llama.toml");
    let text = format!("robot_config = {:?}\n{extra}\n", robot.display().to_string());
    let path = dir.join("driver.toml");
    std::fs::write(&path, text).unwrap();
    DriverSetup::load(&path)
}

/// An impedance command to every one of `n` joints: hold `q`, with stiffness `kp`.
pub fn command(n: usize, q: f64, kp: f64) -> JointCommand {
    let mut c = JointCommand::zeroed();
    c.len = n as u32;
    for i in 0..n {
        c.q_des_rad[i] = q;
        c.kp_nm_per_rad[i] = kp;
        c.kd_nms_per_rad[i] = 1.0;
        c.mode[i] = JointMode::Impedance.code();
    }
    c
}

/// LLAMA's nominal stance reading of joint `i` in bus order (hip roll 0.3 rad, hip pitch 0.6,
/// knee -1.2; 5 N m sensed): inside every joint's limits.
pub fn stance(i: usize) -> JointReading {
    JointReading { q_rad: [0.3, 0.6, -1.2][i % 3], qd_rad_s: 0.0, tau_nm: 5.0 }
}

/// The reply frame each motor would send with joint reading `reading(i)` (the simulated motor's
/// side).
pub fn replies(actuators: &[Actuator], reading: impl Fn(usize) -> JointReading) -> Frames {
    let mut f = Frames::default();
    for (i, a) in actuators.iter().enumerate() {
        f.push(encode_reply(&a.motor_scale, a.bus, 0, &a.reading_to_motor(&reading(i))).unwrap());
    }
    f
}

/// The joint-side set point each frame carries, by motor, as the motor decodes it.
pub fn decoded(actuators: &[Actuator], frames: &[CanFrame]) -> Vec<MitCommand> {
    assert_eq!(frames.len(), actuators.len(), "one frame per motor");
    actuators
        .iter()
        .zip(frames)
        .map(|(a, f)| {
            assert_eq!((f.bus, f.id), (a.bus, u32::from(a.can_id)), "frames in bus joint order");
            match decode_command(&a.motor_scale, u32::from(a.can_id), f) {
                Ok(MitFrame::Command(c)) => a.command_to_joint(&c),
                other => panic!("not a command frame: {other:?}"),
            }
        })
        .collect()
}

/// Whether a decoded set point is damping: no stiffness, no feed-forward torque.
pub fn is_damping(c: &MitCommand) -> bool {
    // Within one quantisation step of zero (the torque field's zero is mid-range).
    c.kp_nm_per_rad.abs() < 0.2 && c.torque_nm.abs() < 0.1
}
