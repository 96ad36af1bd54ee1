//! Synthetic recordings whose figures are known by construction: a straight trot at a known
//! speed, with a known DCM offset, a known estimator drift, one late and one early touchdown,
//! known tick timing and health, optionally a controller restart, a fall, or channels left out.

#![allow(dead_code)]

use std::io::Cursor;

use cairn_recorder::format::ChannelSource;
use cairn_recorder::{parse_recording, ReadOptions, Recording, RecordingWriter, WriterSettings};
use shared_types::channels::{CONTROLLER_STATUS, ESTIMATOR_STATE, FOOTSTEP_PLAN, GROUND_TRUTH, SUPERVISOR_HEALTH};
use shared_types::{ControllerStatus, EstimatorState, FootstepPlan, GroundTruth, Header, OperatorModeKind, SupervisorHealth};

/// Ticks recorded (1 kHz): 2.5 s.
pub const TICKS: u64 = 2500;
/// First walking tick: 0.5 s.
pub const WALK_FROM: u64 = 500;
/// True forward speed while walking, m/s.
pub const SPEED_M_S: f64 = 0.4;
/// DCM reference minus estimate, world xy, m (norm 0.05).
pub const DCM_OFFSET_M: [f64; 2] = [0.03, 0.04];
/// Estimator drift rate while walking, world frame, m/s.
pub const DRIFT_M_S: [f64; 3] = [0.05, 0.0, -0.1];
/// Constant offset of the estimator's frame from the simulator's, m (not drift).
pub const FRAME_OFFSET_M: [f64; 3] = [1.0, 2.0, 0.1];
/// Standing base height above the feet, m.
pub const HEIGHT_M: f64 = 0.5;
/// The touchdown error of an on-time landing, s.
pub const ON_TIME_S: f64 = 0.01;
/// Late: FL's second walking touchdown; early: HL's third.
pub const LATE_S: f64 = 0.08;
/// See [`LATE_S`].
pub const EARLY_S: f64 = -0.06;
/// The tick after which every status stamp is 2 ms later (one 3 ms period).
pub const SLOW_TICK: u64 = 1000;
/// Ticks with an infeasible QP.
pub const QP_FAILED: std::ops::Range<u64> = 1500..1503;
/// Tick at which a restarted controller takes over.
pub const RESTART_TICK: u64 = 2000;

/// What to put in the recording.
#[derive(Debug, Clone, Copy)]
pub struct Synthetic {
    /// Record ground truth.
    pub ground_truth: bool,
    /// Record controller status.
    pub status: bool,
    /// Record a footstep plan at the walk's start.
    pub plan: bool,
    /// The controller restarts at [`RESTART_TICK`] (new writer, counted by the supervisor).
    pub restart: bool,
    /// The robot falls at this tick (detector fires, base drops to 0.1 m).
    pub fall_at: Option<u64>,
    /// The supervisor's health engages the e-stop from this tick.
    pub estop_at: Option<u64>,
    /// The controller stands up (mode stand-up) over the first ticks, balancing after.
    pub stand_up_ticks: u64,
    /// The simulator's fall detector fires (latched) at this tick, the base staying up.
    pub detector_at: Option<u64>,
}

impl Default for Synthetic {
    fn default() -> Self {
        Self { ground_truth: true, status: true, plan: true, restart: false, fall_at: None, estop_at: None, stand_up_ticks: 0, detector_at: None }
    }
}

/// Walking time at tick `i`, s (0 before the walk).
pub fn walk_s(i: u64) -> f64 {
    i.saturating_sub(WALK_FROM) as f64 * 1e-3
}

fn stamp(i: u64) -> u64 {
    1_000_000_000 + i * 1_000_000 + if i >= SLOW_TICK { 2_000_000 } else { 0 }
}

/// Contact of `leg` at tick `i`: a trot of 0.5 s cycles from the walk's start, FL and HR
/// swinging over [0, 0.2) s of each cycle, FR and HL over [0.25, 0.45).
pub fn contact(leg: usize, i: u64) -> bool {
    if i < WALK_FROM {
        return true;
    }
    let phase = (i - WALK_FROM) % 500;
    let first_pair = leg == 0 || leg == 3;
    if first_pair {
        phase >= 200
    } else {
        !(250..450).contains(&phase)
    }
}

/// The number of walking touchdowns of `leg` up to tick `i` included.
fn landings(leg: usize, i: u64) -> u64 {
    (WALK_FROM..=i).filter(|&k| k > 0 && contact(leg, k) && !contact(leg, k - 1)).count() as u64
}

/// The touchdown error the controller reports for `leg` at tick `i`.
fn touchdown_error(leg: usize, i: u64) -> f64 {
    match (leg, landings(leg, i)) {
        (_, 0) => 0.0,
        (0, 2) => LATE_S,
        (2, 3) => EARLY_S,
        _ => ON_TIME_S,
    }
}

/// True base position at tick `i`, simulator world, m.
pub fn true_base(i: u64, spec: &Synthetic) -> [f64; 3] {
    let fallen = spec.fall_at.is_some_and(|f| i >= f);
    [SPEED_M_S * walk_s(i), 0.0, if fallen { 0.1 } else { HEIGHT_M }]
}

/// Estimated base position at tick `i`, estimator world, m.
pub fn estimated_base(i: u64, spec: &Synthetic) -> [f64; 3] {
    let t = true_base(i, spec);
    std::array::from_fn(|k| t[k] + FRAME_OFFSET_M[k] + DRIFT_M_S[k] * walk_s(i))
}

fn writer_of(i: u64, spec: &Synthetic) -> (u64, u64) {
    // (writer id, sequence number)
    if spec.restart && i >= RESTART_TICK {
        (8, i - RESTART_TICK + 1)
    } else {
        (7, i + 1)
    }
}

fn status(i: u64, spec: &Synthetic) -> ControllerStatus {
    let mut s: ControllerStatus = bytemuck::Zeroable::zeroed();
    let (writer_id, seq) = writer_of(i, spec);
    s.header = Header { stamp_ns: stamp(i), seq, writer_id };
    let est = estimated_base(i, spec);
    s.dcm_estimate_world_m = est;
    s.dcm_reference_world_m = [est[0] + DCM_OFFSET_M[0], est[1] + DCM_OFFSET_M[1], est[2]];
    s.com_world_m = est;
    s.mode = match i {
        _ if i >= WALK_FROM => OperatorModeKind::Walk.code(),
        _ if i >= spec.stand_up_ticks => OperatorModeKind::Stand.code(),
        _ => OperatorModeKind::StandUp.code(),
    };
    for leg in 0..4 {
        s.contact[leg] = u8::from(contact(leg, i));
        s.touchdown_error_s[leg] = touchdown_error(leg, i);
        let side = if leg % 2 == 0 { 0.25 } else { -0.25 };
        let front = if leg < 2 { 0.5 } else { -0.5 };
        let next = est[0] + front + 0.1;
        s.planned_foothold_world_m[leg] = [next, est[1] + side, 0.0];
        s.adjusted_foothold_world_m[leg] = [next + 0.02, est[1] + side - 0.01, 0.0];
    }
    s.tick_compute_ns = 200_000 + (i % 100) * 1000;
    s.tick_period_ns = 1_000_000;
    let restarted = spec.restart && i >= RESTART_TICK;
    s.step_adjustments = if restarted { (i - RESTART_TICK) / 200 } else { i / 400 };
    s.overruns = if restarted { 1 } else { 3 };
    s.qp_status = if QP_FAILED.contains(&i) { 3 } else { 1 };
    s
}

fn estimate(i: u64, spec: &Synthetic) -> EstimatorState {
    let mut e: EstimatorState = bytemuck::Zeroable::zeroed();
    let (writer_id, seq) = writer_of(i, spec);
    e.header = Header { stamp_ns: stamp(i), seq, writer_id };
    e.world_pose_base.position_m = estimated_base(i, spec);
    e.world_pose_base.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
    let feet_z = FRAME_OFFSET_M[2] + DRIFT_M_S[2] * walk_s(i);
    e.foot_pos_world_m = [[0.0, 0.0, feet_z]; 4];
    e
}

fn truth(i: u64, spec: &Synthetic) -> GroundTruth {
    let mut g: GroundTruth = bytemuck::Zeroable::zeroed();
    g.header = Header { stamp_ns: stamp(i), seq: i + 1, writer_id: 5 };
    g.sim_time_ns = i * 1_000_000;
    g.world_pose_base.position_m = true_base(i, spec);
    g.world_pose_base.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
    g.fallen = u8::from(spec.fall_at.or(spec.detector_at).is_some_and(|f| i >= f));
    g
}

fn health(i: u64, spec: &Synthetic) -> SupervisorHealth {
    let mut h: SupervisorHealth = bytemuck::Zeroable::zeroed();
    h.header = Header { stamp_ns: stamp(i), seq: i / 100 + 1, writer_id: 2 };
    let procs = [("sim", 0), ("controller", u32::from(spec.restart && i >= RESTART_TICK)), ("planner", 2)];
    h.process_len = procs.len() as u32;
    for (p, (name, restarts)) in h.processes.iter_mut().zip(procs) {
        shared_types::text::set(&mut p.name, name);
        p.restarts = restarts;
        p.state = shared_types::ProcessState::Running.code();
    }
    let chans = [("controller/status", 4), ("driver/joint_state", 0)];
    h.channel_len = chans.len() as u32;
    for (c, (name, misses)) in h.channels.iter_mut().zip(chans) {
        shared_types::text::set(&mut c.name, name);
        c.deadline_misses = misses * (i + 1) / TICKS;
    }
    h.estop = u8::from(spec.estop_at.is_some_and(|e| i >= e));
    h
}

fn plan() -> FootstepPlan {
    let mut p: FootstepPlan = bytemuck::Zeroable::zeroed();
    p.header = Header { stamp_ns: stamp(WALK_FROM), seq: 1, writer_id: 3 };
    p.plan_id = 1;
    p
}

/// The recording's bytes, flushed into a chunk every 250 ticks.
pub fn bytes(spec: &Synthetic) -> Vec<u8> {
    let settings = WriterSettings { flush_period_ns: 1_000_000_000, compression_level: 1, chunk_size_bytes: 1 << 24 };
    let mut w = RecordingWriter::create(Cursor::new(Vec::new()), settings, stamp(0), 0).unwrap();
    let st = spec.status.then(|| w.add_channel(&CONTROLLER_STATUS.spec, ChannelSource::Registry).unwrap());
    let es = w.add_channel(&ESTIMATOR_STATE.spec, ChannelSource::Registry).unwrap();
    let gt = spec.ground_truth.then(|| w.add_channel(&GROUND_TRUTH.spec, ChannelSource::Registry).unwrap());
    let he = w.add_channel(&SUPERVISOR_HEALTH.spec, ChannelSource::Registry).unwrap();
    let pl = spec.plan.then(|| w.add_channel(&FOOTSTEP_PLAN.spec, ChannelSource::Registry).unwrap());
    for i in 0..TICKS {
        let t = stamp(i) + 100_000;
        if let Some(ch) = st {
            let s = status(i, spec);
            w.record(ch, &s.header, bytemuck::bytes_of(&s), t).unwrap();
        }
        let e = estimate(i, spec);
        w.record(es, &e.header, bytemuck::bytes_of(&e), t).unwrap();
        if let Some(ch) = gt {
            let g = truth(i, spec);
            w.record(ch, &g.header, bytemuck::bytes_of(&g), t).unwrap();
        }
        if i % 100 == 99 {
            let h = health(i, spec);
            w.record(he, &h.header, bytemuck::bytes_of(&h), t).unwrap();
        }
        if let (Some(ch), true) = (pl, i == WALK_FROM) {
            let p = plan();
            w.record(ch, &p.header, bytemuck::bytes_of(&p), t).unwrap();
        }
        if i % 250 == 249 {
            w.flush(t).unwrap();
        }
    }
    w.finish().unwrap().into_inner()
}

/// The recording, read back.
pub fn recording(spec: &Synthetic) -> Recording {
    parse_recording(&bytes(spec), ReadOptions { decode: false }).unwrap()
}
