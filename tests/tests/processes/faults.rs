//! Issue 17, acceptance 3 (the fault-injection suite), in CI: `cairn faults` runs the whole
//! stack under the supervisor in real time and injects one fault at a time drawn from the seed.
//! Each fault of the suite has a test here, at its own injection time: the killed planner,
//! perception and recorder (restarted and heard again, the recording kept), the killed or
//! stopped controller and the killed driver (the driver damps, the operator re-arms, the robot
//! stands again without a torque spike), the broken bus at 1 % and 10 % (refused and counted),
//! and broken samples on every input channel of every process (refused, counted, the robot
//! balances on).
//!
//! The robot stands through the fault (`--standing`; the planner streams all the same): what
//! these tests check is the stack's handling of the fault, and this shared 2-core machine does
//! not hold the 1 kHz loop's timing well enough for a walk to be certain (the baseline row of
//! `docs/faults.md`: the walk alone fails now and then in real time here, with or without a
//! fault). The walking figures are the sweep's (`cairn faults --runs N`, `docs/faults.md`).
//! The robot stands 1 s, the fault comes 0.3-1 s after that, and the faults that do not damp
//! are watched for 3 s after it (the sweep's defaults: 2 s, 1.5-4 s and 6 s), so that the nine
//! runs fit CI's time.
//!
//! A run whose robot fell or damped before the fault came, or never stood up, says nothing of
//! the fault: it is void, and the next seed is tried, at most [`ATTEMPTS`] in all. A failure
//! after the fault fails the test.
//!
//! Needs the binaries built (`cargo build --workspace --bins`, or `cargo test --workspace`).

use std::path::PathBuf;
use std::process::Command;

use cairn_tests::{binary_path, Scope};

/// Seeds tried per fault before the test gives up on the machine.
const ATTEMPTS: u64 = 3;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().expect("the workspace")
}

/// Runs `fault` until a run is not void; panics with the run's checks when it fails.
fn passes(fault: &str, first_seed: u64) {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let scope = Scope::new(&format!("faults-{fault}"));
    for seed in first_seed..first_seed + ATTEMPTS {
        let out = Command::new(binary_path("cairn"))
            .current_dir(workspace())
            .args(["faults", "--standing", "--fault", fault, "--runs", "1", "--seed", &seed.to_string(), "--json"])
            .args(["--stand-s", "1", "--inject-from-s", "0.3", "--inject-to-s", "1", "--observe-s", "3", "--runs-dir"])
            .arg(scope.dir.join(format!("s{seed}")))
            .output()
            .expect("cairn faults runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let runs: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or("")).unwrap_or_else(|e| panic!("no result from cairn faults ({e}): {stdout}\n{}", String::from_utf8_lossy(&out.stderr)));
        let run = &runs[0];
        println!("{fault} seed {seed}: {}", serde_json::to_string_pretty(run).unwrap());
        if run["void"].as_bool() == Some(true) {
            continue;
        }
        if run["passed"].as_bool() != Some(true) {
            let logs = PathBuf::from(run["folder"].as_str().unwrap_or_default()).join("logs");
            let tails = cairn_tests::log_tails(&logs, &["supervisor.log", "motor-driver.log", "controller.log", "sim.log"], 15);
            panic!("{fault} seed {seed} failed: {}\n{tails}", run["checks"]);
        }
        assert!(out.status.success(), "a passed run exits 0: {:?}", out.status);
        return;
    }
    panic!("{fault}: the walk failed before the fault in all {ATTEMPTS} runs");
}

#[test]
fn a_killed_planner_is_restarted_and_plans_again() {
    passes("kill-planner", 1);
}

#[test]
fn a_killed_perception_is_restarted_and_maps_again() {
    passes("kill-perception", 1);
}

#[test]
fn a_killed_recorder_is_restarted_and_its_file_holds_the_second_before_the_kill() {
    passes("kill-recorder", 1);
}

#[test]
fn a_killed_controller_is_restarted_and_the_re_armed_robot_stands_again() {
    passes("kill-controller", 1);
}

#[test]
fn a_controller_stopped_for_50_ms_misses_its_deadline_the_driver_damps_and_the_re_armed_robot_stands_again() {
    passes("stop-controller", 1);
}

#[test]
fn a_killed_driver_leaves_the_motors_to_their_own_timeout_and_is_restarted() {
    passes("kill-driver", 1);
}

#[test]
fn one_percent_of_bus_frames_broken_are_refused_and_counted() {
    passes("bus-1", 1);
}

#[test]
fn ten_percent_of_bus_frames_broken_are_refused_and_counted() {
    passes("bus-10", 1);
}

#[test]
fn broken_samples_on_every_input_are_refused_and_counted_and_the_robot_balances_on() {
    passes("nan-inputs", 1);
}
