//! The supervisor with real processes over real shared memory: kill -9 and restart, SIGSTOP and
//! deadline misses, hot-swap, and killing the supervisor itself.
//!
//! The timing figures each test measures are printed (`cargo test -- --nocapture` shows them).
//! The bounds asserted are the issue's acceptance bounds (issue 2, item 2).

use std::time::Duration;

use cairn_runtime::iceoryx2::prelude::*;
use cairn_runtime::{monotonic_ns, Runtime, Subscriber};
use cairn_tests::{alive, poll, signal, Scope};
use shared_types::channels::{PULSE_MEDIUM, SUPERVISOR_HEALTH, SUPERVISOR_REPLY, SUPERVISOR_REQUEST};
use shared_types::{text, ProcessState, SupervisorAction, SupervisorHealth};


const THREE_PULSES: &str = r#"
deployment = "placeholder"

[[process]]
name = "fast"
command = "cairn-pulse"
args = ["--channel", "test/pulse_fast"]
[[process.publishes]]
channel = "test/pulse_fast"

[[process]]
name = "medium"
command = "cairn-pulse"
args = ["--channel", "test/pulse_medium"]
[[process.publishes]]
channel = "test/pulse_medium"

[[process]]
name = "slow"
command = "cairn-pulse"
args = ["--channel", "test/pulse_slow"]
[[process.publishes]]
channel = "test/pulse_slow"
"#;

struct Health {
    sub: Subscriber<SupervisorHealth>,
}

impl Health {
    fn new(rt: &Runtime) -> Self {
        Self { sub: rt.subscriber(&SUPERVISOR_HEALTH).unwrap() }
    }

    /// The first health sample (oldest first) satisfying `pred` within `timeout`.
    fn until(&self, timeout: Duration, mut pred: impl FnMut(&SupervisorHealth) -> bool) -> Option<Box<SupervisorHealth>> {
        poll(timeout, || {
            while let Some(h) = self.sub.receive() {
                if pred(&h) {
                    return Some(Box::new(*h));
                }
            }
            None
        })
    }
}

fn start_supervisor(scope: &mut Scope, launch: &str) -> u32 {
    let path = scope.write("launch.toml", launch);
    let mut cmd = scope.command("cairn-supervisor");
    cmd.arg(path);
    scope.spawn(cmd)
}

fn state(h: &SupervisorHealth, name: &str) -> (ProcessState, u32, u32) {
    let p = h.process(name).unwrap_or_else(|| panic!("{name} missing from health"));
    (ProcessState::from_code(p.state).unwrap(), p.pid, p.restarts)
}

fn all_running(h: &SupervisorHealth) -> bool {
    (0..h.process_len as usize).all(|i| h.processes[i].state == ProcessState::Running.code())
}

fn dead_nodes(scope: &Scope) -> usize {
    let mut dead = 0;
    Node::<ipc::Service>::list(scope.deployment.config(), |s| {
        if matches!(s, NodeState::Dead(_)) {
            dead += 1;
        }
        CallbackProgression::Continue
    })
    .unwrap();
    dead
}

#[test]
fn a_killed_process_is_noticed_restarted_and_heard_again_without_stale_memory() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut scope = Scope::new("sup-kill");
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let health = Health::new(&rt);
    let medium = rt.subscriber(&PULSE_MEDIUM).unwrap();
    start_supervisor(&mut scope, THREE_PULSES);
    let h = health.until(Duration::from_secs(10), all_running).expect("all three processes running");
    let (_, old_pid, _) = state(&h, "medium");
    while medium.receive().is_some() {}

    let killed_ns = monotonic_ns();
    signal(old_pid, libc::SIGKILL);
    let noticed = health.until(Duration::from_secs(2), |h| state(h, "medium").1 != old_pid).expect("death noticed");
    let notice_ms = (noticed.header.stamp_ns - killed_ns) as f64 / 1e6;
    let restarted = health
        .until(Duration::from_secs(2), |h| {
            let (_, pid, restarts) = state(h, "medium");
            pid != 0 && pid != old_pid && restarts == 1
        })
        .expect("restarted");
    let restart_ms = (restarted.header.stamp_ns - killed_ns) as f64 / 1e6;
    let new_pid = state(&restarted, "medium").1;
    println!("kill -9: noticed after {notice_ms:.1} ms, restarted (pid {old_pid} -> {new_pid}) after {restart_ms:.1} ms");
    assert!(notice_ms < 100.0, "noticed after {notice_ms} ms");
    assert!(restart_ms < 500.0, "restarted after {restart_ms} ms");
    assert_eq!(noticed.process("medium").unwrap().last_exit, -libc::SIGKILL);

    // The subscriber that was there before hears the new instance.
    let fresh = poll(Duration::from_secs(2), || {
        let mut writers = Vec::new();
        while let Some(s) = medium.receive() {
            writers.push(s.header.writer_id);
        }
        (medium.stats().writer_changes >= 1 && !writers.is_empty()).then_some(writers.len())
    });
    assert!(fresh.is_some(), "no samples from the restarted process");
    assert_eq!(dead_nodes(&scope), 0, "stale resources of the killed node remain");
}

#[test]
fn a_stalled_process_misses_its_deadline_in_health_within_2_ms_and_recovers() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut scope = Scope::new("sup-stall");
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let health = Health::new(&rt);
    start_supervisor(&mut scope, THREE_PULSES);
    let h = health.until(Duration::from_secs(10), all_running).expect("all running");
    let (_, pid, _) = state(&h, "fast");
    // Let the machine settle after start-up before measuring.
    std::thread::sleep(Duration::from_millis(300));

    let stopped_ns = monotonic_ns();
    signal(pid, libc::SIGSTOP);
    let miss = health
        .until(Duration::from_secs(2), |h| {
            let c = h.channel("test/pulse_fast").unwrap();
            c.late == 1 && c.last_deadline_miss_ns > stopped_ns
        })
        .expect("deadline miss reported");
    let c = miss.channel("test/pulse_fast").unwrap();
    let due_ns = c.last_sample_ns + c.deadline_ns;
    let report_us = (miss.header.stamp_ns as i64 - due_ns as i64) as f64 / 1e3;
    let detect_us = (c.last_deadline_miss_ns as i64 - due_ns as i64) as f64 / 1e3;
    println!("SIGSTOP: miss detected {detect_us:.0} us and reported in health {report_us:.0} us after the deadline");
    assert!((0.0..2000.0).contains(&report_us), "reported {report_us} us after the deadline");

    signal(pid, libc::SIGCONT);
    let back = health
        .until(Duration::from_secs(2), |h| h.channel("test/pulse_fast").unwrap().late == 0)
        .expect("health recovers after SIGCONT");
    assert_eq!(state(&back, "fast").0, ProcessState::Running);
    assert_eq!(state(&back, "fast").1, pid, "a stalled process is not restarted");
    assert!(back.channel("test/pulse_fast").unwrap().deadline_misses >= 1);
}

#[test]
fn killing_the_supervisor_leaves_no_child_and_the_next_start_no_stale_memory() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut scope = Scope::new("sup-orphan");
    let sup = start_supervisor(&mut scope, THREE_PULSES);
    let pids: Vec<u32> = {
        let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
        let health = Health::new(&rt);
        let h = health.until(Duration::from_secs(10), all_running).expect("all running");
        ["fast", "medium", "slow"].iter().map(|n| state(&h, n).1).collect()
    };
    signal(sup, libc::SIGKILL);
    scope.wait_exit(sup, Duration::from_secs(2)).expect("supervisor gone");
    let survivors = poll(Duration::from_secs(2), || pids.iter().all(|&p| !alive(p)).then_some(())).is_none();
    assert!(!survivors, "children outlived the supervisor: {:?}", pids.iter().filter(|&&p| alive(p)).collect::<Vec<_>>());
    assert!(dead_nodes(&scope) > 0, "the kill should have left dead nodes to clean");

    // The next start removes what the killed processes left behind.
    let sup2 = start_supervisor(&mut scope, THREE_PULSES);
    {
        let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
        let health = Health::new(&rt);
        health.until(Duration::from_secs(10), all_running).expect("second start runs");
        assert_eq!(dead_nodes(&scope), 0);
    }
    signal(sup2, libc::SIGTERM);
    let status = scope.wait_exit(sup2, Duration::from_secs(10)).expect("clean stop");
    assert!(status.success(), "{status:?}");
    let left = scope.deployment.leftover_files();
    assert!(left.is_empty(), "a clean stop left files: {left:?}");
}

#[test]
fn a_hot_swap_starts_the_replacement_waits_for_it_and_stops_the_old_without_a_missed_deadline() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // As `cairn swap planner --to b` asks: the role's active process, the member `b`.
    hot_swap(Scope::new("sup-swap"), "b", "", "planner-b");
}

/// `cairn swap planner --to PATH`: the supervisor adds a member of the role that runs PATH with
/// the active member's arguments and channels, and swaps to it as to a named one. PATH is a
/// copy of the pulse binary, as a newly built planner would be (the same path as a member's
/// would find that member).
#[test]
fn a_hot_swap_to_a_binary_runs_it_as_a_new_member_of_the_role_without_a_missed_deadline() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let scope = Scope::new("sup-swap-bin");
    let new_binary = std::path::absolute(scope.dir.join("cairn-pulse-new")).unwrap();
    std::fs::copy(cairn_tests::binary_path("cairn-pulse"), &new_binary).unwrap();
    hot_swap(scope, "", new_binary.to_str().unwrap(), "planner-bin1");
}

/// Swaps the role `planner` (`planner-a` active, `planner-b` its alternative) to `member` or
/// `executable`; checks that `expect` runs and is active, `planner-a` stopped, and that the
/// watched channel never went quiet.
fn hot_swap(mut scope: Scope, member: &str, executable: &str, expect: &str) {
    let launch = r#"
deployment = "placeholder"
[[process]]
name = "planner-a"
command = "cairn-pulse"
args = ["--channel", "test/pulse_medium"]
role = "planner"
[[process.publishes]]
channel = "test/pulse_medium"
[[process]]
name = "planner-b"
command = "cairn-pulse"
args = ["--channel", "test/pulse_medium"]
role = "planner"
autostart = false
[[process.publishes]]
channel = "test/pulse_medium"
"#;
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let health = Health::new(&rt);
    let replies = rt.subscriber(&SUPERVISOR_REPLY).unwrap();
    let mut requests = rt.publisher(&SUPERVISOR_REQUEST).unwrap();
    start_supervisor(&mut scope, launch);
    let h = health.until(Duration::from_secs(10), |h| state(h, "planner-a").0 == ProcessState::Running).expect("a runs");
    assert_eq!(h.process("planner-a").unwrap().active, 1);
    assert_eq!(state(&h, "planner-b").0, ProcessState::Stopped);
    std::thread::sleep(Duration::from_millis(200));

    requests
        .publish(|r| {
            r.request_id = 42;
            r.action = SupervisorAction::Swap.code();
            text::set(&mut r.process, "planner");
            text::set(&mut r.replacement, member);
            text::set(&mut r.executable, executable);
        })
        .unwrap();
    let reply = poll(Duration::from_secs(12), || replies.receive().map(|r| *r)).expect("swap reply");
    assert_eq!(reply.request_id, 42);
    assert_eq!(reply.ok, 1, "{}", text::as_str(&reply.message).unwrap_or(""));
    let after = health
        .until(Duration::from_secs(5), |h| state(h, "planner-a").0 == ProcessState::Stopped && h.process(expect).is_some_and(|p| p.state == ProcessState::Running.code()))
        .unwrap_or_else(|| panic!("a stopped, the replacement running; reply `{}`", text::as_str(&reply.message).unwrap_or("")));
    assert_eq!((after.process("planner-a").unwrap().active, after.process(expect).unwrap().active), (0, 1));
    assert_eq!(after.channel("test/pulse_medium").unwrap().deadline_misses, 0, "the channel went quiet during the swap");
    println!("swap: {}", text::as_str(&reply.message).unwrap_or(""));
}

#[test]
fn processes_start_in_order_each_once_the_one_before_it_publishes() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut scope = Scope::new("sup-order");
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let health = Health::new(&rt);
    // Slowest first: the 10 Hz pulse publishes its first sample 100 ms after it starts.
    let reordered = format!(
        "deployment = \"placeholder\"\n{}",
        THREE_PULSES.split("[[process]]").skip(1).collect::<Vec<_>>().into_iter().rev().map(|p| format!("[[process]]{p}")).collect::<String>()
    );
    start_supervisor(&mut scope, &reordered);
    let mut violations = Vec::new();
    let done = health.until(Duration::from_secs(10), |h| {
        let states: Vec<(ProcessState, u32)> = ["slow", "medium", "fast"].iter().map(|n| (state(h, n).0, state(h, n).1)).collect();
        for k in 1..states.len() {
            if states[k].1 != 0 && states[k - 1].0 != ProcessState::Running {
                violations.push(format!("{k} started before {} ran: {states:?}", k - 1));
            }
        }
        all_running(h)
    });
    assert!(done.is_some(), "all three run");
    assert!(violations.is_empty(), "{violations:?}");
}

#[test]
fn with_spawn_false_the_supervisor_watches_a_process_it_did_not_start_and_refuses_to_stop_it() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut scope = Scope::new("sup-watch");
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    let health = Health::new(&rt);
    let replies = rt.subscriber(&SUPERVISOR_REPLY).unwrap();
    let mut requests = rt.publisher(&SUPERVISOR_REQUEST).unwrap();
    // Started by the test, as systemd starts a unit; the supervisor only knows its channel.
    let mut pulse = scope.command("cairn-pulse");
    pulse.args(["--channel", "test/pulse_medium"]);
    let pid = scope.spawn(pulse);
    start_supervisor(&mut scope, "deployment = \"placeholder\"\nspawn = false\n[[process]]\nname = \"pulse\"\n[[process.publishes]]\nchannel = \"test/pulse_medium\"\ncritical = true\n");
    let h = health.until(Duration::from_secs(10), |h| state(h, "pulse").0 == ProcessState::Running).expect("the adopted process runs");
    assert_eq!((h.estop, state(&h, "pulse").1), (0, 0), "no e-stop; no pid, since the supervisor did not start it");

    requests
        .publish(|r| {
            r.request_id = 7;
            r.action = SupervisorAction::Stop.code();
            text::set(&mut r.process, "pulse");
        })
        .unwrap();
    let reply = poll(Duration::from_secs(5), || replies.receive().map(|r| *r)).expect("a reply to the stop request");
    let message = text::as_str(&reply.message).unwrap_or("").to_string();
    assert!(reply.ok == 0 && message.contains("spawn = false: systemd owns `pulse`"), "{message}");
    assert!(alive(pid), "a refused stop must leave the process running");

    // Its loop hangs: the critical channel misses its 20 ms deadline and the e-stop engages.
    signal(pid, libc::SIGSTOP);
    let late = health.until(Duration::from_secs(2), |h| h.estop == 1);
    signal(pid, libc::SIGCONT);
    let late = late.expect("a stalled watched process engages the e-stop");
    assert!(late.channel("test/pulse_medium").unwrap().deadline_misses >= 1);
}
