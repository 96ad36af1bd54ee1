//! The driver core without shared memory: every safety rule, cycle by cycle, on LLAMA's twelve
//! motors with the shipped `driver.toml`.

use cairn_bus_protocol::actuator::JointReading;
use cairn_motor_driver::{DampReason, Driver, DriverInput, DriverOutput, Frames, Safety};
use crate::common::*;
use shared_types::joint_status::{CLAMPED, DAMPING, OUT_OF_RANGE, REPLY_MISSING};
use shared_types::{JointCommand, JointMode, Validate};

struct Rig {
    driver: Driver,
    out: DriverOutput,
    replies: Frames,
}

impl Rig {
    fn new() -> Self {
        Self::from(Driver::new(llama_setup().params).unwrap())
    }

    fn from(driver: Driver) -> Self {
        let replies = replies(&driver.params().actuators, stance);
        Self { driver, out: DriverOutput::default(), replies }
    }

    fn step(&mut self, command: Option<&JointCommand>, estop: Option<bool>, rearm: bool) -> Safety {
        let input = DriverInput { now_ns: 0, command, commands_refused_upstream: 0, estop, rearm, replies: self.replies.as_slice() };
        self.driver.step(&input, &mut self.out);
        self.out.safety
    }

    fn sent(&self) -> Vec<cairn_bus_protocol::mit::MitCommand> {
        decoded(&self.driver.params().actuators, self.out.frames.as_slice())
    }

    fn all_damping(&self) -> bool {
        self.sent().iter().all(is_damping) && self.out.state.status[..12].iter().all(|s| s & DAMPING != 0)
    }
}

/// `frames` without its `skip`-th frame.
fn without(frames: &Frames, skip: usize) -> Frames {
    let mut out = Frames::default();
    for (i, f) in frames.as_slice().iter().enumerate() {
        if i != skip {
            out.push(*f);
        }
    }
    out
}

fn knee_hold() -> JointCommand {
    // Hip roll 0.3, hip pitch 0.6, knee -1.2 on every leg: inside every joint's limits.
    let mut c = command(12, 0.0, 100.0);
    for leg in 0..4 {
        c.q_des_rad[3 * leg] = 0.3;
        c.q_des_rad[3 * leg + 1] = 0.6;
        c.q_des_rad[3 * leg + 2] = -1.2;
    }
    c
}

#[test]
fn the_driver_damps_until_the_first_valid_command_and_then_follows_it() {
    let mut rig = Rig::new();
    assert_eq!(rig.step(None, None, false), Safety::Waiting);
    assert!(rig.all_damping());
    assert_eq!(rig.step(Some(&knee_hold()), None, false), Safety::Armed);
    let sent = rig.sent();
    assert!((sent[2].position_rad - -1.2).abs() < 1e-3, "{:?}", sent[2]);
    assert!((sent[0].kp_nm_per_rad - 100.0).abs() < 0.2);
    assert_eq!(rig.out.state.status[..12], [0; 12]);
    assert_eq!(rig.out.state.len, 12);
    assert!((rig.out.state.q_rad[5] - -1.2).abs() < 1e-3 && (rig.out.state.tau_measured_nm[5] - 5.0).abs() < 0.1);
    rig.out.state.validate().unwrap();
}

#[test]
fn the_driver_damps_every_motor_when_commands_stop_for_two_periods_and_stays_damped_until_rearmed() {
    let mut rig = Rig::new();
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    // One period without a command: the last command is held.
    assert_eq!(rig.step(None, None, false), Safety::Armed);
    assert!(!rig.sent().iter().any(is_damping));
    // Two: damping, in that very cycle's frames.
    assert_eq!(rig.step(None, None, false), Safety::Damping(DampReason::CommandTimeout));
    assert!(rig.all_damping());
    // Commands resuming do not re-arm by themselves.
    assert_eq!(rig.step(Some(&c), None, false), Safety::Damping(DampReason::CommandTimeout));
    assert!(rig.all_damping());
    // A re-arm with a current command restores control at once.
    assert_eq!(rig.step(Some(&c), None, true), Safety::Armed);
    assert!(!rig.sent().iter().any(is_damping));
    assert_eq!((rig.driver.counters().dampings, rig.driver.counters().rearms), (1, 1));
}

#[test]
fn an_estop_damps_in_the_same_cycle_and_a_rearm_waits_for_its_release() {
    let mut rig = Rig::new();
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    assert_eq!(rig.step(Some(&c), Some(true), false), Safety::Damping(DampReason::EStop));
    assert!(rig.all_damping());
    // Re-arm requested while the e-stop is still engaged: it waits...
    assert_eq!(rig.step(Some(&c), None, true), Safety::Damping(DampReason::EStop));
    assert_eq!(rig.step(Some(&c), Some(true), false), Safety::Damping(DampReason::EStop));
    // ...and the release (as the supervisor sends it right after forwarding the request) arms.
    assert_eq!(rig.step(Some(&c), Some(false), false), Safety::Armed);
    assert_eq!(rig.driver.counters().rearms, 1);
}

#[test]
fn a_released_estop_alone_does_not_rearm() {
    let mut rig = Rig::new();
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    rig.step(Some(&c), Some(true), false);
    for _ in 0..10 {
        assert_eq!(rig.step(Some(&c), Some(false), false), Safety::Damping(DampReason::EStop));
    }
}

#[test]
fn a_rearm_that_cannot_be_honoured_expires_after_its_window_and_is_counted() {
    let setup = llama_setup();
    let window = setup.params.rearm_window_periods;
    let mut rig = Rig::from(Driver::new(setup.params).unwrap());
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    rig.step(None, None, false);
    rig.step(None, None, false);
    // Re-arm without commands: nothing to follow, so it waits, then expires.
    rig.step(None, None, true);
    for _ in 0..window {
        assert!(matches!(rig.step(None, None, false), Safety::Damping(_)));
    }
    assert_eq!(rig.driver.counters().rearms_refused, 1);
    // Expired: a command arriving now does not arm.
    assert!(matches!(rig.step(Some(&c), None, false), Safety::Damping(_)));
}

#[test]
fn a_command_beyond_the_limits_is_clamped_and_the_clamp_is_reported() {
    let mut rig = Rig::new();
    let mut c = knee_hold();
    c.q_des_rad[2] = 0.5; // knee limit is -2.09..0
    c.tau_ff_nm[4] = 1000.0; // actuator limit 160 N m, within the sample's 2000 N m bound
    c.qd_des_rad_s[7] = -150.0; // speed limit 20 rad/s
    c.kp_nm_per_rad[9] = 4000.0; // MIT kp range 0..500
    rig.step(Some(&c), None, false);
    let sent = rig.sent();
    assert!(sent[2].position_rad.abs() < 1e-3, "knee clamped to 0: {:?}", sent[2]);
    assert!((sent[4].torque_nm - 160.0).abs() < 0.1, "{:?}", sent[4]);
    assert!((sent[7].velocity_rad_s - -20.0).abs() < 0.02, "{:?}", sent[7]);
    assert!((sent[9].kp_nm_per_rad - 500.0).abs() < 0.2, "{:?}", sent[9]);
    let clamped: Vec<usize> = (0..12).filter(|&i| rig.out.state.status[i] & CLAMPED != 0).collect();
    assert_eq!(clamped, [2, 4, 7, 9]);
    assert_eq!(rig.driver.counters().clamps, 4);
}

#[test]
fn an_invalid_command_is_refused_counted_and_never_encoded() {
    let mut rig = Rig::new();
    let good = knee_hold();
    rig.step(Some(&good), None, false);
    let mut nan = good;
    nan.q_des_rad[3] = f64::NAN;
    let mut oversize = good;
    oversize.tau_ff_nm[0] = 1e9;
    let mut short = good;
    short.len = 11;
    let mut bad_mode = good;
    bad_mode.mode[1] = 9;
    let followed = rig.sent();
    for bad in [nan, oversize, short, bad_mode] {
        assert!(bad.validate().is_err() || bad.len != 12);
        // A refused command is no command: the last valid one is still followed...
        assert_eq!(rig.step(Some(&bad), None, false), Safety::Armed);
        assert_eq!(rig.sent(), followed, "the refused command shaped a frame");
        // ...and the next valid command resets the timeout.
        assert_eq!(rig.step(Some(&good), None, false), Safety::Armed);
        assert_eq!(rig.sent(), followed);
    }
    assert_eq!(rig.driver.counters().commands_refused, 4);
    // Refused upstream (by the subscriber's validation): counted the same way.
    let input = DriverInput { commands_refused_upstream: 3, replies: rig.replies.as_slice(), ..Default::default() };
    rig.driver.step(&input, &mut rig.out);
    assert_eq!(rig.driver.counters().commands_refused, 7);
    assert_eq!(rig.sent(), followed);
    assert_eq!(rig.step(Some(&good), None, false), Safety::Armed);
}

#[test]
fn refused_commands_in_a_row_time_out_like_missing_ones() {
    let mut rig = Rig::new();
    let good = knee_hold();
    rig.step(Some(&good), None, false);
    let mut nan = good;
    nan.kd_nms_per_rad[0] = f64::NAN;
    rig.step(Some(&nan), None, false);
    assert_eq!(rig.step(Some(&nan), None, false), Safety::Damping(DampReason::CommandTimeout));
}

#[test]
fn a_motor_without_a_reply_is_reported_missing_with_its_last_values() {
    let mut setup = llama_setup();
    setup.params.critical = vec![false; 12];
    let mut rig = Rig::from(Driver::new(setup.params).unwrap());
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    rig.replies = without(&rig.replies, 5);
    for _ in 0..10 {
        assert_eq!(rig.step(Some(&c), None, false), Safety::Armed, "a non-critical motor's loss only reports");
    }
    let s = rig.out.state;
    assert_eq!(s.status[5] & REPLY_MISSING, REPLY_MISSING);
    assert!((s.q_rad[5] - -1.2).abs() < 1e-3, "last value kept");
    assert!((0..12).filter(|&i| i != 5).all(|i| s.status[i] == 0));
    assert_eq!(rig.driver.counters().replies_missing, 10);
}

#[test]
fn a_critical_motor_silent_for_motor_lost_after_periods_cycles_damps_every_motor() {
    let mut rig = Rig::new();
    let lost_after = rig.driver.params().motor_lost_after_periods;
    assert_eq!(lost_after, 5, "the shipped default");
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    let all = rig.replies;
    rig.replies = without(&all, 8);
    for _ in 1..lost_after {
        assert_eq!(rig.step(Some(&c), None, false), Safety::Armed);
    }
    assert_eq!(rig.step(Some(&c), None, false), Safety::Damping(DampReason::MotorLost { joint: 8 }));
    assert!(rig.all_damping());
    // It answers again, but a re-arm is still needed; with it, control returns.
    rig.replies = all;
    assert!(matches!(rig.step(Some(&c), None, false), Safety::Damping(_)));
    assert_eq!(rig.step(Some(&c), None, true), Safety::Armed);
}

#[test]
fn a_rearm_while_a_critical_motor_is_lost_is_not_honoured() {
    let mut rig = Rig::new();
    let c = knee_hold();
    rig.step(Some(&c), None, false);
    rig.replies = Frames::default();
    for _ in 0..rig.driver.params().motor_lost_after_periods {
        rig.step(Some(&c), None, false);
    }
    for _ in 0..5 {
        assert!(matches!(rig.step(Some(&c), None, true), Safety::Damping(DampReason::MotorLost { joint: 0 })));
    }
}

#[test]
fn a_reading_beyond_the_joint_limits_or_at_the_end_of_the_wire_range_is_out_of_range() {
    let mut rig = Rig::new();
    let acts = rig.driver.params().actuators.clone();
    let f = replies(&acts, |i| match i {
        2 => JointReading { q_rad: 0.2, ..stance(i) },      // knee above its 0 rad limit + 0.05 tolerance
        3 => JointReading { tau_nm: 500.0, ..stance(i) },   // saturates the +-180 N m field
        4 => JointReading { qd_rad_s: -30.0, ..stance(i) }, // saturates the +-25 rad/s field
        5 => JointReading { q_rad: 0.03, ..stance(i) },     // beyond the limit, within tolerance
        _ => stance(i),
    });
    rig.replies = f;
    rig.step(Some(&knee_hold()), None, false);
    let flagged: Vec<usize> = (0..12).filter(|&i| rig.out.state.status[i] & OUT_OF_RANGE != 0).collect();
    assert_eq!(flagged, [2, 3, 4]);
}

#[test]
fn malformed_and_unknown_reply_frames_are_counted_and_do_not_count_as_replies() {
    let mut setup = llama_setup();
    setup.params.critical = vec![false; 12];
    let mut rig = Rig::from(Driver::new(setup.params).unwrap());
    let mut f = rig.replies;
    let mut frames = Frames::default();
    for (i, fr) in f.as_slice().iter().enumerate() {
        let mut fr = *fr;
        if i == 0 {
            fr.dlc = 8; // a reply is 6 bytes
        }
        if i == 1 {
            fr.data[0] = 42; // no motor 42 on bus 0
        }
        frames.push(fr);
    }
    f = frames;
    rig.replies = f;
    rig.step(Some(&knee_hold()), None, false);
    let c = rig.driver.counters();
    assert_eq!((c.replies_malformed, c.replies_unknown), (1, 1));
    assert_eq!(rig.out.state.status[0] & REPLY_MISSING, REPLY_MISSING);
    assert_eq!(rig.out.state.status[1] & REPLY_MISSING, REPLY_MISSING);
    assert_eq!(rig.out.state.status[2], 0);
}

#[test]
fn per_joint_modes_damp_or_switch_off_single_joints() {
    let mut rig = Rig::new();
    let mut c = knee_hold();
    c.mode[0] = JointMode::Damping.code();
    c.mode[1] = JointMode::Off.code();
    assert_eq!(rig.step(Some(&c), None, false), Safety::Armed);
    let sent = rig.sent();
    assert!(is_damping(&sent[0]) && (sent[0].kd_nms_per_rad - 2.0).abs() < 0.01);
    assert!(is_damping(&sent[1]) && sent[1].kd_nms_per_rad.abs() < 1e-9);
    assert!(!is_damping(&sent[2]));
    assert_eq!(rig.out.state.status[0], DAMPING);
    assert_eq!(rig.out.state.status[1], 0);
}

#[test]
fn without_arm_on_first_command_the_driver_needs_a_rearm_to_start() {
    let mut setup = llama_setup();
    setup.params.arm_on_first_command = false;
    let mut rig = Rig::from(Driver::new(setup.params).unwrap());
    let c = knee_hold();
    assert_eq!(rig.step(Some(&c), None, false), Safety::Waiting);
    assert_eq!(rig.step(Some(&c), None, true), Safety::Armed);
}

#[test]
fn the_same_inputs_give_the_same_frames_and_state() {
    let run = || {
        let mut rig = Rig::new();
        let mut log = Vec::new();
        for k in 0..50u32 {
            let c = command(12, -0.01 * f64::from(k), 50.0);
            let cmd = (k % 7 != 3).then_some(&c);
            rig.step(cmd, (k == 30).then_some(true), k == 40);
            log.push((rig.out.frames.as_slice().to_vec(), bytemuck::bytes_of(&rig.out.state).to_vec(), rig.out.safety));
        }
        log
    };
    assert_eq!(run(), run());
}

#[test]
fn start_up_names_the_motors_that_did_not_answer() {
    let rig = Rig::new();
    let silent = rig.driver.silent_motors(&rig.replies.as_slice()[..10]);
    assert_eq!(silent, [10, 11]);
    // A motor whose answer does not decode has not answered.
    let mut garbled = rig.replies;
    let mut frames = Frames::default();
    for (i, f) in garbled.as_slice().iter().enumerate() {
        let mut f = *f;
        if i == 4 {
            f.dlc = 2;
        }
        frames.push(f);
    }
    garbled = frames;
    assert_eq!(rig.driver.silent_motors(garbled.as_slice()), [4]);
    assert!(rig.driver.silent_motors(rig.replies.as_slice()).is_empty());
}

#[test]
fn parameters_the_step_could_not_index_are_refused_at_construction() {
    let good = llama_setup().params;
    let mut p = good.clone();
    p.critical.pop();
    assert_eq!(Driver::new(p).unwrap_err().to_string(), "`critical` has 11 entries for 12 motors");
    let mut p = good.clone();
    p.limits[3].position_rad = [0.5, -0.5];
    assert_eq!(Driver::new(p).unwrap_err().to_string(), "limits of joint 3 (`fr_hip_roll`) need finite values, min <= max and non-negative speed, torque and gain bounds");
    let mut p = good.clone();
    p.actuators[0].motor_scale.torque_nm = cairn_bus_protocol::mit::Range::new(1.0, f64::NAN);
    assert!(Driver::new(p).unwrap_err().to_string().starts_with("MIT range `torque_nm` of joint `fl_hip_roll`"));
    let mut p = good;
    p.damping_kd_nms_per_rad = -1.0;
    assert!(Driver::new(p).is_err());
}

mod arbitrary_inputs {
    use super::*;
    use proptest::prelude::*;
    use shared_types::CanFrame;

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY), -1e7f64..1e7, -3.0f64..3.0]
    }

    fn any_command() -> impl Strategy<Value = JointCommand> {
        (0u32..20, proptest::collection::vec(any_f64(), 5 * 16), proptest::collection::vec(0u8..4, 16)).prop_map(|(len, v, modes)| {
            let mut c = command(12, 0.0, 0.0);
            c.len = len;
            for i in 0..16 {
                (c.q_des_rad[i], c.qd_des_rad_s[i], c.tau_ff_nm[i], c.kp_nm_per_rad[i], c.kd_nms_per_rad[i]) =
                    (v[i], v[16 + i], v[32 + i], v[48 + i], v[64 + i]);
                c.mode[i] = modes[i];
            }
            c
        })
    }

    fn any_frame() -> impl Strategy<Value = CanFrame> {
        (0u32..0x900, 0u8..3, 0u8..12, 0u8..2, any::<[u8; 8]>())
            .prop_map(|(id, bus, dlc, extended, data)| CanFrame { id, bus, dlc, extended, _pad: 0, data })
    }

    proptest! {
        // "Never panics" on any input: garbage commands, garbage frames, any e-stop and re-arm
        // sequence; every cycle still sends exactly one frame per motor, and a command that
        // fails validation never shapes a frame.
        #[test]
        fn any_input_sequence_gives_one_safe_frame_per_motor_and_no_panic(
            steps in proptest::collection::vec(
                (proptest::option::of(any_command()), proptest::option::of(any::<bool>()), any::<bool>(), proptest::collection::vec(any_frame(), 0..20)),
                1..40,
            ),
        ) {
            let setup = llama_setup();
            let limits = setup.params.limits.clone();
            let mut driver = Driver::new(setup.params).unwrap();
            let acts = driver.params().actuators.clone();
            let mut out = DriverOutput::default();
            for (cmd, estop, rearm, frames) in &steps {
                let mut replies = Frames::default();
                for f in frames {
                    replies.push(*f);
                }
                let input = DriverInput { now_ns: 0, command: cmd.as_ref(), commands_refused_upstream: 0, estop: *estop, rearm: *rearm, replies: replies.as_slice() };
                // A refused command must act as no command: a twin given none sends the same.
                let refused = cmd.is_some_and(|c| c.validate().is_err() || c.len != 12);
                let twin = refused.then(|| {
                    let (mut twin, mut twin_out) = (driver.clone(), DriverOutput::default());
                    twin.step(&DriverInput { command: None, ..input }, &mut twin_out);
                    decoded(&acts, twin_out.frames.as_slice())
                });
                driver.step(&input, &mut out);
                let sent = decoded(&acts, out.frames.as_slice());
                prop_assert_eq!(sent.len(), 12);
                for (i, c) in sent.iter().enumerate() {
                    prop_assert!(c.torque_nm.abs() <= limits[i].torque_nm + 0.1, "joint {}: {:?}", i, c);
                }
                if let Some(twin) = twin {
                    prop_assert_eq!(&sent, &twin, "a refused command shaped a frame");
                }
                prop_assert!(out.state.validate().is_ok());
            }
        }
    }
}
