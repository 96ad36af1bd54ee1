//! Issue 6, acceptance 4 (restart), with the real processes: kill -9 the `cairn-controller`
//! while the robot stands; the `cairn-motor-driver` damps on its command timeout; a new
//! controller instance (`start_mode = "stand-up"`), re-armed as the operator would, brings the
//! robot back to stand without a fall. Ground truth from the `cairn-sim` binary is the judge.
//!
//! The simulator runs in lockstep (one 1 ms control period per `bus/can_tx` batch), so
//! simulated time is independent of the wall clock, and the driver runs at a wall-clock 250 Hz:
//! each simulated millisecond has 4 ms of wall time for the driver, the simulator and the
//! controller on a machine shared with builds. Periods are counted in joint-state samples, that
//! is in control periods of simulated time.
//!
//! The joint-state stamps are wall time (the driver's `CLOCK_MONOTONIC`), four times slower
//! than the simulation here, so the controller runs with `clock = "ticks"`: its time advances one
//! period per joint state, in step with the simulated robot (a 2 s stand-up is 2 s of physics).
//!
//! Needs the binaries built: `cargo build -p cairn-controller -p cairn-sim -p cairn-motor-driver
//! --bins` (or `cargo test --workspace`). The figures are printed (`-- --nocapture`).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cairn_runtime::{Runtime, Subscriber, Wake};
use cairn_tests::{poll, signal, Scope};
use shared_types::channels::{CAN_TX, CONTROLLER_STATUS, GROUND_TRUTH, JOINT_STATE, SUPERVISOR_REQUEST};
use shared_types::joint_status::DAMPING;
use shared_types::{CanFrameBatch, ControllerStatus, GroundTruth, JointState, OperatorModeKind, SupervisorAction};

/// The driver's wall-clock rate, Hz.
const DRIVER_RATE_HZ: f64 = 250.0;
/// Cycles without a fresh command before the driver latches damping.
const COMMAND_TIMEOUT_PERIODS: usize = 5;
/// Cycles without a motor's reply before the driver damps everything. A simulator process
/// descheduled for three cycles (12 ms here) on a machine busy with builds would otherwise
/// damp the robot in the middle of the test: 25 tolerates a 100 ms stall, which a real bus
/// never needs, and the motor-loss rule has tests of its own.
const MOTOR_LOST_AFTER_PERIODS: usize = 25;
/// LLAMA's nominal base height (robot TOML, `nominal_stance.base_height_m`), m.
const NOMINAL_HEIGHT_M: f64 = 0.5942;
/// "Standing": the base within this of the nominal height, m.
const HEIGHT_TOLERANCE_M: f64 = 0.03;
/// ... for this many consecutive ground-truth samples (simulated periods), with status Stand.
const SETTLED_PERIODS: usize = 200;
/// The operator's re-arm after the new controller's first command, simulated s: later than its
/// 2 s stand-up.
const REARM_AFTER_S: f64 = 3.0;
/// How long the driver damps before the new controller starts, simulated s.
const DAMP_S: f64 = 0.5;
/// Down: the base below this, m (as the closed-loop tests judge a fall on flat ground).
const DOWN_HEIGHT_M: f64 = 0.3;
/// Down: the base tilted more than this, rad.
const DOWN_TILT_RAD: f64 = 0.6;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A thigh or the body touches the flat floor (z = 0) when its lowest point is below this, m
/// (rapier's contacts start a little above the surface: the simulator's flag fires at about
/// 15 mm).
const TOUCH_M: f64 = 0.005;
/// ... and is clear of it above this, m.
const CLEAR_M: f64 = 0.02;

/// What the test keeps of one ground-truth sample.
#[derive(Debug, Clone, Copy)]
struct Truth {
    t_s: f64,
    z_m: f64,
    tilt_rad: f64,
    /// The simulator's flag: a part other than a foot (shin, thigh, body) touches the ground.
    body_contact: bool,
    /// Lowest point of the thigh capsules and the body box above the floor, m (from the
    /// ground-truth pose and joint angles). The simulator's own fall flag fires on a thigh or
    /// body contact too, but it latches; this does not.
    thigh_or_body_z_m: f64,
}

/// When contacts of parts other than the feet end for good in `samples` (which may start with
/// the robot resting on them): the index after which none may come back, and the first one
/// that did. Two kinds: the simulator's `body_contact` (shins, thighs, body), and thighs or
/// body by geometry with hysteresis ([`TOUCH_M`], [`CLEAR_M`]).
fn contacts_after_clearing(samples: &[Truth]) -> [(Option<usize>, Option<Truth>); 2] {
    let any_clear = samples.iter().position(|t| !t.body_contact);
    let any_again = any_clear.and_then(|c| samples[c..].iter().find(|t| t.body_contact).copied());
    let thigh_clear = samples.iter().position(|t| t.thigh_or_body_z_m > CLEAR_M);
    let thigh_again = thigh_clear.and_then(|c| samples[c..].iter().find(|t| t.thigh_or_body_z_m < TOUCH_M).copied());
    [(any_clear, any_again), (thigh_clear, thigh_again)]
}

/// LLAMA's collision geometry as the simulator builds it (`cairn_sim::world`): a box for the
/// body, a capsule from each hip-pitch joint to its knee for the thighs; placed by forward
/// kinematics from ground truth.
struct Geometry {
    model: cairn_robots::Model,
    data: cairn_robots::Data,
    q: Vec<f64>,
    /// Index into q of each bus joint.
    bus_to_q: Vec<usize>,
    /// (thigh body, shin body) of each leg; the shin's origin is the knee.
    legs: Vec<(usize, usize)>,
    thigh_radius_m: f64,
    body_half_m: [f64; 3],
}

impl Geometry {
    fn new(robot_config: &Path) -> Self {
        let robot = cairn_robots::config::load_robot(robot_config, None).expect("LLAMA loads");
        let model = robot.model;
        let bus_to_q = robot
            .config
            .bus_joint_order
            .iter()
            .map(|j| model.bodies[model.body_of_joint(j).expect("bus joint in the model")].idx_q)
            .collect();
        let legs = robot
            .foot_frames
            .iter()
            .map(|&f| {
                let shin = model.frames[f].body;
                (model.bodies[shin].parent.expect("the shin hangs from the thigh"), shin)
            })
            .collect();
        let shapes = cairn_sim::SimConfig::default().shapes;
        let [bx, by, bz] = shapes.body_size_m;
        let data = cairn_robots::Data::new(&model);
        let q = model.neutral();
        Self { model, data, q, bus_to_q, legs, thigh_radius_m: shapes.thigh_radius_m, body_half_m: [bx / 2.0, by / 2.0, bz / 2.0] }
    }

    fn truth(&mut self, g: &GroundTruth) -> Truth {
        let pose = &g.world_pose_base;
        let [x, y, z, w] = pose.orientation_xyzw;
        // The base z axis's world z component, 1 - 2 (x^2 + y^2) for a unit quaternion.
        let up_z = (1.0 - 2.0 * (x * x + y * y)).clamp(-1.0, 1.0);
        self.q[..3].copy_from_slice(&pose.position_m);
        self.q[3..7].copy_from_slice(&[x, y, z, w]);
        for (b, &i) in self.bus_to_q.iter().enumerate() {
            self.q[i] = g.q_rad[b];
        }
        cairn_robots::forward_kinematics::forward_kinematics(&self.model, &mut self.data, &self.q).expect("ground-truth q");
        let mut lowest = f64::INFINITY;
        for &(thigh, knee) in &self.legs {
            let hip_z = self.data.world_X_body[thigh].translation.z;
            let knee_z = self.data.world_X_body[knee].translation.z;
            lowest = lowest.min(hip_z.min(knee_z) - self.thigh_radius_m);
        }
        let base = &self.data.world_X_body[0];
        let [hx, hy, hz] = self.body_half_m;
        // Lowest corner of the box: the half sizes along the base axes, projected on world z.
        let r = &base.rotation;
        let box_low = base.translation.z - (hx * r[(2, 0)].abs() + hy * r[(2, 1)].abs() + hz * r[(2, 2)].abs());
        lowest = lowest.min(box_low);
        Truth { t_s: g.sim_time_ns as f64 * 1e-9, z_m: pose.position_m[2], tilt_rad: up_z.acos(), body_contact: g.body_contact != 0, thigh_or_body_z_m: lowest }
    }
}

/// Everything the processes publish that the test judges by, logged in arrival order.
struct Watch {
    geometry: Geometry,
    truth_sub: Subscriber<GroundTruth>,
    status_sub: Subscriber<ControllerStatus>,
    state_sub: Subscriber<JointState>,
    truths: Vec<Truth>,
    /// Per joint-state sample (one per control period): whether every joint was damping.
    damping: Vec<bool>,
    status: Option<ControllerStatus>,
    /// Status samples seen, by writer (controller instance).
    status_writers: Vec<(u64, usize)>,
    /// Consecutive ground-truth samples (with the newest status) that were "standing".
    settled: usize,
    /// When the simulator's (latching) fall flag first showed, simulated s.
    sim_fallen_at_s: Option<f64>,
    /// `CAIRN_TEST_TRACE=<file>`: every 10th ms of ground truth and status, for diagnosis.
    trace: Option<File>,
}

impl Watch {
    fn new(rt: &Runtime, robot_config: &Path) -> Self {
        Self {
            geometry: Geometry::new(robot_config),
            truth_sub: rt.subscriber_with(&GROUND_TRUTH, GROUND_TRUTH.spec.buffer, Wake::Poll).unwrap(),
            status_sub: rt.subscriber_with(&CONTROLLER_STATUS, CONTROLLER_STATUS.spec.buffer, Wake::Poll).unwrap(),
            state_sub: rt.subscriber_with(&JOINT_STATE, JOINT_STATE.spec.buffer, Wake::Poll).unwrap(),
            truths: Vec::new(),
            damping: Vec::new(),
            status: None,
            status_writers: Vec::new(),
            settled: 0,
            sim_fallen_at_s: None,
            trace: std::env::var_os("CAIRN_TEST_TRACE").map(|p| File::create(p).expect("trace file")),
        }
    }

    /// Reads everything that arrived.
    fn pump(&mut self) {
        while let Some(s) = self.status_sub.receive() {
            let w = s.header.writer_id;
            match self.status_writers.iter_mut().find(|(id, _)| *id == w) {
                Some((_, n)) => *n += 1,
                None => self.status_writers.push((w, 1)),
            }
            self.status = Some(*s);
        }
        while let Some(s) = self.state_sub.receive() {
            let n = s.len as usize;
            self.damping.push(n > 0 && s.status[..n].iter().all(|st| st & DAMPING != 0));
        }
        while let Some(g) = self.truth_sub.receive() {
            let t = self.geometry.truth(&g);
            if let Some(f) = self.trace.as_mut() {
                if g.sim_time_ns % 10_000_000 == 0 {
                    use std::io::Write;
                    let st = self.status.unwrap_or(bytemuck::Zeroable::zeroed());
                    let _ = writeln!(f, "{:.3} z {:.4} tilt {:.3} bc {} low {:.4} mode {} qp {} contact {:?} damping {} q {:.2?}", t.t_s, t.z_m, t.tilt_rad, g.body_contact, t.thigh_or_body_z_m, st.mode, st.qp_status, st.contact, self.damping.last().copied().unwrap_or(true), &g.q_rad[..12]);
                }
            }
            if g.fallen != 0 && self.sim_fallen_at_s.is_none() {
                self.sim_fallen_at_s = Some(t.t_s);
            }
            let standing = self.status.is_some_and(|s| s.mode == OperatorModeKind::Stand.code()) && (t.z_m - NOMINAL_HEIGHT_M).abs() < HEIGHT_TOLERANCE_M;
            self.settled = if standing { self.settled + 1 } else { 0 };
            self.truths.push(t);
        }
    }

    /// Pumps until `done` or `timeout` (wall); panics with `what` and the logs on timeout.
    fn until(&mut self, timeout: Duration, what: &str, logs: &Path, mut done: impl FnMut(&Self) -> bool) {
        let end = Instant::now() + timeout;
        loop {
            self.pump();
            if done(self) {
                return;
            }
            if Instant::now() >= end {
                panic!("timed out ({timeout:?}) waiting for {what}; last truth {:?}, status mode {:?}\n{}", self.truths.last(), self.status.map(|s| s.mode), dump_logs(logs));
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn now_s(&self) -> f64 {
        self.truths.last().map_or(0.0, |t| t.t_s)
    }

    fn statuses_from(&self, writer: u64) -> usize {
        self.status_writers.iter().find(|(w, _)| *w == writer).map_or(0, |(_, n)| *n)
    }
}

fn dump_logs(dir: &Path) -> String {
    cairn_tests::log_tails(dir, &["sim.log", "driver.log", "controller-1.log", "controller-2.log"], 30)
}

fn spawn_controller(scope: &mut Scope, config: &Path, log: &str) -> u32 {
    let mut c = scope.command("cairn-controller");
    c.arg("--config").arg(config).stderr(File::create(scope.dir.join(log)).unwrap());
    scope.spawn(c)
}

/// kill -9 the standing controller and re-arm later than the new controller's stand-up would
/// take (2 s). While every joint state says `DAMPING` the controller holds its stand-up at the
/// start (from the measured posture, at no gain), so the late re-arm still finds a stand-up
/// beginning where the robot lies, not a full-gain stand command (which, before the controller
/// held it, threw the robot: base tilted 1.4 rad within 0.6 s of a re-arm 3 s late). The prompt
/// re-arm is the fault suite's `kill-controller` (`faults.rs`), with the whole stack in real
/// time.
#[test]
fn a_re_arm_after_the_stand_up_duration_still_stands_the_robot_up_without_a_fall() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let started = Instant::now();
    let mut scope = Scope::new("controller-restart");
    let dir = scope.dir.clone();
    let robot_path = workspace().join("robots/llama/llama.toml").canonicalize().expect("robots/llama/llama.toml");
    let robot = format!("{:?}", robot_path.display().to_string());
    let sim_config = scope.write(
        "sim.toml",
        &format!("robot_config = {robot}\n[clock]\nmode = \"lockstep\"\nlockstep_timeout_ms = 60000\n[lidar]\nenabled = false\n"),
    );
    let driver_config = scope.write(
        "driver.toml",
        &format!(
            "robot_config = {robot}\ncontrol_rate_hz = {DRIVER_RATE_HZ:.1}\ncommand_timeout_periods = {COMMAND_TIMEOUT_PERIODS}\nreply_timeout_us = 3000\nmotor_lost_after_periods = {MOTOR_LOST_AFTER_PERIODS}\nstartup_timeout_ms = 5000\narm_on_first_command = true\n"
        ),
    );
    // The shipped defaults, on simulated time (see the module docs).
    let controller_config = scope.write("controller.toml", &format!("robot_config = {robot}\nstart_mode = \"stand-up\"\nclock = \"ticks\"\n"));

    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let mut watch = Watch::new(&rt, &robot_path);
    let mut requests = rt.publisher(&SUPERVISOR_REQUEST).unwrap();

    let mut sim = scope.command("cairn-sim");
    sim.arg("--config").arg(&sim_config).stderr(File::create(dir.join("sim.log")).unwrap());
    scope.spawn(sim);
    // The driver's first batch must not go out before the simulator listens.
    poll(Duration::from_secs(30), || (rt.port_counts::<CanFrameBatch>(&CAN_TX.spec).ok()?.1 >= 1).then_some(()))
        .unwrap_or_else(|| panic!("the simulator subscribes to {}\n{}", CAN_TX.spec.name, dump_logs(&dir)));
    let mut driver = scope.command("cairn-motor-driver");
    driver.arg("--config").arg(&driver_config).stderr(File::create(dir.join("driver.log")).unwrap());
    scope.spawn(driver);
    let first = spawn_controller(&mut scope, &controller_config, "controller-1.log");

    // 1. The first controller stands the robot up by itself.
    watch.until(Duration::from_secs(40), "the first controller to stand the robot up", &dir, |w| w.settled >= SETTLED_PERIODS);
    let first_writer = watch.status.unwrap().header.writer_id;
    let stood_s = watch.now_s();
    let standing_z = watch.truths.last().unwrap().z_m;
    println!("first stand: mode Stand and base {standing_z:.4} m after {stood_s:.3} s simulated ({:.1} s wall)", started.elapsed().as_secs_f64());
    let first_low = watch.truths.iter().map(|t| t.thigh_or_body_z_m).fold(f64::INFINITY, f64::min);
    println!(
        "  on the way: lowest base {:.4} m, lowest thigh or body point {first_low:.4} m, simulator's fall flag {}",
        watch.truths.iter().map(|t| t.z_m).fold(f64::INFINITY, f64::min),
        watch.sim_fallen_at_s.map_or("never set".to_string(), |t| format!("set at {t:.3} s (it latches)"))
    );

    let armed_at = watch.damping.iter().position(|&d| !d).expect("the first command armed the driver");
    assert!(watch.damping[armed_at..].iter().all(|&d| !d), "the driver damped before the kill\n{}", dump_logs(&dir));

    // 2. kill -9 while standing: the driver damps within the command timeout.
    watch.pump();
    let states_at_kill = watch.damping.len();
    let truths_at_kill = watch.truths.len();
    let killed_s = watch.now_s();
    signal(first, libc::SIGKILL);
    scope.wait_exit(first, Duration::from_secs(5)).expect("the controller dies on SIGKILL");
    watch.until(Duration::from_secs(10), "the driver to damp after the kill", &dir, |w| w.damping[states_at_kill..].iter().any(|&d| d));
    let periods_to_damping = watch.damping[states_at_kill..].iter().position(|&d| d).unwrap() + 1;
    println!("kill -9 -> every joint DAMPING in {periods_to_damping} control periods (command timeout {COMMAND_TIMEOUT_PERIODS})");
    assert!(periods_to_damping <= COMMAND_TIMEOUT_PERIODS + 2, "damping after {periods_to_damping} periods");

    // Let it damp (nothing commands the motors) for DAMP_S of simulated time.
    watch.until(Duration::from_secs(20), "the damping interval", &dir, |w| w.now_s() >= killed_s + DAMP_S);
    let damped: Vec<Truth> = watch.truths[truths_at_kill..].to_vec();
    let lowest = damped.iter().map(|t| t.z_m).fold(f64::INFINITY, f64::min);
    let touched = damped.iter().find(|t| t.body_contact).map(|t| t.t_s - killed_s);
    let knelt = damped.iter().find(|t| t.thigh_or_body_z_m < TOUCH_M).map(|t| t.t_s - killed_s);
    let still_damping = watch.damping[states_at_kill + periods_to_damping..].iter().all(|&d| d);
    println!(
        "damped {:.3} s simulated: base {standing_z:.4} -> lowest {lowest:.4} m (end {:.4} m), max tilt {:.3} rad; {}; {}",
        watch.now_s() - killed_s,
        damped.last().unwrap().z_m,
        damped.iter().map(|t| t.tilt_rad).fold(0.0, f64::max),
        match touched {
            Some(t) => format!("parts other than the feet on the ground {t:.3} s after the kill"),
            None => "only the feet on the ground".to_string(),
        },
        match knelt {
            Some(t) => format!("thighs (knees) or body on the ground {t:.3} s after the kill"),
            None => format!("thighs and body clear (lowest {:.3} m)", damped.iter().map(|t| t.thigh_or_body_z_m).fold(f64::INFINITY, f64::min)),
        }
    );
    assert!(still_damping, "the driver left damping without a re-arm");

    // 3. A new controller instance, as the supervisor would restart it (it also removes what the
    // killed process left in shared memory), and the operator's re-arm.
    let (dead, cleaned) = rt.clean_dead_nodes();
    println!("dead nodes after the kill: {dead} found, {cleaned} cleaned");
    let restart_s = watch.now_s();
    let _second = spawn_controller(&mut scope, &controller_config, "controller-2.log");
    watch.until(Duration::from_secs(20), "the new controller's first status", &dir, |w| w.status.is_some_and(|s| s.header.writer_id != first_writer));
    let second_writer = watch.status.unwrap().header.writer_id;
    let first_command_s = watch.now_s();
    watch.until(Duration::from_secs(60), "the operator's delay before the re-arm", &dir, |w| w.now_s() >= first_command_s + REARM_AFTER_S);
    assert!(watch.damping.last().copied().unwrap_or(false), "the driver re-armed by itself");
    // A re-arm needs a current valid command at the driver: repeat until it is honoured.
    let states_at_rearm = watch.damping.len();
    let mut rearms = 0;
    let mut last_request = Instant::now() - Duration::from_secs(1);
    watch.until(Duration::from_secs(10), "the driver to re-arm", &dir, |w| {
        let armed = w.damping[states_at_rearm..].iter().any(|&d| !d);
        if !armed && last_request.elapsed() > Duration::from_millis(50) {
            requests.publish(|r| r.action = SupervisorAction::Rearm.code()).unwrap();
            rearms += 1;
            last_request = Instant::now();
        }
        armed
    });
    let rearmed_s = watch.now_s();
    let truths_at_rearm = watch.truths.len();
    println!(
        "new controller: started at {restart_s:.3} s, first status {:.3} s later, re-armed {:.3} s after that ({rearms} request(s); operator delay {REARM_AFTER_S} s)",
        first_command_s - restart_s,
        rearmed_s - first_command_s
    );

    // 4. It stands the robot up again.
    watch.settled = 0;
    watch.until(Duration::from_secs(45), "the new controller to stand the robot up again", &dir, |w| w.settled >= SETTLED_PERIODS);
    let final_status = watch.status.unwrap();
    let rearmed_at = states_at_rearm + watch.damping[states_at_rearm..].iter().position(|&d| !d).unwrap();
    assert!(watch.damping[rearmed_at..].iter().all(|&d| !d), "the driver damped again after the re-arm\n{}", dump_logs(&dir));
    assert_eq!(final_status.header.writer_id, second_writer);
    assert_eq!(final_status.mode, OperatorModeKind::Stand.code());
    let recovery = &watch.truths[truths_at_rearm..];
    let end = *recovery.last().unwrap();
    // Stood: the first sample of the final settled run.
    let stood_again_s = recovery[recovery.len() - SETTLED_PERIODS].t_s;
    let low = recovery.iter().map(|t| t.z_m).fold(f64::INFINITY, f64::min);
    let tilt = recovery.iter().map(|t| t.tilt_rad).fold(0.0, f64::max);
    // A robot that collapsed while damped still rests on its shins or knees when the new
    // controller takes over; once clear of the ground, nothing but the feet may touch again.
    let [(any_clear, any_again), (thigh_clear, thigh_again)] = contacts_after_clearing(recovery);
    // Down: below 0.3 m, or (after a long damping, which may leave the robot lower than that
    // before the re-arm) more than 2 cm below where it lay at the re-arm; or tilted over.
    let floor_m = DOWN_HEIGHT_M.min(recovery[0].z_m - 0.02);
    let sunk = recovery.iter().find(|t| t.z_m < floor_m || t.tilt_rad > DOWN_TILT_RAD);
    let since_rearm = |i: Option<usize>| i.map_or("never".to_string(), |i| format!("{:.3} s", recovery[i].t_s - rearmed_s));
    println!(
        "stood again {:.3} s simulated after the re-arm ({:.3} s after the kill): base {:.4} m, status mode {}",
        stood_again_s - rearmed_s,
        stood_again_s - killed_s,
        end.z_m,
        final_status.mode
    );
    println!(
        "recovery: base {:.4} m at the re-arm, lowest {low:.4} m, max tilt {tilt:.3} rad; at the re-arm {} and {}; thighs and body clear after {}, every part but the feet after {}; touched again: {}",
        recovery[0].z_m,
        if recovery[0].body_contact { "parts other than the feet on the ground" } else { "only the feet on the ground" },
        if recovery[0].thigh_or_body_z_m < TOUCH_M { "thighs (knees) or body on it" } else { "thighs and body clear" },
        since_rearm(thigh_clear),
        since_rearm(any_clear),
        match (thigh_again, any_again) {
            (None, None) => "no".to_string(),
            (a, b) => format!("{:?}", a.or(b)),
        }
    );
    println!(
        "status samples: first controller {}, second {}; last tick compute {} us (wall clock, test profile)",
        watch.statuses_from(first_writer),
        watch.statuses_from(second_writer),
        final_status.tick_compute_ns / 1000
    );
    println!("wall time {:.1} s", started.elapsed().as_secs_f64());
    assert!((end.z_m - NOMINAL_HEIGHT_M).abs() < HEIGHT_TOLERANCE_M, "base {} m", end.z_m);
    assert!(sunk.is_none(), "the robot went down during the recovery: {sunk:?}");
    assert!(thigh_again.is_none(), "a thigh or the body touched the ground again during the recovery: {thigh_again:?}");
    assert!(any_again.is_none(), "a part other than the feet touched the ground again during the recovery: {any_again:?}");
}
