//! The driver's pure core: the safety layer and the cycle logic, with no I/O and no clock.
//!
//! Each control period the shell calls [`Driver::step`] with what arrived since the last one
//! (the newest joint command, the newest e-stop sample, a re-arm request, the reply frames the
//! last exchange collected) and gets back the command frames to send and the joint state to
//! publish. Time is counted in steps (control periods), so a test or a lockstep simulation sees
//! exactly the same decisions as the robot.
//!
//! Safety rules, in the order a step applies them:
//! 1. An e-stop sample with `engaged = 1` latches damping; it is remembered until a sample
//!    with `engaged = 0` arrives.
//! 2. Replies are matched to motors by bus and motor id; a motor without a reply in a cycle is
//!    reported `REPLY_MISSING` with its last values, and a critical motor missing for
//!    `motor_lost_after_periods` consecutive cycles latches damping of every motor.
//! 3. A command that fails `validate()` or has the wrong joint count is refused and counted (as
//!    are those the transport's validation refused before they reached the core), and is
//!    treated as no command at all: it never shapes a frame, the last valid command is followed
//!    while it is current, and the command timeout keeps running. So a broken or hostile
//!    second writer changes nothing, and a controller that sends only garbage is damped after
//!    the timeout like one that sends nothing.
//! 4. No valid command for `command_timeout_periods` consecutive cycles latches damping.
//! 5. Latched damping ends only on a re-arm request, accepted when no e-stop is engaged, a valid
//!    command is current and no critical motor is lost; a request that cannot be honoured yet
//!    waits `rearm_window_periods` cycles (the supervisor releases its e-stop just after it
//!    forwards the request) and is then counted as refused.
//! 6. Armed, each joint's command is clamped to its position, velocity and torque limits and its
//!    gains to the MIT ranges; a clamp sets `CLAMPED` and is counted.
//!
//! Health bits: `REPLY_MISSING`, `OUT_OF_RANGE` (a reading beyond the joint limits plus a
//! tolerance, or at either end of its wire range, where it may have saturated), `CLAMPED` and
//! `DAMPING`. `FAULT` is never set: the MIT protocol's 6-byte reply carries no fault or
//! temperature field.
//!
//! Damping is zero position gain, the configured velocity damping, zero feed-forward. Before the
//! first valid command the driver also damps (`Safety::Waiting`); with
//! `arm_on_first_command` that first command arms it, otherwise a re-arm request is needed.
//!
//! [`Driver::step`] allocates nothing and never panics: [`Driver::new`] refuses parameters whose
//! tables it could not index.

use cairn_bus_protocol::actuator::{Actuator, JointReading};
use cairn_bus_protocol::mit::{decode_reply, encode_command, encode_special, MitCommand, MitSpecial};
use shared_types::joint_status::{CLAMPED, DAMPING, OUT_OF_RANGE, REPLY_MISSING};
use shared_types::{CanFrame, JointCommand, JointMode, JointState, Validate, MAX_JOINTS};

use crate::bus::Frames;

/// Safety limits of one joint, joint side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Position set points are clamped to `[min, max]`, rad.
    pub position_rad: [f64; 2],
    /// Velocity set points are clamped to `+-` this, rad/s.
    pub velocity_rad_s: f64,
    /// Feed-forward torque is clamped to `+-` this, N m.
    pub torque_nm: f64,
    /// Stiffness is clamped to `[0, max]`, N m/rad.
    pub kp_max_nm_per_rad: f64,
    /// Damping is clamped to `[0, max]`, N m s/rad.
    pub kd_max_nms_per_rad: f64,
}

/// Everything the core needs, resolved from the driver and robot configs.
#[derive(Debug, Clone)]
pub struct DriverParams {
    /// Motors in bus joint order.
    pub actuators: Vec<Actuator>,
    /// Limits per joint, same order.
    pub limits: Vec<JointLimits>,
    /// Whether losing each motor damps all of them, same order.
    pub critical: Vec<bool>,
    /// Cycles without a valid command before damping.
    pub command_timeout_periods: u32,
    /// Velocity damping used in damping, joint side, N m s/rad.
    pub damping_kd_nms_per_rad: f64,
    /// Consecutive cycles without a reply before a motor counts as lost.
    pub motor_lost_after_periods: u32,
    /// Cycles a re-arm request waits for its conditions.
    pub rearm_window_periods: u32,
    /// How far a reported position may lie outside the joint limits before `OUT_OF_RANGE`, rad.
    pub reply_position_tolerance_rad: f64,
    /// Whether the first valid command arms the driver without a re-arm request.
    pub arm_on_first_command: bool,
}

/// Why every motor is damped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DampReason {
    /// No valid command within the command timeout.
    CommandTimeout,
    /// The supervisor's e-stop.
    EStop,
    /// A critical motor stopped replying (index in bus joint order).
    MotorLost {
        /// The motor.
        joint: usize,
    },
}

/// The safety state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Safety {
    /// Damping until the first valid command (or a re-arm request).
    Waiting,
    /// Commands pass, clamped.
    Armed,
    /// Latched damping until re-armed.
    Damping(DampReason),
}

/// Counts since start, for the driver's status and its tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverCounters {
    /// Steps taken.
    pub cycles: u64,
    /// Valid commands used.
    pub commands_accepted: u64,
    /// Commands refused (here or by the transport's validation).
    pub commands_refused: u64,
    /// Joint commands clamped to a limit (one per joint and cycle).
    pub clamps: u64,
    /// Times damping latched.
    pub dampings: u64,
    /// Re-arms honoured.
    pub rearms: u64,
    /// Re-arm requests that expired unmet.
    pub rearms_refused: u64,
    /// Reply frames that did not decode.
    pub replies_malformed: u64,
    /// Reply frames from no configured motor.
    pub replies_unknown: u64,
    /// Motor-cycles without a reply.
    pub replies_missing: u64,
    /// Commands the codec refused (replaced by damping; never expected after validation).
    pub encode_refused: u64,
}

/// What arrived since the last step.
#[derive(Debug, Clone, Copy, Default)]
pub struct DriverInput<'a> {
    /// Time of this step (stamps only; decisions count steps), ns.
    pub now_ns: u64,
    /// The newest joint command received since the last step, if any.
    pub command: Option<&'a JointCommand>,
    /// Commands the transport refused by validation since the last step.
    pub commands_refused_upstream: u64,
    /// `engaged` of the newest e-stop sample since the last step, if any.
    pub estop: Option<bool>,
    /// Whether a re-arm request arrived since the last step.
    pub rearm: bool,
    /// Reply frames collected by the last exchange.
    pub replies: &'a [CanFrame],
}

/// What a step produces.
#[derive(Debug, Clone, Copy)]
pub struct DriverOutput {
    /// Command frames to send this cycle, one per motor.
    pub frames: Frames,
    /// Joint state to publish (the header is the publisher's to stamp).
    pub state: JointState,
    /// The safety state after this step.
    pub safety: Safety,
}

impl Default for DriverOutput {
    fn default() -> Self {
        Self { frames: Frames::default(), state: bytemuck::Zeroable::zeroed(), safety: Safety::Waiting }
    }
}

/// The driver core.
#[derive(Debug, Clone)]
pub struct Driver {
    p: DriverParams,
    safety: Safety,
    estop_engaged: bool,
    rearm_wait: u32,
    last_command: Option<JointCommand>,
    cycles_since_command: u32,
    readings: [JointReading; MAX_JOINTS],
    missing_run: [u32; MAX_JOINTS],
    counters: DriverCounters,
}

/// The parameters cannot drive a [`Driver`]: refused at construction so that `step` can index
/// every per-joint table without a check (and without a panic).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriverCreateError {
    /// More motors than a joint sample carries.
    #[error("{count} motors, more than the {max} a joint sample carries")]
    TooManyMotors {
        /// Motors given.
        count: usize,
        /// Capacity.
        max: usize,
    },
    /// A per-joint table has another length than `actuators`.
    #[error("`{table}` has {len} entries for {motors} motors")]
    TableLength {
        /// The table.
        table: &'static str,
        /// Its length.
        len: usize,
        /// Motors.
        motors: usize,
    },
    /// A joint's limits are not finite or not ordered.
    #[error("limits of joint {joint} (`{name}`) need finite values, min <= max and non-negative speed, torque and gain bounds")]
    BadLimits {
        /// Index in bus order.
        joint: usize,
        /// Joint name.
        name: String,
    },
    /// A motor's wire ranges are unusable.
    #[error("MIT range `{field}` of joint `{name}` needs finite min < max")]
    BadScale {
        /// Joint name.
        name: String,
        /// The range.
        field: &'static str,
    },
    /// The damping gain is not finite and non-negative.
    #[error("damping_kd_nms_per_rad must be finite and non-negative, got {0}")]
    BadDamping(f64),
}

impl Driver {
    /// A driver waiting for its first command; refuses parameters `step` could not use.
    pub fn new(params: DriverParams) -> Result<Self, DriverCreateError> {
        let n = params.actuators.len();
        if n > MAX_JOINTS {
            return Err(DriverCreateError::TooManyMotors { count: n, max: MAX_JOINTS });
        }
        for (table, len) in [("limits", params.limits.len()), ("critical", params.critical.len())] {
            if len != n {
                return Err(DriverCreateError::TableLength { table, len, motors: n });
            }
        }
        for (i, (l, a)) in params.limits.iter().zip(&params.actuators).enumerate() {
            let [lo, hi] = l.position_rad;
            let bounds = [l.velocity_rad_s, l.torque_nm, l.kp_max_nm_per_rad, l.kd_max_nms_per_rad];
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && bounds.iter().all(|b| b.is_finite() && *b >= 0.0)) {
                return Err(DriverCreateError::BadLimits { joint: i, name: a.joint.clone() });
            }
            for scale in [&a.motor_scale, &a.joint_scale] {
                scale.validate().map_err(|field| DriverCreateError::BadScale { name: a.joint.clone(), field })?;
            }
        }
        if !(params.damping_kd_nms_per_rad.is_finite() && params.damping_kd_nms_per_rad >= 0.0) {
            return Err(DriverCreateError::BadDamping(params.damping_kd_nms_per_rad));
        }
        Ok(Self {
            p: params,
            safety: Safety::Waiting,
            estop_engaged: false,
            rearm_wait: 0,
            last_command: None,
            cycles_since_command: 0,
            readings: [JointReading::default(); MAX_JOINTS],
            missing_run: [0; MAX_JOINTS],
            counters: DriverCounters::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &DriverParams {
        &self.p
    }

    /// The safety state.
    pub fn safety(&self) -> Safety {
        self.safety
    }

    /// Counts since start.
    pub fn counters(&self) -> DriverCounters {
        self.counters
    }

    /// Number of motors.
    pub fn motors(&self) -> usize {
        self.p.actuators.len()
    }

    /// The special frame `special` for every motor (enter or exit motor mode).
    pub fn special_frames(&self, special: MitSpecial, out: &mut Frames) {
        out.clear();
        for a in &self.p.actuators {
            if let Ok(f) = encode_special(a.bus, u32::from(a.can_id), special) {
                out.push(f);
            }
        }
    }

    /// Indices of the motors that have no well-formed reply among `replies` (start-up check).
    pub fn silent_motors(&self, replies: &[CanFrame]) -> Vec<usize> {
        let answered = |i: usize| {
            replies.iter().any(|f| self.reply_index(f) == Some(i) && decode_reply(&self.p.actuators[i].motor_scale, f).is_ok())
        };
        (0..self.motors()).filter(|&i| !answered(i)).collect()
    }

    fn reply_index(&self, f: &CanFrame) -> Option<usize> {
        // The reply's first byte is the motor id; ids are unique per bus.
        self.p.actuators.iter().position(|a| a.bus == f.bus && a.can_id == f.data[0])
    }

    fn latch(&mut self, reason: DampReason) {
        if !matches!(self.safety, Safety::Damping(_)) {
            self.safety = Safety::Damping(reason);
            self.counters.dampings += 1;
        }
    }

    /// One control cycle: the stages below, in the order of the rules in the module docs.
    pub fn step(&mut self, input: &DriverInput<'_>, out: &mut DriverOutput) {
        self.take_signals(input);
        let fresh = self.read_replies(input.replies);
        let (mut status, lost) = self.judge_health(&fresh);
        let current = self.judge_command(input);
        self.time_out(current);
        self.arm(current, lost);
        self.encode_frames(&mut status, &mut out.frames);
        self.fill_state(&status, &mut out.state);
        out.safety = self.safety;
    }

    /// Rule 1 and the re-arm request: counts the cycle and the transport's refusals, latches
    /// or clears the e-stop and opens the re-arm window.
    fn take_signals(&mut self, input: &DriverInput<'_>) {
        self.counters.cycles += 1;
        self.counters.commands_refused = self.counters.commands_refused.saturating_add(input.commands_refused_upstream);
        match input.estop {
            Some(true) => {
                self.estop_engaged = true;
                self.latch(DampReason::EStop);
            }
            Some(false) => self.estop_engaged = false,
            None => {}
        }
        if input.rearm {
            self.rearm_wait = self.p.rearm_window_periods.max(1);
        }
    }

    /// Decodes `replies` into the joint readings; returns which motors answered this cycle.
    fn read_replies(&mut self, replies: &[CanFrame]) -> [bool; MAX_JOINTS] {
        let mut fresh = [false; MAX_JOINTS];
        for f in replies {
            let Some(i) = self.reply_index(f) else {
                self.counters.replies_unknown += 1;
                continue;
            };
            match decode_reply(&self.p.actuators[i].motor_scale, f) {
                Ok(r) => {
                    self.readings[i] = self.p.actuators[i].reply_to_joint(&r);
                    fresh[i] = true;
                }
                Err(_) => self.counters.replies_malformed += 1,
            }
        }
        fresh
    }

    /// Rule 2: each motor's health bits from whether it answered (`fresh`), and the first lost
    /// critical motor, which latches damping.
    // Indexing by joint reads several per-joint arrays; iterators would hide that.
    #[allow(clippy::needless_range_loop)]
    fn judge_health(&mut self, fresh: &[bool; MAX_JOINTS]) -> ([u32; MAX_JOINTS], Option<usize>) {
        let mut status = [0u32; MAX_JOINTS];
        let mut lost = None;
        for i in 0..self.motors() {
            if fresh[i] {
                self.missing_run[i] = 0;
                if self.out_of_range(i) {
                    status[i] |= OUT_OF_RANGE;
                }
            } else {
                self.missing_run[i] = self.missing_run[i].saturating_add(1);
                self.counters.replies_missing += 1;
                status[i] |= REPLY_MISSING;
            }
            if self.p.critical[i] && self.missing_run[i] >= self.p.motor_lost_after_periods && lost.is_none() {
                lost = Some(i);
            }
        }
        if let Some(joint) = lost {
            self.latch(DampReason::MotorLost { joint });
        }
        (status, lost)
    }

    /// Rules 3 and 4: takes a valid command, counts a refused one; returns whether a valid
    /// command is current (not timed out).
    fn judge_command(&mut self, input: &DriverInput<'_>) -> bool {
        match input.command {
            Some(c) if c.len as usize == self.motors() && c.validate().is_ok() => {
                self.last_command = Some(*c);
                self.cycles_since_command = 0;
                self.counters.commands_accepted += 1;
            }
            Some(_) => {
                self.counters.commands_refused += 1;
                self.cycles_since_command = self.cycles_since_command.saturating_add(1);
            }
            None => self.cycles_since_command = self.cycles_since_command.saturating_add(1),
        }
        self.last_command.is_some() && self.cycles_since_command < self.p.command_timeout_periods
    }

    /// Rule 4: an armed driver without a current command latches damping.
    fn time_out(&mut self, current: bool) {
        if !current && self.safety == Safety::Armed {
            self.latch(DampReason::CommandTimeout);
        }
    }

    /// Rule 5: arms (first command or re-arm request) when a command is current, no e-stop is
    /// engaged and no critical motor is `lost`; otherwise runs down the re-arm window.
    fn arm(&mut self, current: bool, lost: Option<usize>) {
        let can_arm = current && !self.estop_engaged && lost.is_none();
        match self.safety {
            Safety::Waiting if can_arm && (self.p.arm_on_first_command || self.rearm_wait > 0) => {
                self.safety = Safety::Armed;
                self.rearm_wait = 0;
            }
            Safety::Damping(_) if can_arm && self.rearm_wait > 0 => {
                self.safety = Safety::Armed;
                self.rearm_wait = 0;
                self.counters.rearms += 1;
            }
            Safety::Armed => self.rearm_wait = 0,
            _ if self.rearm_wait > 0 => {
                self.rearm_wait -= 1;
                if self.rearm_wait == 0 {
                    self.counters.rearms_refused += 1;
                }
            }
            _ => {}
        }
    }

    /// Rule 6 and damping: one command frame per motor into `frames`, marking `status`.
    fn encode_frames(&mut self, status: &mut [u32; MAX_JOINTS], frames: &mut Frames) {
        frames.clear();
        let damping = MitCommand::damping(self.p.damping_kd_nms_per_rad);
        let armed = self.safety == Safety::Armed;
        for (i, joint_status) in status.iter_mut().enumerate().take(self.motors()) {
            let joint_cmd = self.joint_command(i, armed, damping, joint_status);
            if let Some(f) = self.encode_joint(i, &joint_cmd, &damping, joint_status) {
                frames.push(f);
            }
        }
    }

    /// Joint `i`'s command: the last command clamped when `armed` and in impedance mode, zero
    /// gains when off, else `damping` (marked in `status`).
    fn joint_command(&mut self, i: usize, armed: bool, damping: MitCommand, status: &mut u32) -> MitCommand {
        match (armed, &self.last_command) {
            (true, Some(c)) => match JointMode::from_code(c.mode[i]) {
                Some(JointMode::Impedance) => {
                    let (cmd, clamped) = self.clamp(i, c);
                    if clamped {
                        *status |= CLAMPED;
                        self.counters.clamps += 1;
                    }
                    cmd
                }
                Some(JointMode::Off) => MitCommand::damping(0.0),
                _ => {
                    *status |= DAMPING;
                    damping
                }
            },
            _ => {
                *status |= DAMPING;
                damping
            }
        }
    }

    /// Joint `i`'s frame for `joint_cmd`, or for `damping` if the codec refuses it (counted and
    /// marked in `status`); `None` if the codec refuses both.
    fn encode_joint(&mut self, i: usize, joint_cmd: &MitCommand, damping: &MitCommand, status: &mut u32) -> Option<CanFrame> {
        let a = &self.p.actuators[i];
        let frame = match encode_command(&a.motor_scale, a.bus, u32::from(a.can_id), &a.command_to_motor(joint_cmd)) {
            Ok(f) => Ok(f),
            Err(_) => {
                self.counters.encode_refused += 1;
                *status |= DAMPING;
                encode_command(&a.motor_scale, a.bus, u32::from(a.can_id), &a.command_to_motor(damping))
            }
        };
        frame.ok()
    }

    /// Copies the readings and `status` into the joint state; unused slots are zeroed.
    // Indexing by joint reads several per-joint arrays; iterators would hide that.
    #[allow(clippy::needless_range_loop)]
    fn fill_state(&self, status: &[u32; MAX_JOINTS], s: &mut JointState) {
        let n = self.motors();
        s.len = n as u32;
        for i in 0..n {
            s.q_rad[i] = self.readings[i].q_rad;
            s.qd_rad_s[i] = self.readings[i].qd_rad_s;
            s.tau_measured_nm[i] = self.readings[i].tau_nm;
            s.status[i] = status[i];
        }
        for i in n..MAX_JOINTS {
            (s.q_rad[i], s.qd_rad_s[i], s.tau_measured_nm[i], s.status[i]) = (0.0, 0.0, 0.0, 0);
        }
    }

    fn out_of_range(&self, i: usize) -> bool {
        let r = &self.readings[i];
        let l = &self.p.limits[i];
        let s = &self.p.actuators[i].joint_scale;
        let tol = self.p.reply_position_tolerance_rad;
        // A field at either end of its wire range may have saturated: its true value is unknown.
        let at_end = |x: f64, lo: f64, hi: f64, step: f64| x <= lo + 0.5 * step || x >= hi - 0.5 * step;
        r.q_rad < l.position_rad[0] - tol
            || r.q_rad > l.position_rad[1] + tol
            || at_end(r.q_rad, s.position_rad.min, s.position_rad.max, s.position_rad.step(16))
            || at_end(r.qd_rad_s, s.velocity_rad_s.min, s.velocity_rad_s.max, s.velocity_rad_s.step(12))
            || at_end(r.tau_nm, s.torque_nm.min, s.torque_nm.max, s.torque_nm.step(12))
    }

    fn clamp(&self, i: usize, c: &JointCommand) -> (MitCommand, bool) {
        let l = &self.p.limits[i];
        let raw = MitCommand {
            position_rad: c.q_des_rad[i],
            velocity_rad_s: c.qd_des_rad_s[i],
            kp_nm_per_rad: c.kp_nm_per_rad[i],
            kd_nms_per_rad: c.kd_nms_per_rad[i],
            torque_nm: c.tau_ff_nm[i],
        };
        let cmd = MitCommand {
            position_rad: bound(raw.position_rad, l.position_rad[0], l.position_rad[1]),
            velocity_rad_s: bound(raw.velocity_rad_s, -l.velocity_rad_s, l.velocity_rad_s),
            kp_nm_per_rad: bound(raw.kp_nm_per_rad, 0.0, l.kp_max_nm_per_rad),
            kd_nms_per_rad: bound(raw.kd_nms_per_rad, 0.0, l.kd_max_nms_per_rad),
            torque_nm: bound(raw.torque_nm, -l.torque_nm, l.torque_nm),
        };
        (cmd, cmd != raw)
    }
}

/// `x` limited to `[lo, hi]`; unlike `f64::clamp` it cannot panic on a bad pair of bounds.
fn bound(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}
