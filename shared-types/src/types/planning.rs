//! Operator inputs and footstep plans.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::types::perception::MAX_WORLD_COORD_M;
use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Steps per plan.
pub const MAX_STEPS: usize = 64;

/// [`Footstep::region_id`] of a step planned on no planar region.
pub const NO_REGION: u32 = u32::MAX;
/// Largest commanded speed accepted, m/s.
pub const MAX_SPEED_M_S: f64 = 3.0;
/// Largest commanded yaw rate accepted, rad/s.
pub const MAX_YAW_RATE_RAD_S: f64 = 3.0;
/// Longest plan accepted, s.
pub const MAX_PLAN_DURATION_S: f64 = 3600.0;

crate::code_enum! {
    /// A leg, named by its quadrant of the body.
    Quadrant {
        /// Front left leg.
        FrontLeft = 0,
        /// Front right leg.
        FrontRight = 1,
        /// Hind left leg.
        HindLeft = 2,
        /// Hind right leg.
        HindRight = 3,
    }
}

crate::code_enum! {
    /// X-Gait phase presets (paper section 4: trot pi, amble pi/2, pace 0).
    Gait {
        /// Diagonal pairs, phase pi.
        Trot = 0,
        /// Four-beat walk, phase pi/2.
        Amble = 1,
        /// Lateral pairs, phase 0.
        Pace = 2,
    }
}

crate::code_enum! {
    /// What the operator asks of the controller.
    OperatorModeKind {
        /// Every joint in damping.
        Damp = 0,
        /// Rise from lying or from whatever posture the robot is in.
        StandUp = 1,
        /// Stand still, balancing.
        Stand = 2,
        /// Execute the active footstep plan.
        Walk = 3,
        /// Lower the body to the ground.
        SitDown = 4,
    }
}

/// A walking command in the body frame (online X-Gait streaming).
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/VelocityCommand/v1")]
pub struct VelocityCommand {
    /// Sample header.
    pub header: Header,
    /// Forward and lateral speed in the body frame, m/s.
    pub linear_body_m_s: [f64; 2],
    /// Yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// [`Gait`] code.
    pub gait: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
}
crate::describe_struct!(VelocityCommand { header, linear_body_m_s, yaw_rate_rad_s, gait, _pad });
crate::impl_sample!(VelocityCommand, "cairn/VelocityCommand/v1");

impl Validate for VelocityCommand {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("VelocityCommand");
        c.all_in_range("linear_body_m_s", &self.linear_body_m_s, -MAX_SPEED_M_S, MAX_SPEED_M_S)?;
        c.range("yaw_rate_rad_s", self.yaw_rate_rad_s, -MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S)?;
        c.code("gait", None, self.gait, Gait::COUNT)
    }
}

/// A goal for the A* planner.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/GoalPose/v1")]
pub struct GoalPose {
    /// Sample header.
    pub header: Header,
    /// Goal position in the world frame, m.
    pub position_world_m: [f64; 3],
    /// Goal yaw in the world frame, rad.
    pub yaw_world_rad: f64,
    /// Desired speed, m/s.
    pub speed_m_s: f64,
    /// [`Gait`] code.
    pub gait: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
}
crate::describe_struct!(GoalPose { header, position_world_m, yaw_world_rad, speed_m_s, gait, _pad });
crate::impl_sample!(GoalPose, "cairn/GoalPose/v1");

impl Validate for GoalPose {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("GoalPose");
        c.all_in_range("position_world_m", &self.position_world_m, -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M)?;
        c.range("yaw_world_rad", self.yaw_world_rad, -4.0 * core::f64::consts::PI, 4.0 * core::f64::consts::PI)?;
        c.range("speed_m_s", self.speed_m_s, 0.0, MAX_SPEED_M_S)?;
        c.code("gait", None, self.gait, Gait::COUNT)
    }
}

/// The operator's requested mode.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/OperatorMode/v1")]
pub struct OperatorMode {
    /// Sample header.
    pub header: Header,
    /// [`OperatorModeKind`] code.
    pub mode: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 7],
}
crate::describe_struct!(OperatorMode { header, mode, _pad });
crate::impl_sample!(OperatorMode, "cairn/OperatorMode/v1");

impl Validate for OperatorMode {
    fn validate(&self) -> Result<(), SampleValidateError> {
        Check::new("OperatorMode").code("mode", None, self.mode, OperatorModeKind::COUNT)
    }
}

/// One timed footstep.
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/Footstep/v1")]
pub struct Footstep {
    /// [`Quadrant`] code of the stepping leg.
    pub quadrant: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 3],
    /// Planar region the touchdown lies on, or [`NO_REGION`] for none (blind walking).
    pub region_id: u32,
    /// Lift-off time, s after the plan's `start_ns`.
    pub start_time_s: f64,
    /// Touchdown time, s after the plan's `start_ns`.
    pub end_time_s: f64,
    /// Touchdown position of the foot in the world frame, m.
    pub touchdown_world_m: [f64; 3],
    /// Unit surface normal at the touchdown, world frame.
    pub surface_normal_world: [f64; 3],
}
crate::describe_struct!(Footstep { quadrant, _pad, region_id, start_time_s, end_time_s, touchdown_world_m, surface_normal_world });

/// A timed footstep plan, from the X-Gait streamer or the A* planner.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/FootstepPlan/v1")]
pub struct FootstepPlan {
    /// Sample header.
    pub header: Header,
    /// Identifies the plan; a new id replaces the previous plan.
    pub plan_id: u64,
    /// `CLOCK_MONOTONIC` time the step times count from, ns.
    pub start_ns: u64,
    /// Number of valid steps.
    pub len: u32,
    /// 1 when the controller may adjust these steps (paper eqs 15-18); the stepping-stone
    /// experiment ran with 0.
    pub step_adjustment: u8,
    /// [`Gait`] code.
    pub gait: u8,
    /// Explicit padding (zero).
    pub _pad: [u8; 2],
    /// Steps ordered by lift-off time.
    pub steps: [Footstep; MAX_STEPS],
}
crate::describe_struct!(FootstepPlan { header, plan_id, start_ns, len, step_adjustment, gait, _pad, steps [len] });
crate::impl_sample!(FootstepPlan, "cairn/FootstepPlan/v1");

impl Validate for FootstepPlan {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("FootstepPlan");
        let n = c.len("len", self.len, MAX_STEPS)?;
        c.code("gait", None, self.gait, Gait::COUNT)?;
        for (i, s) in self.steps[..n].iter().enumerate() {
            let at = |e: SampleValidateError| SampleValidateError { index: Some(i), ..e };
            c.code("steps.quadrant", Some(i), s.quadrant, Quadrant::COUNT)?;
            c.range("steps.start_time_s", s.start_time_s, -MAX_PLAN_DURATION_S, MAX_PLAN_DURATION_S).map_err(at)?;
            c.range("steps.end_time_s", s.end_time_s, s.start_time_s, MAX_PLAN_DURATION_S).map_err(at)?;
            c.all_in_range("steps.touchdown_world_m", &s.touchdown_world_m, -MAX_WORLD_COORD_M, MAX_WORLD_COORD_M).map_err(at)?;
            c.all_in_range("steps.surface_normal_world", &s.surface_normal_world, -1.0, 1.0).map_err(at)?;
            let norm = s.surface_normal_world.iter().map(|v| v * v).sum::<f64>().sqrt();
            c.range("steps.surface_normal_world", norm, 0.99, 1.01).map_err(at)?;
        }
        Ok(())
    }
}
