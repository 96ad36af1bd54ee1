//! The `cairn-recorder` command line, where it fails before touching shared memory: a bad or
//! missing config exits 2 (the README's exit rule) with the key or the file named.

use std::process::Command;

#[test]
fn a_config_with_an_unknown_key_stops_the_recorder_with_exit_2_and_the_key_named() {
    let config = std::env::temp_dir().join(format!("rec-cli-{}.toml", std::process::id()));
    std::fs::write(&config, "flush_period_s = 0.5\nflush_every = 2\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cairn-recorder")).arg("--config").arg(&config).env("CAIRN_LOG", "error").output().unwrap();
    let _ = std::fs::remove_file(&config);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("unknown field `flush_every`"), "{stderr}");
}

#[test]
fn a_missing_config_file_stops_the_recorder_with_exit_2_and_the_path_named() {
    let out = Command::new(env!("CARGO_BIN_EXE_cairn-recorder")).args(["--config", "/nonexistent/recorder.toml"]).env("CAIRN_LOG", "error").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read config /nonexistent/recorder.toml"));
}
