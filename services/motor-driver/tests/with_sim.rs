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

mod common;

use std::fs::File;
use std::time::Duration;

use cairn_motor_driver::mit::MitSpecial;
use cairn_runtime::{Runtime, Wake};
use cairn_tests::{poll, Scope};
use shared_types::channels::{CAN_TX, ESTOP, JOINT_COMMAND, JOINT_STATE, SUPERVISOR_REQUEST};
use shared_types::joint_status::{CLAMPED, DAMPING, REPLY_MISSING};
use shared_types::{CanFrameBatch, JointCommand, JointState, SupervisorAction};
use common::*;

/// LLAMA's nominal stance (robot TOML), bus order: hip roll 0, hip pitch 0.6, knee -1.2.
fn nominal(i: usize) -> f64 {
    [0.0, 0.6, -1.2][i % 3]
}

/// From step `CROUCH` on, every leg crouches: hip pitch +0.1 rad, knee -0.2 rad, which lowers
/// the body by 4 cm with the feet staying put (within 7 mm). The joints must follow.
const CROUCH: usize = 50;
const CROUCH_HIP_PITCH_RAD: f64 = 0.1;
const CROUCH_KNEE_RAD: f64 = -0.2;
const STOP: usize = 600;
const RESUME: usize = 622;
const REARM: usize = 635;
const ESTOP_ON: usize = 700;
const ESTOP_OFF: usize = 720;
const NAN: usize = 750;
const HUGE: usize = 760;
const CLAMP: usize = 770;
const END: usize = 800;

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
    let mut commands = rt.publisher(&JOINT_COMMAND).unwrap();
    let raw = raw_command_publisher(&rt);
    let mut estop = rt.publisher(&ESTOP).unwrap();
    let mut requests = rt.publisher(&SUPERVISOR_REQUEST).unwrap();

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
    while state_log.len() < END {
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
        if !(STOP..RESUME).contains(&k) && ![NAN, HUGE, CLAMP].contains(&k) {
            commands.publish(|c| *c = command_at(k)).unwrap();
        }
        match k {
            REARM => {
                requests.publish(|r| r.action = SupervisorAction::Rearm.code()).unwrap();
            }
            ESTOP_ON => {
                estop.publish(|e| e.engaged = 1).unwrap();
            }
            ESTOP_OFF => {
                estop.publish(|e| e.engaged = 0).unwrap();
                requests.publish(|r| r.action = SupervisorAction::Rearm.code()).unwrap();
            }
            NAN => {
                let mut c = command_at(k);
                c.q_des_rad[4] = f64::NAN;
                raw.loan_uninit().unwrap().write_payload(c).send().unwrap();
            }
            HUGE => {
                let mut c = command_at(k);
                c.tau_ff_nm[7] = 1e6;
                raw.loan_uninit().unwrap().write_payload(c).send().unwrap();
            }
            CLAMP => {
                let mut c = command_at(k);
                c.tau_ff_nm[7] = 1000.0;
                commands.publish(|s| *s = c).unwrap();
            }
            _ => {}
        }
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

    // Stop: the last command, published on state STOP - 1, is carried first by batch `last`.
    let last = (STOP - 10..STOP + 10).find(|&k| step_of(k) == Some((STOP - 1) % RAMP_STEPS)).expect("last command on the bus");
    let damped = (last..RESUME).find(|&k| all_damping(&batches[k])).expect("damping after the stop");
    println!("real sim: command stop -> damping in {} control periods", damped - last);
    assert!(damped - last <= 2);
    assert!((damped..=REARM).all(|k| all_damping(&batches[k]) && state(k).status[..12].iter().all(|s| s & DAMPING != 0)));
    // Re-arm restores control in the next period (two if this test was a period late).
    assert!((REARM + 1..=REARM + 2).any(|k| step_of(k) == Some(REARM % RAMP_STEPS)), "re-arm restores control");

    // E-stop, published on state ESTOP_ON, is read at cycle ESTOP_ON + 1.
    let damped = (ESTOP_ON + 1..ESTOP_OFF).find(|&k| all_damping(&batches[k])).expect("damping after the e-stop");
    println!("real sim: e-stop -> damping in {} control periods", damped - ESTOP_ON);
    assert!(damped - ESTOP_ON <= 2);
    assert!((damped..=ESTOP_OFF).all(|k| all_damping(&batches[k])));
    assert!((ESTOP_OFF + 1..=ESTOP_OFF + 2).any(|k| step_of(k) == Some(ESTOP_OFF % RAMP_STEPS)), "release and re-arm restore control");

    // Acceptance 3 on the simulator's bus.
    // The cycle that reads a refused command damps instead of encoding it.
    for k in [NAN, HUGE] {
        assert!((k + 1..=k + 2).any(|j| all_damping(&batches[j])), "the refused command of step {k}");
    }
    let clamped = (CLAMP + 1..=CLAMP + 2)
        .find(|&j| matches!(&batches[j], Batch::Commands(c) if (c[7].torque_nm - 160.0).abs() < 0.1))
        .expect("the 1000 N m feed-forward clamped to the 160 N m limit");
    assert_eq!(state(clamped).status[7] & CLAMPED, CLAMPED);
    assert_frames_within_limits(&batches, &llama_setup().params.limits);
    assert!(text.contains("commands_refused: 2,"), "{text}");
}
