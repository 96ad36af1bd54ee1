//! Joint state (driver to controller) and joint command (controller to driver).

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Joint capacity of the joint samples.
pub const MAX_JOINTS: usize = 16;

/// Largest joint speed accepted in a sample, rad/s (well above any QDD actuator's 40 rad/s).
pub const MAX_JOINT_SPEED_RAD_S: f64 = 200.0;
/// Largest joint torque accepted in a sample, N m.
pub const MAX_JOINT_TORQUE_NM: f64 = 2000.0;
/// Largest joint angle accepted in a sample, rad (multi-turn encoders stay within this).
pub const MAX_JOINT_ANGLE_RAD: f64 = 100.0;
/// Largest stiffness accepted in a command, N m/rad.
pub const MAX_KP_NM_PER_RAD: f64 = 5000.0;
/// Largest damping accepted in a command, N m s/rad.
pub const MAX_KD_NMS_PER_RAD: f64 = 500.0;

crate::code_enum! {
    /// How a motor is driven for one joint of a [`JointCommand`].
    JointMode {
        /// Zero position gain, velocity damping only, no feed-forward.
        Damping = 0,
        /// Impedance about `q_des`, `qd_des` plus feed-forward `tau_ff`.
        Impedance = 1,
        /// Motor off (zero torque).
        Off = 2,
    }
}

/// Per-joint health bits in [`JointState::status`].
pub mod joint_status {
    /// No reply from the motor in this cycle; the values are the last ones received.
    pub const REPLY_MISSING: u32 = 1 << 0;
    /// A reply was out of the configured range.
    pub const OUT_OF_RANGE: u32 = 1 << 1;
    /// The motor reported a fault.
    pub const FAULT: u32 = 1 << 2;
    /// The command for this joint was clamped to a safety limit.
    pub const CLAMPED: u32 = 1 << 3;
    /// The joint is in damping (timeout, e-stop or refused command).
    pub const DAMPING: u32 = 1 << 4;
}

/// Measured joint positions, velocities and current-sensed torques, in the bus joint order of
/// the robot config.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/JointState/v1")]
pub struct JointState {
    /// Sample header.
    pub header: Header,
    /// Number of valid joints.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Joint positions, rad.
    pub q_rad: [f64; MAX_JOINTS],
    /// Joint velocities, rad/s.
    pub qd_rad_s: [f64; MAX_JOINTS],
    /// Torques sensed through motor current (friction not included), N m.
    pub tau_measured_nm: [f64; MAX_JOINTS],
    /// Health bits, see [`joint_status`].
    pub status: [u32; MAX_JOINTS],
}
crate::describe_struct!(JointState { header, len, _pad, q_rad [len], qd_rad_s [len], tau_measured_nm [len], status [len] });
crate::impl_sample!(JointState, "cairn/JointState/v1");

impl Validate for JointState {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("JointState");
        let n = c.len("len", self.len, MAX_JOINTS)?;
        c.all_in_range("q_rad", &self.q_rad[..n], -MAX_JOINT_ANGLE_RAD, MAX_JOINT_ANGLE_RAD)?;
        c.all_in_range("qd_rad_s", &self.qd_rad_s[..n], -MAX_JOINT_SPEED_RAD_S, MAX_JOINT_SPEED_RAD_S)?;
        c.all_in_range("tau_measured_nm", &self.tau_measured_nm[..n], -MAX_JOINT_TORQUE_NM, MAX_JOINT_TORQUE_NM)
    }
}

/// Desired joint impedance and feed-forward torque per joint, in the bus joint order.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/JointCommand/v1")]
pub struct JointCommand {
    /// Sample header.
    pub header: Header,
    /// Number of valid joints.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Desired positions, rad.
    pub q_des_rad: [f64; MAX_JOINTS],
    /// Desired velocities, rad/s.
    pub qd_des_rad_s: [f64; MAX_JOINTS],
    /// Feed-forward torques, N m.
    pub tau_ff_nm: [f64; MAX_JOINTS],
    /// Position gains, N m/rad.
    pub kp_nm_per_rad: [f64; MAX_JOINTS],
    /// Velocity gains, N m s/rad.
    pub kd_nms_per_rad: [f64; MAX_JOINTS],
    /// Per-joint [`JointMode`] codes.
    pub mode: [u8; MAX_JOINTS],
}
crate::describe_struct!(JointCommand {
    header, len, _pad, q_des_rad [len], qd_des_rad_s [len], tau_ff_nm [len], kp_nm_per_rad [len],
    kd_nms_per_rad [len], mode [len]
});
crate::impl_sample!(JointCommand, "cairn/JointCommand/v1");

impl Validate for JointCommand {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("JointCommand");
        let n = c.len("len", self.len, MAX_JOINTS)?;
        c.all_in_range("q_des_rad", &self.q_des_rad[..n], -MAX_JOINT_ANGLE_RAD, MAX_JOINT_ANGLE_RAD)?;
        c.all_in_range("qd_des_rad_s", &self.qd_des_rad_s[..n], -MAX_JOINT_SPEED_RAD_S, MAX_JOINT_SPEED_RAD_S)?;
        c.all_in_range("tau_ff_nm", &self.tau_ff_nm[..n], -MAX_JOINT_TORQUE_NM, MAX_JOINT_TORQUE_NM)?;
        c.all_in_range("kp_nm_per_rad", &self.kp_nm_per_rad[..n], 0.0, MAX_KP_NM_PER_RAD)?;
        c.all_in_range("kd_nms_per_rad", &self.kd_nms_per_rad[..n], 0.0, MAX_KD_NMS_PER_RAD)?;
        for (i, &m) in self.mode[..n].iter().enumerate() {
            c.code("mode", Some(i), m, JointMode::COUNT)?;
        }
        Ok(())
    }
}
