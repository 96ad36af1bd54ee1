//! The map between joints and motors: where each motor sits on which bus, and how joint-side set
//! points and readings become the values its MIT frames carry (direction, and the gear ratio when
//! the frames are at the motor side).
//!
//! The robot TOML gives the MIT ranges at the joint side (`actuator_types.*.mit`, chosen to cover
//! the joint's torque and speed limits). Which side the frames are at depends on the motor
//! controller's firmware ([`WireSide`]):
//!
//! - `joint` (default): the controller reports at the actuator output, after its gearbox, as the
//!   Mini Cheetah firmware and the simulator's motors do. The TOML's ranges are the wire's;
//!   only the direction applies.
//! - `motor`: a bare MIT controller on the rotor, behind a gearbox it knows nothing of. The
//!   rotor turns `gear_ratio` times for one joint turn and gives `1 / gear_ratio` of the joint
//!   torque:
//!
//! | quantity | motor side |
//! | --- | --- |
//! | position, velocity | `direction * gear_ratio * joint` |
//! | torque | `direction * joint / gear_ratio` |
//! | kp, kd | `joint / gear_ratio^2` |
//!
//! and the wire ranges are the joint ranges mapped the same way. The map is linear, so a field's
//! quantisation step is the same fraction of its range on both sides and a joint-side round
//! trip is within one joint-side step. Both ends of the bus can use this module: the driver
//! ([`Actuator::command_to_motor`], [`Actuator::reply_to_joint`]) and a simulated motor
//! ([`Actuator::command_to_joint`], [`Actuator::reading_to_motor`]).
//!
//! This module owns no safety logic and no I/O.

use cairn_robots::config::RobotConfig;

use crate::mit::{MitCommand, MitReply, MitScale, Range};

/// Which side of the gearbox the MIT frames' values are at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WireSide {
    /// At the joint (the controller applies its gear ratio itself); the default, as the
    /// robot TOML's ranges and the simulator's motors are joint side.
    #[default]
    Joint,
    /// At the rotor: the driver maps through the gear ratio.
    Motor,
}

/// A joint-side reading of one motor: what a reply frame says about the joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointReading {
    /// Joint position, rad.
    pub q_rad: f64,
    /// Joint velocity, rad/s.
    pub qd_rad_s: f64,
    /// Joint torque from motor current, N m.
    pub tau_nm: f64,
}

/// One motor and the joint it drives.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Joint name (from the robot config), for messages.
    pub joint: String,
    /// Bus index (the robot config's `actuators.*.bus`).
    pub bus: u8,
    /// The motor's CAN id (`actuators.*.bus_id`); its replies carry it as the first data byte.
    pub can_id: u8,
    /// Motor turns per joint turn.
    pub gear_ratio: f64,
    /// Which side the frames are at.
    pub wire: WireSide,
    /// +1 or -1, motor to joint.
    pub direction: f64,
    /// The MIT ranges at the joint side, as configured.
    pub joint_scale: MitScale,
    /// The MIT ranges the frames encode (at the side `wire` says).
    pub motor_scale: MitScale,
}

/// Building the actuator map from a robot config failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActuatorMapError {
    /// A joint of `bus_joint_order` has no `actuators` entry.
    #[error("joint `{joint}` of bus_joint_order has no entry in `actuators`")]
    NoActuator {
        /// The joint.
        joint: String,
    },
    /// An actuator names an actuator type that does not exist.
    #[error("`actuators.{joint}.actuator_type`: `{actuator_type}` is not a key of actuator_types")]
    UnknownType {
        /// The joint.
        joint: String,
        /// The type named.
        actuator_type: String,
    },
    /// The ranges are unusable.
    #[error("`actuator_types.{actuator_type}.mit.{field}`: needs finite min < max")]
    BadRange {
        /// The actuator type.
        actuator_type: String,
        /// The range.
        field: &'static str,
    },
    /// More joints than a joint sample can carry.
    #[error("{count} joints in bus_joint_order, more than the {max} a joint sample carries")]
    TooManyJoints {
        /// Joints configured.
        count: usize,
        /// Capacity.
        max: usize,
    },
}

/// Maps a joint-side range to the motor side by `x -> factor * x` (flipping the ends when
/// `factor` is negative).
fn map_range(r: Range, factor: f64) -> Range {
    let (a, b) = (r.min * factor, r.max * factor);
    Range::new(a.min(b), a.max(b))
}

impl Actuator {
    /// An actuator with the given joint-side ranges.
    pub fn new(joint: &str, bus: u8, can_id: u8, gear_ratio: f64, direction: f64, joint_scale: MitScale, wire: WireSide) -> Self {
        let n = match wire {
            WireSide::Joint => 1.0,
            WireSide::Motor => gear_ratio,
        };
        let motor_scale = MitScale {
            position_rad: map_range(joint_scale.position_rad, direction * n),
            velocity_rad_s: map_range(joint_scale.velocity_rad_s, direction * n),
            kp_nm_per_rad: map_range(joint_scale.kp_nm_per_rad, 1.0 / (n * n)),
            kd_nms_per_rad: map_range(joint_scale.kd_nms_per_rad, 1.0 / (n * n)),
            torque_nm: map_range(joint_scale.torque_nm, direction / n),
        };
        Self { joint: joint.to_string(), bus, can_id, gear_ratio, wire, direction, joint_scale, motor_scale }
    }

    /// One actuator per joint of `config.bus_joint_order`, in that order, frames at `wire`.
    pub fn from_robot(config: &RobotConfig, wire: WireSide) -> Result<Vec<Actuator>, ActuatorMapError> {
        if config.bus_joint_order.len() > shared_types::MAX_JOINTS {
            return Err(ActuatorMapError::TooManyJoints { count: config.bus_joint_order.len(), max: shared_types::MAX_JOINTS });
        }
        config
            .bus_joint_order
            .iter()
            .map(|joint| {
                let a = config.actuators.get(joint).ok_or_else(|| ActuatorMapError::NoActuator { joint: joint.clone() })?;
                let t = config.actuator_types.get(&a.actuator_type).ok_or_else(|| ActuatorMapError::UnknownType {
                    joint: joint.clone(),
                    actuator_type: a.actuator_type.clone(),
                })?;
                let r = |v: [f64; 2]| Range::new(v[0], v[1]);
                let scale = MitScale {
                    position_rad: r(t.mit.position_range_rad),
                    velocity_rad_s: r(t.mit.velocity_range_rad_s),
                    kp_nm_per_rad: r(t.mit.kp_range_nm_per_rad),
                    kd_nms_per_rad: r(t.mit.kd_range_nm_s_per_rad),
                    torque_nm: r(t.mit.torque_range_nm),
                };
                scale.validate().map_err(|field| ActuatorMapError::BadRange { actuator_type: a.actuator_type.clone(), field })?;
                Ok(Actuator::new(joint, a.bus, a.bus_id, t.gear_ratio, f64::from(a.direction), scale, wire))
            })
            .collect()
    }

    /// Wire units per joint unit of position (1 at the joint side, the gear ratio at the rotor).
    fn ratio(&self) -> f64 {
        match self.wire {
            WireSide::Joint => 1.0,
            WireSide::Motor => self.gear_ratio,
        }
    }

    /// A joint-side set point as the command its frame carries.
    pub fn command_to_motor(&self, joint: &MitCommand) -> MitCommand {
        let (n, d) = (self.ratio(), self.direction);
        MitCommand {
            position_rad: d * n * joint.position_rad,
            velocity_rad_s: d * n * joint.velocity_rad_s,
            kp_nm_per_rad: joint.kp_nm_per_rad / (n * n),
            kd_nms_per_rad: joint.kd_nms_per_rad / (n * n),
            torque_nm: d * joint.torque_nm / n,
        }
    }

    /// A decoded command back at the joint side (the simulated motor's view).
    pub fn command_to_joint(&self, motor: &MitCommand) -> MitCommand {
        let (n, d) = (self.ratio(), self.direction);
        MitCommand {
            position_rad: d * motor.position_rad / n,
            velocity_rad_s: d * motor.velocity_rad_s / n,
            kp_nm_per_rad: motor.kp_nm_per_rad * n * n,
            kd_nms_per_rad: motor.kd_nms_per_rad * n * n,
            torque_nm: d * motor.torque_nm * n,
        }
    }

    /// A decoded reply at the joint side.
    pub fn reply_to_joint(&self, reply: &MitReply) -> JointReading {
        let (n, d) = (self.ratio(), self.direction);
        JointReading { q_rad: d * reply.position_rad / n, qd_rad_s: d * reply.velocity_rad_s / n, tau_nm: d * reply.torque_nm * n }
    }

    /// A joint-side reading as the reply a motor sends (the simulated motor's side).
    pub fn reading_to_motor(&self, reading: &JointReading) -> MitReply {
        let (n, d) = (self.ratio(), self.direction);
        MitReply {
            motor_id: self.can_id,
            position_rad: d * n * reading.q_rad,
            velocity_rad_s: d * n * reading.qd_rad_s,
            torque_nm: d * reading.tau_nm / n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mit::{decode_command, decode_reply, encode_command, encode_reply, MitFrame};
    use proptest::prelude::*;

    fn llama() -> Vec<Actuator> {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/llama/llama.toml");
        let cfg = RobotConfig::from_file(std::path::Path::new(path)).expect("llama.toml parses");
        Actuator::from_robot(&cfg, WireSide::Joint).expect("llama actuators")
    }

    fn within(a: f64, b: f64, step: f64) -> bool {
        (a - b).abs() <= step * (1.0 + 1e-9)
    }

    fn with(a: &Actuator, direction: f64, wire: WireSide) -> Actuator {
        Actuator::new(&a.joint, a.bus, a.can_id, a.gear_ratio, direction, a.joint_scale, wire)
    }

    #[test]
    fn the_llama_map_has_twelve_motors_in_bus_order_with_the_toml_ranges_on_the_wire() {
        let a = llama();
        assert_eq!(a.len(), 12);
        assert_eq!((a[2].joint.as_str(), a[2].bus, a[2].can_id), ("fl_knee", 0, 3));
        assert_eq!((a[6].joint.as_str(), a[6].bus, a[6].can_id), ("hl_hip_roll", 1, 1));
        assert_eq!(a[0].motor_scale, a[0].joint_scale);
        assert_eq!(a[0].joint_scale.torque_nm, Range::new(-180.0, 180.0));
    }

    #[test]
    fn motor_side_frames_carry_rotor_values_through_the_gear() {
        let a = with(&llama()[0], 1.0, WireSide::Motor);
        // Joint torque +-180 N m through a 9:1 gear is +-20 N m at the rotor, position +-12.5 rad
        // is +-112.5 rad of rotor travel, stiffness 500 N m/rad is 500/81 at the rotor.
        assert_eq!(a.motor_scale.torque_nm, Range::new(-20.0, 20.0));
        assert_eq!(a.motor_scale.position_rad, Range::new(-112.5, 112.5));
        assert!((a.motor_scale.kp_nm_per_rad.max - 500.0 / 81.0).abs() < 1e-12);
    }

    #[test]
    fn a_mirrored_motor_flips_position_velocity_and_torque_but_not_gains() {
        let a = Actuator::new("j", 0, 1, 9.0, -1.0, MitScale::MINI_CHEETAH, WireSide::Motor);
        let joint = MitCommand { position_rad: 0.5, velocity_rad_s: -2.0, kp_nm_per_rad: 81.0, kd_nms_per_rad: 8.1, torque_nm: 9.0 };
        let m = a.command_to_motor(&joint);
        assert_eq!((m.position_rad, m.velocity_rad_s, m.kp_nm_per_rad, m.torque_nm), (-4.5, 18.0, 1.0, -1.0));
        assert!((m.kd_nms_per_rad - 0.1).abs() < 1e-12);
        let reading = a.reply_to_joint(&MitReply { motor_id: 1, position_rad: 9.0, velocity_rad_s: -9.0, torque_nm: 2.0 });
        assert_eq!(reading, JointReading { q_rad: -1.0, qd_rad_s: 1.0, tau_nm: -18.0 });
    }

    proptest! {
        // Acceptance 1 over the LLAMA ranges of the robot TOML, through gear and direction.
        #[test]
        fn a_llama_joint_command_round_trips_through_the_frame_within_one_joint_side_step(
            joint in 0usize..12, mirrored in any::<bool>(), rotor in any::<bool>(),
            p in -12.5f64..12.5, v in -25.0f64..25.0, kp in 0.0f64..500.0, kd in 0.0f64..5.0, t in -180.0f64..180.0,
        ) {
            let a = with(&llama()[joint], if mirrored { -1.0 } else { 1.0 }, if rotor { WireSide::Motor } else { WireSide::Joint });
            let cmd = MitCommand { position_rad: p, velocity_rad_s: v, kp_nm_per_rad: kp, kd_nms_per_rad: kd, torque_nm: t };
            let f = encode_command(&a.motor_scale, a.bus, u32::from(a.can_id), &a.command_to_motor(&cmd)).unwrap();
            let MitFrame::Command(m) = decode_command(&a.motor_scale, u32::from(a.can_id), &f).unwrap() else { panic!("special") };
            let back = a.command_to_joint(&m);
            prop_assert!(crate::mit::within_one_step(&a.joint_scale, &back, &cmd), "{back:?} vs {cmd:?}");
        }

        #[test]
        fn a_llama_joint_reading_round_trips_through_the_reply_within_one_joint_side_step(
            joint in 0usize..12, mirrored in any::<bool>(), rotor in any::<bool>(),
            q in -12.5f64..12.5, qd in -25.0f64..25.0, tau in -180.0f64..180.0,
        ) {
            let a = &with(&llama()[joint], if mirrored { -1.0 } else { 1.0 }, if rotor { WireSide::Motor } else { WireSide::Joint });
            let r = JointReading { q_rad: q, qd_rad_s: qd, tau_nm: tau };
            let f = encode_reply(&a.motor_scale, a.bus, 0, &a.reading_to_motor(&r)).unwrap();
            let m = decode_reply(&a.motor_scale, &f).unwrap();
            prop_assert_eq!(m.motor_id, a.can_id);
            let back = a.reply_to_joint(&m);
            let s = a.joint_scale;
            prop_assert!(within(back.q_rad, q, s.position_rad.step(16)));
            prop_assert!(within(back.qd_rad_s, qd, s.velocity_rad_s.step(12)));
            prop_assert!(within(back.tau_nm, tau, s.torque_nm.step(12)));
        }

        #[test]
        fn a_llama_command_beyond_the_ranges_saturates_at_the_joint_side_ends(
            x in prop_oneof![-1e9f64..-500.0, 500.0f64..1e9], mirrored in any::<bool>(), rotor in any::<bool>(),
        ) {
            let a = &with(&llama()[4], if mirrored { -1.0 } else { 1.0 }, if rotor { WireSide::Motor } else { WireSide::Joint });
            let cmd = MitCommand { position_rad: x, velocity_rad_s: x, kp_nm_per_rad: x, kd_nms_per_rad: x, torque_nm: x };
            let f = encode_command(&a.motor_scale, a.bus, u32::from(a.can_id), &a.command_to_motor(&cmd)).unwrap();
            let MitFrame::Command(m) = decode_command(&a.motor_scale, u32::from(a.can_id), &f).unwrap() else { panic!("special") };
            let back = a.command_to_joint(&m);
            let end = |r: Range| if x > 0.0 { r.max } else { r.min };
            let s = a.joint_scale;
            prop_assert!((back.position_rad - end(s.position_rad)).abs() < 1e-9);
            prop_assert!((back.velocity_rad_s - end(s.velocity_rad_s)).abs() < 1e-9);
            prop_assert!((back.kp_nm_per_rad - end(s.kp_nm_per_rad)).abs() < 1e-9);
            prop_assert!((back.kd_nms_per_rad - end(s.kd_nms_per_rad)).abs() < 1e-9);
            prop_assert!((back.torque_nm - end(s.torque_nm)).abs() < 1e-9);
        }
    }
}
