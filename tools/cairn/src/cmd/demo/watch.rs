//! The demo's operator and referee: joins the run's deployment, waits until the robot stands
//! and the terrain is there, sends the walk (the goal to A*, or velocity commands to X-Gait),
//! shows the progress, and asks the [`Judge`] how it ended.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use anyhow::Context;
use cairn_report::gait::landed_legs;
use cairn_runtime::process::Shutdown;
use cairn_runtime::{Deployment, Publisher, Runtime, Subscriber, Wake};
use shared_types::channels::{CONTROLLER_STATUS, ESTIMATOR_STATE, FOOTSTEP_PLAN, GOAL_POSE, GROUND_TRUTH, OPERATOR_MODE, PERCEPTION_STATUS, SUPERVISOR_HEALTH, VELOCITY_COMMAND};
use shared_types::{ControllerStatus, EstimatorState, FootstepPlan, GoalPose, GroundTruth, OperatorMode, OperatorModeKind, PerceptionStatus, SupervisorHealth, VelocityCommand};

use super::judge::{into_estimate_frame, yaw_of, Failure, Judge, JudgeConfig, Observation, Verdict};
use super::setup::RunPlan;

/// How often the watcher looks, wall time.
const POLL: Duration = Duration::from_millis(10);
/// How often velocity commands are repeated (the planner drops them after 0.5 s), s simulated.
const VELOCITY_PERIOD_S: f64 = 0.1;

/// What the watcher saw.
#[derive(Debug, Clone)]
pub struct Watched {
    /// Success, or why not.
    pub result: Result<(), Failure>,
    /// Simulated time of the walk, s.
    pub walk_s: f64,
    /// Simulated time of the whole run, s.
    pub sim_s: f64,
    /// Straight-line distance of the true stance centre from the walk's start, m.
    pub distance_m: f64,
    /// Distance of the true stance centre to the goal at the end, m.
    pub goal_error_m: f64,
    /// Touchdowns in the controller's status to its last sample before the processes stopped,
    /// counted as the report counts them (`cairn_report::gait::landed_legs`).
    pub touchdowns: u64,
    /// Plans received.
    pub plans: u64,
    /// Sweeps integrated.
    pub sweeps: u64,
    /// Deadline misses, all processes.
    pub deadline_misses: u64,
    /// Restarts, all processes.
    pub restarts: u64,
}

struct Channels {
    truth: Subscriber<GroundTruth>,
    status: Subscriber<ControllerStatus>,
    estimate: Subscriber<EstimatorState>,
    health: Subscriber<SupervisorHealth>,
    plans: Subscriber<FootstepPlan>,
    perception: Subscriber<PerceptionStatus>,
    mode: Publisher<OperatorMode>,
    goal: Publisher<GoalPose>,
    velocity: Publisher<VelocityCommand>,
}

impl Channels {
    fn open(runtime: &Runtime) -> anyhow::Result<Self> {
        Ok(Self {
            truth: runtime.subscriber_with(&GROUND_TRUTH, 4, Wake::Poll)?,
            status: runtime.subscriber_with(&CONTROLLER_STATUS, CONTROLLER_STATUS.spec.buffer, Wake::Poll)?,
            estimate: runtime.subscriber_with(&ESTIMATOR_STATE, 4, Wake::Poll)?,
            health: runtime.subscriber_with(&SUPERVISOR_HEALTH, 4, Wake::Poll)?,
            plans: runtime.subscriber_with(&FOOTSTEP_PLAN, FOOTSTEP_PLAN.spec.buffer, Wake::Poll)?,
            perception: runtime.subscriber_with(&PERCEPTION_STATUS, PERCEPTION_STATUS.spec.buffer, Wake::Poll)?,
            mode: runtime.publisher(&OPERATOR_MODE)?,
            goal: runtime.publisher(&GOAL_POSE)?,
            velocity: runtime.publisher(&VELOCITY_COMMAND)?,
        })
    }
}

/// The newest of everything, and the counts.
#[derive(Default)]
struct Seen {
    truth: Option<GroundTruth>,
    estimate: Option<EstimatorState>,
    mode: Option<u8>,
    status: Option<ControllerStatus>,
    touchdowns: u64,
    plans: u64,
    sweeps: u64,
    estop: bool,
    deadline_misses: u64,
    restarts: u64,
}

impl Seen {
    /// Every status sample waiting, counting the touchdowns between them.
    fn drain_status(&mut self, ch: &Channels) {
        while let Some(s) = ch.status.receive() {
            if let Some(before) = &self.status {
                self.touchdowns += landed_legs(before, &s).count() as u64;
            }
            self.status = Some(*s);
            self.mode = Some(s.mode);
        }
    }

    fn drain(&mut self, ch: &Channels) {
        if let Some(t) = ch.truth.latest() {
            self.truth = Some(*t);
        }
        if let Some(e) = ch.estimate.latest() {
            self.estimate = Some(*e);
        }
        self.drain_status(ch);
        while ch.plans.receive().is_some() {
            self.plans += 1;
        }
        if let Some(p) = ch.perception.latest() {
            self.sweeps = p.sweeps_integrated;
        }
        if let Some(h) = ch.health.latest() {
            let procs = &h.processes[..(h.process_len as usize).min(h.processes.len())];
            self.estop = h.estop != 0;
            self.deadline_misses = procs.iter().map(|p| p.deadline_misses).sum();
            self.restarts = procs.iter().map(|p| u64::from(p.restarts)).sum();
        }
    }
}

/// The stance centre of `feet_world_m`: the feet's mean, x-y, in their frame.
fn stance_xy(feet_world_m: &[[f64; 3]; 4]) -> [f64; 2] {
    let f = feet_world_m;
    [(f[0][0] + f[1][0] + f[2][0] + f[3][0]) / 4.0, (f[0][1] + f[1][1] + f[2][1] + f[3][1]) / 4.0]
}

/// Watches the run on `deployment` until the judge ends it or `shutdown`, then requests the
/// shutdown and goes on counting touchdowns until `stopped` says the processes are down: the
/// recording runs on until then, and the report counts its touchdowns to the last sample.
pub fn watch(deployment: &str, plan: &RunPlan, config: JudgeConfig, shutdown: &Shutdown, progress: bool, stopped: &dyn Fn() -> bool) -> anyhow::Result<Watched> {
    let runtime = Runtime::new(Deployment::new(deployment)?, "demo-operator").context("joining the run's deployment")?;
    let mut ch = Channels::open(&runtime)?;
    let mut judge = Judge::new(config);
    let mut seen = Seen::default();
    let mut line = Progress::new(progress);
    let (mut start_xy, mut last_command_s) = (None, f64::NEG_INFINITY);
    // The course's goal (world) in the estimator's frame, taken when the walk starts.
    let mut goal_est = config.goal_xy_m;
    let result = loop {
        if shutdown.requested() {
            break Err(Failure::ProcessFault("interrupted".into()));
        }
        std::thread::sleep(POLL);
        seen.drain(&ch);
        // A planner started after the goal or the mode was sent (a hot-swap, a restart) gets
        // them from the channels' history.
        for connected in [ch.goal.update_connections(), ch.mode.update_connections(), ch.velocity.update_connections()] {
            connected.context("connecting a new reader of the operator's channels")?;
        }
        let Some(truth) = seen.truth else { continue };
        let sim_s = truth.sim_time_ns as f64 * 1e-9;
        let o = Observation {
            sim_s,
            stance_xy_m: stance_xy(&truth.foot_pos_world_m),
            fallen: truth.fallen != 0,
            balanced: matches!(seen.mode.and_then(OperatorModeKind::from_code), Some(OperatorModeKind::Stand | OperatorModeKind::Walk)),
            terrain_ready: !plan.perception || seen.sweeps > 0,
            plans: seen.plans,
            estop: seen.estop,
        };
        match judge.observe(&o).clone() {
            Verdict::Done(r) => break r,
            Verdict::Ready => {
                start_xy = Some(o.stance_xy_m);
                let est = seen.estimate.context("no estimate from the controller")?;
                let pose = |p: &shared_types::Pose| ([p.position_m[0], p.position_m[1]], yaw_of(p.orientation_xyzw));
                goal_est = into_estimate_frame(config.goal_xy_m, pose(&truth.world_pose_base), pose(&est.world_pose_base));
                start_walk(&mut ch, plan, &seen, goal_est)?;
                judge.start_walk(sim_s);
                last_command_s = sim_s;
            }
            Verdict::Walking if !plan.astar && sim_s - last_command_s >= VELOCITY_PERIOD_S => {
                stream(&mut ch, plan, &seen, goal_est)?;
                last_command_s = sim_s;
            }
            _ => {}
        }
        line.show(&judge, &o, &seen, start_xy);
    };
    line.finish();
    shutdown.request();
    while !stopped() {
        std::thread::sleep(POLL);
        seen.drain_status(&ch);
    }
    seen.drain_status(&ch);
    let truth = seen.truth;
    let end_xy = truth.as_ref().map(|t| stance_xy(&t.foot_pos_world_m));
    let sim_s = truth.map_or(0.0, |t| t.sim_time_ns as f64 * 1e-9);
    let distance_m = match (start_xy, end_xy) {
        (Some(a), Some(b)) => (b[0] - a[0]).hypot(b[1] - a[1]),
        _ => 0.0,
    };
    Ok(Watched {
        result,
        walk_s: judge.walk_s(sim_s),
        sim_s,
        distance_m,
        goal_error_m: end_xy.map_or(f64::NAN, |xy| judge.to_goal_m(xy)),
        touchdowns: seen.touchdowns,
        plans: seen.plans,
        sweeps: seen.sweeps,
        deadline_misses: seen.deadline_misses,
        restarts: seen.restarts,
    })
}

/// Asks the controller to walk and sends the goal (A*; `goal_est`: the stance centre's goal in
/// the estimator's frame) or the first velocity command.
fn start_walk(ch: &mut Channels, plan: &RunPlan, seen: &Seen, goal_est: [f64; 2]) -> anyhow::Result<()> {
    ch.mode.publish(|m| m.mode = OperatorModeKind::Walk as u8).context("asking the controller to walk")?;
    if plan.astar {
        // The course's goal names the stance centre; a goal pose names the base: the offset is
        // the one the robot stands with now, in the estimator's frame.
        let est = seen.estimate.context("no estimate from the controller")?;
        let centre = stance_xy(&est.foot_pos_world_m);
        let base = est.world_pose_base.position_m;
        let goal_base = [goal_est[0] - (centre[0] - base[0]), goal_est[1] - (centre[1] - base[1])];
        let yaw = plan.course.goal.yaw_rad;
        let gait = plan.gait as u8;
        let speed = plan.speed_m_s;
        ch.goal.publish(|g| {
            g.position_world_m = [goal_base[0], goal_base[1], base[2]];
            g.yaw_world_rad = yaw;
            g.speed_m_s = speed;
            g.gait = gait;
        })
        .context("sending the goal")?;
        Ok(())
    } else {
        stream(ch, plan, seen, goal_est)
    }
}

/// One velocity command towards `goal_est` (estimator frame): forward at the plan's speed until
/// the estimated stance is within stopping distance, then zero.
fn stream(ch: &mut Channels, plan: &RunPlan, seen: &Seen, goal_est: [f64; 2]) -> anyhow::Result<()> {
    let Some(est) = seen.estimate else { return Ok(()) };
    let centre = stance_xy(&est.foot_pos_world_m);
    // Straight ahead: what is left along the heading.
    let (sin, cos) = yaw_of(est.world_pose_base.orientation_xyzw).sin_cos();
    let remaining = (goal_est[0] - centre[0]) * cos + (goal_est[1] - centre[1]) * sin;
    let v = plan.speed_m_s;
    let stop_m = v * v / (2.0 * plan.stream.max_linear_acceleration_m_s2);
    let speed = if remaining > stop_m { v } else { 0.0 };
    let gait = plan.gait as u8;
    ch.velocity
        .publish(|c| {
            c.linear_body_m_s = [speed, 0.0];
            c.yaw_rate_rad_s = 0.0;
            c.gait = gait;
        })
        .context("sending a velocity command")?;
    Ok(())
}

/// The live line: a rewritten line on a terminal, a line every 5 s elsewhere.
struct Progress {
    enabled: bool,
    tty: bool,
    last: Option<Instant>,
    started: Instant,
}

impl Progress {
    fn new(enabled: bool) -> Self {
        Self { enabled, tty: std::io::stderr().is_terminal(), last: None, started: Instant::now() }
    }

    fn show(&mut self, judge: &Judge, o: &Observation, seen: &Seen, start_xy: Option<[f64; 2]>) {
        let every = if self.tty { Duration::from_millis(250) } else { Duration::from_secs(5) };
        if !self.enabled || self.last.is_some_and(|t| t.elapsed() < every) {
            return;
        }
        self.last = Some(Instant::now());
        let phase = if start_xy.is_some() { "walking" } else { "standing up" };
        let walked = start_xy.map_or(0.0, |a| (o.stance_xy_m[0] - a[0]).hypot(o.stance_xy_m[1] - a[1]));
        let walk_s = judge.walk_s(o.sim_s);
        let speed = if walk_s > 0.5 { walked / walk_s } else { 0.0 };
        let rate = o.sim_s / self.started.elapsed().as_secs_f64().max(1e-3);
        let text = format!(
            "{phase:<11} sim {:6.1} s  walked {walked:5.2} m  to goal {:5.2} m  {speed:5.3} m/s  touchdowns {:4}  plans {:3}  sweeps {:3}  misses {}  {rate:4.2}x real time",
            o.sim_s,
            judge.to_goal_m(o.stance_xy_m),
            seen.touchdowns,
            seen.plans,
            seen.sweeps,
            seen.deadline_misses
        );
        let mut err = std::io::stderr();
        let _ = if self.tty { write!(err, "\r{text}\x1b[K") } else { writeln!(err, "{text}") };
    }

    fn finish(&mut self) {
        if self.enabled && self.tty && self.last.is_some() {
            let _ = writeln!(std::io::stderr());
        }
    }
}
