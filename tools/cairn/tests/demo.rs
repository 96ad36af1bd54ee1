//! The main job end to end (issue 16): `cairn demo` on the default course runs the whole stack
//! under the supervisor, stands the robot up and walks it; its run folder holds the configs,
//! the outcome and an MCAP recording that the official Python `mcap` package reads, with every
//! channel of the stack's process graph present and no sample missing, and whose Foxglove
//! channels decode against the published Foxglove schemas (`foxglove-schemas-protobuf`,
//! through the recorder crate's `foxglove_check.py`).
//!
//! Whether a walk reaches the goal is the closed loop's to say, not this test's: the planner
//! and the perception run on the wall clock beside the lockstep loop, so one run on a loaded CI
//! machine is no measure of a success rate (`cairn courses` is). The test asks that the robot
//! stood, walked a metre towards the goal, and that the run was recorded whole.
//!
//! The A* planner is hot-swapped with its standby every 2 s of the walk (`--swap-every 2`,
//! issue 17): every swap is done, no deadline is missed, and the plan channel's samples run on
//! without a gap from each planner that wrote them.

use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::time::Duration;

use cairn_tests::Scope;

/// Channels of the process graph the demo runs: all but the synthetic ones and the EtherCAT bus
/// (the demo's driver is on the simulated CAN bus).
fn stack_channels() -> BTreeSet<&'static str> {
    shared_types::channels::ALL.iter().map(|c| c.name).filter(|n| !n.starts_with("test/") && !n.starts_with("bench/") && !n.starts_with("bus/ethercat")).collect()
}

#[test]
fn the_demo_stands_the_robot_up_walks_it_and_records_every_channel_whole() {
    let mut scope = Scope::new("demo");
    let runs = scope.dir.join("runs");
    let out_path = scope.dir.join("outcome.json");
    let mut demo = Command::new(env!("CARGO_BIN_EXE_cairn"));
    demo.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    demo.args(["--deployment", scope.deployment.name(), "demo", "gym-platform", "--swap-every", "2", "--quiet", "--json", "--timeout-s", "60", "--runs-dir"]).arg(&runs);
    demo.stdout(Stdio::from(std::fs::File::create(&out_path).unwrap())).stderr(Stdio::null());
    let pid = scope.spawn(demo);
    let status = scope.wait_exit(pid, Duration::from_secs(240)).expect("the demo ends by itself");
    let text = std::fs::read_to_string(&out_path).unwrap();
    let outcome: serde_json::Value = serde_json::from_str(text.lines().last().expect("an outcome line")).expect("the outcome is JSON");
    eprintln!("demo outcome: {outcome}");
    assert_eq!(status.success(), outcome["success"] == true, "exit 0 exactly when the run succeeded");
    assert!(outcome["walk_s"].as_f64().unwrap() > 0.0, "the robot stood up and was sent walking: {outcome}");
    assert!(outcome["distance_m"].as_f64().unwrap() > 1.0, "it walked a metre or more: {outcome}");
    assert!(outcome["plans"].as_u64().unwrap() >= 1 && outcome["sweeps"].as_u64().unwrap() >= 1, "planned on perceived terrain: {outcome}");
    let swaps = &outcome["swaps"];
    assert!(swaps["asked"].as_u64().unwrap() >= 2 && swaps["done"] == swaps["asked"], "every hot-swap done: {swaps}");
    assert_eq!(outcome["deadline_misses"], 0, "no deadline missed during the swaps: {outcome}");
    let folder = std::path::PathBuf::from(outcome["folder"].as_str().unwrap());
    for f in ["outcome.json", "report.json", "plots/top_view.png", "plots/gait_timing.png", "plots/dcm_com_height.png", "launch.toml", "config/sim.toml", "config/driver.toml", "config/controller.toml", "config/perception.toml", "config/planner-astar.toml"] {
        assert!(folder.join(f).is_file(), "{f} in the run folder");
    }
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(folder.join("report.json")).unwrap()).unwrap();
    assert_eq!(outcome["touchdowns"], report["steps"]["touchdowns"], "the live line counts touchdowns as the report does");
    let recording = outcome["recording"].as_str().unwrap();
    let counts = python_counts(recording);
    assert_eq!(counts["end"], "complete", "the recording was finished");
    let topics: BTreeSet<&str> = counts["topics"].as_object().unwrap().keys().map(String::as_str).collect();
    let missing: Vec<_> = stack_channels().into_iter().filter(|c| !topics.contains(c)).collect();
    assert!(missing.is_empty(), "channels missing from the recording: {missing:?}");
    for (topic, t) in counts["topics"].as_object().unwrap() {
        let numbers = |key: &str| -> Vec<u64> { t[key].as_array().unwrap().iter().filter_map(|v| v.as_u64()).collect() };
        let (seqs, writers) = (numbers("seqs"), numbers("writers"));
        // Each writer numbers its own samples: the swapped planners each have a run of seqs.
        let gaps: u64 = writers.iter().collect::<BTreeSet<_>>().into_iter().map(|w| {
            let own: Vec<u64> = seqs.iter().zip(&writers).filter(|(_, v)| *v == w).map(|(s, _)| *s).collect();
            own.windows(2).map(|p| p[1].saturating_sub(p[0] + 1)).sum::<u64>()
        }).sum();
        assert_eq!(gaps, 0, "{topic}: {gaps} samples missing between the first and the last recorded of a writer");
    }
    let planners = counts["topics"]["planner/footstep_plan"]["writers"].as_array().unwrap().iter().filter_map(serde_json::Value::as_u64).collect::<BTreeSet<_>>().len();
    assert!(planners >= 2, "plans from the swapped planners: {planners} writer(s)");
    foxglove_check(recording);
}

/// The recorder crate's `foxglove_check.py` on `path`: every viewer message decodes against the
/// published schemas, LLAMA's 16 links per `/tf`, the robot, regions, footsteps and LIDAR there.
fn foxglove_check(path: &str) {
    let import = "import mcap_protobuf, foxglove_schemas_protobuf";
    let has = || Command::new("python3").args(["-c", import]).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
    if !has() {
        let ok = Command::new("python3").args(["-m", "pip", "install", "--quiet", "mcap-protobuf-support", "foxglove-schemas-protobuf"]).status().is_ok_and(|s| s.success());
        assert!(ok && has(), "`python3 -m pip install mcap-protobuf-support foxglove-schemas-protobuf` failed");
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../services/recorder/tests/foxglove_check.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(path).args(["--links", "16", "--rate-hz", "50"]);
    for topic in ["/tf", "/tf/base", "/tf/truth", "/scene/robot", "/scene/regions", "/scene/terrain", "/scene/footsteps", "/scene/controller", "/lidar", "/plot/controller"] {
        cmd.args(["--require", topic]);
    }
    let out = cmd.output().expect("python3 runs");
    assert!(out.status.success(), "foxglove_check.py failed: {}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
}

/// The recorder crate's check script (`mcap_counts.py`) on `path`, installing `mcap` with pip
/// when it is missing.
fn python_counts(path: &str) -> serde_json::Value {
    let has = |args: &[&str]| Command::new("python3").args(args).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
    assert!(has(&["--version"]), "python3 is needed to read the recording with the official mcap package");
    if !has(&["-c", "import mcap"]) {
        let ok = Command::new("python3").args(["-m", "pip", "install", "--quiet", "mcap"]).status().is_ok_and(|s| s.success());
        assert!(ok && has(&["-c", "import mcap"]), "`python3 -m pip install mcap` failed");
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../services/recorder/tests/mcap_counts.py");
    let out = Command::new("python3").arg(script).arg(path).output().expect("python3 runs");
    assert!(out.status.success(), "mcap_counts.py failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("mcap_counts.py prints JSON")
}
