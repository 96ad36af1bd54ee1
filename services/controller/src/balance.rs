//! The stages of the balance tick (stand and walk) that sit between the algorithm modules, each
//! a function of what it is given: contact detection against the gait schedule, the
//! footholds, step adjustment and speed-up, the swing references, the QP's foot tasks, the
//! hand-over blend of the joint command, and the status and estimate samples.
//! [`crate::controller::Controller`] chains them with the estimator, the DCM planner, momentum
//! control, the whole-body QP and leaky integration.

use nalgebra::Vector3;
use shared_types::{ControllerStatus, EstimatorState as EstimateSample, JointCommand as JointCommandSample, JointMode};

use crate::config::{ControllerConfig, PostureConfig};
use crate::contact::LEGS;
use crate::contact_detection::{ContactDetector, FootObservation, Touchdown};
use crate::dcm::DcmReference;
use crate::estimator::EstimatorState;
use crate::gait_schedule::{GaitSchedule, Leg, Swing};
use crate::inverse_dynamics_qp::{FootInput, InverseDynamicsQpOutput};
use crate::joint_impedance::JointCommand;
use crate::kinematics::FootMeasurements;
use crate::leg_reach::StanceLeg;
use crate::step_adjustment::{step_offset, swing_speedup_s, StepAdjustmentConfig};
use crate::swing::{swing_step, SwingConfig};

/// What contact detection found this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvents {
    /// The touchdowns, by leg.
    pub touchdowns: [Option<Touchdown>; LEGS],
    /// How many of them were declared because the foot was later than
    /// `balance.max_late_touchdown_s`.
    pub forced: u64,
}

/// Contact detection against the schedule at `now_s`: the switches of
/// [`ContactDetector::update`] on the measured `feet`, expecting the swings the schedule plans,
/// then a foot still in the air `balance.max_late_touchdown_s` after its touchdown time is
/// declared down (the plan must go on).
// Per-leg loops index several per-leg arrays at once; iterators would hide that.
#[allow(clippy::needless_range_loop)]
pub fn detect_contacts(detector: &mut ContactDetector, config: &ControllerConfig, schedule: &GaitSchedule, now_s: f64, walking: bool, feet: &FootMeasurements) -> ContactEvents {
    let observations: [FootObservation; LEGS] = std::array::from_fn(|leg| FootObservation {
        virtual_force_z_n: feet.force_world_n[leg].z,
        velocity_world_m_s: feet.velocity_world_m_s[leg],
        planned_swing_s: schedule.planned_swing_s(leg, walking),
        no_touchdown_before_s: schedule.legs()[leg].swing.map_or(f64::NEG_INFINITY, |sw| edge_descent_s(&config.swing, &sw)),
    });
    let mut events = ContactEvents { touchdowns: [None; LEGS], forced: 0 };
    detector.update(&config.contact_detection, now_s, &observations, &mut events.touchdowns);
    let contacts = detector.contacts();
    for leg in 0..LEGS {
        if events.touchdowns[leg].is_some() || contacts[leg] {
            continue;
        }
        if let Some(t) = schedule.overdue_touchdown(leg, now_s, config.balance.max_late_touchdown_s) {
            detector.set_contact(leg, true);
            events.touchdowns[leg] = Some(t);
            events.forced += 1;
        }
    }
    events
}

/// Before when no touchdown of the swing `sw` is accepted if it crosses an edge
/// (`swing.edge_touchdown_after_fraction`, on its way down from the second waypoint,
/// [`crate::swing`]); minus infinity for an ordinary swing.
pub fn edge_descent_s(config: &SwingConfig, sw: &Swing) -> f64 {
    if crosses_edge(config, sw) {
        let lift = sw.planned.step.start_s;
        lift + config.edge_touchdown_after_fraction * (sw.touchdown_s - lift)
    } else {
        f64::NEG_INFINITY
    }
}

/// Whether the swing `sw` crosses an edge: the surface it lifted off against the plane of the
/// planned touchdown (both in the plan's terms).
fn crosses_edge(config: &SwingConfig, sw: &Swing) -> bool {
    let lift_off = Vector3::new(sw.lift_off_world.x, sw.lift_off_world.y, sw.lift_off_surface_z_m);
    config.crosses_edge(&lift_off, &sw.planned.step.touchdown_world, &sw.planned.normal)
}

/// Each leg standing in `contacts` with a planned lift-off in `schedule` (walking): where its
/// foot is and how long until it lifts, for the legs' reach.
pub fn stance_legs(schedule: &GaitSchedule, contacts: &[bool; LEGS], feet_world: &[Vector3<f64>; LEGS], now_s: f64, walking: bool) -> [Option<StanceLeg>; LEGS] {
    std::array::from_fn(|leg| {
        let standing = contacts[leg] && schedule.legs()[leg].swing.is_none();
        let (lift_off_s, _) = schedule.planned_swing_s(leg, walking).filter(|_| standing)?;
        Some(StanceLeg { foot_world_m: feet_world[leg], lift_off_in_s: lift_off_s - now_s })
    })
}

/// Each leg's foothold for the ground plane: where a swinging foot will land (its adjusted
/// target), where any other foot is (`feet_world`).
pub fn footholds(legs: &[Leg; LEGS], feet_world: &[Vector3<f64>; LEGS]) -> [Vector3<f64>; LEGS] {
    std::array::from_fn(|leg| legs[leg].swing.map_or(feet_world[leg], |sw| sw.target_world))
}

/// The DCM stage's result: where the DCM is and where the plan wants it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DcmState {
    /// The LIP time constant, 1/s.
    pub omega: f64,
    /// The measured DCM, world, m.
    pub dcm_world: Vector3<f64>,
    /// The plan's reference now.
    pub reference: DcmReference,
}

/// Step adjustment (eqs 15-18) and swing speed-up of one swing at `now_s`, a tick of `dt_s`,
/// from the DCM error; `heading_rad` is the frame the speed-up reads the error in. Returns
/// whether the touchdown moved off the planned one.
pub fn adjust_step(config: &StepAdjustmentConfig, sw: &mut Swing, dcm: &DcmState, heading_rad: f64, now_s: f64, dt_s: f64) -> bool {
    let remaining = sw.touchdown_s - now_s;
    let offset = step_offset(config, dcm.omega, remaining, &dcm.dcm_world, &dcm.reference.dcm_world);
    let region = sw.planned.region.as_ref().filter(|_| config.constrain_to_region);
    let walls = Some(&sw.planned.walls).filter(|_| config.constrain_to_region);
    sw.target_world = sw.adjuster.update(config, dt_s, offset, &sw.planned.step.touchdown_world, region, walls);
    let earlier = swing_speedup_s(config, dcm.omega, heading_rad, remaining, &dcm.dcm_world, &dcm.reference.dcm_world, &dcm.reference.vrp_world);
    sw.touchdown_s = sw.touchdown_s.min(sw.planned.step.end_s - earlier);
    (sw.target_world - sw.planned.step.touchdown_world).norm() > 1e-4
}

/// Every swing's reference one tick on, towards its (adjusted) target; the leg's adjusted
/// foothold is that target.
pub fn track_swings(config: &SwingConfig, legs: &mut [Leg; LEGS], now_s: f64, dt_s: f64) {
    for leg in legs.iter_mut() {
        let Some(sw) = &mut leg.swing else { continue };
        let over_edge = crosses_edge(config, sw);
        sw.desired = swing_step(config, &sw.desired, sw.lift_off_surface_z_m, over_edge, &sw.target_world, sw.planned.step.start_s, sw.touchdown_s, now_s, dt_s);
        leg.adjusted_foothold = sw.target_world;
    }
}

/// The QP's foot tasks: a foot in contact on its surface; a swinging foot following its swing
/// reference; a foot out of contact without a swing (contact lost) held at `feet_world`.
pub fn qp_feet(legs: &[Leg; LEGS], contacts: &[bool; LEGS], feet_world: &[Vector3<f64>; LEGS]) -> [FootInput; LEGS] {
    let mut feet = [FootInput::in_contact_flat(); LEGS];
    for leg in 0..LEGS {
        feet[leg].in_contact = contacts[leg];
        feet[leg].contact_normal_world = legs[leg].normal;
        if let Some(sw) = legs[leg].swing.filter(|_| !contacts[leg]) {
            feet[leg].position_world = sw.desired.position_world_m;
            feet[leg].velocity_world = sw.desired.velocity_world_m_s;
            feet[leg].acceleration_world = sw.desired.acceleration_world_m_s2;
        } else if !contacts[leg] {
            feet[leg].position_world = feet_world[leg];
        }
    }
    feet
}

/// How far the hand-over from the stand-up posture has come at `now_s`, 0 to 1, balance having
/// started at `start_s` and the hand-over lasting `ramp_s`.
pub fn hand_over_fraction(now_s: f64, start_s: f64, ramp_s: f64) -> f64 {
    if ramp_s > 0.0 {
        ((now_s - start_s) / ramp_s).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The joint command, bus order: the whole-body `joints` (model order) blended with the
/// stance posture (`stance`, the posture gains) by the hand-over fraction `s`.
pub fn blend_command(joints: &[JointCommand], stance: &[f64], bus_to_model: &[usize], posture: &PostureConfig, s: f64, c: &mut JointCommandSample) {
    *c = bytemuck::Zeroable::zeroed();
    c.len = bus_to_model.len() as u32;
    for (b, &mi) in bus_to_model.iter().enumerate() {
        let j = &joints[mi];
        c.q_des_rad[b] = (1.0 - s) * stance[mi] + s * j.position_rad;
        c.qd_des_rad_s[b] = s * j.velocity_rad_s;
        c.tau_ff_nm[b] = s * j.feedforward_torque_nm;
        c.kp_nm_per_rad[b] = (1.0 - s) * posture.transition_kp_nm_per_rad + s * j.stiffness_nm_per_rad;
        c.kd_nms_per_rad[b] = (1.0 - s) * posture.transition_kd_nm_s_per_rad + s * j.damping_nm_s_per_rad;
        c.mode[b] = JointMode::Impedance as u8;
    }
}

/// The balance fields of the status: the DCM, CoM and VRP, the QP's outcome (`qp_status` its
/// code) and each leg's footholds and touchdown error.
pub fn fill_balance_status(st: &mut ControllerStatus, dcm: &DcmState, com_world: &Vector3<f64>, vrp_world: &Vector3<f64>, qp: &InverseDynamicsQpOutput, qp_status: u32, legs: &[Leg; LEGS]) {
    st.dcm_reference_world_m = dcm.reference.dcm_world.into();
    st.dcm_estimate_world_m = dcm.dcm_world.into();
    st.com_world_m = (*com_world).into();
    st.vrp_world_m = (*vrp_world).into();
    st.qp_iterations = qp.iterations;
    st.qp_status = qp_status;
    for (leg, l) in legs.iter().enumerate() {
        st.planned_foothold_world_m[leg] = l.planned_foothold.into();
        st.adjusted_foothold_world_m[leg] = l.adjusted_foothold.into();
        st.touchdown_error_s[leg] = l.touchdown_error_s;
    }
}

/// The estimate sample of `est` with `contacts`.
#[allow(clippy::needless_range_loop)]
pub fn fill_estimate(e: &mut EstimateSample, est: &EstimatorState, contacts: &[bool; LEGS]) {
    e.world_pose_base.position_m = est.base_position_world_m.into();
    e.world_pose_base.orientation_xyzw = est.base_orientation_world.quaternion().coords.into();
    e.base_linear_velocity_world_m_s = est.base_velocity_world_m_s.into();
    e.base_angular_velocity_body_rad_s = est.base_angular_velocity_body_rad_s.into();
    for leg in 0..LEGS {
        e.foot_pos_world_m[leg] = est.foot_position_world_m[leg].into();
        e.contact[leg] = u8::from(contacts[leg]);
    }
}
