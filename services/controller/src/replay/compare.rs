//! Comparing a replayed joint command with the recorded one, field by field and bit for bit.

use serde::Serialize;
use shared_types::{JointCommand, MAX_JOINTS};

/// A field of [`JointCommand`] that replay compares (the header, written by the publisher, is
/// not).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandField {
    /// `len`, the number of valid joints.
    Len,
    /// `q_des_rad`.
    QDesRad,
    /// `qd_des_rad_s`.
    QdDesRadS,
    /// `tau_ff_nm`.
    TauFfNm,
    /// `kp_nm_per_rad`.
    KpNmPerRad,
    /// `kd_nms_per_rad`.
    KdNmsPerRad,
    /// `mode`, the per-joint [`JointMode`](shared_types::JointMode) codes.
    Mode,
}

impl CommandField {
    /// Every field, in the order a tick's first difference is looked for.
    pub const ALL: [CommandField; 7] = [Self::Len, Self::QDesRad, Self::QdDesRadS, Self::TauFfNm, Self::KpNmPerRad, Self::KdNmsPerRad, Self::Mode];

    /// The field's name in the sample type.
    pub fn name(self) -> &'static str {
        match self {
            Self::Len => "len",
            Self::QDesRad => "q_des_rad",
            Self::QdDesRadS => "qd_des_rad_s",
            Self::TauFfNm => "tau_ff_nm",
            Self::KpNmPerRad => "kp_nm_per_rad",
            Self::KdNmsPerRad => "kd_nms_per_rad",
            Self::Mode => "mode",
        }
    }

    /// The field's values as f64 (every joint slot, valid or not: both sides zero the rest).
    fn values(self, c: &JointCommand) -> [f64; MAX_JOINTS] {
        let mut v = [0.0; MAX_JOINTS];
        match self {
            Self::Len => v[0] = f64::from(c.len),
            Self::QDesRad => v = c.q_des_rad,
            Self::QdDesRadS => v = c.qd_des_rad_s,
            Self::TauFfNm => v = c.tau_ff_nm,
            Self::KpNmPerRad => v = c.kp_nm_per_rad,
            Self::KdNmsPerRad => v = c.kd_nms_per_rad,
            Self::Mode => {
                for (d, &m) in v.iter_mut().zip(&c.mode) {
                    *d = f64::from(m);
                }
            }
        }
        v
    }

    fn slots(self) -> usize {
        if self == Self::Len {
            1
        } else {
            MAX_JOINTS
        }
    }
}

/// One value that differs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValueDifference {
    /// The field.
    pub field: CommandField,
    /// The joint (bus order; 0 for `len`).
    pub joint: usize,
    /// The recorded value.
    pub recorded: f64,
    /// The replayed value.
    pub replayed: f64,
}

impl ValueDifference {
    /// `|replayed - recorded|`; infinite when either is NaN (the bits differ, the distance is
    /// unknown).
    pub fn abs(&self) -> f64 {
        let d = (self.replayed - self.recorded).abs();
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }
}

/// How a replayed command compares with the recorded one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandComparison {
    /// The first value whose bits differ, in [`CommandField::ALL`] order then by joint; `None`
    /// when the commands are identical.
    pub first: Option<ValueDifference>,
    /// The largest difference of each field ([`CommandField::ALL`] order), `None` where every
    /// value is identical.
    pub largest: [Option<ValueDifference>; 7],
}

impl CommandComparison {
    /// Whether every compared bit is equal.
    pub fn identical(&self) -> bool {
        self.first.is_none()
    }
}

/// Compares every field of `replayed` with `recorded` bit for bit (so `0.0` and `-0.0`
/// differ, by a distance of 0).
pub fn compare_commands(recorded: &JointCommand, replayed: &JointCommand) -> CommandComparison {
    let mut out = CommandComparison { first: None, largest: [None; 7] };
    for (k, field) in CommandField::ALL.into_iter().enumerate() {
        let (a, b) = (field.values(recorded), field.values(replayed));
        for joint in 0..field.slots() {
            if a[joint].to_bits() == b[joint].to_bits() {
                continue;
            }
            let d = ValueDifference { field, joint, recorded: a[joint], replayed: b[joint] };
            out.first.get_or_insert(d);
            if out.largest[k].is_none_or(|l| d.abs() > l.abs()) {
                out.largest[k] = Some(d);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command() -> JointCommand {
        let mut c: JointCommand = bytemuck::Zeroable::zeroed();
        c.len = 12;
        for j in 0..12 {
            c.q_des_rad[j] = 0.1 * j as f64;
            c.kp_nm_per_rad[j] = 300.0;
            c.kd_nms_per_rad[j] = 5.0;
            c.tau_ff_nm[j] = -1.5 + j as f64;
            c.mode[j] = 1;
        }
        c
    }

    #[test]
    fn identical_commands_compare_identical_whatever_their_headers() {
        let a = command();
        let mut b = a;
        b.header.seq = 99;
        b.header.stamp_ns = 12345;
        let c = compare_commands(&a, &b);
        assert!(c.identical());
        assert_eq!(c.largest, [None; 7]);
    }

    #[test]
    fn the_first_difference_is_by_field_order_then_joint_and_the_largest_is_per_field() {
        let a = command();
        let mut b = a;
        b.kp_nm_per_rad[3] = 250.0;
        b.kp_nm_per_rad[7] = 200.0;
        b.tau_ff_nm[9] += 1e-12;
        b.mode[11] = 0;
        let c = compare_commands(&a, &b);
        assert!(!c.identical());
        // tau_ff comes before kp in the field order.
        assert_eq!(c.first, Some(ValueDifference { field: CommandField::TauFfNm, joint: 9, recorded: a.tau_ff_nm[9], replayed: b.tau_ff_nm[9] }));
        let kp = c.largest[4].expect("kp differs");
        assert_eq!((kp.field, kp.joint, kp.abs()), (CommandField::KpNmPerRad, 7, 100.0));
        let mode = c.largest[6].expect("mode differs");
        assert_eq!((mode.joint, mode.recorded, mode.replayed), (11, 1.0, 0.0));
        assert!(c.largest[1].is_none() && c.largest[2].is_none() && c.largest[5].is_none());
    }

    #[test]
    fn bits_decide_signed_zero_differs_and_nan_is_an_infinite_distance() {
        let a = command();
        let mut b = a;
        b.qd_des_rad_s[0] = -0.0;
        let c = compare_commands(&a, &b);
        let d = c.first.expect("-0.0 is not the bits of 0.0");
        assert_eq!((d.field, d.joint, d.abs()), (CommandField::QdDesRadS, 0, 0.0));
        b.q_des_rad[2] = f64::NAN;
        let c = compare_commands(&a, &b);
        assert_eq!(c.first.map(|d| (d.field, d.joint)), Some((CommandField::QDesRad, 2)));
        assert_eq!(c.largest[1].map(|d| d.abs()), Some(f64::INFINITY));
    }

    #[test]
    fn a_different_joint_count_is_reported_as_len() {
        let a = command();
        let mut b = a;
        b.len = 8;
        let c = compare_commands(&a, &b);
        assert_eq!(c.first, Some(ValueDifference { field: CommandField::Len, joint: 0, recorded: 12.0, replayed: 8.0 }));
    }
}
