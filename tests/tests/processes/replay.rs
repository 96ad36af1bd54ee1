//! `cairn replay` on a real recording: the simulator (lockstep), the motor-driver, the
//! controller (standing the robot up by itself) and the recorder run for 1.5 s of simulated
//! time, then the controller is killed (-9) and a new one runs for 0.3 s; the recording
//! replayed through the same build and config reproduces every command of both instances bit
//! for bit (exit 0), and with the stand-up's stiffness changed it differs first in
//! `kp_nm_per_rad` during the stand-up (exit 1).
//!
//! The recorder must hold the controller's first tick and its inputs: the test creates the
//! command and status channels itself and starts the controller only once the recorder
//! subscribes to them and to the joint states and IMU samples. At the end the driver stops
//! first, so that no tick is in flight when the recorder finishes the file.
//!
//! Needs the binaries built: `cargo build -p cairn -p cairn-controller -p cairn-sim
//! -p cairn-motor-driver -p cairn-recorder --bins` (or `cargo test --workspace`).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use cairn_runtime::{Runtime, Subscriber, Wake};
use cairn_tests::{binary_path, poll, signal, Scope};
use shared_types::channels::{CAN_TX, CONTROLLER_STATUS, IMU, JOINT_COMMAND, JOINT_STATE};
use shared_types::{CanFrameBatch, ControllerStatus, Imu, JointCommand, JointState, OperatorModeKind};

/// The driver's wall-clock rate, Hz: two wall ms per simulated ms.
const DRIVER_RATE_HZ: f64 = 500.0;
/// Controller ticks (simulated ms) recorded: a 1 s stand-up and 0.5 s of standing balance.
const TICKS: u64 = 1500;
/// Ticks of the restarted controller recorded.
const RESTART_TICKS: u64 = 300;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn log_tail(dir: &Path, names: &[&str]) -> String {
    cairn_tests::log_tails(dir, names, 20)
}

fn spawn_controller(scope: &mut Scope, config: &Path, log: &str) -> u32 {
    let mut c = scope.command("cairn-controller");
    c.arg("--config").arg(config).stderr(File::create(scope.dir.join(log)).unwrap());
    scope.spawn(c)
}

/// Reads statuses until a controller other than `not_writer` has ticked `ticks` times; returns
/// its last status.
fn wait_ticks(sub: &Subscriber<ControllerStatus>, not_writer: Option<u64>, ticks: u64, dir: &Path, logs: &[&str]) -> ControllerStatus {
    let mut last: Option<ControllerStatus> = None;
    poll(Duration::from_secs(60), || {
        while let Some(s) = sub.receive() {
            if Some(s.header.writer_id) != not_writer {
                last = Some(*s);
            }
        }
        last.is_some_and(|s| s.header.seq >= ticks).then_some(())
    })
    .unwrap_or_else(|| panic!("{ticks} controller ticks; last status {:?}\n{}", last.map(|s| (s.header.seq, s.mode)), log_tail(dir, logs)));
    last.unwrap()
}

/// `cairn replay` of `mcap` with `config`: exit code and the JSON report.
fn cairn_replay(mcap: &Path, config: &Path) -> (Option<i32>, serde_json::Value, String) {
    let out = Command::new(binary_path("cairn")).arg("replay").arg(mcap).arg("--config").arg(config).arg("--json").output().expect("cairn runs");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let report = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("cairn replay printed no JSON report ({e}); stderr: {stderr}"));
    (out.status.code(), report, stderr)
}

/// Runs the four processes until the controller has ticked `TICKS` times; returns the
/// recording and the controller configs (as run, and with the stand-up's kp changed).
fn record(scope: &mut Scope) -> (PathBuf, PathBuf, PathBuf) {
    let dir = scope.dir.clone();
    let robot = format!("{:?}", workspace().join("robots/llama/llama.toml").canonicalize().expect("robots/llama/llama.toml").display().to_string());
    let sim_config = scope.write("sim.toml", &format!("robot_config = {robot}\n[clock]\nmode = \"lockstep\"\nlockstep_timeout_ms = 60000\n[lidar]\nenabled = false\n"));
    let driver_config = scope.write(
        "driver.toml",
        &format!("robot_config = {robot}\ncontrol_rate_hz = {DRIVER_RATE_HZ:.1}\ncommand_timeout_periods = 10\nreply_timeout_us = 1500\nmotor_lost_after_periods = 50\nstartup_timeout_ms = 5000\narm_on_first_command = true\n"),
    );
    // Simulated time (module docs of controller_restart); a 1 s stand-up to reach balance soon.
    let base = format!("robot_config = {robot}\nstart_mode = \"stand-up\"\nclock = \"ticks\"\n[modes]\ntransition_duration_s = 1.0\n");
    let controller_config = scope.write("controller.toml", &base);
    let changed_config = scope.write("controller-kp.toml", &format!("{base}[posture]\ntransition_kp_nm_per_rad = 250.0\n"));
    let mcap = dir.join("run.mcap");

    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    // Created here so that the recorder subscribes before the controller's first tick.
    let status_sub = rt.subscriber_with(&CONTROLLER_STATUS, CONTROLLER_STATUS.spec.buffer, Wake::Poll).unwrap();
    let _command_sub = rt.subscriber_with(&JOINT_COMMAND, JOINT_COMMAND.spec.buffer, Wake::Poll).unwrap();
    let mut sim = scope.command("cairn-sim");
    sim.arg("--config").arg(&sim_config).stderr(File::create(dir.join("sim.log")).unwrap());
    scope.spawn(sim);
    poll(Duration::from_secs(30), || (rt.port_counts::<CanFrameBatch>(&CAN_TX.spec).ok()?.1 >= 1).then_some(()))
        .unwrap_or_else(|| panic!("the simulator subscribes to {}\n{}", CAN_TX.spec.name, log_tail(&dir, &["sim.log"])));
    let mut recorder = scope.command("cairn-recorder");
    recorder.arg("--output").arg(&mcap).stderr(File::create(dir.join("recorder.log")).unwrap());
    let recorder = scope.spawn(recorder);
    let mut driver = scope.command("cairn-motor-driver");
    driver.arg("--config").arg(&driver_config).stderr(File::create(dir.join("driver.log")).unwrap());
    let driver = scope.spawn(driver);
    let subscribed = || -> Option<()> {
        let ok = rt.port_counts::<ControllerStatus>(&CONTROLLER_STATUS.spec).ok()?.1 >= 2
            && rt.port_counts::<JointCommand>(&JOINT_COMMAND.spec).ok()?.1 >= 2
            && rt.port_counts::<JointState>(&JOINT_STATE.spec).ok()?.1 >= 1
            && rt.port_counts::<Imu>(&IMU.spec).ok()?.1 >= 1;
        ok.then_some(())
    };
    poll(Duration::from_secs(20), subscribed).unwrap_or_else(|| panic!("the recorder subscribes\n{}", log_tail(&dir, &["recorder.log", "driver.log"])));
    let logs = ["sim.log", "driver.log", "controller-1.log", "controller-2.log", "recorder.log"];
    let first = spawn_controller(scope, &controller_config, "controller-1.log");
    let status = wait_ticks(&status_sub, None, TICKS, &dir, &logs);
    println!("first controller: {} ticks, mode {} (stand is {})", status.header.seq, status.mode, OperatorModeKind::Stand.code());
    // A restart: kill -9, as a crash, and a new instance that starts from the posture it finds.
    signal(first, libc::SIGKILL);
    scope.wait_exit(first, Duration::from_secs(5)).expect("the controller dies on SIGKILL");
    rt.clean_dead_nodes();
    spawn_controller(scope, &controller_config, "controller-2.log");
    let second = wait_ticks(&status_sub, Some(status.header.writer_id), RESTART_TICKS, &dir, &logs);
    println!("second controller: {} ticks, mode {}", second.header.seq, second.mode);
    // No joint state, no tick: nothing is in flight when the recorder finishes.
    signal(driver, libc::SIGTERM);
    scope.wait_exit(driver, Duration::from_secs(10)).expect("the driver stops on SIGTERM");
    std::thread::sleep(Duration::from_millis(300));
    signal(recorder, libc::SIGTERM);
    let st = scope.wait_exit(recorder, Duration::from_secs(10)).expect("the recorder stops on SIGTERM");
    assert!(st.success(), "the recorder failed\n{}", log_tail(&dir, &logs));
    (mcap, controller_config, changed_config)
}

#[test]
fn a_recorded_stand_up_replays_identical_and_a_changed_gain_is_found_with_exit_1() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let started = Instant::now();
    let mut scope = Scope::new("replay");
    let (mcap, config, changed) = record(&mut scope);
    let recorded_s = started.elapsed().as_secs_f64();

    let t = Instant::now();
    let (code, same, stderr) = cairn_replay(&mcap, &config);
    let replay_s = t.elapsed().as_secs_f64();
    println!("same config: {}", serde_json::to_string(&same).unwrap());
    assert_eq!(code, Some(0), "{stderr}");
    let replayed = same["ticks_replayed"].as_u64().unwrap();
    assert!(replayed >= TICKS + RESTART_TICKS, "{replayed} ticks replayed");
    assert_eq!(same["ticks_identical"].as_u64(), Some(replayed));
    let segments = same["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2, "the killed controller and its successor");
    assert!(segments[0]["ticks_replayed"].as_u64() >= Some(TICKS) && segments[1]["ticks_replayed"].as_u64() >= Some(RESTART_TICKS));
    // kill -9 may leave the first instance's last status without its command.
    assert!(same["ticks_cut_at_end"].as_u64() <= Some(1));
    assert!(same["first_difference"].is_null());

    let (code, diff, stderr) = cairn_replay(&mcap, &changed);
    println!("kp changed: first difference {}", diff["first_difference"]);
    assert_eq!(code, Some(1), "a changed gain is a failed check; stderr: {stderr}");
    assert!(stderr.contains("replay differs"), "{stderr}");
    let first = &diff["first_difference"];
    assert_eq!(first["field"], "kp_nm_per_rad");
    assert_eq!(first["segment"], 0);
    let tick = first["tick"].as_u64().unwrap();
    assert!(tick < 1000, "the stand-up (1 s) differs, at tick {tick}");
    assert!(first["abs_difference"].as_f64().unwrap() > 0.0);
    let kp = diff["max_abs_difference"].as_array().unwrap().iter().find(|m| m["field"] == "kp_nm_per_rad").unwrap();
    let largest = kp["largest"]["abs_difference"].as_f64().unwrap();
    assert!(largest > 0.0 && largest <= 50.0 + 1e-9, "kp differs by at most the 50 N m/rad changed: {largest}");
    assert!(diff["ticks_identical"].as_u64().unwrap() < replayed);
    let text = Command::new(binary_path("cairn")).arg("replay").arg(&mcap).arg("--config").arg(&changed).output().expect("cairn runs");
    let text_out = String::from_utf8_lossy(&text.stdout);
    println!("{text_out}");
    assert_eq!(text.status.code(), Some(1));
    assert!(text_out.contains(&format!("first difference: segment 0 tick {tick} joint")) && text_out.contains("kp_nm_per_rad"), "{text_out}");
    println!("recording {recorded_s:.1} s wall, one replay of {replayed} ticks {replay_s:.2} s, total {:.1} s", started.elapsed().as_secs_f64());
}
