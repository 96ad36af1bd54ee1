//! Helpers shared by the driver's tests: LLAMA's driver setup, commands, simulated motor replies
//! and decoding of the frames the driver sends.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use bytemuck::Zeroable;
use cairn_bus_protocol::actuator::{Actuator, JointReading};
use cairn_bus_protocol::mit::{decode_command, encode_reply, MitCommand, MitFrame};
use cairn_motor_driver::config::DriverSetup;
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
    Special(cairn_bus_protocol::mit::MitSpecial),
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
    rt.pubsub_service::<JointCommand>(&shared_types::channels::JOINT_COMMAND.spec)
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

/// The publishers a command-publishing test needs.
pub struct CommandPorts {
    /// Valid commands.
    pub commands: cairn_runtime::Publisher<JointCommand>,
    /// Commands that bypass validation ([`raw_command_publisher`]).
    pub raw: cairn_runtime::iceoryx2::port::publisher::Publisher<cairn_runtime::iceoryx2::prelude::ipc::Service, JointCommand, ()>,
    /// The supervisor's e-stop.
    pub estop: cairn_runtime::Publisher<shared_types::EStop>,
    /// Re-arm requests.
    pub requests: cairn_runtime::Publisher<shared_types::SupervisorRequest>,
}

impl CommandPorts {
    /// Opens them on `rt`.
    pub fn open(rt: &cairn_runtime::Runtime) -> Self {
        use shared_types::channels::{ESTOP, JOINT_COMMAND, SUPERVISOR_REQUEST};
        Self {
            commands: rt.publisher(&JOINT_COMMAND).unwrap(),
            raw: raw_command_publisher(rt),
            estop: rt.publisher(&ESTOP).unwrap(),
            requests: rt.publisher(&SUPERVISOR_REQUEST).unwrap(),
        }
    }
}

/// The safety part both lockstep tests run, by control period: stop commands (acceptance 2),
/// resume them without re-arming, re-arm; engage the e-stop, release it and re-arm; send a NaN
/// command, a 1e6 N m one (both bypassing validation) and a valid 1000 N m one (acceptance 3).
///
/// The test publishes what step `k` asks for when it sees period `k`, so the driver reads it
/// at period `k + 1`; `slack` is how many periods late a test that can be descheduled may be.
pub struct Script {
    /// The last command is published at `stop - 1`.
    pub stop: usize,
    /// Commands resume (the driver stays damped).
    pub resume: usize,
    /// Re-arm request.
    pub rearm: usize,
    /// E-stop engaged.
    pub estop_on: usize,
    /// E-stop released, with a re-arm request.
    pub estop_off: usize,
    /// A NaN command instead of the step's.
    pub nan: usize,
    /// A 1e6 N m command instead of the step's.
    pub huge: usize,
    /// A valid command with 1000 N m feed-forward on joint 7 instead of the step's.
    pub clamp: usize,
    /// Periods a check may be late.
    pub slack: usize,
}

impl Script {
    /// The script with its stop at `stop`, taking 200 periods.
    pub fn at(stop: usize, slack: usize) -> Self {
        Self {
            stop,
            resume: stop + 22,
            rearm: stop + 35,
            estop_on: stop + 100,
            estop_off: stop + 120,
            nan: stop + 150,
            huge: stop + 160,
            clamp: stop + 170,
            slack,
        }
    }

    /// The first period after the script.
    pub fn end(&self) -> usize {
        self.stop + 200
    }

    /// Publishes what step `k` asks for; `command` is the step's normal command.
    pub fn publish(&self, k: usize, command: JointCommand, ports: &mut CommandPorts) {
        use shared_types::SupervisorAction;
        if !(self.stop..self.resume).contains(&k) && ![self.nan, self.huge, self.clamp].contains(&k) {
            ports.commands.publish(|c| *c = command).unwrap();
        }
        let mut c = command;
        if k == self.estop_on || k == self.estop_off {
            let engaged = u8::from(k == self.estop_on);
            ports.estop.publish(|e| e.engaged = engaged).unwrap();
        }
        if k == self.rearm || k == self.estop_off {
            ports.requests.publish(|r| r.action = SupervisorAction::Rearm.code()).unwrap();
        }
        if k == self.nan || k == self.huge {
            if k == self.nan {
                c.q_des_rad[4] = f64::NAN;
            } else {
                c.tau_ff_nm[7] = 1e6;
            }
            ports.raw.loan_uninit().unwrap().write_payload(c).send().unwrap();
        }
        if k == self.clamp {
            // Valid for the sample (below 2000 N m), six times the actuator's limit.
            c.tau_ff_nm[7] = 1000.0;
            ports.commands.publish(|s| *s = c).unwrap();
        }
    }

    /// Checks the bus record: `batches[k]` is what period `k` sent, `step_of(k)` the ramp step of
    /// its command, `state(k)` the joint state published with it. Returns the periods from the
    /// last command to damping and from the e-stop to damping.
    pub fn check(
        &self,
        batches: &[Batch],
        step_of: impl Fn(usize) -> Option<usize>,
        state: impl Fn(usize) -> Option<shared_types::JointState>,
        limits: &[cairn_motor_driver::JointLimits],
    ) -> (usize, usize) {
        use shared_types::joint_status::{CLAMPED, DAMPING};
        let within = |from: usize, what: &dyn Fn(usize) -> bool| (from..=from + self.slack).any(what);
        let damped_state = |k: usize| state(k).is_some_and(|s| s.status[..12].iter().all(|st| st & DAMPING != 0));

        // Stop: the last command (published at stop - 1) is first carried by batch `last`.
        let last = (self.stop - 10..self.stop + 10).find(|&k| step_of(k) == Some((self.stop - 1) % RAMP_STEPS)).expect("last command on the bus");
        let damped = (last..self.resume).find(|&k| all_damping(&batches[k])).expect("damping after the stop");
        let stop_latency = damped - last;
        assert!(stop_latency <= 2, "damping {stop_latency} periods after the last command");
        // It stays damped when commands resume, until the re-arm, which restores control.
        assert!((damped..=self.rearm).all(|k| all_damping(&batches[k]) && damped_state(k)), "damping held until the re-arm");
        assert!(within(self.rearm + 1, &|k| step_of(k) == Some(self.rearm % RAMP_STEPS)), "re-arm restores control");

        let damped = (self.estop_on + 1..self.estop_off).find(|&k| all_damping(&batches[k])).expect("damping after the e-stop");
        let estop_latency = damped - self.estop_on;
        assert!(estop_latency <= 2, "damping {estop_latency} periods after the e-stop");
        assert!((damped..=self.estop_off).all(|k| all_damping(&batches[k])), "damping held until release and re-arm");
        assert!(within(self.estop_off + 1, &|k| step_of(k) == Some(self.estop_off % RAMP_STEPS)), "release and re-arm restore control");

        // A refused command is never encoded: its period follows the valid command before it,
        // and the next valid command is followed again.
        for k in [self.nan, self.huge] {
            assert!(within(k + 1, &|j| step_of(j) == Some((k - 1) % RAMP_STEPS)), "the command before the refused one of period {k} is not followed");
            assert!(!within(k, &|j| all_damping(&batches[j])), "the refused command of period {k} damped");
            assert!(within(k + 2, &|j| step_of(j) == Some((k + 1) % RAMP_STEPS)), "control after the refused command of period {k}");
        }
        let clamped = (self.clamp + 1..=self.clamp + 1 + self.slack)
            .find(|&j| matches!(&batches[j], Batch::Commands(c) if (c[7].torque_nm - 160.0).abs() < 0.1))
            .expect("the 1000 N m feed-forward clamped to the 160 N m limit");
        let status = state(clamped).expect("state").status;
        assert_eq!((status[7] & CLAMPED, status[6] & CLAMPED), (CLAMPED, 0));
        assert_frames_within_limits(batches, limits);
        (stop_latency, estop_latency)
    }
}
