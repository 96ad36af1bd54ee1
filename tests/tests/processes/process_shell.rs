//! The process shell every Cairn binary shares, seen from outside: a quiet start (no iceoryx2
//! config-file warning), a clean exit on SIGTERM that leaves no shared memory, and a clear
//! refusal of bad arguments.

use std::process::Stdio;
use std::time::Duration;

use cairn_tests::{poll, signal, Scope};

#[test]
fn a_process_starts_without_the_iceoryx2_config_warning_and_exits_cleanly_on_sigterm() {
    let scope = Scope::new("shell-term");
    let mut cmd = scope.command("cairn-pulse");
    cmd.args(["--channel", "test/pulse_medium"]).stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap();
    // Killed if an assertion fails before it exits.
    struct KillOnDrop(u32);
    impl Drop for KillOnDrop {
        fn drop(&mut self) {
            signal(self.0, libc::SIGKILL);
        }
    }
    let _guard = KillOnDrop(child.id());
    // Running: its node and service files exist.
    assert!(poll(Duration::from_secs(5), || (!scope.deployment.leftover_files().is_empty()).then_some(())).is_some());
    std::thread::sleep(Duration::from_millis(200));
    signal(child.id(), libc::SIGTERM);
    let out = poll(Duration::from_secs(5), || child.try_wait().ok().flatten()).expect("exits on SIGTERM");
    assert!(out.success(), "{out:?}");
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    let mut stdout = String::new();
    std::io::Read::read_to_string(child.stdout.as_mut().unwrap(), &mut stdout).unwrap();
    assert!(!stderr.contains("No config file was loaded"), "iceoryx2 warned: {stderr}");
    assert!(stdout.starts_with("published "), "{stdout}");
    let left = scope.deployment.leftover_files();
    assert!(left.is_empty(), "a clean exit left {left:?}");
}

#[test]
fn bad_arguments_are_refused_naming_what_was_wrong() {
    let scope = Scope::new("shell-args");
    let out = scope.command("cairn-pulse").args(["--channel", "driver/joint_state"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("`--channel driver/joint_state` is not a pulse channel"), "{err}");
    let out = scope.command("cairn-pulse").args(["--channel", "test/pulse_fast", "--rate-hz=-3"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`--rate-hz -3` must be a positive number"));
}
