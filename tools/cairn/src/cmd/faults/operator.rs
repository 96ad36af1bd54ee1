//! One fault run: the demo's stack under the supervisor in real time, the robot walking
//! (X-Gait streaming straight ahead), the fault injected at its time, the robot re-armed the
//! way an operator would once the faulted process runs again, and everything the criteria
//! need gathered into a [`Trace`].

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use cairn_runtime::process::Shutdown;
use cairn_runtime::{monotonic_ns, Deployment, Publisher, Runtime, Subscriber, Wake};
use shared_types::channels::{CONTROLLER_STATUS, FOOTSTEP_PLAN, GROUND_TRUTH, JOINT_COMMAND, JOINT_STATE, OPERATOR_MODE, PERCEPTION_STATUS, RECORDER_STATS, SUPERVISOR_HEALTH, VELOCITY_COMMAND};
use shared_types::joint_status::DAMPING;
use shared_types::{ControllerStatus, FootstepPlan, GroundTruth, JointCommand, JointState, OperatorMode, OperatorModeKind, PerceptionStatus, RecorderStats, SupervisorAction, SupervisorHealth, VelocityCommand};

use super::catalog::{Fault, STOP_S};
use super::inject::{pid_of, signal, NanInjector};
use super::verdict::{stood_again_at, StatePoint, TargetPoint, Trace, TruthPoint, TOPPLED_RAD};
use crate::cmd::request::ask;

/// How often the operator looks, wall time.
const POLL: Duration = Duration::from_millis(5);
/// How often velocity commands are repeated, s simulated (the planner drops them after 0.5 s).
const VELOCITY_PERIOD_S: f64 = 0.1;
/// A run whose robot has not stood (and seen the perception's first map) by this simulated
/// time is void, s: the stand-up takes about 3 s, and one that hangs never ends.
const STAND_UP_WITHIN_S: f64 = 20.0;
/// Faults that damp: the longest wait from the fault to the robot standing again, s.
const RECOVER_S: f64 = 25.0;
/// ... and how long it is watched once it stands again, s.
const STAND_AFTER_S: f64 = 1.0;
/// How long broken samples are sent, s, and how often, wall time.
const NAN_S: f64 = 1.0;
const NAN_EVERY: Duration = Duration::from_millis(20);
/// Re-arm requests are repeated this often while the driver damps, s.
const REARM_EVERY_S: f64 = 1.0;
/// The operator re-arms this long after the faulted process runs again, s.
const REARM_AFTER_S: f64 = 0.5;
/// The longest run, wall time: a stack that hangs ends the run as an error.
const WALL_LIMIT: Duration = Duration::from_secs(180);

/// The robot did not stand up to walk: the run never came to its fault.
#[derive(Debug, thiserror::Error)]
pub enum NeverStood {
    /// Not standing by [`STAND_UP_WITHIN_S`].
    #[error("the robot did not stand up within {STAND_UP_WITHIN_S} s")]
    TimedOut,
    /// The supervisor engaged the e-stop (a missed deadline at start-up): nobody re-arms
    /// before the fault.
    #[error("the supervisor e-stopped before the fault, at {at_s:.2} s")]
    EStopped {
        /// Simulated time, s.
        at_s: f64,
    },
}

/// What the run was set up with.
pub struct Setup {
    /// The fault.
    pub fault: Fault,
    /// The deployment the stack runs in.
    pub deployment: String,
    /// Walk time before the fault, s.
    pub inject_after_s: f64,
    /// A fault the simulator starts by itself (the bus faults' `start_s`): its simulated time,
    /// s, in place of the walk time.
    pub inject_sim_s: Option<f64>,
    /// Faults that do not damp: the run goes on this long after the fault, s.
    pub observe_s: f64,
    /// How long the robot stands balanced before it walks (or the fault's time counts), s.
    pub stand_s: f64,
    /// Whether the robot walks (or stands) once it has stood for `stand_s`.
    pub walk: bool,
    /// Commanded speed, m/s, and gait code.
    pub speed_m_s: f64,
    pub gait: u8,
    /// Joint torque limits in bus order, N m.
    pub torque_limits_nm: Vec<f64>,
    /// The driver's command timeout, periods.
    pub command_timeout_periods: u32,
    /// The supervisor's deadline on the controller's commands, s.
    pub command_deadline_s: f64,
    /// Whether the perception runs (its first sweep is waited for).
    pub perception: bool,
}

/// What the operator saw and did.
pub struct Operated {
    /// The trace for the criteria.
    pub trace: Trace,
    /// Channels broken samples were sent on.
    pub injected: Vec<String>,
}

struct Channels {
    truth: Subscriber<GroundTruth>,
    states: Subscriber<JointState>,
    commands: Subscriber<JointCommand>,
    status: Subscriber<ControllerStatus>,
    health: Subscriber<SupervisorHealth>,
    plans: Subscriber<FootstepPlan>,
    perception: Subscriber<PerceptionStatus>,
    recorder: Subscriber<RecorderStats>,
    mode: Publisher<OperatorMode>,
    velocity: Publisher<VelocityCommand>,
}

impl Channels {
    fn open(rt: &Runtime) -> anyhow::Result<Self> {
        Ok(Self {
            truth: rt.subscriber_with(&GROUND_TRUTH, GROUND_TRUTH.spec.buffer, Wake::Poll)?,
            states: rt.subscriber_with(&JOINT_STATE, JOINT_STATE.spec.buffer, Wake::Poll)?,
            commands: rt.subscriber_with(&JOINT_COMMAND, JOINT_COMMAND.spec.buffer, Wake::Poll)?,
            status: rt.subscriber_with(&CONTROLLER_STATUS, 4, Wake::Poll)?,
            health: rt.subscriber_with(&SUPERVISOR_HEALTH, 4, Wake::Poll)?,
            plans: rt.subscriber_with(&FOOTSTEP_PLAN, FOOTSTEP_PLAN.spec.buffer, Wake::Poll)?,
            perception: rt.subscriber_with(&PERCEPTION_STATUS, PERCEPTION_STATUS.spec.buffer, Wake::Poll)?,
            recorder: rt.subscriber_with(&RECORDER_STATS, RECORDER_STATS.spec.buffer, Wake::Poll)?,
            mode: rt.publisher(&OPERATOR_MODE)?,
            velocity: rt.publisher(&VELOCITY_COMMAND)?,
        })
    }
}

/// The run's state between looks.
struct Look {
    trace: Trace,
    now_s: f64,
    state: Option<JointState>,
    health: Option<SupervisorHealth>,
    mode: Option<u8>,
    stood_since_s: Option<f64>,
    injected_at: Option<Instant>,
    /// The pid the fault's signal went to.
    signalled: Option<u32>,
    back_since_s: Option<f64>,
}

impl Look {
    /// Reads everything waiting into the trace.
    fn drain(&mut self, ch: &Channels, setup: &Setup) {
        while let Some(g) = ch.truth.receive() {
            let [x, y, _, _] = g.world_pose_base.orientation_xyzw;
            let up_z = (1.0 - 2.0 * (x * x + y * y)).clamp(-1.0, 1.0);
            self.now_s = g.sim_time_ns as f64 * 1e-9;
            self.trace.truth.push(TruthPoint { t_s: self.now_s, stamp_ns: g.header.stamp_ns, z_m: g.world_pose_base.position_m[2], tilt_rad: up_z.acos(), fallen: g.fallen != 0 });
        }
        let t = self.now_s;
        while let Some(s) = ch.states.receive() {
            let n = (s.len as usize).min(s.status.len());
            self.trace.states.push(StatePoint { t_s: t, stamp_ns: s.header.stamp_ns, damping: n > 0 && s.status[..n].iter().all(|st| st & DAMPING != 0) });
            self.state = Some(*s);
        }
        while let Some(c) = ch.commands.receive() {
            if let (Some(js), Some(_)) = (&self.state, self.injected_at) {
                self.trace.requested_torque_ratio.push((t, requested_ratio(&c, js, &setup.torque_limits_nm)));
            }
        }
        if let Some(s) = ch.status.latest() {
            if self.mode != Some(s.mode) {
                self.mode = Some(s.mode);
                self.trace.modes.push((t, s.mode));
            }
        }
        for (sub, times) in [(&ch.plans as &dyn Arrivals, &mut self.trace.plans), (&ch.perception, &mut self.trace.sweeps), (&ch.recorder, &mut self.trace.recorder_stats)] {
            for _ in 0..sub.count() {
                times.push(t);
            }
        }
        if let Some(h) = ch.health.latest() {
            if let Some(target) = setup.fault.target() {
                let pid = pid_of(&h, target).unwrap_or(0);
                self.trace.target.push(TargetPoint { t_s: t, pid, running: pid != 0 });
            }
            let misses = h.process("controller").map_or(0, |p| p.deadline_misses);
            self.trace.controller_misses.push((t, misses));
            self.health = Some(*h);
        }
    }

    /// Since when the faulted process runs again (a killed one with a new pid: until the
    /// supervisor notices the death, its health still lists the old one), s.
    fn back_since_s(&mut self, fault: Fault) -> Option<f64> {
        let name = fault.target()?;
        let pid = self.health.as_ref().and_then(|h| pid_of(h, name));
        let back = pid.is_some() && (fault.signal() == Some(libc::SIGSTOP) || pid != self.signalled);
        self.back_since_s = if back { self.back_since_s.or(Some(self.now_s)) } else { None };
        self.back_since_s
    }

    fn damping(&self) -> bool {
        self.trace.states.last().is_some_and(|s| s.damping)
    }

    fn fallen(&self) -> bool {
        self.trace.truth.last().is_some_and(|p| p.fallen || p.tilt_rad > TOPPLED_RAD)
    }
}

/// Counts what arrived on a channel whose samples only matter by their arrival.
trait Arrivals {
    fn count(&self) -> usize;
}

impl<T: shared_types::Sample> Arrivals for Subscriber<T> {
    fn count(&self) -> usize {
        std::iter::from_fn(|| self.receive()).count()
    }
}

/// The largest |requested torque| / limit over the joints of `c` at the joint state `js`.
fn requested_ratio(c: &JointCommand, js: &JointState, limits: &[f64]) -> f64 {
    let n = (c.len as usize).min(js.len as usize).min(limits.len());
    (0..n)
        .map(|j| {
            let tau = c.kp_nm_per_rad[j] * (c.q_des_rad[j] - js.q_rad[j]) + c.kd_nms_per_rad[j] * (c.qd_des_rad_s[j] - js.qd_rad_s[j]) + c.tau_ff_nm[j];
            tau.abs() / limits[j]
        })
        .fold(0.0, f64::max)
}

/// Operates the run on `setup.deployment` until it ends, `shutdown`, or `stopped` says the
/// supervisor has.
pub fn operate(setup: &Setup, shutdown: &Shutdown, stopped: &dyn Fn() -> bool) -> anyhow::Result<Operated> {
    let rt = Runtime::new(Deployment::new(&setup.deployment)?, "faults-operator").context("joining the run's deployment")?;
    let mut ch = Channels::open(&rt)?;
    let mut look = Look { trace: Trace { command_timeout_periods: setup.command_timeout_periods, command_deadline_s: setup.command_deadline_s, ..Trace::default() }, now_s: 0.0, state: None, health: None, mode: None, stood_since_s: None, injected_at: None, signalled: None, back_since_s: None };
    let mut nan = if setup.fault == Fault::NanInputs { Some(NanInjector::open(&rt)?) } else { None };
    let (mut walk_start, mut last_velocity_s, mut last_rearm_s) = (None::<f64>, f64::NEG_INFINITY, f64::NEG_INFINITY);
    let wall = Instant::now();
    loop {
        if shutdown.requested() {
            bail!("interrupted");
        }
        if stopped() {
            bail!("the supervisor stopped");
        }
        if wall.elapsed() > WALL_LIMIT {
            bail!("the run took longer than {} s of wall time (at {:.1} s simulated)", WALL_LIMIT.as_secs(), look.now_s);
        }
        std::thread::sleep(POLL);
        look.drain(&ch, setup);
        for connected in [ch.mode.update_connections(), ch.velocity.update_connections()] {
            connected.context("connecting a new reader of the operator's channels")?;
        }
        let t = look.now_s;
        let Some(start) = walk_start else {
            let standing = look.mode == Some(OperatorModeKind::Stand.code());
            look.stood_since_s = if standing { look.stood_since_s.or(Some(t)) } else { None };
            let terrain = !setup.perception || !look.trace.sweeps.is_empty();
            if look.stood_since_s.is_some_and(|s| t - s >= setup.stand_s) && terrain {
                if setup.walk {
                    ch.mode.publish(|m| m.mode = OperatorModeKind::Walk as u8).context("asking the controller to walk")?;
                }
                look.trace.walk_start_s = t;
                look.trace.standing_z_m = look.trace.truth.last().map_or(0.0, |p| p.z_m);
                walk_start = Some(t);
            } else if look.health.as_ref().is_some_and(|h| h.estop != 0) {
                return Err(NeverStood::EStopped { at_s: t }.into());
            } else if t > STAND_UP_WITHIN_S {
                return Err(NeverStood::TimedOut.into());
            }
            continue;
        };
        // Standing too, so that the planner streams (a controller that stands keeps the plan
        // without walking it) and a restarted planner is seen to plan again.
        if t - last_velocity_s >= VELOCITY_PERIOD_S {
            let (speed, gait) = (setup.speed_m_s, setup.gait);
            ch.velocity.publish(|c| (c.linear_body_m_s, c.gait) = ([speed, 0.0], gait)).context("sending a velocity command")?;
            last_velocity_s = t;
        }
        let due = setup.inject_sim_s.map_or(t - start >= setup.inject_after_s, |at| t >= at);
        if look.injected_at.is_none() && due {
            look.trace.inject_mono_ns = monotonic_ns();
            look.signalled = inject(setup, &look)?;
            look.trace.inject_s = t;
            look.injected_at = Some(Instant::now());
        }
        let Some(at) = look.injected_at else { continue };
        if let Some(n) = nan.as_mut().filter(|_| at.elapsed().as_secs_f64() < NAN_S) {
            n.send_all()?;
            std::thread::sleep(NAN_EVERY.saturating_sub(POLL));
        }
        // The operator's re-arm, after the faults that damp: once the faulted process runs
        // again and the driver damps.
        let back = look.back_since_s(setup.fault);
        if setup.fault.needs_rearm() && look.damping() && back.is_some_and(|b| t - b >= REARM_AFTER_S) && t - last_rearm_s >= REARM_EVERY_S {
            if ask(Some(&setup.deployment), SupervisorAction::Rearm, "", "", 5.0).is_ok() {
                look.trace.rearms.push(t);
            }
            last_rearm_s = t;
        }
        if ended(setup, &look, t) {
            break;
        }
    }
    let injected = nan.map(|n| n.sent.iter().filter(|s| s.1 > 0).map(|s| s.0.to_string()).collect()).unwrap_or_default();
    Ok(Operated { trace: look.trace, injected })
}

/// Does the fault; returns the pid signalled.
fn inject(setup: &Setup, look: &Look) -> anyhow::Result<Option<u32>> {
    let (Some(target), Some(sig)) = (setup.fault.target(), setup.fault.signal()) else { return Ok(None) };
    let health = look.health.as_ref().context("no supervisor health yet")?;
    let pid = pid_of(health, target).with_context(|| format!("`{target}` is not running"))?;
    signal(pid, sig)?;
    if sig == libc::SIGSTOP {
        std::thread::sleep(Duration::from_secs_f64(STOP_S));
        signal(pid, libc::SIGCONT)?;
    }
    Ok(Some(pid))
}

/// Whether the run has seen enough.
fn ended(setup: &Setup, look: &Look, t: f64) -> bool {
    let (fault, since) = (setup.fault, t - look.trace.inject_s);
    if !fault.needs_rearm() {
        // The bus faults run to their end (a safe stop included), so their counts are whole.
        return since >= setup.observe_s || (look.fallen() && fault.bus_rates().is_none());
    }
    since >= RECOVER_S || stood_again_at(&look.trace).is_some_and(|s| t - s >= STAND_AFTER_S)
}

/// The joint torque limits of the robot in `robot_config`, in bus order, N m.
pub fn torque_limits(robot_config: &Path) -> anyhow::Result<Vec<f64>> {
    let c = cairn_robots::config::RobotConfig::from_file(robot_config)?;
    c.bus_joint_order
        .iter()
        .map(|j| {
            let a = c.actuators.get(j).with_context(|| format!("{}: joint `{j}` has no actuator", robot_config.display()))?;
            let t = c.actuator_types.get(&a.actuator_type).with_context(|| format!("{}: no actuator type `{}`", robot_config.display(), a.actuator_type))?;
            Ok(t.torque_limit_nm)
        })
        .collect()
}

/// The value of `key` in the TOML file `path`.
pub fn toml_value(path: &Path, key: &str) -> anyhow::Result<toml::Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let table: toml::Table = text.parse().with_context(|| format!("parsing {}", path.display()))?;
    table.get(key).cloned().with_context(|| format!("{} sets no `{key}`", path.display()))
}

/// The run folder's config file of `process`.
pub fn config_of(folder: &Path, process: &str) -> PathBuf {
    folder.join("config").join(format!("{process}.toml"))
}

/// Writes `trace` as CSV (`t_s,z_m,tilt_rad,fallen,mode,damping`, one row per 10 ms of
/// simulated time) for a look at a failed run.
pub fn write_trace_csv(path: &Path, trace: &Trace) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let mut text = String::from("t_s,z_m,tilt_rad,fallen,mode,damping\n");
    let (mut next_s, mut mode_i, mut state_i) = (f64::NEG_INFINITY, 0, 0);
    for p in &trace.truth {
        // The newest mode and joint state at this sample (both are in time order).
        while trace.modes.get(mode_i + 1).is_some_and(|m| m.0 <= p.t_s) {
            mode_i += 1;
        }
        while trace.states.get(state_i + 1).is_some_and(|s| s.t_s <= p.t_s) {
            state_i += 1;
        }
        if p.t_s < next_s {
            continue;
        }
        next_s = p.t_s + 0.01;
        let mode = trace.modes.get(mode_i).filter(|m| m.0 <= p.t_s).and_then(|m| OperatorModeKind::from_code(m.1)).map_or("-".to_string(), |m| format!("{m:?}"));
        let damping = trace.states.get(state_i).is_some_and(|s| s.t_s <= p.t_s && s.damping);
        let _ = writeln!(text, "{:.3},{:.4},{:.3},{},{mode},{}", p.t_s, p.z_m, p.tilt_rad, u8::from(p.fallen), u8::from(damping));
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}
