//! Starting, signalling and reaping children.
//!
//! Each child runs in its own process group (so a terminal's Ctrl-C reaches only the supervisor,
//! which then stops the children in order) and with `PR_SET_PDEATHSIG = SIGKILL`, so killing the
//! supervisor, even with `kill -9`, takes every child with it: no orphan keeps driving motors.

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Child, Command, Stdio};

use cairn_runtime::deployment::DEPLOYMENT_ENV;

use crate::launch::ProcessSpec;
use crate::table::ExitKind;

/// Environment variable telling a child its process name.
pub const PROCESS_NAME_ENV: &str = "CAIRN_PROCESS_NAME";

/// Spawns `spec` in `deployment`, its stdout and stderr appended to `<log_dir>/<name>.log`
/// when `log_dir` is given (else shared with the supervisor's).
pub fn spawn(spec: &ProcessSpec, deployment: &str, log_dir: Option<&Path>) -> std::io::Result<Child> {
    let Some(executable) = &spec.executable else {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("`{}` has no command: the launch file says spawn = false", spec.entry.name)));
    };
    let mut cmd = Command::new(executable);
    cmd.args(&spec.entry.args)
        .envs(&spec.entry.env)
        .env(DEPLOYMENT_ENV, deployment)
        .env(PROCESS_NAME_ENV, &spec.entry.name)
        .stdin(Stdio::null());
    if let Some(dir) = log_dir {
        let path = dir.join(format!("{}.log", spec.entry.name));
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| std::io::Error::new(e.kind(), format!("cannot open its log {}: {e}", path.display())))?;
        cmd.stdout(log.try_clone()?).stderr(log);
    }
    // SAFETY: only async-signal-safe calls between fork and exec.
    let parent = unsafe { libc::getpid() };
    unsafe {
        cmd.pre_exec(move || {
            if libc::setpgid(0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The supervisor may have died between fork and prctl: then nobody would reap us.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
    cmd.spawn()
}

/// Sends `signal` to the process group of `pid` (the child and anything it started).
pub fn signal_group(pid: u32, signal: i32) {
    // SAFETY: plain system call; a group that is already gone gives ESRCH, which is fine.
    unsafe {
        libc::kill(-(pid as i32), signal);
    }
}

/// Reaps `child` if it exited.
pub fn try_reap(child: &mut Child) -> Option<ExitKind> {
    match child.try_wait() {
        Ok(Some(status)) => Some(match (status.code(), status.signal()) {
            (Some(c), _) => ExitKind::Code(c),
            (None, Some(s)) => ExitKind::Signal(s),
            (None, None) => ExitKind::Code(-1),
        }),
        _ => None,
    }
}
