//! Replay of recordings made here by a minimal shell around [`TickCore`] (as the process runs
//! it: one tick per joint state, the status naming the samples applied and the command): the
//! same config reproduces every command, a changed gain is found at the first tick it matters,
//! a restart is replayed as two instances, and what a recording lacks is named.

use std::collections::BTreeMap;

use cairn_recorder::{RecordedChannel, RecordedMessage, Recording, RecordingEnd};
use shared_types::{Header, Sample};

use super::*;
use crate::config::{ClockSource, StartMode};

const JOINT_WRITER: u64 = 0x11 << 32;
const IMU_WRITER: u64 = 0x12 << 32;
const MODE_WRITER: u64 = 0x13 << 32;

fn llama() -> Robot {
    load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml"), None).expect("LLAMA loads")
}

fn config() -> ControllerConfig {
    ControllerConfig { start_mode: StartMode::StandUp, clock: ClockSource::Ticks, ..ControllerConfig::default() }
}

/// A recording in the making: channels by topic.
#[derive(Default)]
struct Recorder {
    channels: BTreeMap<String, RecordedChannel>,
}

impl Recorder {
    fn record<T: Sample>(&mut self, topic: &str, sample: &T) {
        let h = *sample.header();
        let ch = self.channels.entry(topic.to_string()).or_insert_with(|| RecordedChannel {
            topic: topic.to_string(),
            type_name: T::TYPE_NAME.to_string(),
            schema_encoding: String::new(),
            message_encoding: String::new(),
            metadata: BTreeMap::new(),
            layout_matches: true,
            messages: Vec::new(),
        });
        ch.messages.push(RecordedMessage { log_time_ns: h.stamp_ns, publish_time_ns: h.stamp_ns, sequence: h.seq as u32, data: bytemuck::bytes_of(sample).to_vec(), decoded: None });
    }

    fn finish(self) -> Recording {
        Recording { channels: self.channels, metadata: Vec::new(), chunks: 1, end: RecordingEnd::Complete }
    }
}

/// A robot lying with its joints drifting slowly (so that every tick's input differs).
fn joint_state(tick: u64, n: usize) -> JointState {
    let mut js: JointState = bytemuck::Zeroable::zeroed();
    js.header = Header { stamp_ns: 1_000_000_000 + tick * 1_000_000, seq: tick, writer_id: JOINT_WRITER };
    js.len = n as u32;
    for j in 0..n {
        js.q_rad[j] = 0.3 - 0.05 * j as f64 + 1e-4 * tick as f64;
        js.qd_rad_s[j] = 1e-3 * (tick as f64 * 0.1 + j as f64).sin();
    }
    js
}

fn imu(seq: u64) -> Imu {
    let mut i: Imu = bytemuck::Zeroable::zeroed();
    i.header = Header { stamp_ns: 1_000_000_000 + seq * 2_000_000, seq, writer_id: IMU_WRITER };
    i.orientation_world_xyzw = [0.0, 0.0, 0.0, 1.0];
    i.linear_acceleration_imu_m_s2 = [0.0, 0.0, 9.81];
    i
}

/// The health, regions and plan a tick takes, if any.
type Others = (Option<Box<SupervisorHealth>>, Option<Box<PlanarRegions>>, Option<Box<FootstepPlan>>);

/// The supervisor health at tick 20, empty planar regions at tick 25 and a one-step plan at
/// tick 50 (refused or not, it is handed over and named in the status).
fn others(tick: u64, stamp_ns: u64) -> Others {
    let header = |writer: u64| Header { stamp_ns, seq: 1, writer_id: writer << 32 };
    let health = (tick == 20).then(|| {
        let mut h: Box<SupervisorHealth> = bytemuck::zeroed_box();
        h.header = header(0x14);
        h
    });
    let regions = (tick == 25).then(|| {
        let mut r: Box<PlanarRegions> = bytemuck::zeroed_box();
        r.header = header(0x15);
        r
    });
    let plan = (tick == 50).then(|| {
        let mut p: Box<FootstepPlan> = bytemuck::zeroed_box();
        p.header = header(0x16);
        p.len = 1;
        p.steps[0].start_time_s = 0.2;
        p.steps[0].end_time_s = 0.5;
        p.steps[0].surface_normal_world = [0.0, 0.0, 1.0];
        p
    });
    (health, regions, plan)
}

/// Runs `ticks` joint states through controller instances, as the process would with the IMU
/// publishing every other tick and a damp request at tick 40; a new instance (writer) starts at
/// each tick of `restarts`.
fn record_run(robot: &Robot, config: &ControllerConfig, ticks: u64, restarts: &[u64]) -> Recording {
    let mut rec = Recorder::default();
    let n = robot.config.bus_joint_order.len();
    let mut writer = 0x20u64 << 32;
    let mut controller = Controller::new(robot, config.clone()).unwrap();
    let mut core = TickCore::new(config);
    let mut out = ControllerOutput::default();
    let mut seq = 0;
    for tick in 1..=ticks {
        if restarts.contains(&tick) {
            (writer, seq) = (writer + (1 << 32), 0);
            controller = Controller::new(robot, config.clone()).unwrap();
            core = TickCore::new(config);
            out = ControllerOutput::default();
        }
        let js = joint_state(tick, n);
        rec.record(JOINT_STATE.spec.name, &js);
        // The IMU starts at the third joint state: the first two ticks cannot run.
        let imu_sample = (tick >= 3 && tick % 2 == 1).then(|| imu(tick));
        if let Some(i) = &imu_sample {
            rec.record(IMU.spec.name, i);
        }
        let mode = (tick == 40).then_some(OperatorMode { header: Header { stamp_ns: js.header.stamp_ns, seq: 1, writer_id: MODE_WRITER }, mode: 0, _pad: [0; 7] });
        if let Some(m) = &mode {
            rec.record(OPERATOR_MODE.spec.name, m);
        }
        let (health, regions, plan) = others(tick, js.header.stamp_ns);
        if let Some(h) = &health {
            rec.record(SUPERVISOR_HEALTH.spec.name, &**h);
        }
        if let Some(r) = &regions {
            rec.record(PLANAR_REGIONS.spec.name, &**r);
        }
        if let Some(p) = &plan {
            rec.record(FOOTSTEP_PLAN.spec.name, &**p);
        }
        if !core.take_imu(imu_sample.as_ref()) {
            continue;
        }
        let inputs = TickInputs { mode: mode.as_ref(), health: health.as_deref(), regions: regions.as_deref(), plan: plan.as_deref() };
        core.tick(&mut controller, &js, inputs, &mut out).expect("an IMU sample was taken");
        seq += 1;
        out.command.header = Header { stamp_ns: js.header.stamp_ns, seq, writer_id: writer };
        rec.record(JOINT_COMMAND.spec.name, &out.command);
        let mut status = out.status;
        status.header = Header { stamp_ns: js.header.stamp_ns, seq, writer_id: writer };
        status.command = out.command.header;
        rec.record(CONTROLLER_STATUS.spec.name, &status);
    }
    rec.finish()
}

#[test]
fn the_same_config_reproduces_every_command_bit_for_bit() {
    let robot = llama();
    let rec = record_run(&robot, &config(), 120, &[]);
    let r = replay(&rec, &robot, &config()).expect("replays");
    // Ticks 1 and 2 had no IMU sample: 118 ticks ran.
    assert_eq!((r.ticks_replayed, r.ticks_identical), (118, 118));
    assert!(r.identical() && r.first_difference.is_none());
    assert_eq!(r.inputs_fed, InputsFed { modes: 1, plans: 1, regions: 1, health: 1 }, "the damp request at tick 40, a plan, regions and health");
    assert!(r.max_abs_difference.iter().all(|m| m.largest.is_none()));
}

#[test]
fn a_changed_gain_is_found_at_the_first_tick_it_acts_and_its_field_named() {
    let robot = llama();
    let rec = record_run(&robot, &config(), 120, &[]);
    let mut changed = config();
    changed.posture.transition_kp_nm_per_rad = 250.0;
    let r = replay(&rec, &robot, &changed).expect("replays");
    assert!(!r.identical());
    let first = r.first_difference.clone().expect("a difference");
    assert_eq!(first.segment, 0);
    assert!(first.tick >= 1 && first.tick < 40, "the stand-up's gains differ before the damp request, at tick {}", first.tick);
    let kp = r.max_abs_difference.iter().find(|m| m.field == compare::CommandField::KpNmPerRad).unwrap();
    let largest = kp.largest.as_ref().expect("kp differs");
    assert!(largest.abs_difference > 0.0 && largest.abs_difference <= 50.0 + 1e-9, "{largest:?}");
    assert!(r.ticks_identical < r.ticks_replayed);
    // After the damp request (tick 40 of the joint states, tick 38 of the controller) the
    // posture gains no longer act, and the commands agree again.
    assert!(kp.ticks_differing < 38, "{}", kp.ticks_differing);
}

#[test]
fn a_restart_is_replayed_as_a_second_controller_from_the_posture_it_found() {
    let robot = llama();
    let rec = record_run(&robot, &config(), 100, &[60]);
    let r = replay(&rec, &robot, &config()).expect("replays");
    assert_eq!(r.segments.len(), 2);
    assert_eq!(r.segments[0].ticks_replayed, 57);
    // The second instance runs from tick 60 on, its first IMU sample the one taken at 61.
    assert_eq!(r.segments[1].ticks_replayed, 40);
    assert!(r.identical(), "{:?}", r.first_difference);
}

#[test]
fn a_status_naming_a_sample_not_recorded_is_refused_with_the_channel_and_tick() {
    let robot = llama();
    let mut rec = record_run(&robot, &config(), 30, &[]);
    let imus = &mut rec.channels.get_mut(IMU.spec.name).unwrap().messages;
    imus.remove(4);
    let e = replay(&rec, &robot, &config()).unwrap_err();
    assert!(matches!(e, ReplayError::MissingSample { topic: "driver/imu", tick: 9, .. }), "{e:?}");
    assert!(e.to_string().contains("driver/imu") && e.to_string().contains("tick 9 "), "{e}");
}

#[test]
fn the_last_tick_of_an_instance_without_its_command_is_cut_not_refused() {
    let robot = llama();
    let mut rec = record_run(&robot, &config(), 30, &[]);
    let commands = &mut rec.channels.get_mut(JOINT_COMMAND.spec.name).unwrap().messages;
    let last = commands.pop().unwrap();
    let r = replay(&rec, &robot, &config()).expect("replays");
    assert_eq!((r.ticks_replayed, r.ticks_identical, r.ticks_cut_at_end), (27, 27, 1));
    assert!(r.identical());
    // Anywhere else a missing command is an error.
    let commands = &mut rec.channels.get_mut(JOINT_COMMAND.spec.name).unwrap().messages;
    commands.push(last);
    commands.remove(5);
    let e = replay(&rec, &robot, &config()).unwrap_err();
    assert!(matches!(e, ReplayError::MissingSample { topic: "controller/joint_command", tick: 6, .. }), "{e:?}");
}

#[test]
fn missing_channels_gaps_other_layouts_and_truncation_are_refused() {
    let robot = llama();
    let rec = record_run(&robot, &config(), 60, &[]);
    let mut no_commands = rec.clone();
    no_commands.channels.remove(JOINT_COMMAND.spec.name);
    assert!(matches!(replay(&no_commands, &robot, &config()), Err(ReplayError::MissingChannel { topic: "controller/joint_command" })));

    let mut gap = rec.clone();
    gap.channels.get_mut(CONTROLLER_STATUS.spec.name).unwrap().messages.remove(10);
    assert!(matches!(replay(&gap, &robot, &config()), Err(ReplayError::StatusGap { after: 10, next: 12, .. })));

    let mut late = rec.clone();
    late.channels.get_mut(CONTROLLER_STATUS.spec.name).unwrap().messages.remove(0);
    assert!(matches!(replay(&late, &robot, &config()), Err(ReplayError::FirstTicksMissing { first_seq: 2, .. })));

    let mut old = rec.clone();
    old.channels.get_mut(CONTROLLER_STATUS.spec.name).unwrap().type_name = "cairn/ControllerStatus/v1".into();
    let e = replay(&old, &robot, &config()).unwrap_err();
    assert!(e.to_string().contains("cairn/ControllerStatus/v1") && e.to_string().contains("v2"), "{e}");

    let mut short = rec.clone();
    short.channels.get_mut(JOINT_STATE.spec.name).unwrap().messages[3].data.truncate(100);
    assert!(matches!(replay(&short, &robot, &config()), Err(ReplayError::BadSample { topic: "driver/joint_state", index: 3, len: 100, .. })));

    let mut no_plan = rec.clone();
    no_plan.channels.remove(FOOTSTEP_PLAN.spec.name);
    // The plan of joint-state tick 50 is the controller's tick 48.
    let e = replay(&no_plan, &robot, &config()).unwrap_err();
    assert!(matches!(e, ReplayError::MissingSample { topic: "planner/footstep_plan", tick: 48, .. }), "{e:?}");

    let mut cut = rec;
    cut.end = RecordingEnd::Truncated { reason: "unexpected end of file".into() };
    assert!(matches!(replay(&cut, &robot, &config()), Err(ReplayError::Truncated { .. })));
    cut.channels.clear();
    cut.end = RecordingEnd::Complete;
    assert!(matches!(replay(&cut, &robot, &config()), Err(ReplayError::MissingChannel { topic: "controller/status" })));
}
