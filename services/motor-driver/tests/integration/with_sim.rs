//! Acceptance 2 and 3 of issue 5 against the real simulator: the `cairn-sim` binary in lockstep
//! (it advances one 1 ms control period per `CAN_TX` batch) and the `cairn-motor-driver`
//! binary, with this test as the command publisher.
//!
//! Lockstep makes simulated time independent of the wall clock, so the driver runs here at a
//! wall-clock 100 Hz: each batch is still one simulated control period, and the test, which
//! publishes the command for the next period as soon as it sees the joint state of this one,
//! has 10 ms instead of 1 ms to do it on a machine shared with other builds. Latencies are
//! counted in batches on the bus, that is in control periods of simulated time.
//!
//! Needs the `cairn-sim` binary built (`cargo test --workspace` builds it; alone:
//! `cargo build -p cairn-sim --bin cairn-sim`).

use std::fs::File;
use std::time::Duration;

use cairn_bus_protocol::mit::MitSpecial;
use cairn_runtime::{Runtime, Wake};
use cairn_tests::{poll, Scope};
use shared_types::channels::{CAN_TX, JOINT_STATE};
use shared_types::joint_status::REPLY_MISSING;
use shared_types::{CanFrameBatch, JointCommand, JointState};
use crate::common::*;

/// LLAMA's nominal stance (robot TOML), bus order: hip roll 0, hip pitch 0.6, knee -1.2.
fn nominal(i: usize) -> f64 {
    [0.0, 0.6, -1.2][i % 3]
}

/// From step `CROUCH` on, every leg crouches: hip pitch +0.1 rad, knee -0.2 rad, which lowers
/// the body by 4 cm with the feet staying put (within 7 mm). The joints must follow.
const CROUCH: usize = 50;
const CROUCH_HIP_PITCH_RAD: f64 = 0.1;
const CROUCH_KNEE_RAD: f64 = -0.2;

fn crouch(i: usize) -> f64 {
    nominal(i) + [0.0, CROUCH_HIP_PITCH_RAD, CROUCH_KNEE_RAD][i % 3]
}

fn command_at(k: usize) -> JointCommand {
    let mut c = if k >= CROUCH { ramp_command(k, 400.0, crouch) } else { ramp_command(k, 400.0, nominal) };
    for i in 0..12 {
        c.kd_nms_per_rad[i] = 5.0;
    }
    c
}

#[test]
fn on_the_lockstep_simulator_joints_follow_commands_and_stop_estop_and_rearm_work_within_two_periods() {
    let mut scope = Scope::new("driver-with-sim");
    let robot = package_dir().join("../../robots/llama/llama.toml");
    let sim_config = scope.write(
        "sim.toml",
        &format!("robot_config = {:?}\n[clock]\nmode = \"lockstep\"\nlockstep_timeout_ms = 60000\n[lidar]\nenabled = false\n", robot.display().to_string()),
    );
    let driver_config = scope.write(
        "driver.toml",
        &format!("robot_config = {:?}\ncontrol_rate_hz = 100.0\nreply_timeout_us = 200000\nstartup_timeout_ms = 5000\n", robot.display().to_string()),
    );

    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let bus = rt.subscriber_with(&CAN_TX, CAN_TX.spec.buffer, Wake::Poll).unwrap();
    let states = rt.subscriber_with(&JOINT_STATE, JOINT_STATE.spec.buffer, Wake::OnPublish).unwrap();
    let mut ports = CommandPorts::open(&rt);
    // One period of slack: this test, unlike the driver, is not paced by the bus.
    let script = Script::at(600, 1);

    let mut sim = scope.command("cairn-sim");
    sim.arg("--config").arg(&sim_config).stderr(File::create(scope.dir.join("sim.log")).unwrap());
    let sim_pid = scope.spawn(sim);
    // The driver's first batch must not go out before the simulator listens.
    poll(Duration::from_secs(30), || (rt.port_counts::<CanFrameBatch>(&CAN_TX.spec).ok()?.1 >= 2).then_some(()))
        .expect("the simulator subscribes to CAN_TX");
    let log = scope.dir.join("driver.log");
    let mut driver = scope.command(env!("CARGO_BIN_EXE_cairn-motor-driver"));
    driver.arg("--config").arg(&driver_config).stderr(File::create(&log).unwrap());
    let driver_pid = scope.spawn(driver);

    let actuators = llama_setup().params.actuators;
    let mut batches: Vec<Batch> = Vec::new();
    let mut state_log: Vec<JointState> = Vec::new();
    let drain = |batches: &mut Vec<Batch>| {
        while let Some(b) = bus.receive() {
            batches.push(decode_batch(&actuators, &b.frames[..b.len as usize]));
        }
    };
    // State k (k >= 1) is the driver's cycle k, published just before it sends batch k; batch 0
    // is start-up's "enter motor mode". The command published on seeing state k is read at
    // cycle k + 1.
    while state_log.len() < script.end() {
        let Some(s) = poll(Duration::from_secs(30), || {
            states.receive().map(|s| *s).or_else(|| {
                states.wait(Duration::from_millis(5));
                None
            })
        }) else {
            panic!("no joint state after {}: {}", state_log.len(), std::fs::read_to_string(&log).unwrap_or_default());
        };
        state_log.push(s);
        drain(&mut batches);
        let k = state_log.len();
        script.publish(k, command_at(k), &mut ports);
    }
    cairn_tests::signal(driver_pid, libc::SIGTERM);
    let status = scope.wait_exit(driver_pid, Duration::from_secs(20)).expect("the driver exits on SIGTERM");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "{status:?}\n{text}");
    drain(&mut batches);
    cairn_tests::signal(sim_pid, libc::SIGTERM);

    // state_log[k - 1] is state k; batches[k] is batch k.
    let state = |k: usize| &state_log[k - 1];
    let step_of = |k: usize| match &batches[k] {
        Batch::Commands(c) if c.len() == 12 => ramp_step(&c[2], crouch(2)),
        _ => None,
    };
    assert!(matches!(batches[0], Batch::Special(MitSpecial::EnterMotorMode)));
    assert!(matches!(batches.last(), Some(Batch::Special(MitSpecial::ExitMotorMode))), "SIGTERM takes the motors out of motor mode");
    // Every simulated motor answered every cycle.
    assert!(state_log.iter().all(|s| s.status[..12].iter().all(|st| st & REPLY_MISSING == 0)));

    // Joints follow commands: 50 ms after the crouch command every leg has crouched (later the
    // PD-held body sways on its legs, which says nothing about the driver).
    let before = state(CROUCH - 1);
    let after = state(CROUCH + 50);
    let target = command_at(CROUCH + 50);
    for i in 0..12 {
        let commanded = [0.0, CROUCH_HIP_PITCH_RAD, CROUCH_KNEE_RAD][i % 3];
        let moved = after.q_rad[i] - before.q_rad[i];
        println!("joint {i}: {:+.4} -> {:+.4} rad, command {:+.4}", before.q_rad[i], after.q_rad[i], target.q_des_rad[i]);
        if commanded == 0.0 {
            assert!((after.q_rad[i] - target.q_des_rad[i]).abs() < 0.05, "hip roll {i} held at {}", after.q_rad[i]);
        } else {
            assert!(moved / commanded > 0.5, "joint {i} moved {moved} of {commanded}");
        }
    }

    let (stop, estop) = script.check(&batches, step_of, |k| state_log.get(k.wrapping_sub(1)).copied(), &llama_setup().params.limits);
    println!("real sim: command stop -> damping in {stop} control periods, e-stop -> damping in {estop}");
    assert!(text.contains("commands_refused: 2,"), "{text}");
}
