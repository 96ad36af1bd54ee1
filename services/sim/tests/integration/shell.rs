//! Acceptance (c): the `cairn-sim` process in lockstep, driven over shared memory by a test
//! publisher of `CAN_TX` batches, answering on `CAN_RX` and publishing `GROUND_TRUTH`.

use std::path::Path;
use std::time::Duration;

use cairn_bus_protocol::mit;
use cairn_runtime::{Runtime, Wake};
use cairn_sim::SimConfig;
use cairn_tests::{poll, Scope};
use shared_types::channels::{CAN_RX, CAN_TX, GROUND_TRUTH, SIM_IMU};
use shared_types::Validate;

use crate::common;

#[test]
fn the_shipped_sim_toml_equals_the_built_in_defaults() {
    let c = SimConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("sim.toml")).unwrap();
    assert_eq!(c, SimConfig::default());
}

#[test]
fn a_lockstep_sim_process_steps_once_per_command_batch_and_answers_every_frame() {
    let mut scope = Scope::new("sim-lockstep");
    let steps = 50u64;
    let config = scope.write(
        "sim.toml",
        &format!(
            "robot_config = {:?}\n[clock]\nmode = \"lockstep\"\nlockstep_timeout_ms = 20000\nmax_steps = {steps}\n[lidar]\nenabled = false\n",
            cairn_sim::config::default_robot_config()
        ),
    );
    let mut cmd = scope.command(env!("CARGO_BIN_EXE_cairn-sim"));
    cmd.arg("--config").arg(&config);
    let pid = scope.spawn(cmd);
    let runtime = Runtime::new(scope.deployment.clone(), "sim-test").unwrap();
    let mut tx = runtime.publisher(&CAN_TX).unwrap();
    let rx = runtime.subscriber_with(&CAN_RX, 256, Wake::OnPublish).unwrap();
    let truth = runtime.subscriber_with(&GROUND_TRUTH, 256, Wake::Poll).unwrap();
    let imu = runtime.subscriber_with(&SIM_IMU, 256, Wake::Poll).unwrap();
    // Commands published before the simulator subscribes would be lost: wait for it.
    poll(Duration::from_secs(20), || (runtime.port_counts::<shared_types::CanFrameBatch>(&CAN_TX.spec).ok()?.1 >= 1).then_some(()))
        .expect("the simulator subscribes to CAN_TX");
    let robot = common::llama();
    let motors = common::motors(&robot);
    let q = common::nominal_q(&robot);
    let n = q.len();
    let hold = common::hold_frames(&robot, &q, 500.0, 5.0, &vec![0.0; n]);
    for k in 0..steps {
        let frames = if k == 0 { common::enter_frames(&robot) } else { hold.clone() };
        tx.publish(|b| {
            b.len = frames.len() as u32;
            b.frames[..frames.len()].copy_from_slice(&frames);
        })
        .unwrap();
        let replies = poll(Duration::from_secs(20), || {
            rx.receive().or_else(|| {
                rx.wait(Duration::from_millis(10));
                None
            })
        })
        .unwrap_or_else(|| panic!("no CAN_RX batch for step {k}"));
        replies.validate().unwrap();
        assert_eq!(replies.len as usize, n, "step {k}: one reply per motor");
        for (f, &(_, id, scale)) in replies.frames[..n].iter().zip(&motors) {
            let r = mit::decode_reply(&scale, f).unwrap();
            assert_eq!(u32::from(r.motor_id), id);
        }
        let gt = poll(Duration::from_secs(5), || truth.receive()).unwrap_or_else(|| panic!("no ground truth for step {k}"));
        gt.validate().unwrap();
        assert_eq!(gt.sim_time_ns, (k + 1) * 1_000_000, "one control period per batch");
        assert_eq!(gt.joint_len as usize, n);
        assert_eq!(gt.fallen, 0);
        poll(Duration::from_secs(5), || imu.receive()).expect("an IMU sample per step").validate().unwrap();
    }
    let status = scope.wait_exit(pid, Duration::from_secs(20)).expect("exits after max_steps");
    assert!(status.success(), "{status:?}");
}

/// A ground-truth sample as a test sees it: simulated time, and the monotonic clock at
/// publication (the header stamp, on the clock this process reads too), ns.
#[derive(Debug, Clone, Copy)]
struct Published {
    sim_time_ns: u64,
    stamp_ns: u64,
}

/// Runs `cairn-sim` with `clock` settings and no command publisher; returns the first and the
/// last ground truth it read once the process exits by itself.
fn run_without_commands(tag: &str, clock: &str) -> (Published, Published) {
    let mut scope = Scope::new(tag);
    let config = scope.write("sim.toml", &format!("robot_config = {:?}\n[clock]\n{clock}\n[lidar]\nenabled = false\n", cairn_sim::config::default_robot_config()));
    let runtime = Runtime::new(scope.deployment.clone(), "sim-test").unwrap();
    let truth = runtime.subscriber_with(&GROUND_TRUTH, 256, Wake::Poll).unwrap();
    let mut cmd = scope.command(env!("CARGO_BIN_EXE_cairn-sim"));
    cmd.arg("--config").arg(&config);
    let pid = scope.spawn(cmd);
    // Read while it runs: a publisher's samples go with it when it exits.
    let (mut first, mut last) = (None, None);
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    let status = loop {
        while let Some(s) = truth.receive() {
            let p = Published { sim_time_ns: s.sim_time_ns, stamp_ns: s.header.stamp_ns };
            first.get_or_insert(p);
            last = Some(p);
        }
        if let Some(st) = scope.wait_exit(pid, Duration::from_millis(2)) {
            break st;
        }
        assert!(std::time::Instant::now() < deadline, "did not exit after max_steps");
    };
    assert!(status.success(), "{status:?}");
    (first.expect("ground truth was published"), last.expect("ground truth was published"))
}

// The last few samples may go with the process before the test reads them, hence a window.
//
// Wall time, from the samples' publication stamps: the timer skips a late tick instead of
// catching up, so no step comes before its place on the timer's phase, and two samples are at
// least their simulated time apart in wall time, less how late the first one was (under a
// period, plus its step): 50 ms of slack covers a loaded machine. A simulator ignoring its
// clock covers the 500 ms in about 100 ms (0.2 ms a step). The upper bound only catches one
// that stalls: 4x is far above what skipped ticks cost on a loaded 2-core machine.
#[test]
fn a_realtime_sim_steps_on_the_wall_clock_without_commands() {
    let (first, last) = run_without_commands("sim-realtime", "mode = \"realtime\"\nmax_steps = 500");
    assert!((490_000_000..=500_000_000).contains(&last.sim_time_ns), "last simulated time {} ns", last.sim_time_ns);
    let sim_ns = last.sim_time_ns - first.sim_time_ns;
    let wall_ns = last.stamp_ns - first.stamp_ns;
    assert!(wall_ns + 50_000_000 >= sim_ns, "{sim_ns} ns simulated in {wall_ns} ns of wall time: ahead of the clock");
    assert!(wall_ns <= 4 * sim_ns, "{sim_ns} ns simulated in {wall_ns} ns of wall time: stalled");
}

#[test]
fn a_lockstep_sim_steps_after_the_timeout_when_no_command_comes() {
    let (_, last) = run_without_commands("sim-timeout", "mode = \"lockstep\"\nlockstep_timeout_ms = 2\nmax_steps = 20");
    assert!((15_000_000..=20_000_000).contains(&last.sim_time_ns), "last simulated time {} ns", last.sim_time_ns);
}
