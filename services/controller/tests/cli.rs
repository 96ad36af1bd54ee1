//! The `cairn-controller` command line, where it fails before touching shared memory: a bad
//! config exits 2 (the README's exit rule) with the key named.

use std::process::Command;

#[test]
fn a_config_value_out_of_range_stops_the_controller_with_exit_2_and_the_key_named() {
    let dir = std::env::temp_dir().join(format!("cairn-controller-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("controller.toml");
    std::fs::write(&config, "control_rate_hz = 5.0\n").unwrap();
    // A unique deployment: should the controller get further than its config, nothing it
    // creates meets another test's.
    let out = Command::new(env!("CARGO_BIN_EXE_cairn-controller")).arg("--config").arg(&config).env("CAIRN_DEPLOYMENT", format!("ctl-cli-{}", std::process::id())).output();
    std::fs::remove_dir_all(&dir).unwrap();
    let out = out.unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("`control_rate_hz`: must be in [10, 10000] Hz, got 5"), "{stderr}");
}
