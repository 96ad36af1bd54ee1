//! The `cairn-motor-driver` process on the simulated bus (`CAN_TX`/`CAN_RX` in shared memory),
//! against simulated motors built in this test on the driver's own codec: no physics, so every
//! period is exact and the test can also silence motors. `with_sim.rs` runs the same script
//! against the real simulator.
//!
//! The test is the simulated robot and the command publisher, in lockstep with the driver:
//! every `CAN_TX` batch the driver sends is one control period. While answering batch `b` the
//! test publishes what the driver should read at its next cycle (the command, e-stop, re-arm),
//! before the replies the driver waits for, so every latency below is counted exactly in
//! control periods, not in wall time.
//!
//! Acceptance 2 (follow, stop, e-stop, re-arm) and 3 (a NaN or oversize command never becomes a
//! frame) of issue 5, plus start-up, IMU pass-through and the exit from motor mode on SIGTERM.

use std::fs::File;
use std::time::Duration;

use cairn_bus_protocol::actuator::{Actuator, JointReading};
use cairn_bus_protocol::mit::{encode_reply, MitSpecial};
use cairn_runtime::{Publisher, Runtime, Subscriber, Wake};
use cairn_tests::Scope;
use shared_types::channels::{CAN_RX, CAN_TX, IMU, JOINT_STATE, SIM_IMU};
use shared_types::{CanFrame, CanFrameBatch, Imu, JointCommand, JointState};
use crate::common::*;

/// Simulated motors: a joint moves half the way to its set point per period under stiffness,
/// and coasts down under damping. Motors in `silent` never answer.
struct Motors {
    actuators: Vec<Actuator>,
    q: Vec<f64>,
    qd: Vec<f64>,
    silent: Vec<usize>,
}

impl Motors {
    fn new(actuators: Vec<Actuator>) -> Self {
        let n = actuators.len();
        Self { actuators, q: (0..n).map(|i| stance(i).q_rad).collect(), qd: vec![0.0; n], silent: Vec::new() }
    }

    /// Decodes a batch, moves the joints, and returns the replies and what the batch carried.
    fn answer(&mut self, frames: &[CanFrame], replies: &mut Vec<CanFrame>) -> Batch {
        replies.clear();
        let batch = decode_batch(&self.actuators, frames);
        for i in 0..self.actuators.len() {
            let tau = match &batch {
                Batch::Commands(cmds) => {
                    let c = cmds[i];
                    let q0 = self.q[i];
                    if c.kp_nm_per_rad > 1.0 {
                        self.q[i] += 0.5 * (c.position_rad - q0);
                        self.qd[i] = (self.q[i] - q0) / 1e-3;
                    } else {
                        self.qd[i] *= 0.5;
                        self.q[i] += self.qd[i] * 1e-3;
                    }
                    c.kp_nm_per_rad * (c.position_rad - self.q[i]) + c.kd_nms_per_rad * (c.velocity_rad_s - self.qd[i]) + c.torque_nm
                }
                Batch::Special(_) => 0.0,
            };
            if !self.silent.contains(&i) {
                let a = &self.actuators[i];
                let r = JointReading { q_rad: self.q[i], qd_rad_s: self.qd[i], tau_nm: tau.clamp(-160.0, 160.0) };
                replies.push(encode_reply(&a.motor_scale, a.bus, 0, &a.reading_to_motor(&r)).unwrap());
            }
        }
        batch
    }
}

/// The test's side of the deployment.
struct Bench {
    _rt: Runtime,
    tx: Subscriber<CanFrameBatch>,
    rx: Publisher<CanFrameBatch>,
    ports: CommandPorts,
    sim_imu: Publisher<Imu>,
    states: Subscriber<JointState>,
    imu: Subscriber<Imu>,
}

impl Bench {
    fn open(scope: &Scope) -> Self {
        let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
        Self {
            tx: rt.subscriber_with(&CAN_TX, CAN_TX.spec.buffer, Wake::OnPublish).unwrap(),
            rx: rt.publisher(&CAN_RX).unwrap(),
            ports: CommandPorts::open(&rt),
            sim_imu: rt.publisher(&SIM_IMU).unwrap(),
            states: rt.subscriber_with(&JOINT_STATE, JOINT_STATE.spec.buffer, Wake::Poll).unwrap(),
            imu: rt.subscriber_with(&IMU, IMU.spec.buffer, Wake::Poll).unwrap(),
            _rt: rt,
        }
    }

    /// The next batch the driver sends; `None` if none comes within 10 s (the driver died).
    fn next_batch(&self) -> Option<Vec<CanFrame>> {
        for _ in 0..1000 {
            if let Some(b) = self.tx.receive() {
                return Some(b.frames[..b.len as usize].to_vec());
            }
            self.tx.wait(Duration::from_millis(10));
        }
        None
    }

    fn reply(&mut self, frames: &[CanFrame]) {
        self.rx
            .publish(|b| {
                b.len = frames.len() as u32;
                b.frames[..frames.len()].copy_from_slice(frames);
            })
            .unwrap();
    }
}

fn driver_config(scope: &Scope) -> std::path::PathBuf {
    let robot = package_dir().join("../../robots/llama/llama.toml");
    // Replies may wait up to 100 ms: the test process shares two cores with other builds, and a
    // late simulated motor must not look like a lost one. Lockstep makes the wait harmless.
    scope.write("driver.toml", &format!("robot_config = {:?}\nreply_timeout_us = 100000\nstartup_timeout_ms = 3000\n", robot.display().to_string()))
}

fn start_driver(scope: &mut Scope) -> (u32, std::path::PathBuf) {
    let log = scope.dir.join("driver.log");
    let mut cmd = scope.command("cairn-motor-driver");
    cmd.arg("--config").arg(driver_config(scope)).stderr(File::create(&log).unwrap());
    (scope.spawn(cmd), log)
}

/// The command published while answering batch `b`: a stance ramp (see `ramp_command`).
fn ramp(b: usize) -> JointCommand {
    ramp_command(b, 150.0, |i| stance(i).q_rad)
}

#[test]
fn the_driver_follows_commands_damps_within_two_periods_on_stop_and_estop_and_rearms() {
    let mut scope = Scope::new("driver-lockstep");
    let mut bench = Bench::open(&scope);
    let mut motors = Motors::new(llama_setup().params.actuators);
    let (pid, log) = start_driver(&mut scope);

    let mut batches: Vec<Batch> = Vec::new();
    let mut states: Vec<Option<JointState>> = Vec::new();
    let mut replies = Vec::new();
    let mut command_of_batch: Vec<Option<usize>> = Vec::new();
    let script = Script::at(300, 0);
    for b in 0..script.end() {
        let frames = bench.next_batch().unwrap_or_else(|| panic!("no batch {b}: {}", std::fs::read_to_string(&log).unwrap_or_default()));
        let batch = motors.answer(&frames, &mut replies);
        // The state the driver published just before sending this batch.
        states.push(bench.states.latest().map(|s| *s));
        command_of_batch.push(match &batch {
            Batch::Commands(c) if c.len() == 12 => ramp_step(&c[2], stance(2).q_rad),
            _ => None,
        });
        batches.push(batch);
        // What the driver reads at its next cycle, published before the replies it waits for.
        script.publish(b, ramp(b), &mut bench.ports);
        bench
            .sim_imu
            .publish(|m| {
                m.orientation_world_xyzw = [0.0, 0.0, 0.0, 1.0];
                m.angular_velocity_imu_rad_s = [b as f64 * 1e-3, 0.0, 0.0];
            })
            .unwrap();
        bench.reply(&replies);
    }

    // Start-up entered motor mode, then the first command armed the driver.
    assert!(matches!(batches[0], Batch::Special(MitSpecial::EnterMotorMode)));
    assert_eq!(command_of_batch[1], Some(0), "batch 1 carries the command published while answering batch 0");

    // Joint states follow commands: after 300 periods each joint sits at its set point.
    let s = states[script.stop - 1].expect("joint state");
    let c = ramp(script.stop - 2);
    for i in 0..12 {
        assert!((s.q_rad[i] - c.q_des_rad[i]).abs() < 0.01, "joint {i}: q {} vs q_des {}", s.q_rad[i], c.q_des_rad[i]);
        assert_eq!(s.status[i], 0, "joint {i} healthy");
    }

    let (stop, estop) = script.check(&batches, |k| command_of_batch[k], |k| states[k], &llama_setup().params.limits);
    println!("command stop -> damping: {stop} control periods; e-stop -> damping: {estop}");

    // The IMU was passed through, re-stamped by the driver.
    let imu = bench.imu.latest().expect("IMU passed through");
    let b = (imu.angular_velocity_imu_rad_s[0] / 1e-3).round();
    assert!((0.0..500.0).contains(&b) && imu.header.writer_id != bench._rt.writer_id());

    // SIGTERM: the driver takes every motor out of motor mode and exits cleanly.
    cairn_tests::signal(pid, libc::SIGTERM);
    let exit = loop {
        let frames = bench.next_batch().expect("exit frames");
        if let Batch::Special(s) = motors.answer(&frames, &mut replies) {
            assert_eq!(frames.len(), 12);
            break s;
        }
        bench.reply(&replies);
    };
    bench.reply(&replies);
    assert_eq!(exit, MitSpecial::ExitMotorMode);
    let status = scope.wait_exit(pid, Duration::from_secs(10)).expect("driver exits");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(status.success(), "{status:?}\n{text}");
    // The two refused commands were counted (by the subscriber's validation).
    assert!(text.contains("commands_refused: 2,"), "{text}");
}

#[test]
fn the_driver_refuses_to_start_naming_the_motors_that_do_not_answer() {
    let mut scope = Scope::new("driver-silent");
    let mut bench = Bench::open(&scope);
    let mut motors = Motors::new(llama_setup().params.actuators);
    motors.silent = vec![2, 7];
    let (pid, log) = start_driver(&mut scope);
    let mut replies = Vec::new();
    let frames = bench.next_batch().expect("enter motor mode");
    assert!(matches!(motors.answer(&frames, &mut replies), Batch::Special(MitSpecial::EnterMotorMode)));
    bench.reply(&replies);
    // Then the driver leaves the answering motors as it found them.
    let frames = bench.next_batch().expect("exit motor mode");
    assert!(matches!(motors.answer(&frames, &mut replies), Batch::Special(MitSpecial::ExitMotorMode)));
    bench.reply(&replies);
    let status = scope.wait_exit(pid, Duration::from_secs(10)).expect("driver exits");
    let text = std::fs::read_to_string(&log).unwrap();
    // A failure of the run, not of the config: exit 1 (the README's exit rule).
    assert_eq!(status.code(), Some(1), "{text}");
    assert!(text.contains("2 motor(s) did not answer \"enter motor mode\" within 3000 ms: fl_knee (bus 0 id 3), hl_hip_pitch (bus 1 id 2)"), "{text}");
}
