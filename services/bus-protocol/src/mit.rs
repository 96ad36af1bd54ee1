//! The MIT Mini-Cheetah / T-Motor "MIT mode" CAN protocol: command and reply frames and the
//! special mode frames, with every value scaled linearly over a per-motor range.
//!
//! A field of `bits` bits maps `x` in `[min, max]` to `floor((x - min) (2^bits - 1) / (max - min))`,
//! truncating as the reference firmware's `float_to_uint` does, so a round trip is within one
//! quantisation step.
//! Values outside the range saturate at its ends (never wrap); NaN is refused before any byte is
//! written, so a NaN can never reach a motor. Decoding refuses frames of the wrong length or
//! id. All quantities are in SI units at the side of the range given ([`crate::actuator`]
//! converts between motor and joint side with gear ratio and direction).
//!
//! Layouts (big-endian bit packing, as the original firmware):
//!
//! | frame | bytes | content |
//! | --- | --- | --- |
//! | command | 8 | position 16, velocity 12, kp 12, kd 12, torque 12 bits |
//! | reply | 6 | motor id 8, position 16, velocity 12, torque 12 bits |
//! | enter / exit / set zero | 8 | `FF FF FF FF FF FF FF` then `FC` / `FD` / `FE` |

use shared_types::CanFrame;

/// A closed range `[min, max]` a fixed-point field maps onto.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Smallest value, encoded as 0.
    pub min: f64,
    /// Largest value, encoded as all ones.
    pub max: f64,
}

impl Range {
    /// The range `[min, max]`.
    pub const fn new(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// One quantisation step of a `bits`-bit field over this range.
    pub fn step(&self, bits: u32) -> f64 {
        (self.max - self.min) / ((1u32 << bits) - 1) as f64
    }

    fn encode(&self, x: f64, bits: u32) -> u32 {
        let top = (1u32 << bits) - 1;
        let x = x.clamp(self.min, self.max);
        // Truncation, as the firmware: the same value encodes to the same bits on both ends.
        (((x - self.min) / (self.max - self.min)) * top as f64) as u32
    }

    fn decode(&self, v: u32, bits: u32) -> f64 {
        let top = (1u32 << bits) - 1;
        self.min + (v.min(top) as f64) * (self.max - self.min) / top as f64
    }

    fn is_valid(&self) -> bool {
        self.min.is_finite() && self.max.is_finite() && self.max > self.min
    }
}

/// The ranges of one motor's fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitScale {
    /// Position, rad.
    pub position_rad: Range,
    /// Velocity, rad/s.
    pub velocity_rad_s: Range,
    /// Stiffness, N m/rad.
    pub kp_nm_per_rad: Range,
    /// Damping, N m s/rad.
    pub kd_nms_per_rad: Range,
    /// Torque, N m.
    pub torque_nm: Range,
}

impl MitScale {
    /// The Mini Cheetah actuator's ranges: P +-12.5 rad, V +-65 rad/s, Kp 0-500, Kd 0-5,
    /// T +-18 N m (Katz 2018, and the reference firmware's defaults).
    pub const MINI_CHEETAH: MitScale = MitScale {
        position_rad: Range::new(-12.5, 12.5),
        velocity_rad_s: Range::new(-65.0, 65.0),
        kp_nm_per_rad: Range::new(0.0, 500.0),
        kd_nms_per_rad: Range::new(0.0, 5.0),
        torque_nm: Range::new(-18.0, 18.0),
    };

    /// Checks every range is finite with `max > min`; names the first that is not.
    pub fn validate(&self) -> Result<(), &'static str> {
        for (name, r) in [
            ("position_rad", self.position_rad),
            ("velocity_rad_s", self.velocity_rad_s),
            ("kp_nm_per_rad", self.kp_nm_per_rad),
            ("kd_nms_per_rad", self.kd_nms_per_rad),
            ("torque_nm", self.torque_nm),
        ] {
            if !r.is_valid() {
                return Err(name);
            }
        }
        Ok(())
    }
}

/// A motor command: impedance set point plus feed-forward torque.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitCommand {
    /// Desired position, rad.
    pub position_rad: f64,
    /// Desired velocity, rad/s.
    pub velocity_rad_s: f64,
    /// Stiffness, N m/rad.
    pub kp_nm_per_rad: f64,
    /// Damping, N m s/rad.
    pub kd_nms_per_rad: f64,
    /// Feed-forward torque, N m.
    pub torque_nm: f64,
}

impl MitCommand {
    /// Damping: no position gain, velocity damping `kd`, no feed-forward.
    pub fn damping(kd_nms_per_rad: f64) -> Self {
        Self { position_rad: 0.0, velocity_rad_s: 0.0, kp_nm_per_rad: 0.0, kd_nms_per_rad, torque_nm: 0.0 }
    }
}

/// A motor's reply: measured state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitReply {
    /// The replying motor's id (first data byte).
    pub motor_id: u8,
    /// Position, rad.
    pub position_rad: f64,
    /// Velocity, rad/s.
    pub velocity_rad_s: f64,
    /// Torque (from motor current), N m.
    pub torque_nm: f64,
}

/// The special frames that change a motor's mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MitSpecial {
    /// Enter motor mode (`...FC`).
    EnterMotorMode,
    /// Exit motor mode (`...FD`).
    ExitMotorMode,
    /// Set the current position as zero (`...FE`).
    SetZero,
}

impl MitSpecial {
    fn last_byte(self) -> u8 {
        match self {
            MitSpecial::EnterMotorMode => 0xFC,
            MitSpecial::ExitMotorMode => 0xFD,
            MitSpecial::SetZero => 0xFE,
        }
    }
}

/// What a command frame decodes to on the motor side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MitFrame {
    /// A set point.
    Command(MitCommand),
    /// A mode change.
    Special(MitSpecial),
}

/// A value could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MitEncodeError {
    /// A field is NaN: refused, never sent.
    #[error("MIT command field `{field}` is NaN")]
    NotANumber {
        /// The field.
        field: &'static str,
    },
    /// The CAN id does not fit an 11-bit standard id.
    #[error("motor id {id} does not fit an 11-bit CAN id")]
    BadId {
        /// The id.
        id: u32,
    },
}

/// A frame could not be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum MitDecodeError {
    /// Wrong data length for the frame kind.
    #[error("frame of {got} bytes where {expected} were expected")]
    WrongLength {
        /// Bytes expected.
        expected: u8,
        /// Bytes received.
        got: u8,
    },
    /// A 29-bit frame, which the protocol never uses.
    #[error("extended (29-bit) frame id {id:#x}: the MIT protocol uses 11-bit ids")]
    ExtendedId {
        /// The id.
        id: u32,
    },
    /// The frame is addressed to another motor.
    #[error("frame for id {got}, expected {expected}")]
    WrongId {
        /// Id expected.
        expected: u32,
        /// Id found.
        got: u32,
    },
}

fn frame(bus: u8, id: u32, data: [u8; 8], dlc: u8) -> Result<CanFrame, MitEncodeError> {
    if id > 0x7FF {
        return Err(MitEncodeError::BadId { id });
    }
    Ok(CanFrame { id, bus, dlc, extended: 0, _pad: 0, data })
}

/// Encodes a command to the motor with CAN id `id` on `bus`. Out-of-range values saturate;
/// NaN is refused.
pub fn encode_command(scale: &MitScale, bus: u8, id: u32, cmd: &MitCommand) -> Result<CanFrame, MitEncodeError> {
    for (field, v) in [
        ("position_rad", cmd.position_rad),
        ("velocity_rad_s", cmd.velocity_rad_s),
        ("kp_nm_per_rad", cmd.kp_nm_per_rad),
        ("kd_nms_per_rad", cmd.kd_nms_per_rad),
        ("torque_nm", cmd.torque_nm),
    ] {
        if v.is_nan() {
            return Err(MitEncodeError::NotANumber { field });
        }
    }
    let p = scale.position_rad.encode(cmd.position_rad, 16);
    let v = scale.velocity_rad_s.encode(cmd.velocity_rad_s, 12);
    let kp = scale.kp_nm_per_rad.encode(cmd.kp_nm_per_rad, 12);
    let kd = scale.kd_nms_per_rad.encode(cmd.kd_nms_per_rad, 12);
    let t = scale.torque_nm.encode(cmd.torque_nm, 12);
    let data = [
        (p >> 8) as u8,
        p as u8,
        (v >> 4) as u8,
        (((v & 0xF) << 4) | (kp >> 8)) as u8,
        kp as u8,
        (kd >> 4) as u8,
        (((kd & 0xF) << 4) | (t >> 8)) as u8,
        t as u8,
    ];
    frame(bus, id, data, 8)
}

/// Encodes a special mode frame.
pub fn encode_special(bus: u8, id: u32, special: MitSpecial) -> Result<CanFrame, MitEncodeError> {
    let mut data = [0xFF; 8];
    data[7] = special.last_byte();
    frame(bus, id, data, 8)
}

fn check_standard(f: &CanFrame, expected_len: u8) -> Result<(), MitDecodeError> {
    if f.extended != 0 {
        return Err(MitDecodeError::ExtendedId { id: f.id });
    }
    if f.dlc != expected_len {
        return Err(MitDecodeError::WrongLength { expected: expected_len, got: f.dlc });
    }
    Ok(())
}

/// Decodes a frame received by the motor with CAN id `id` (the simulated motor's side).
pub fn decode_command(scale: &MitScale, id: u32, f: &CanFrame) -> Result<MitFrame, MitDecodeError> {
    check_standard(f, 8)?;
    if f.id != id {
        return Err(MitDecodeError::WrongId { expected: id, got: f.id });
    }
    let d = &f.data;
    if d[..7].iter().all(|&b| b == 0xFF) {
        match d[7] {
            0xFC => return Ok(MitFrame::Special(MitSpecial::EnterMotorMode)),
            0xFD => return Ok(MitFrame::Special(MitSpecial::ExitMotorMode)),
            0xFE => return Ok(MitFrame::Special(MitSpecial::SetZero)),
            _ => {}
        }
    }
    let p = (u32::from(d[0]) << 8) | u32::from(d[1]);
    let v = (u32::from(d[2]) << 4) | (u32::from(d[3]) >> 4);
    let kp = ((u32::from(d[3]) & 0xF) << 8) | u32::from(d[4]);
    let kd = (u32::from(d[5]) << 4) | (u32::from(d[6]) >> 4);
    let t = ((u32::from(d[6]) & 0xF) << 8) | u32::from(d[7]);
    Ok(MitFrame::Command(MitCommand {
        position_rad: scale.position_rad.decode(p, 16),
        velocity_rad_s: scale.velocity_rad_s.decode(v, 12),
        kp_nm_per_rad: scale.kp_nm_per_rad.decode(kp, 12),
        kd_nms_per_rad: scale.kd_nms_per_rad.decode(kd, 12),
        torque_nm: scale.torque_nm.decode(t, 12),
    }))
}

/// Encodes a motor's reply, sent with CAN id `reply_id` on `bus` (the simulated motor's side).
/// Out-of-range values saturate; NaN is refused.
pub fn encode_reply(scale: &MitScale, bus: u8, reply_id: u32, reply: &MitReply) -> Result<CanFrame, MitEncodeError> {
    for (field, v) in [("position_rad", reply.position_rad), ("velocity_rad_s", reply.velocity_rad_s), ("torque_nm", reply.torque_nm)] {
        if v.is_nan() {
            return Err(MitEncodeError::NotANumber { field });
        }
    }
    let p = scale.position_rad.encode(reply.position_rad, 16);
    let v = scale.velocity_rad_s.encode(reply.velocity_rad_s, 12);
    let t = scale.torque_nm.encode(reply.torque_nm, 12);
    let data = [reply.motor_id, (p >> 8) as u8, p as u8, (v >> 4) as u8, (((v & 0xF) << 4) | (t >> 8)) as u8, t as u8, 0, 0];
    frame(bus, reply_id, data, 6)
}

/// Decodes a reply frame (the driver's side). The motor id is the first data byte.
pub fn decode_reply(scale: &MitScale, f: &CanFrame) -> Result<MitReply, MitDecodeError> {
    check_standard(f, 6)?;
    let d = &f.data;
    let p = (u32::from(d[1]) << 8) | u32::from(d[2]);
    let v = (u32::from(d[3]) << 4) | (u32::from(d[4]) >> 4);
    let t = ((u32::from(d[4]) & 0xF) << 8) | u32::from(d[5]);
    Ok(MitReply {
        motor_id: d[0],
        position_rad: scale.position_rad.decode(p, 16),
        velocity_rad_s: scale.velocity_rad_s.decode(v, 12),
        torque_nm: scale.torque_nm.decode(t, 12),
    })
}

/// Whether every field of `a` is within one quantisation step of `b` over `s` (the round-trip
/// property the tests hold the codec to).
#[cfg(test)]
pub(crate) fn within_one_step(s: &MitScale, a: &MitCommand, b: &MitCommand) -> bool {
    let within = |x: f64, y: f64, step: f64| (x - y).abs() <= step * (1.0 + 1e-9);
    within(a.position_rad, b.position_rad, s.position_rad.step(16))
        && within(a.velocity_rad_s, b.velocity_rad_s, s.velocity_rad_s.step(12))
        && within(a.kp_nm_per_rad, b.kp_nm_per_rad, s.kp_nm_per_rad.step(12))
        && within(a.kd_nms_per_rad, b.kd_nms_per_rad, s.kd_nms_per_rad.step(12))
        && within(a.torque_nm, b.torque_nm, s.torque_nm.step(12))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const S: MitScale = MitScale::MINI_CHEETAH;

    fn within(a: f64, b: f64, step: f64) -> bool {
        (a - b).abs() <= step * (1.0 + 1e-9)
    }

    proptest! {
        #[test]
        fn a_command_round_trips_within_one_step(
            p in -12.5f64..12.5, v in -65.0f64..65.0, kp in 0.0f64..500.0, kd in 0.0f64..5.0, t in -18.0f64..18.0,
        ) {
            let cmd = MitCommand { position_rad: p, velocity_rad_s: v, kp_nm_per_rad: kp, kd_nms_per_rad: kd, torque_nm: t };
            let f = encode_command(&S, 0, 3, &cmd).unwrap();
            let MitFrame::Command(back) = decode_command(&S, 3, &f).unwrap() else { panic!("decoded as special") };
            prop_assert!(within_one_step(&S, &back, &cmd), "{back:?} vs {cmd:?}");
        }

        #[test]
        fn a_reply_round_trips_within_one_step(id in 0u8..=255, p in -12.5f64..12.5, v in -65.0f64..65.0, t in -18.0f64..18.0) {
            let r = MitReply { motor_id: id, position_rad: p, velocity_rad_s: v, torque_nm: t };
            let back = decode_reply(&S, &encode_reply(&S, 1, 0, &r).unwrap()).unwrap();
            prop_assert_eq!(back.motor_id, id);
            prop_assert!(within(back.position_rad, p, S.position_rad.step(16)));
            prop_assert!(within(back.velocity_rad_s, v, S.velocity_rad_s.step(12)));
            prop_assert!(within(back.torque_nm, t, S.torque_nm.step(12)));
        }

        #[test]
        fn out_of_range_values_saturate_and_never_wrap(x in prop_oneof![-1e12f64..-18.0, 18.0f64..1e12]) {
            let cmd = MitCommand { position_rad: x, velocity_rad_s: x, kp_nm_per_rad: x, kd_nms_per_rad: x, torque_nm: x };
            let MitFrame::Command(back) = decode_command(&S, 1, &encode_command(&S, 0, 1, &cmd).unwrap()).unwrap() else { panic!() };
            let end = |r: Range| if x > 0.0 { r.max } else { r.min };
            prop_assert_eq!(back.position_rad, end(S.position_rad));
            prop_assert_eq!(back.velocity_rad_s, end(S.velocity_rad_s));
            prop_assert_eq!(back.kp_nm_per_rad, end(S.kp_nm_per_rad));
            prop_assert_eq!(back.kd_nms_per_rad, end(S.kd_nms_per_rad));
            prop_assert_eq!(back.torque_nm, end(S.torque_nm));
        }
    }

    #[test]
    fn infinities_saturate_and_nan_is_refused() {
        let mut cmd = MitCommand::damping(1.0);
        cmd.torque_nm = f64::INFINITY;
        let MitFrame::Command(back) = decode_command(&S, 1, &encode_command(&S, 0, 1, &cmd).unwrap()).unwrap() else { panic!() };
        assert_eq!(back.torque_nm, 18.0);
        cmd.kd_nms_per_rad = f64::NAN;
        assert_eq!(encode_command(&S, 0, 1, &cmd), Err(MitEncodeError::NotANumber { field: "kd_nms_per_rad" }));
        let r = MitReply { motor_id: 1, position_rad: f64::NAN, velocity_rad_s: 0.0, torque_nm: 0.0 };
        assert_eq!(encode_reply(&S, 0, 0, &r).unwrap_err().to_string(), "MIT command field `position_rad` is NaN");
    }

    #[test]
    fn special_frames_have_the_reference_bytes() {
        let f = encode_special(0, 5, MitSpecial::EnterMotorMode).unwrap();
        assert_eq!(f.data, [0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC]);
        assert_eq!(decode_command(&S, 5, &f), Ok(MitFrame::Special(MitSpecial::EnterMotorMode)));
        assert_eq!(encode_special(0, 5, MitSpecial::ExitMotorMode).unwrap().data[7], 0xFD);
        assert_eq!(encode_special(0, 5, MitSpecial::SetZero).unwrap().data[7], 0xFE);
    }

    #[test]
    fn a_zero_command_packs_the_reference_bit_layout() {
        // Mid-range position and velocity, zero gains, zero torque: the firmware's known bytes.
        let f = encode_command(&S, 0, 1, &MitCommand::damping(0.0)).unwrap();
        assert_eq!(f.data, [0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF]);
    }

    #[test]
    fn malformed_frames_are_refused_with_a_reason() {
        let mut f = encode_command(&S, 0, 1, &MitCommand::damping(1.0)).unwrap();
        f.dlc = 6;
        assert_eq!(decode_command(&S, 1, &f), Err(MitDecodeError::WrongLength { expected: 8, got: 6 }));
        f.dlc = 8;
        assert_eq!(decode_command(&S, 2, &f), Err(MitDecodeError::WrongId { expected: 2, got: 1 }));
        f.extended = 1;
        assert!(matches!(decode_command(&S, 1, &f), Err(MitDecodeError::ExtendedId { .. })));
        let mut r = encode_reply(&S, 0, 0, &MitReply { motor_id: 1, position_rad: 0.0, velocity_rad_s: 0.0, torque_nm: 0.0 }).unwrap();
        r.dlc = 8;
        assert_eq!(decode_reply(&S, &r).unwrap_err().to_string(), "frame of 8 bytes where 6 were expected");
        assert_eq!(encode_special(0, 0x800, MitSpecial::SetZero), Err(MitEncodeError::BadId { id: 0x800 }));
    }
}
