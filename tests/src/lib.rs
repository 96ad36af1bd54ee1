//! Helpers for Cairn's process-level tests: a deployment that removes every file it created,
//! child processes that are killed however a test ends, and the paths of the workspace's
//! binaries.
//!
//! Every test takes its own deployment (`Scope::new("name")`), so tests may run in parallel and
//! in any order; dropping the scope kills what it started and removes the deployment's files,
//! also when the test panics.
#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use cairn_runtime::Deployment;

/// A test's deployment and the processes it started.
pub struct Scope {
    /// The deployment.
    pub deployment: Deployment,
    children: Vec<Child>,
    /// Scratch directory for the test's files, removed on drop.
    pub dir: PathBuf,
}

impl Scope {
    /// A fresh deployment `<tag>-<pid>` with nothing left from an earlier run.
    pub fn new(tag: &str) -> Self {
        let deployment = Deployment::new(&format!("{tag}-{}", std::process::id())).expect("valid test deployment name");
        let _ = deployment.remove_all_files();
        let dir = std::env::temp_dir().join(format!("cairn-test-{}", deployment.name()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Self { deployment, children: Vec::new(), dir }
    }

    /// A command for `binary` in this deployment.
    pub fn command(&self, binary: &str) -> Command {
        let mut cmd = Command::new(binary_path(binary));
        cmd.env(cairn_runtime::deployment::DEPLOYMENT_ENV, self.deployment.name());
        cmd
    }

    /// Runs `cmd` to its end and checks that it was refused as bad configuration or arguments
    /// (exit 2, the README's exit rule); returns its stderr, for the test to check what it named.
    pub fn run_refused(&self, cmd: &mut Command) -> String {
        let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(2), "{cmd:?} should exit 2 (bad configuration); stderr: {stderr}");
        stderr
    }

    /// Starts `cmd` and keeps it to be killed when the scope ends. Returns its pid.
    pub fn spawn(&mut self, mut cmd: Command) -> u32 {
        let child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {cmd:?}: {e}"));
        let pid = child.id();
        self.children.push(child);
        pid
    }

    /// Waits up to `timeout` for the child `pid` to exit; returns its status.
    pub fn wait_exit(&mut self, pid: u32, timeout: Duration) -> Option<std::process::ExitStatus> {
        let i = self.children.iter().position(|c| c.id() == pid)?;
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if let Ok(Some(st)) = self.children[i].try_wait() {
                return Some(st);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        None
    }

    /// Writes `text` to a file in the scratch dir and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.dir.join(name);
        std::fs::write(&p, text).expect("write scratch file");
        p
    }
}

impl Drop for Scope {
    fn drop(&mut self) {
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
        let _ = self.deployment.remove_all_files();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Sends `signal` to `pid`.
pub fn signal(pid: u32, signal: i32) {
    // SAFETY: plain system call.
    unsafe {
        libc::kill(pid as i32, signal);
    }
}

/// Whether a process `pid` exists (and is not a zombie).
pub fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat.rsplit(')').next().is_some_and(|rest| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// The directory holding the workspace's binaries (the test executable's `target/<profile>`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let mut dir = exe.parent().expect("exe dir").to_path_buf();
    if dir.ends_with("deps") {
        dir.pop();
    }
    dir
}

/// Path of the workspace binary `name`, which must have been built (`cargo test --workspace`
/// builds every service binary, since each has integration tests of its own).
pub fn binary_path(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(Path::new(&p).exists(), "{} is not built: run `cargo build --workspace --bins` (or `cargo test --workspace`)", p.display());
    p
}

/// The last `lines` lines of each log file `names` in `dir`, headed by its name: for a failed
/// test's message (a missing file shows as empty).
pub fn log_tails(dir: &Path, names: &[&str], lines: usize) -> String {
    let mut out = String::new();
    for name in names {
        let text = std::fs::read_to_string(dir.join(name)).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(lines).collect();
        out += &format!("--- {name} (last lines)\n");
        for l in tail.into_iter().rev() {
            out += l;
            out.push('\n');
        }
    }
    out
}

/// Polls `f` every millisecond until it returns `Some` or `timeout` passes.
pub fn poll<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let end = Instant::now() + timeout;
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() >= end {
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
