//! The pass criteria of each fault, judged from what one run saw ([`Trace`]: the simulator's
//! ground truth, the driver's joint states, the controller's commands and mode, the
//! supervisor's health) and what it left behind ([`Leftovers`]: the processes' logs, the
//! recording of a killed recorder). Pure: no channel, no file, no clock.

use serde::{Deserialize, Serialize};

use super::catalog::Fault;

/// Tilt beyond which the robot has toppled over (on its side or back), rad.
pub const TOPPLED_RAD: f64 = 0.6;
/// Standing again: base height within this of the height it walked off with, m ...
pub const STAND_HEIGHT_TOLERANCE_M: f64 = 0.05;
/// ... tilted less than this, rad ...
pub const STAND_TILT_RAD: f64 = 0.2;
/// ... for this long, s, in the controller's stand mode.
pub const STAND_FOR_S: f64 = 0.5;
/// The longest a killed process may take to run again, s.
pub const RESTART_WITHIN_S: f64 = 10.0;
/// The window after a re-arm in which no joint may be asked for more than its limit, s.
pub const REARM_TORQUE_WINDOW_S: f64 = 1.0;
/// The recording of a killed recorder must reach this close to the kill, s.
pub const RECORDING_BEFORE_KILL_S: f64 = 1.0;

/// One ground-truth sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthPoint {
    /// Simulated time, s.
    pub t_s: f64,
    /// The sample's stamp (`CLOCK_MONOTONIC` when it was published), ns.
    pub stamp_ns: u64,
    /// Base height, m.
    pub z_m: f64,
    /// Base tilt from upright, rad.
    pub tilt_rad: f64,
    /// The simulator's fall flag (latches on a thigh or body contact).
    pub fallen: bool,
}

/// One joint state of the driver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatePoint {
    /// Simulated time of the newest ground truth when it was read, s.
    pub t_s: f64,
    /// Its stamp, `CLOCK_MONOTONIC` ns.
    pub stamp_ns: u64,
    /// Every joint damping.
    pub damping: bool,
}

/// The faulted process as the supervisor's health showed it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetPoint {
    /// Simulated time, s.
    pub t_s: f64,
    /// Its pid (0: not running).
    pub pid: u32,
    /// It is running (publishing every channel it must).
    pub running: bool,
}

/// What a run saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Base height when the walk started, m.
    pub standing_z_m: f64,
    /// When the walk started, s.
    pub walk_start_s: f64,
    /// When the fault was injected, s.
    pub inject_s: f64,
    /// ... and on `CLOCK_MONOTONIC`, ns.
    pub inject_mono_ns: u64,
    /// Ground truth.
    pub truth: Vec<TruthPoint>,
    /// Joint states.
    pub states: Vec<StatePoint>,
    /// Largest |torque requested| / torque limit over the joints, per command after the fault
    /// (`kp (q_des - q) + kd (qd_des - qd) + tau_ff` at the newest joint state), with its time.
    pub requested_torque_ratio: Vec<(f64, f64)>,
    /// The controller's mode code at each change, with its time.
    pub modes: Vec<(f64, u8)>,
    /// The faulted process, at each health sample.
    pub target: Vec<TargetPoint>,
    /// Deadline misses the health counted for the controller, at each health sample.
    pub controller_misses: Vec<(f64, u64)>,
    /// Arrival times of plans, perception status samples and recorder statistics.
    pub plans: Vec<f64>,
    /// Perception status arrivals.
    pub sweeps: Vec<f64>,
    /// Recorder statistics arrivals.
    pub recorder_stats: Vec<f64>,
    /// Re-arms that the supervisor and the driver honoured, s.
    pub rearms: Vec<f64>,
    /// The driver's command timeout, periods.
    pub command_timeout_periods: u32,
    /// The supervisor's deadline on the controller's commands, s.
    pub command_deadline_s: f64,
}

/// What a run left behind, read after it ended.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Leftovers {
    /// The killed recorder's file: the newest sample's lead over the kill, s (negative: it
    /// ends before the kill), or why it could not be read.
    pub killed_recording: Option<Result<f64, String>>,
    /// Channels whose broken samples some process logged as refused, with the most refused one
    /// process counted on it.
    pub refusals: Vec<(String, u64)>,
    /// Channels the injector sent broken samples on.
    pub injected: Vec<String>,
    /// Counters of the simulator's bus and its fault injector (name, value), from its log.
    pub sim_bus: Vec<(String, u64)>,
    /// The motor-driver's counters (name, value), from its log at shutdown.
    pub driver: Vec<(String, u64)>,
    /// The motor-driver logged that it damped for a lost motor.
    pub driver_lost_motor: bool,
}

/// One criterion's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// What was checked.
    pub name: String,
    /// Whether it held.
    pub passed: bool,
    /// The figures.
    pub detail: String,
}

fn check(name: &str, passed: bool, detail: String) -> Check {
    Check { name: name.to_string(), passed, detail }
}

/// Name of the check that voids a run: the walk failed before the fault came.
pub const BEFORE_FAULT: &str = "the walk before the fault";

/// Name of the check that voids a failed run: the simulator stalled as long as the command
/// deadline. Every process of the run stopped together (this machine's scheduling, the virtual
/// machine's host), the simulated robot's physics with them, which no robot's does; the e-stop
/// or the fall that follows says nothing of the stack.
pub const SIMULATOR_STALLED: &str = "the simulator kept time";

/// The checks that void a run when they fail.
pub const VOID_CHECKS: [&str; 2] = [BEFORE_FAULT, SIMULATOR_STALLED];

/// The criteria of `fault` (issue 17's list) on one run. Only [`BEFORE_FAULT`], failed, when
/// the robot fell or the driver damped before the fault, and only [`SIMULATOR_STALLED`] when
/// a criterion failed after the simulator stalled as long as the command deadline: such a run
/// says nothing of the fault (the baseline row counts how often the walk alone fails).
pub fn judge(fault: Fault, t: &Trace, left: &Leftovers) -> Vec<Check> {
    let checks = criteria(fault, t, left);
    match longest_stall(t) {
        Some((stall_s, at_s)) if stall_s >= t.command_deadline_s && checks.iter().any(|c| !c.passed) => {
            let failed: Vec<&str> = checks.iter().filter(|c| !c.passed).map(|c| c.name.as_str()).collect();
            vec![check(SIMULATOR_STALLED, false, format!("it stalled {:.0} ms at {at_s:.2} s, {:.2} s after the fault (the command deadline is {:.0} ms); failed: {}", stall_s * 1e3, at_s - t.inject_s, t.command_deadline_s * 1e3, failed.join(", ")))]
        }
        _ => checks,
    }
}

/// The simulator's longest stall after the walk started, s, and its simulated time: the wall
/// time between two ground-truth samples beyond the simulated time between them (samples the
/// operator's reader dropped leave both apart alike).
fn longest_stall(t: &Trace) -> Option<(f64, f64)> {
    let walk = t.truth.partition_point(|p| p.t_s < t.walk_start_s);
    t.truth[walk..].windows(2).map(|w| (w[1].stamp_ns.saturating_sub(w[0].stamp_ns) as f64 * 1e-9 - (w[1].t_s - w[0].t_s), w[1].t_s)).max_by(|a, b| a.0.total_cmp(&b.0))
}

/// The criteria of `fault` (or [`BEFORE_FAULT`]), whatever the simulator's timing.
fn criteria(fault: Fault, t: &Trace, left: &Leftovers) -> Vec<Check> {
    let before = Trace {
        walk_start_s: t.walk_start_s,
        inject_s: t.inject_s,
        truth: t.truth.iter().filter(|p| p.t_s < t.inject_s).copied().collect(),
        states: t.states.iter().filter(|s| s.t_s < t.inject_s).copied().collect(),
        ..Trace::default()
    };
    let (fall, damp) = (no_fall(&before), never_damped(&before));
    if fault != Fault::Baseline && !(fall.passed && damp.passed) {
        return vec![check(BEFORE_FAULT, false, if fall.passed { damp.detail } else { fall.detail })];
    }
    let mut c = Vec::new();
    match fault {
        Fault::KillPlanner | Fault::KillPerception | Fault::KillRecorder => {
            c.push(no_fall(t));
            c.push(never_damped(t));
            let restart = restarted(t);
            let after = restart.as_ref().ok().map(|s| t.inject_s + s);
            c.push(restart_check(&restart));
            let arrivals = match fault {
                Fault::KillPlanner => &t.plans,
                Fault::KillPerception => &t.sweeps,
                _ => &t.recorder_stats,
            };
            c.push(resumed(arrivals, after));
            if fault == Fault::KillRecorder {
                c.push(recording_kept(left));
            }
        }
        Fault::KillController | Fault::KillDriver => {
            c.push(restart_check(&restarted(t)));
            if fault == Fault::KillController {
                c.push(damps_in_time(t));
            } else {
                c.push(motors_timed_out(left));
            }
            c.extend(recovery(t));
        }
        Fault::StopController => {
            c.push(miss_reported(t));
            c.push(same_process(t));
            c.push(damps_in_time(t));
            c.extend(recovery(t));
        }
        Fault::Baseline => {
            c.push(no_fall(t));
            c.push(never_damped(t));
        }
        Fault::Bus1 | Fault::Bus10 => {
            c.push(bus_faults_refused(left));
            c.push(walked_on_or_stopped_safely(t, left));
        }
        Fault::NanInputs => {
            c.push(no_fall(t));
            c.push(never_damped(t));
            c.push(refusals_counted(left));
        }
    }
    c
}

/// The checks after a fault that damps: re-armed, standing again, no topple, no torque spike.
fn recovery(t: &Trace) -> Vec<Check> {
    vec![stands_again(t), no_topple(t), torque_within_limits(t)]
}

fn after_walk(t: &Trace) -> impl Iterator<Item = &TruthPoint> {
    t.truth.iter().filter(move |p| p.t_s >= t.walk_start_s)
}

fn no_fall(t: &Trace) -> Check {
    let fell = after_walk(t).find(|p| p.fallen || p.tilt_rad > TOPPLED_RAD);
    let min_z = after_walk(t).map(|p| p.z_m).fold(f64::INFINITY, f64::min);
    let tilt = after_walk(t).map(|p| p.tilt_rad).fold(0.0, f64::max);
    let detail = match fell {
        Some(p) => format!("fell {:.2} s after the fault (base {:.3} m, tilt {:.2} rad)", p.t_s - t.inject_s, p.z_m, p.tilt_rad),
        None => format!("lowest base {min_z:.3} m, largest tilt {tilt:.2} rad"),
    };
    check("no fall", fell.is_none(), detail)
}

fn no_topple(t: &Trace) -> Check {
    let tilt = after_walk(t).map(|p| p.tilt_rad).fold(0.0, f64::max);
    let min_z = after_walk(t).map(|p| p.z_m).fold(f64::INFINITY, f64::min);
    check("no hard fall", tilt <= TOPPLED_RAD, format!("largest tilt {tilt:.2} rad (limit {TOPPLED_RAD}), lowest base {min_z:.3} m"))
}

fn never_damped(t: &Trace) -> Check {
    let first = t.states.iter().find(|s| s.t_s >= t.walk_start_s && s.damping);
    check("the driver never damped", first.is_none(), first.map_or_else(|| "every joint state armed".to_string(), |s| format!("damping {:.2} s after the fault", s.t_s - t.inject_s)))
}

/// When the faulted process ran again with another pid, s after the fault.
fn restarted(t: &Trace) -> Result<f64, String> {
    let before = t.target.iter().rev().find(|p| p.t_s < t.inject_s && p.running).map(|p| p.pid).ok_or("it was not running before the fault")?;
    let again = t.target.iter().find(|p| p.t_s >= t.inject_s && p.running && p.pid != before && p.pid != 0);
    again.map(|p| p.t_s - t.inject_s).ok_or_else(|| "it never ran again with a new pid".to_string())
}

fn restart_check(r: &Result<f64, String>) -> Check {
    match r {
        Ok(s) => check("restarted", *s <= RESTART_WITHIN_S, format!("running again {s:.2} s after the fault")),
        Err(why) => check("restarted", false, why.clone()),
    }
}

fn resumed(arrivals: &[f64], restart_after_s: Option<f64>) -> Check {
    let Some(after) = restart_after_s else { return check("resumed", false, "no restart to resume from".into()) };
    let n = arrivals.iter().filter(|&&a| a >= after).count();
    check("resumed", n > 0, format!("{n} samples after the restart"))
}

fn same_process(t: &Trace) -> Check {
    let pids: Vec<u32> = t.target.iter().filter(|p| p.pid != 0).map(|p| p.pid).collect();
    let same = pids.windows(2).all(|w| w[0] == w[1]);
    check("the same process resumes", same && !pids.is_empty(), if same { "one pid throughout".into() } else { format!("pids {pids:?}") })
}

fn miss_reported(t: &Trace) -> Check {
    let before = t.controller_misses.iter().rev().find(|(s, _)| *s < t.inject_s).map_or(0, |m| m.1);
    let after = t.controller_misses.last().map_or(0, |m| m.1);
    check("deadline miss reported", after > before, format!("controller misses {before} before the fault, {after} at the end"))
}

/// Lost frames must not stop the robot, but a bus so bad that the driver loses a motor may:
/// damping for the lost motor before any fall, and no topple, is a safe stop.
fn walked_on_or_stopped_safely(t: &Trace, left: &Leftovers) -> Check {
    let name = "walked on, or stopped safely";
    let (fall, damp) = (no_fall(t), never_damped(t));
    if fall.passed && damp.passed {
        return check(name, true, format!("walked on: {}", fall.detail));
    }
    let first_damp = t.states.iter().find(|s| s.t_s >= t.walk_start_s && s.damping).map(|s| s.t_s);
    let first_fall = after_walk(t).find(|p| p.fallen || p.tilt_rad > TOPPLED_RAD).map(|p| p.t_s);
    let topple = no_topple(t);
    let safe = left.driver_lost_motor && topple.passed && matches!((first_damp, first_fall), (Some(d), f) if f.is_none_or(|f| d <= f));
    let detail = match first_damp {
        Some(d) => format!("the driver damped {:.2} s after the fault{}; {}", d - t.inject_s, if left.driver_lost_motor { " for a lost motor" } else { "" }, topple.detail),
        None => fall.detail,
    };
    check(name, safe, if safe { format!("safe stop: {detail}") } else { detail })
}

fn damps_in_time(t: &Trace) -> Check {
    let after: Vec<&StatePoint> = t.states.iter().filter(|s| s.stamp_ns >= t.inject_mono_ns).collect();
    let limit = t.command_timeout_periods as usize + 2;
    match after.iter().position(|s| s.damping) {
        Some(i) => check("the driver damps", i < limit, format!("every joint damping at the {}th joint state after the fault (command timeout {} periods)", i + 1, t.command_timeout_periods)),
        None => check("the driver damps", false, "it never damped".into()),
    }
}

/// When the robot stood again after the last re-arm: the start of the first [`STAND_FOR_S`]
/// in the controller's stand mode at the walk's height and upright; `None` if it has not.
pub fn stood_again_at(t: &Trace) -> Option<f64> {
    let rearm = *t.rearms.last()?;
    let stand = shared_types::OperatorModeKind::Stand.code();
    let (mut since, mut mode_i) = (None::<f64>, 0);
    for p in t.truth.iter().filter(|p| p.t_s >= rearm) {
        while t.modes.get(mode_i + 1).is_some_and(|m| m.0 <= p.t_s) {
            mode_i += 1;
        }
        let mode = t.modes.get(mode_i).filter(|m| m.0 <= p.t_s).map(|m| m.1);
        let ok = mode == Some(stand) && (p.z_m - t.standing_z_m).abs() < STAND_HEIGHT_TOLERANCE_M && p.tilt_rad < STAND_TILT_RAD;
        since = if ok { since.or(Some(p.t_s)) } else { None };
        if let Some(s) = since.filter(|s| p.t_s - s >= STAND_FOR_S) {
            return Some(s);
        }
    }
    None
}

fn stands_again(t: &Trace) -> Check {
    let name = "re-armed and standing again";
    let Some(&rearm) = t.rearms.last() else { return check(name, false, "never re-armed".into()) };
    match stood_again_at(t) {
        Some(s) => check(name, true, format!("re-armed {:.2} s after the fault, standing {:.2} s after the re-arm", rearm - t.inject_s, s - rearm)),
        None => {
            let end = t.truth.last().map_or(f64::NAN, |p| p.z_m);
            check(name, false, format!("re-armed {:.2} s after the fault; not standing by the end, {:.1} s later (base {end:.3} m)", rearm - t.inject_s, t.truth.last().map_or(0.0, |p| p.t_s) - rearm))
        }
    }
}

/// No torque spike from the re-arm: in the [`REARM_TORQUE_WINDOW_S`] after it, no joint is
/// asked for more than its limit (a controller that re-armed onto a stale full-gain command
/// would be). The largest request of the whole recovery is reported beside it: the balance may
/// saturate a joint while it catches a tilted robot, which the motors bound.
fn torque_within_limits(t: &Trace) -> Check {
    let worst = |from: f64, to: f64| t.requested_torque_ratio.iter().copied().filter(|r| r.0 >= from && r.0 <= to).fold((f64::NAN, 0.0f64), |w, r| if r.1 > w.1 { r } else { w });
    let Some(&rearm) = t.rearms.last() else { return check("no torque spike at the re-arm", false, "never re-armed".into()) };
    let (at, all) = (worst(rearm, rearm + REARM_TORQUE_WINDOW_S), worst(f64::NEG_INFINITY, f64::INFINITY));
    check(
        "no torque spike at the re-arm",
        at.1 <= 1.0,
        format!("largest requested torque {:.0} % of its joint's limit in the {REARM_TORQUE_WINDOW_S} s after the re-arm; {:.0} % over the recovery ({:.2} s after the fault)", at.1 * 100.0, all.1 * 100.0, all.0 - t.inject_s),
    )
}

fn recording_kept(left: &Leftovers) -> Check {
    match &left.killed_recording {
        Some(Ok(lead)) => check("the killed recording is readable", *lead >= -RECORDING_BEFORE_KILL_S, format!("its newest sample {:.2} s before the kill", -lead)),
        Some(Err(why)) => check("the killed recording is readable", false, why.clone()),
        None => check("the killed recording is readable", false, "no recording of the killed recorder".into()),
    }
}

fn motors_timed_out(left: &Leftovers) -> Check {
    let n = counter(&left.sim_bus, "command_timeouts");
    check("the motors' own timeout", n > 0, format!("{n} motor command timeouts in the simulator"))
}

fn counter(counters: &[(String, u64)], name: &str) -> u64 {
    counters.iter().find(|(k, _)| k == name).map_or(0, |c| c.1)
}

/// Every corrupted frame refused by its receiver: the motors for commands (a malformed frame
/// or an unknown id), the driver for replies, which also drops undecoded the replies that come
/// after their cycle (`late_frames`, corrupted or not): the counts bound what was not refused.
fn bus_faults_refused(left: &Leftovers) -> Check {
    let sim = |k| counter(&left.sim_bus, k);
    let (corrupted, refused) = (sim("corrupted_commands"), sim("malformed") + sim("unknown_id"));
    let (corrupted_replies, refused_replies, late) = (sim("corrupted_replies"), counter(&left.driver, "replies_malformed"), counter(&left.driver, "late_frames"));
    check(
        "corrupt frames refused",
        corrupted + sim("dropped_commands") > 0 && refused >= corrupted && refused_replies + late >= corrupted_replies,
        format!(
            "commands: {} dropped, {corrupted} corrupted, {refused} refused by the motors; replies: {} dropped, {corrupted_replies} corrupted, {refused_replies} refused by the driver, {late} dropped undecoded as late",
            sim("dropped_commands"),
            sim("dropped_replies")
        ),
    )
}

fn refusals_counted(left: &Leftovers) -> Check {
    let missing: Vec<&String> = left.injected.iter().filter(|ch| !left.refusals.iter().any(|(r, _)| r == *ch)).collect();
    let total: u64 = left.refusals.iter().map(|r| r.1).sum();
    let detail = if missing.is_empty() { format!("{} channels, {total} refusals logged", left.injected.len()) } else { format!("no refusal logged on {missing:?}") };
    check("every broken sample refused and counted", missing.is_empty() && !left.injected.is_empty(), detail)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(ts: &[f64], z: f64, tilt: f64) -> Vec<TruthPoint> {
        ts.iter().map(|&t_s| TruthPoint { t_s, stamp_ns: (t_s * 1e9) as u64, z_m: z, tilt_rad: tilt, fallen: false }).collect()
    }

    fn base() -> Trace {
        let ts: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        Trace {
            standing_z_m: 0.59,
            walk_start_s: 1.0,
            inject_s: 3.0,
            inject_mono_ns: 3_000_000_000,
            truth: walk(&ts, 0.59, 0.05),
            states: ts.iter().map(|&t_s| StatePoint { t_s, stamp_ns: (t_s * 1e9) as u64, damping: false }).collect(),
            target: ts.iter().map(|&t_s| TargetPoint { t_s, pid: if t_s < 3.0 { 10 } else if t_s < 4.0 { 0 } else { 11 }, running: !(3.0..4.0).contains(&t_s) }).collect(),
            plans: vec![2.0, 5.0],
            command_timeout_periods: 20,
            command_deadline_s: 0.02,
            ..Trace::default()
        }
    }

    #[test]
    fn a_killed_planner_that_restarts_and_plans_again_without_a_fall_passes() {
        let c = judge(Fault::KillPlanner, &base(), &Leftovers::default());
        assert!(c.iter().all(|c| c.passed), "{c:#?}");
    }

    #[test]
    fn a_fall_a_damping_or_no_new_plan_each_fails_its_check() {
        let mut t = base();
        t.truth[50].tilt_rad = 1.0;
        t.states[60].damping = true;
        t.plans = vec![2.0];
        let failed: Vec<String> = judge(Fault::KillPlanner, &t, &Leftovers::default()).into_iter().filter(|c| !c.passed).map(|c| c.name).collect();
        assert_eq!(failed, ["no fall", "the driver never damped", "resumed"]);
    }

    #[test]
    fn a_process_that_never_comes_back_is_not_restarted() {
        let mut t = base();
        for p in &mut t.target {
            if p.t_s >= 3.0 {
                (p.pid, p.running) = (0, false);
            }
        }
        let c = judge(Fault::KillPerception, &t, &Leftovers::default());
        assert!(!c.iter().find(|c| c.name == "restarted").unwrap().passed);
    }

    #[test]
    fn recovery_needs_a_re_arm_then_stand_mode_at_height_for_half_a_second() {
        let mut t = base();
        let stand = shared_types::OperatorModeKind::Stand.code();
        for s in &mut t.states {
            s.damping = (3.05..5.0).contains(&s.t_s);
        }
        let stands = |t: &Trace| judge(Fault::KillController, t, &Leftovers::default()).into_iter().find(|c| c.name == "re-armed and standing again").unwrap().passed;
        assert!(!stands(&t), "no re-arm");
        t.rearms = vec![5.0];
        t.modes = vec![(0.0, stand)];
        assert!(stands(&t));
        for p in &mut t.truth {
            if p.t_s >= 5.0 && p.t_s < 9.5 {
                p.z_m = 0.3;
            }
        }
        assert!(!stands(&t), "only 0.4 s at height before the end");
    }

    #[test]
    fn the_driver_must_damp_within_its_timeout_and_two_periods() {
        let mut t = base();
        t.states = (0..200).map(|i| StatePoint { t_s: 0.0, stamp_ns: 2_900_000_000 + i * 1_000_000, damping: i >= 125 }).collect();
        let damps = |t: &Trace| judge(Fault::KillController, t, &Leftovers::default()).into_iter().find(|c| c.name == "the driver damps").unwrap().passed;
        // The fault at 3.0 s: the 26th state after it damps, within 20 + 2 periods? No.
        assert!(!damps(&t));
        t.states = (0..200).map(|i| StatePoint { t_s: 0.0, stamp_ns: 2_900_000_000 + i * 1_000_000, damping: i >= 121 }).collect();
        assert!(damps(&t));
    }

    #[test]
    fn nan_inputs_pass_only_when_every_injected_channel_has_a_refusal() {
        let t = base();
        let mut left = Leftovers { injected: vec!["a".into(), "b".into()], refusals: vec![("a".into(), 4)], ..Leftovers::default() };
        let counted = |l: &Leftovers| judge(Fault::NanInputs, &t, l).into_iter().find(|c| c.name.starts_with("every broken")).unwrap().passed;
        assert!(!counted(&left));
        left.refusals.push(("b".into(), 1));
        assert!(counted(&left));
    }

    #[test]
    fn a_fall_before_the_fault_voids_the_run_but_fails_the_baseline() {
        let mut t = base();
        t.truth[20].tilt_rad = 1.0;
        let c = judge(Fault::KillPlanner, &t, &Leftovers::default());
        assert_eq!(c.len(), 1);
        assert_eq!((c[0].name.as_str(), c[0].passed), (BEFORE_FAULT, false));
        let c = judge(Fault::Baseline, &t, &Leftovers::default());
        assert!(!c.iter().find(|c| c.name == "no fall").unwrap().passed);
    }

    #[test]
    fn a_failure_after_the_simulator_stalled_as_long_as_the_deadline_voids_the_run_and_a_pass_stays() {
        let mut t = base();
        for p in &mut t.truth[60..] {
            p.stamp_ns += 25_000_000;
        }
        assert!(judge(Fault::KillPlanner, &t, &Leftovers::default()).iter().all(|c| c.passed), "a stall alone fails nothing");
        t.truth[70].tilt_rad = 1.0;
        let c = judge(Fault::KillPlanner, &t, &Leftovers::default());
        assert_eq!((c.len(), c[0].name.as_str(), c[0].passed), (1, SIMULATOR_STALLED, false), "{c:#?}");
        assert!(c[0].detail.contains("stalled 25 ms at 6.00 s") && c[0].detail.contains("no fall"), "{}", c[0].detail);
        // A stall shorter than the deadline leaves the failure standing.
        for p in &mut t.truth[60..] {
            p.stamp_ns -= 10_000_000;
        }
        assert!(judge(Fault::KillPlanner, &t, &Leftovers::default()).iter().any(|c| c.name == "no fall" && !c.passed));
    }
}
