//! Acceptance 2 and 3: the simulated bus through the shared MIT codec, and lockstep determinism.

use cairn_bus_protocol::mit::{self, MitCommand};
use cairn_sim::{Course, Sim, SimOutput};

use crate::common;

#[test]
fn the_motors_answer_each_command_with_a_reply_the_driver_can_decode() {
    let config = common::config();
    let robot = common::llama();
    let mut sim = Sim::new(&config, &robot, &Course::flat(0.8)).unwrap();
    let mut out = SimOutput::default();
    let motors = common::motors(&robot);
    sim.step(&common::enter_frames(&robot), &mut out);
    assert_eq!(out.replies.len(), motors.len(), "every special frame is answered");
    let q = common::nominal_q(&robot);
    let n = q.len();
    sim.step(&common::hold_frames(&robot, &q, 500.0, 5.0, &vec![0.0; n]), &mut out);
    assert_eq!(out.replies.len(), n);
    for (reply, (i, &(bus, id, scale))) in out.replies.iter().zip(motors.iter().enumerate()) {
        assert_eq!(reply.bus, bus);
        assert_eq!(reply.id, config.actuators.reply_can_id);
        let r = mit::decode_reply(&scale, reply).unwrap();
        assert_eq!(u32::from(r.motor_id), id);
        // Encoder count plus one 16-bit MIT step of the position range.
        let tol = std::f64::consts::TAU / (16384.0 * 9.0) + scale.position_rad.step(16);
        assert!((r.position_rad - q[i]).abs() <= tol + 1e-3, "motor {id}: {} vs {}", r.position_rad, q[i]);
    }
    // The torque in the reply is the motor's (current) torque, never the friction: a motor
    // told 20 N m of feed-forward at rest reports 20 N m one period later.
    let mut ff = vec![0.0; n];
    ff[0] = 20.0;
    let frames = common::hold_frames(&robot, &q, 0.0, 0.0, &ff);
    sim.step(&frames, &mut out);
    sim.step(&frames, &mut out);
    let r = mit::decode_reply(&motors[0].2, &out.replies[0]).unwrap();
    assert!((r.torque_nm - 20.0).abs() <= 2.0 * motors[0].2.torque_nm.step(12), "sensed {} N m", r.torque_nm);
}

#[test]
fn corrupt_frames_are_ignored_and_counted() {
    let config = common::config();
    let robot = common::llama();
    let mut sim = Sim::new(&config, &robot, &Course::flat(0.8)).unwrap();
    let mut out = SimOutput::default();
    let (bus, id, scale) = common::motors(&robot)[0];
    let good = mit::encode_command(&scale, bus, id, &MitCommand::damping(1.0)).unwrap();
    let mut short = good;
    short.dlc = 6;
    let mut stranger = good;
    stranger.id = 0x55;
    let mut extended = good;
    extended.extended = 1;
    sim.step(&[short, stranger, extended, good], &mut out);
    assert_eq!(out.replies.len(), 1, "only the good frame is answered");
    let s = sim.bus_stats();
    assert_eq!((s.accepted, s.malformed, s.unknown_id, s.replies), (1, 2, 1, 1));
}

#[test]
fn motors_left_without_commands_go_limp_at_the_timeout_and_count_it() {
    let config = common::config();
    let (mut sim, _, frames) = common::standing(&config);
    let mut out = SimOutput::default();
    for _ in 0..10 {
        sim.step(&frames, &mut out);
    }
    let timeout = config.actuators.command_timeout_periods;
    for k in 1..timeout {
        sim.step(&[], &mut out);
        assert!(sim.motor_torques().iter().any(|t| *t != 0.0), "period {k}: still holding");
    }
    sim.step(&[], &mut out);
    assert!(sim.motor_torques().iter().all(|t| *t == 0.0), "limp: {:?}", sim.motor_torques());
    assert_eq!(sim.bus_stats().command_timeouts, 12, "one per motor");
    sim.step(&frames, &mut out);
    assert!(sim.motor_torques().iter().any(|t| *t != 0.0), "the next command holds again");
}

#[test]
fn bus_faults_reach_the_motors_as_refused_frames_and_the_replies_as_losses() {
    let mut config = common::config();
    config.bus_faults.drop_rate = 0.1;
    config.bus_faults.corrupt_rate = 0.1;
    let (mut sim, _, frames) = common::standing(&config);
    let mut out = SimOutput::default();
    let (s0, f0) = (sim.bus_stats(), sim.bus_fault_stats());
    let mut delivered = 0;
    for _ in 0..300 {
        sim.step(&frames, &mut out);
        delivered += out.replies.len() as u64;
    }
    // The enter frames of `standing` went through the faults too.
    let (s, f) = (sim.bus_stats(), sim.bus_fault_stats());
    let sent = 301 * frames.len() as u64;
    assert_eq!(f.dropped_commands + s.accepted + s.malformed + s.unknown_id, sent, "{s:?} {f:?}");
    assert_eq!(s.malformed + s.unknown_id, f.corrupted_commands, "every corrupted command is refused");
    assert_eq!(s.replies, s.accepted, "every accepted frame is answered");
    assert!(f.dropped_commands > 0 && f.corrupted_commands > 0 && f.dropped_replies > 0 && f.corrupted_replies > 0, "{f:?}");
    assert_eq!(delivered, (s.replies - s0.replies) - (f.dropped_replies - f0.dropped_replies), "a dropped reply is not sent");
}

#[test]
fn bus_faults_start_at_start_s_and_end_at_stop_s() {
    let mut config = common::config();
    config.bus_faults.drop_rate = 0.5;
    (config.bus_faults.start_s, config.bus_faults.stop_s) = (0.1, 0.2);
    let (mut sim, _, frames) = common::standing(&config);
    let mut out = SimOutput::default();
    let mut step_to = |sim: &mut cairn_sim::Sim, t_ns: u64| {
        while sim.time_ns() < t_ns {
            sim.step(&frames, &mut out);
        }
        sim.bus_fault_stats().dropped_commands
    };
    assert_eq!(step_to(&mut sim, 100_000_000), 0, "a clean bus before start_s");
    let during = step_to(&mut sim, 200_000_000);
    assert!(during > 0);
    assert_eq!(step_to(&mut sim, 300_000_000), during, "a clean bus again from stop_s");
}

fn run(seed: u64, steps: usize) -> Vec<u8> {
    let mut config = common::config();
    config.seed = seed;
    // With the LIDAR: its noise and mixed points draw from the same stream.
    config.lidar.enabled = true;
    let (mut sim, robot, _) = common::standing(&config);
    let mut out = SimOutput::default();
    let q0 = common::nominal_q(&robot);
    let n = q0.len();
    let mut bytes = Vec::new();
    for k in 0..steps {
        // A command sequence that moves every joint, so contacts change.
        let phase = k as f64 * 0.01;
        let q: Vec<f64> = q0.iter().enumerate().map(|(i, q)| q + 0.1 * (phase + i as f64).sin()).collect();
        sim.step(&common::hold_frames(&robot, &q, 400.0, 4.0, &vec![1.0; n]), &mut out);
        bytes.extend_from_slice(bytemuck::bytes_of(&out.ground_truth));
        bytes.extend_from_slice(bytemuck::bytes_of(&out.imu));
        for r in &out.replies {
            bytes.extend_from_slice(bytemuck::bytes_of(r));
        }
        if out.cloud_ready {
            bytes.extend_from_slice(bytemuck::cast_slice(&out.cloud.points_sensor[..out.cloud.len as usize]));
        }
    }
    bytes
}

#[test]
fn two_lockstep_runs_with_one_seed_and_one_command_sequence_are_bit_identical() {
    // 1500 periods: a LIDAR sweep completes at 1000.
    let a = run(7, 1500);
    let b = run(7, 1500);
    assert!(a == b, "ground truth, IMU, replies or point cloud differ between identical runs");
    // The seed reaches the noise: another seed gives other IMU samples.
    assert!(run(8, 10) != a[..run(8, 10).len()], "the seed changes nothing");
}

#[test]
fn replies_carry_the_state_of_one_period_earlier() {
    let config = common::config();
    let (mut sim, robot, _) = common::standing(&config);
    let motors = common::motors(&robot);
    let q0 = common::nominal_q(&robot);
    let n = q0.len();
    let mut out = SimOutput::default();
    let mut previous: Option<Vec<f64>> = None;
    for k in 0..300 {
        // Swing the legs so every period's state differs from the last.
        let q: Vec<f64> = q0.iter().map(|q| q + 0.2 * (k as f64 * 0.05).sin()).collect();
        sim.step(&common::hold_frames(&robot, &q, 300.0, 3.0, &vec![0.0; n]), &mut out);
        if let Some(prev) = &previous {
            for (i, f) in out.replies.iter().enumerate() {
                let scale = motors[i].2;
                let r = mit::decode_reply(&scale, f).unwrap();
                let tol = std::f64::consts::TAU / (16384.0 * 9.0) / 2.0 + scale.position_rad.step(16);
                let prev_q: f64 = prev[i];
                assert!((r.position_rad - prev_q).abs() <= tol, "step {k} motor {i}: reply {} vs last period's {}", r.position_rad, prev_q);
            }
        }
        previous = Some(out.ground_truth.q_rad[..n].to_vec());
    }
}
