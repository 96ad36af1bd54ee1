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

/// What one batch on the bus carried, decoded per motor at the joint side.
#[derive(Debug, Clone)]
pub enum Batch {
    /// Mode frames (the same for every motor).
    Special(cairn_motor_driver::mit::MitSpecial),
    /// One set point per motor, bus order.
    Commands(Vec<MitCommand>),
}

/// Decodes a batch as the motors do; frames must be for configured motors.
pub fn decode_batch(actuators: &[Actuator], frames: &[CanFrame]) -> Batch {
    let mut cmds = Vec::new();
    let mut special = None;
    for f in frames {
        let a = actuators.iter().find(|a| a.bus == f.bus && u32::from(a.can_id) == f.id).expect("frame for a configured motor");
        match decode_command(&a.motor_scale, f.id, f).expect("a frame the motor decodes") {
            MitFrame::Special(s) => special = Some(s),
            MitFrame::Command(m) => cmds.push(a.command_to_joint(&m)),
        }
    }
    match special {
        Some(s) => Batch::Special(s),
        None => Batch::Commands(cmds),
    }
}

/// Whether every motor of a twelve-motor batch is in damping.
pub fn all_damping(b: &Batch) -> bool {
    matches!(b, Batch::Commands(c) if c.len() == 12 && c.iter().all(is_damping))
}

/// Commands repeat their values after this many steps of [`ramp_command`].
pub const RAMP_STEPS: usize = 50;

/// The command a lockstep test publishes at step `k`: `base(i)` for every joint, knees lowered
/// by 1 mrad per step (several quantisation steps) over [`RAMP_STEPS`] steps, so a batch tells
/// which command built it.
pub fn ramp_command(k: usize, kp: f64, base: impl Fn(usize) -> f64) -> JointCommand {
    let mut c = command(12, 0.0, kp);
    for i in 0..12 {
        c.q_des_rad[i] = base(i) - if i % 3 == 2 { 0.001 * (k % RAMP_STEPS) as f64 } else { 0.0 };
    }
    c
}

/// Which ramp step (`k % RAMP_STEPS`) a knee set point came from; `None` for damping.
pub fn ramp_step(c: &MitCommand, base_knee: f64) -> Option<usize> {
    let k = ((base_knee - c.position_rad) / 0.001).round();
    (c.kp_nm_per_rad > 1.0 && (0.0..RAMP_STEPS as f64).contains(&k)).then_some(k as usize)
}

/// A publisher on `JOINT_COMMAND` that skips validation, to put samples the runtime would
/// refuse on the channel: what a buggy or corrupted writer would do.
pub fn raw_command_publisher(
    rt: &cairn_runtime::Runtime,
) -> cairn_runtime::iceoryx2::port::publisher::Publisher<cairn_runtime::iceoryx2::prelude::ipc::Service, JointCommand, ()> {
    use cairn_runtime::channel::{MAX_NODES, MAX_PUBLISHERS, MAX_SUBSCRIBERS};
    use cairn_runtime::iceoryx2::prelude::*;
    let spec = shared_types::channels::JOINT_COMMAND.spec;
    rt.node()
        .service_builder(&ServiceName::new(spec.name).unwrap())
        .publish_subscribe::<JointCommand>()
        .history_size(spec.history)
        .subscriber_max_buffer_size(spec.buffer)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .unwrap()
        .publisher_builder()
        .create()
        .unwrap()
}

/// Checks that no command frame of `batches` carried a torque beyond the joint limits or (out
/// of damping) a position beyond them: acceptance 3's inspection of the bus.
pub fn assert_frames_within_limits(batches: &[Batch], limits: &[cairn_motor_driver::JointLimits]) {
    for (k, b) in batches.iter().enumerate() {
        if let Batch::Commands(cmds) = b {
            for (i, c) in cmds.iter().enumerate() {
                let l = &limits[i];
                // One torque quantisation step (360 N m / 4095) of slack; positions a tenth of that.
                assert!(c.torque_nm.abs() <= l.torque_nm + 0.1, "batch {k} joint {i}: {c:?}");
                let inside = c.position_rad >= l.position_rad[0] - 0.01 && c.position_rad <= l.position_rad[1] + 0.01;
                assert!(inside || is_damping(c), "batch {k} joint {i}: {c:?}");
            }
        }
    }
}
