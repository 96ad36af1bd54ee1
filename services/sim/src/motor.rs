//! The simulated motor controllers on the simulated CAN buses: each decodes the command frames
//! addressed to it with the MIT codec the motor-driver encodes with (`cairn-bus-protocol`) and
//! answers with a reply frame, as the reference firmware does.
//!
//! Owns each motor's protocol state (motor mode, zero offset, last command) and the bus
//! counters. It does not move anything: [`SimMotor::torque`] turns a command into a requested
//! torque, and the simulator applies it.
//!
//! Behaviour, as the Mini Cheetah firmware: a motor starts outside motor mode and gives no
//! torque; `enter` starts it, `exit` stops it, `set zero` makes the present position zero. It
//! answers every frame it accepts (commands and special frames) with its position, velocity
//! and current-sensed torque. A frame for no motor on its bus, of the wrong length or with an
//! extended id is ignored and counted. A motor keeps its last command when a period brings none
//! (counted as missed while in motor mode), but not forever: after `command_timeout_periods`
//! consecutive periods in motor mode without an accepted command frame it drops it as the
//! firmware's CAN timeout does (kp, kd and feed-forward torque zero: limp, still in motor mode),
//! counted once per event; the next command frame takes effect again. Special frames do not
//! reset the count (as the STM32 firmware, where only a command frame renews the lease).
//! The default (`[actuators]`, 50 periods) is longer than the motor-driver's own command timeout
//! (20 in the demo), so a driver that loses its controller damps before the motors go limp;
//! only a silent driver (dead, or its frames lost) lets the motors time out.
//!
//! Wire values are mapped to the joint with the driver's own wire map (direction, and the gear
//! ratio for motor-side firmware), so both ends of the bus share one codec and one map.

use cairn_bus_protocol::actuator::{Actuator as WireMap, JointReading};
use cairn_bus_protocol::mit::{self, MitCommand, MitFrame, MitSpecial};
use shared_types::CanFrame;

/// One simulated motor.
#[derive(Clone, Debug, PartialEq)]
pub struct SimMotor {
    /// Bus, CAN id, wire ranges and the wire-to-joint map, as the driver sees this motor.
    pub wire: WireMap,
    /// In motor mode (torque on).
    pub enabled: bool,
    /// Joint position that reads as zero, rad.
    pub zero_offset_rad: f64,
    /// The command in force, at the joint side.
    pub command: Option<MitCommand>,
    got_command: bool,
    /// Consecutive periods in motor mode without an accepted command frame.
    periods_without_command: u32,
}

/// Bus counters since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Frames accepted (commands and special frames).
    pub accepted: u64,
    /// Replies sent.
    pub replies: u64,
    /// Frames addressed to no motor on their bus.
    pub unknown_id: u64,
    /// Frames a motor refused (wrong length, extended id).
    pub malformed: u64,
    /// Periods in which a motor in motor mode received no command.
    pub missed_commands: u64,
    /// Times a motor dropped its command on the command timeout (per motor, summed).
    pub command_timeouts: u64,
}

/// What a motor measured, at the joint, before its reply is encoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Encoder position, rad (joint side, before the zero offset).
    pub position_rad: f64,
    /// Velocity, rad/s.
    pub velocity_rad_s: f64,
    /// Torque from motor current, N m (friction not included).
    pub torque_nm: f64,
}

impl SimMotor {
    /// A motor at rest, outside motor mode.
    pub fn new(wire: WireMap) -> Self {
        Self { wire, enabled: false, zero_offset_rad: 0.0, command: None, got_command: false, periods_without_command: 0 }
    }

    /// The torque the command asks for at measured position `q_rad` (joint side, before the
    /// zero offset) and velocity `qd_rad_s`: `kp (p - q) + kd (v - qd) + tau`; zero outside
    /// motor mode.
    pub fn torque(&self, q_rad: f64, qd_rad_s: f64) -> f64 {
        match (self.enabled, &self.command) {
            (true, Some(c)) => {
                let q = q_rad - self.zero_offset_rad;
                c.kp_nm_per_rad * (c.position_rad - q) + c.kd_nms_per_rad * (c.velocity_rad_s - qd_rad_s) + c.torque_nm
            }
            _ => 0.0,
        }
    }
}

/// Every simulated motor, in bus order of the joints.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorBus {
    /// The motors, one per joint in bus order.
    pub motors: Vec<SimMotor>,
    /// CAN id the motors reply on.
    pub reply_can_id: u32,
    /// Periods without a command frame after which a motor in motor mode goes limp; 0 never.
    pub command_timeout_periods: u32,
    /// Counters.
    pub stats: BusStats,
}

impl MotorBus {
    /// A bus of `motors`, replying on `reply_can_id`, whose motors time out after
    /// `command_timeout_periods` periods without a command (0: never).
    pub fn new(motors: Vec<SimMotor>, reply_can_id: u32, command_timeout_periods: u32) -> Self {
        Self { motors, reply_can_id, command_timeout_periods, stats: BusStats::default() }
    }

    /// Delivers one period's frames: each motor decodes what is addressed to it and answers with
    /// its state `measured[i]` (joint `i` in bus order). Replies are appended to `replies` in the
    /// order the frames came.
    pub fn deliver(&mut self, frames: &[CanFrame], measured: &[Measured], replies: &mut Vec<CanFrame>) {
        for m in &mut self.motors {
            m.got_command = false;
        }
        for f in frames {
            let Some(i) = self.motors.iter().position(|m| m.wire.bus == f.bus && u32::from(m.wire.can_id) == f.id && f.extended == 0) else {
                if f.extended != 0 {
                    self.stats.malformed += 1;
                } else {
                    self.stats.unknown_id += 1;
                }
                continue;
            };
            let m = &mut self.motors[i];
            let decoded = match mit::decode_command(&m.wire.motor_scale, u32::from(m.wire.can_id), f) {
                Ok(d) => d,
                Err(_) => {
                    self.stats.malformed += 1;
                    continue;
                }
            };
            self.stats.accepted += 1;
            match decoded {
                MitFrame::Command(c) => {
                    m.command = Some(m.wire.command_to_joint(&c));
                    m.got_command = true;
                }
                MitFrame::Special(MitSpecial::EnterMotorMode) => m.enabled = true,
                MitFrame::Special(MitSpecial::ExitMotorMode) => {
                    m.enabled = false;
                    m.command = None;
                }
                MitFrame::Special(MitSpecial::SetZero) => m.zero_offset_rad = measured[i].position_rad,
            }
            let s = &measured[i];
            let reply = m.wire.reading_to_motor(&JointReading { q_rad: s.position_rad - m.zero_offset_rad, qd_rad_s: s.velocity_rad_s, tau_nm: s.torque_nm });
            // A measured NaN cannot happen (physics is finite); if it ever did, no reply is
            // better than a made-up one.
            if let Ok(r) = mit::encode_reply(&m.wire.motor_scale, m.wire.bus, self.reply_can_id, &reply) {
                replies.push(r);
                self.stats.replies += 1;
            }
        }
        self.end_period();
    }

    /// Counts the motors in motor mode that got no command this period and times out those
    /// that have gone `command_timeout_periods` without one.
    fn end_period(&mut self) {
        let timeout = self.command_timeout_periods;
        for m in &mut self.motors {
            if !m.enabled || m.got_command {
                m.periods_without_command = 0;
                continue;
            }
            self.stats.missed_commands += 1;
            m.periods_without_command = m.periods_without_command.saturating_add(1);
            // Equality, not `>=`: one event per silence; a motor without a command has none to drop.
            if timeout > 0 && m.periods_without_command == timeout && m.command.is_some() {
                m.command = Some(MitCommand::damping(0.0));
                self.stats.command_timeouts += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_bus_protocol::actuator::WireSide;
    use cairn_bus_protocol::mit::MitScale;

    const REST: Measured = Measured { position_rad: 0.1, velocity_rad_s: 0.0, torque_nm: 0.0 };

    fn bus(timeout: u32) -> MotorBus {
        MotorBus::new(vec![SimMotor::new(WireMap::new("knee", 0, 1, 1.0, 1.0, MitScale::MINI_CHEETAH, WireSide::Joint))], 0, timeout)
    }

    fn send(b: &mut MotorBus, frames: &[CanFrame]) {
        b.deliver(frames, &[REST], &mut Vec::new());
    }

    fn hold() -> CanFrame {
        let c = MitCommand { position_rad: 0.5, velocity_rad_s: 0.0, kp_nm_per_rad: 100.0, kd_nms_per_rad: 1.0, torque_nm: 3.0 };
        mit::encode_command(&MitScale::MINI_CHEETAH, 0, 1, &c).unwrap()
    }

    /// A bus whose motor is in motor mode holding [`hold`].
    fn holding(timeout: u32) -> MotorBus {
        let mut b = bus(timeout);
        send(&mut b, &[mit::encode_special(0, 1, MitSpecial::EnterMotorMode).unwrap()]);
        send(&mut b, &[hold()]);
        assert!(b.motors[0].torque(0.1, 0.0) > 10.0);
        b
    }

    #[test]
    fn a_motor_holds_its_command_until_the_timeout_then_goes_limp_once() {
        let mut b = holding(50);
        let (held, missed) = (b.motors[0].torque(0.1, 0.0), b.stats.missed_commands);
        for k in 1..50 {
            send(&mut b, &[]);
            assert_eq!(b.motors[0].torque(0.1, 0.0), held, "period {k} without a frame");
        }
        assert_eq!(b.stats.command_timeouts, 0);
        send(&mut b, &[]);
        for (q, qd) in [(0.1, 0.0), (-2.0, 5.0), (3.0, -20.0)] {
            assert_eq!(b.motors[0].torque(q, qd), 0.0, "limp at q {q}, qd {qd}");
        }
        assert!(b.motors[0].enabled, "still in motor mode");
        for _ in 0..200 {
            send(&mut b, &[]);
        }
        assert_eq!((b.stats.command_timeouts, b.stats.missed_commands - missed), (1, 250), "one timeout per silence");
    }

    #[test]
    fn a_new_command_re_arms_a_timed_out_motor() {
        let mut b = holding(3);
        let held = b.motors[0].torque(0.1, 0.0);
        for _ in 0..3 {
            send(&mut b, &[]);
        }
        assert_eq!(b.motors[0].torque(0.1, 0.0), 0.0);
        send(&mut b, &[hold()]);
        assert_eq!(b.motors[0].torque(0.1, 0.0), held, "the next command takes effect");
        // The count starts again from that command.
        for _ in 0..2 {
            send(&mut b, &[]);
        }
        assert_eq!(b.motors[0].torque(0.1, 0.0), held);
        send(&mut b, &[]);
        assert_eq!((b.motors[0].torque(0.1, 0.0), b.stats.command_timeouts), (0.0, 2));
    }

    #[test]
    fn a_zero_timeout_keeps_the_last_command_forever() {
        let mut b = holding(0);
        let held = b.motors[0].torque(0.1, 0.0);
        for _ in 0..10_000 {
            send(&mut b, &[]);
        }
        assert_eq!((b.motors[0].torque(0.1, 0.0), b.stats.command_timeouts), (held, 0));
    }

    #[test]
    fn a_motor_outside_motor_mode_or_without_a_command_never_times_out() {
        let mut b = bus(2);
        for _ in 0..5 {
            send(&mut b, &[]);
        }
        send(&mut b, &[mit::encode_special(0, 1, MitSpecial::EnterMotorMode).unwrap()]);
        for _ in 0..5 {
            send(&mut b, &[]);
        }
        assert_eq!((b.stats.command_timeouts, b.stats.missed_commands), (0, 6));
    }
}
