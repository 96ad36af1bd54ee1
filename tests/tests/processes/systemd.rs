//! The systemd deployment (`deploy/systemd/`, issue 17, acceptance 1 and 2): the units as the
//! install script lays them out pass `systemd-analyze verify` and name files it installed, the
//! configs their command lines name load; and a process started the way systemd starts a
//! `Type=notify` unit with `WatchdogSec=` says READY, pings the watchdog at half its interval
//! while its loop runs, and stops pinging when the loop stalls.

use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use cairn_tests::{alive, bin_dir, signal, Scope};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `deploy/systemd/install.sh` into the staging root `root`, with this build's binaries.
fn stage_install(root: &Path) {
    let out = Command::new("bash")
        .arg(repo().join("deploy/systemd/install.sh"))
        .arg("--root")
        .arg(root)
        .arg("--from")
        .arg(bin_dir())
        .output()
        .expect("bash runs install.sh");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "install.sh --root {} failed: {text}", root.display());
}

/// The unit files (and the shared drop-in) installed below `root`, by file name.
fn installed_units(root: &Path) -> Vec<(String, String)> {
    let dir = root.join("etc/systemd/system");
    let mut units: Vec<(String, String)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            (name.ends_with(".service") || name.ends_with(".target")).then(|| (name.clone(), std::fs::read_to_string(dir.join(&name)).unwrap()))
        })
        .collect();
    units.sort();
    units
}

/// What `systemd-analyze verify` found wrong with the units in `dir`: its failure, or any line
/// it printed (an unknown key or a value it cannot parse is only a warning, exit status 0).
fn verify(dir: &Path) -> Result<(), String> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect();
    files.sort();
    let out = match Command::new("systemd-analyze").arg("verify").arg("--man=no").args(&files).output() {
        Ok(out) => out,
        Err(e) => panic!("cannot run systemd-analyze ({e}): install systemd (`apt-get install -y systemd`, as .ci/run does)"),
    };
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if out.status.success() && said.trim().is_empty() {
        Ok(())
    } else {
        Err(format!("systemd-analyze verify: {}\n{said}", out.status))
    }
}

/// Copies `units` into `dir` with the binaries' directory `/usr/local/bin/` replaced by
/// `bin`: verify checks that every command exists. The drop-in directory comes along.
fn copy_for_verify(units: &[(String, String)], root: &Path, bin: &Path, dir: &Path) {
    std::fs::create_dir_all(dir.join("cairn-.service.d")).unwrap();
    for (name, text) in units {
        std::fs::write(dir.join(name), text.replace("/usr/local/bin/", &format!("{}/", bin.display()))).unwrap();
    }
    let drop_in = "cairn-.service.d/10-cairn.conf";
    std::fs::copy(root.join("etc/systemd/system").join(drop_in), dir.join(drop_in)).unwrap();
}

/// The words of `unit`'s `ExecStart=` line, a shell's quoting taken off.
fn exec_start(name: &str, unit: &str) -> Vec<String> {
    let line = unit.lines().find_map(|l| l.strip_prefix("ExecStart=")).unwrap_or_else(|| panic!("{name} has no ExecStart="));
    line.split_whitespace().map(|w| w.trim_matches('\'').to_string()).collect()
}

/// Checks that the binary and every `/etc/cairn` file `words` name were installed below `root`,
/// and loads each config with its process's own loader (the robot and course it names too).
fn check_command(name: &str, words: &[String], root: &Path) -> Result<(), String> {
    let installed = |w: &str| root.join(w.trim_start_matches('/'));
    for w in words.iter().filter(|w| w.starts_with("/etc/cairn/") || w.starts_with("/usr/local/bin/")) {
        if !installed(w).exists() {
            return Err(format!("{name} names {w}, which install.sh did not install"));
        }
    }
    let binary = words.iter().find_map(|w| w.strip_prefix("/usr/local/bin/")).ok_or_else(|| format!("{name} runs no /usr/local/bin binary"))?;
    let flag = |f: &str| words.windows(2).find(|p| p[0] == f).map(|p| installed(&p[1])).ok_or_else(|| format!("{name}: no {f}"));
    let fail = |e: &dyn std::fmt::Display| format!("{name}: {e}");
    let robot = |p: &Path| cairn_robots::config::load_robot(p, None).map(drop).map_err(|e| fail(&e));
    match binary {
        "cairn-sim" => {
            let config = cairn_sim::config::SimConfig::load(&flag("--config")?).map_err(|e| fail(&e))?;
            robot(&config.robot_config)?;
            cairn_sim::course::Course::from_file(&flag("--course")?).map(drop).map_err(|e| fail(&e))
        }
        "cairn-motor-driver" => cairn_motor_driver::config::DriverSetup::load(&flag("--config")?).map(drop).map_err(|e| fail(&e)),
        "cairn-controller" => robot(&cairn_controller::config::ControllerConfig::load(&flag("--config")?).map_err(|e| fail(&e))?.robot_config),
        "cairn-planner" => cairn_planner::config::PlannerConfig::load(&flag("--config")?).map(drop).map_err(|e| fail(&e)),
        "cairn-perception" => cairn_perception::config::PerceptionConfig::load(&flag("--config")?).map(drop).map_err(|e| fail(&e)),
        // Not dependencies of this test binary: their files are checked installed above, and
        // the supervisor's unit tests load deploy/launch/robot.toml.
        "cairn-recorder" | "cairn-supervisor" => Ok(()),
        other => Err(format!("{name} runs {other}, which this test does not know")),
    }
}

/// The dependency rules of deploy/systemd/README.md: every unit is part of the target (the
/// shared drop-in says so) and wanted by it but the X-Gait alternative, and nothing binds the
/// driver to the controller.
fn check_dependencies(units: &[(String, String)], drop_in: &str) {
    assert!(drop_in.lines().any(|l| l == "PartOf=cairn.target"), "the shared drop-in must make every unit PartOf=cairn.target");
    let target = &units.iter().find(|(n, _)| n == "cairn.target").expect("cairn.target installed").1;
    let wanted: Vec<&str> = target.lines().filter_map(|l| l.strip_prefix("Wants=")).flat_map(str::split_whitespace).collect();
    for (name, text) in units.iter().filter(|(n, _)| n.ends_with(".service")) {
        assert_eq!(wanted.contains(&name.as_str()), name != "cairn-planner-xgait.service", "cairn.target's Wants= and {name}");
        for key in ["Requires=", "BindsTo=", "Requisite="] {
            assert!(!text.lines().any(|l| l.starts_with(key) && l.contains("cairn-")), "{name}: {key} on a Cairn unit lets one failure stop another");
        }
    }
}

#[test]
fn every_unit_as_installed_passes_systemd_analyze_verify_and_names_files_that_load() {
    let scope = Scope::new("sd-verify");
    let t0 = Instant::now();
    let root = scope.dir.join("root");
    stage_install(&root);
    let units = installed_units(&root);
    let names: Vec<&str> = units.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names.len(), 9, "a target and eight services: {names:?}");
    check_dependencies(&units, &std::fs::read_to_string(root.join("etc/systemd/system/cairn-.service.d/10-cairn.conf")).unwrap());
    for (name, text) in units.iter().filter(|(n, _)| n.ends_with(".service")) {
        check_command(name, &exec_start(name, text), &root).unwrap_or_else(|e| panic!("{e}"));
    }

    let good = scope.dir.join("verify");
    copy_for_verify(&units, &root, &root.join("usr/local/bin"), &good);
    verify(&good).unwrap_or_else(|e| panic!("{e}"));

    // The check itself: a typo that systemd only warns about must fail it.
    let broken = scope.dir.join("broken");
    let typo: Vec<(String, String)> = units.iter().map(|(n, t)| (n.clone(), t.replace("CPUSchedulingPolicy=fifo", "CPUSchedulingPolicy=fifoo"))).collect();
    copy_for_verify(&typo, &root, &root.join("usr/local/bin"), &broken);
    let e = verify(&broken).expect_err("a unit with a bad scheduling policy must fail the check");
    assert!(e.contains("cairn-controller.service") && e.contains("fifoo"), "{e}");
    println!("{} units staged, checked and verified in {:.2} s", units.len(), t0.elapsed().as_secs_f64());
}

/// The notification socket a test binds in place of systemd's.
struct NotifySocket {
    socket: UnixDatagram,
}

impl NotifySocket {
    fn bind(path: &Path) -> Self {
        Self { socket: UnixDatagram::bind(path).unwrap_or_else(|e| panic!("cannot bind {}: {e}", path.display())) }
    }

    /// The next message (its lines joined by spaces) and when it arrived, if one arrives within
    /// `timeout`.
    fn next_within(&self, timeout: Duration) -> Option<(Instant, String)> {
        self.socket.set_read_timeout(Some(timeout.max(Duration::from_millis(1)))).unwrap();
        let mut buf = [0u8; 4096];
        let n = self.socket.recv(&mut buf).ok()?;
        Some((Instant::now(), String::from_utf8_lossy(&buf[..n]).split_whitespace().collect::<Vec<_>>().join(" ")))
    }
}

#[test]
fn a_process_started_as_systemd_starts_it_says_ready_and_pings_the_watchdog_only_while_its_loop_runs() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut scope = Scope::new("sd-notify");
    let path = scope.dir.join("notify.sock");
    let notes = NotifySocket::bind(&path);
    // WatchdogSec=200ms: a ping every 100 ms. At 100 Hz the loop runs 0.5 s, then hangs.
    let interval = Duration::from_millis(200);
    let mut cmd = scope.command("cairn-pulse");
    cmd.args(["--channel", "test/pulse_medium", "--stall-after", "50"]).env("NOTIFY_SOCKET", &path).env("WATCHDOG_USEC", interval.as_micros().to_string());
    let pid = scope.spawn(cmd);

    let (ready_at, ready) = notes.next_within(Duration::from_secs(5)).expect("READY within 5 s of the start");
    assert_eq!(ready, "READY=1", "the first message");
    // Pings until none arrives for three intervals: systemd would have killed it by then.
    let mut pings = Vec::new();
    while let Some((at, message)) = notes.next_within(3 * interval) {
        assert_eq!(message, "WATCHDOG=1", "while the loop runs");
        assert!(at - ready_at < Duration::from_secs(5), "the pings never stopped although the loop stalled after 50 samples");
        pings.push(at);
    }
    assert!(alive(pid), "the stalled process must still be alive: the pings stopped because its loop did");
    assert!(pings.len() >= 4, "0.5 s of loop at a ping per 100 ms gave {} pings", pings.len());
    assert!(pings[0] - ready_at < interval, "first ping {:?} after READY", pings[0] - ready_at);
    let gaps: Vec<Duration> = pings.windows(2).map(|w| w[1] - w[0]).collect();
    for g in &gaps {
        assert!(*g >= interval * 2 / 5 && *g <= interval, "pings {gaps:?} apart: each must come at about half the interval ({interval:?}) and never later than it");
    }

    // A stalled loop still sees SIGTERM: systemd's stop finds it stopping cleanly.
    signal(pid, libc::SIGTERM);
    let (_, stopping) = notes.next_within(Duration::from_secs(2)).expect("STOPPING after SIGTERM");
    assert_eq!(stopping, "STOPPING=1");
    let status = scope.wait_exit(pid, Duration::from_secs(2)).expect("exits after SIGTERM");
    assert!(status.success(), "{status:?}");
    println!("READY, then {} pings {gaps:?} apart, then none for {:?} while stalled", pings.len(), 3 * interval);
}
