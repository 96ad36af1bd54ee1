//! The `cairn-planner` command line, where it fails before touching shared memory: a bad
//! config exits 2 (the README's exit rule) with the key named, for either planner.

use std::process::Command;

fn run_with(tag: &str, planner: &str, config_text: &str) -> (Option<i32>, String) {
    let dir = std::env::temp_dir().join(format!("cairn-planner-cli-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("planner.toml");
    std::fs::write(&config, config_text).unwrap();
    // A unique deployment: should the planner get further than its config, nothing it creates
    // meets another test's.
    let out = Command::new(env!("CARGO_BIN_EXE_cairn-planner")).args(["--planner", planner, "--config"]).arg(&config).env("CAIRN_DEPLOYMENT", format!("planner-cli-{}", std::process::id())).output();
    std::fs::remove_dir_all(&dir).unwrap();
    let out = out.unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_bad_config_value_stops_either_planner_with_exit_2_and_the_key_named() {
    let (code, stderr) = run_with("stream", "xgait", "robot_config = 'r.toml'\n[stream]\npreview_steps = 0\n");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("stream.preview_steps"), "{stderr}");
    let (code, stderr) = run_with("astar", "astar", "robot_config = 'r.toml'\n[astar]\nlattice_m = -1.0\n");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("astar.lattice_m"), "{stderr}");
}

#[test]
fn a_missing_robot_stops_the_planner_with_exit_2() {
    let (code, stderr) = run_with("robot", "xgait", "robot_config = 'no-such-robot.toml'\n");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("no-such-robot.toml"), "{stderr}");
}
