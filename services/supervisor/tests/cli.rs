//! The `cairn-supervisor` binary refuses bad launch files with the key that is wrong, and exits 2.

use std::process::Command;

fn run_with(launch: &str) -> (Option<i32>, String) {
    let dir = std::env::temp_dir().join(format!("cairn-sup-cli-{}-{}", std::process::id(), launch.len()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, launch).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cairn-supervisor")).arg(&path).output().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_launch_file_with_an_unknown_key_is_refused_naming_the_key() {
    let (code, err) = run_with("deployment = \"x\"\n[[process]]\nname = \"a\"\ncommand = \"/bin/true\"\nrestart_policy = \"always\"\n");
    assert_eq!(code, Some(2));
    assert!(err.contains("key `process[0]") && err.contains("unknown field `restart_policy`"), "{err}");
}

#[test]
fn a_launch_file_with_a_missing_binary_is_refused_naming_the_process() {
    let (code, err) = run_with("deployment = \"x\"\n[[process]]\nname = \"planner\"\ncommand = \"cairn-planner-that-does-not-exist\"\n");
    assert_eq!(code, Some(2));
    assert!(err.contains("`process[0].command`: `cairn-planner-that-does-not-exist` of process `planner` is not an executable file"), "{err}");
}

#[test]
fn a_launch_file_with_a_wrong_type_is_refused_naming_the_key() {
    let (code, err) = run_with("deployment = \"x\"\nhealth_rate_hz = \"often\"\n");
    assert_eq!(code, Some(2));
    assert!(err.contains("key `health_rate_hz`: invalid type: string \"often\", expected f64"), "{err}");
}
