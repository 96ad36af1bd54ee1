//! Robot state: the estimator's belief, the controller's status and the simulator's ground truth.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::types::joint::{MAX_JOINTS, MAX_JOINT_ANGLE_RAD, MAX_JOINT_SPEED_RAD_S};
use crate::types::perception::{Pose, MAX_WORLD_COORD_M};
use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Legs of a quadruped, indexed by [`Quadrant`](crate::Quadrant) code.
pub const LEGS: usize = 4;
/// Largest linear speed accepted in a state, m/s.
pub const MAX_BASE_SPEED_M_S: f64 = 20.0;
/// Largest angular speed accepted in a state, rad/s.
pub const MAX_BASE_RATE_RAD_S: f64 = 50.0;
/// Largest contact force accepted, N.
pub const MAX_CONTACT_FORCE_N: f64 = 1.0e5;

/// The state estimator's output (IMU and leg kinematics; never ground truth).
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/EstimatorState/v1")]
pub struct EstimatorState {
    /// Sample header.
    pub header: Header,
    /// Base pose in the world frame.
    pub world_pose_base: Pose,
    /// Base linear velocity in the world frame, m/s.
    pub base_linear_velocity_world_m_s: [f64; 3],
    /// Base angular velocity in the base frame, rad/s.
    pub base_angular_velocity_body_rad_s: [f64; 3],
    /// Foot positions in the world frame, by quadrant, m.
    pub foot_pos_world_m: [[f64; 3]; LEGS],
    /// 1 where the leg is in contact, by quadrant.
    pub contact: [u8; LEGS],
    /// Explicit padding (zero).
    pub _pad: [u8; 4],
}
crate::describe_struct!(EstimatorState { header, world_pose_base, base_linear_velocity_world_m_s, base_angular_velocity_body_rad_s, foot_pos_world_m, contact, _pad });
crate::impl_sample!(EstimatorState, "cairn/EstimatorState/v1");

impl Validate for EstimatorState {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("EstimatorState");
        self.world_pose_base.check(&c, "world_pose_base")?;
        c.all_in_range("base_linear_velocity_world_m_s", &self.base_linear_velocity_world_m_s, -MAX_BASE_SPEED_M_S, MAX_BASE_SPEED_M_S)?;
        c.all_in_range("base_angular_velocity_body_rad_s", &self.base_angular_velocity_body_rad_s, -MAX_BASE_RATE_RAD_S, MAX_BASE_RATE_RAD_S)?;
        c.all_in_range("foot_pos_world_m", self.foot_pos_world_m.as_flattened(), -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)
    }
}

/// The controller's status, published every tick.
///
/// v2 added the `input_*` headers and `command`: which samples the tick applied and which
/// command it published, so that `cairn replay` can feed a recording's inputs to another build
/// tick by tick (a recording's log times cannot say which IMU or plan sample a tick took).
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/ControllerStatus/v2")]
pub struct ControllerStatus {
    /// Sample header.
    pub header: Header,
    /// DCM reference, world frame, m.
    pub dcm_reference_world_m: [f64; 3],
    /// DCM estimate, world frame, m.
    pub dcm_estimate_world_m: [f64; 3],
    /// Centre of mass, world frame, m.
    pub com_world_m: [f64; 3],
    /// Virtual repellent point commanded, world frame, m.
    pub vrp_world_m: [f64; 3],
    /// Planned touchdowns of the current swing per quadrant, world frame, m.
    pub planned_foothold_world_m: [[f64; 3]; LEGS],
    /// Adjusted touchdowns (after step adjustment) per quadrant, world frame, m.
    pub adjusted_foothold_world_m: [[f64; 3]; LEGS],
    /// Last touchdown time error per quadrant (actual minus planned; negative is early), s.
    pub touchdown_error_s: [f64; LEGS],
    /// Compute time of the last tick, ns.
    pub tick_compute_ns: u64,
    /// Period between the last two ticks, ns.
    pub tick_period_ns: u64,
    /// Ticks that overran their period since start.
    pub overruns: u64,
    /// Step adjustments applied since start.
    pub step_adjustments: u64,
    /// Header of the joint-state sample this tick ran on.
    pub input_joint_state: Header,
    /// Header of the IMU sample this tick used (the newest so far).
    pub input_imu: Header,
    /// Header of the last operator-mode request taken, this tick or before; zero before the
    /// first. A tick takes at most one.
    pub input_mode: Header,
    /// Header of the newest footstep plan taken (executed, ignored or refused), this tick or
    /// before; zero before the first.
    pub input_plan: Header,
    /// Header of the newest planar-regions sample taken; zero before the first.
    pub input_regions: Header,
    /// Header of the newest supervisor-health sample taken; zero before the first.
    pub input_health: Header,
    /// Header of the joint command this tick published (written by the process after the
    /// command went out; zero if publishing it failed).
    pub command: Header,
    /// Iterations of the last QP solve.
    pub qp_iterations: u32,
    /// Solver status code of the last QP solve: 0 not solved this tick, 1 solved, 2 almost
    /// solved, 3 primal infeasible, 4 dual infeasible, 5 iteration limit, 6 numerical trouble.
    pub qp_status: u32,
    /// Controller mode, [`OperatorModeKind`](crate::OperatorModeKind) code.
    pub mode: u8,
    /// 1 where the leg is detected in contact, by quadrant.
    pub contact: [u8; LEGS],
    /// Explicit padding (zero).
    pub _pad: [u8; 3],
}
crate::describe_struct!(ControllerStatus {
    header, dcm_reference_world_m, dcm_estimate_world_m, com_world_m, vrp_world_m, planned_foothold_world_m,
    adjusted_foothold_world_m, touchdown_error_s, tick_compute_ns, tick_period_ns, overruns, step_adjustments,
    input_joint_state, input_imu, input_mode, input_plan, input_regions, input_health, command,
    qp_iterations, qp_status, mode, contact, _pad
});
crate::impl_sample!(ControllerStatus, "cairn/ControllerStatus/v2");

impl Validate for ControllerStatus {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("ControllerStatus");
        for (field, v) in [
            ("dcm_reference_world_m", &self.dcm_reference_world_m),
            ("dcm_estimate_world_m", &self.dcm_estimate_world_m),
            ("com_world_m", &self.com_world_m),
            ("vrp_world_m", &self.vrp_world_m),
        ] {
            c.all_in_range(field, v, -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        }
        c.all_in_range("planned_foothold_world_m", self.planned_foothold_world_m.as_flattened(), -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        c.all_in_range("adjusted_foothold_world_m", self.adjusted_foothold_world_m.as_flattened(), -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        c.all_finite("touchdown_error_s", &self.touchdown_error_s)?;
        c.code("mode", None, self.mode, crate::OperatorModeKind::COUNT)
    }
}

/// What the simulator knows and the robot could not: for tests and evaluation only. The
/// controller and estimator never subscribe to it.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/GroundTruth/v1")]
pub struct GroundTruth {
    /// Sample header.
    pub header: Header,
    /// Simulated time, ns since the start of the run.
    pub sim_time_ns: u64,
    /// Number of valid joints.
    pub joint_len: u32,
    /// 1 while any body part other than a foot touches the terrain.
    pub body_contact: u8,
    /// 1 once the fall detector has fired (it arms once the robot has stood: a robot that
    /// starts lying down has not fallen).
    pub fallen: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 2],
    /// Base pose in the world frame.
    pub world_pose_base: Pose,
    /// Base linear velocity in the world frame, m/s.
    pub base_linear_velocity_world_m_s: [f64; 3],
    /// Base angular velocity in the world frame, rad/s.
    pub base_angular_velocity_world_rad_s: [f64; 3],
    /// Joint positions, rad.
    pub q_rad: [f64; MAX_JOINTS],
    /// Joint velocities, rad/s.
    pub qd_rad_s: [f64; MAX_JOINTS],
    /// Foot positions, world frame, by quadrant, m.
    pub foot_pos_world_m: [[f64; 3]; LEGS],
    /// Contact force on each foot, world frame, by quadrant, N: the force the terrain (and any
    /// object) exerts on the foot, averaged over the last physics step. +z holds a foot up on
    /// level ground; friction, the part along the terrain, opposes the foot's slip.
    pub foot_force_world_n: [[f64; 3]; LEGS],
}
crate::describe_struct!(GroundTruth {
    header, sim_time_ns, joint_len, body_contact, fallen, _pad, world_pose_base, base_linear_velocity_world_m_s,
    base_angular_velocity_world_rad_s, q_rad [joint_len], qd_rad_s [joint_len], foot_pos_world_m, foot_force_world_n
});
crate::impl_sample!(GroundTruth, "cairn/GroundTruth/v1");

impl Validate for GroundTruth {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("GroundTruth");
        let n = c.len("joint_len", self.joint_len, MAX_JOINTS)?;
        self.world_pose_base.check(&c, "world_pose_base")?;
        c.all_in_range("base_linear_velocity_world_m_s", &self.base_linear_velocity_world_m_s, -MAX_BASE_SPEED_M_S, MAX_BASE_SPEED_M_S)?;
        c.all_in_range("base_angular_velocity_world_rad_s", &self.base_angular_velocity_world_rad_s, -MAX_BASE_RATE_RAD_S, MAX_BASE_RATE_RAD_S)?;
        c.all_in_range("q_rad", &self.q_rad[..n], -MAX_JOINT_ANGLE_RAD, MAX_JOINT_ANGLE_RAD)?;
        c.all_in_range("qd_rad_s", &self.qd_rad_s[..n], -MAX_JOINT_SPEED_RAD_S, MAX_JOINT_SPEED_RAD_S)?;
        c.all_in_range("foot_pos_world_m", self.foot_pos_world_m.as_flattened(), -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        c.all_in_range("foot_force_world_n", self.foot_force_world_n.as_flattened(), -MAX_CONTACT_FORCE_N, MAX_CONTACT_FORCE_N)
    }
}
