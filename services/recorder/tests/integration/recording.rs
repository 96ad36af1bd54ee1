//! The recorder binary against real publishers in real shared memory, writing real files, read
//! back by the crate's reader and by the official Python `mcap` package (issue 2's acceptance).
//!
//! Each test has its own deployment (`rec-<test>-<pid>`) and a [`Fixture`] whose `Drop` stops
//! the publisher threads, kills the recorder and removes every file either created, also when an
//! assertion fails halfway.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use cairn_recorder::{read_recording, RecordingEnd};
use cairn_runtime::{monotonic_ns, Deployment, PeriodicTimer, Runtime, Subscriber};
use shared_types::channels::{PULSE_FAST, PULSE_MEDIUM, PULSE_SLOW, RECORDER_STATS};
use shared_types::{Channel, Pulse, RecorderStats};

const PULSES: [Channel<Pulse>; 3] = [PULSE_FAST, PULSE_MEDIUM, PULSE_SLOW];

/// What a publisher thread sent: (seq, stamp_ns) of every sample.
type Sent = Vec<(u64, u64)>;

/// A deployment with a recorder child and publisher threads, torn down whatever happens.
pub(crate) struct Fixture {
    pub(crate) deployment: Deployment,
    pub(crate) output: PathBuf,
    log: PathBuf,
    recorder: Option<Child>,
    /// Set to make publisher threads stop publishing.
    stop: Arc<AtomicBool>,
    /// Set to let publisher threads drop their publishers and return.
    release: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

/// The handles of running publishers.
struct Publishers {
    /// Each thread's index once its publisher exists.
    ready: mpsc::Receiver<usize>,
    /// Send to start publishing.
    go: Vec<mpsc::Sender<()>>,
    /// Each thread's index and what it sent, once it stopped publishing.
    done: mpsc::Receiver<(usize, Sent)>,
}

impl Publishers {
    /// What each channel's thread sent, in the order of [`PULSES`], once all stopped publishing.
    fn sent(&self, timeout: Duration) -> Vec<Sent> {
        let mut out = vec![Sent::new(); PULSES.len()];
        for _ in 0..PULSES.len() {
            let (i, sent) = self.done.recv_timeout(timeout).expect("a publisher thread did not finish");
            out[i] = sent;
        }
        out
    }
}

impl Fixture {
    pub(crate) fn new(test: &str) -> Self {
        let name = format!("rec-{test}-{}", std::process::id());
        let deployment = Deployment::new(&name).unwrap();
        // A previous run killed before its clean-up must not leak into this one.
        deployment.remove_all_files().unwrap();
        let dir = std::env::temp_dir();
        Self {
            deployment,
            output: dir.join(format!("{name}.mcap")),
            log: dir.join(format!("{name}.log")),
            recorder: None,
            stop: Arc::new(AtomicBool::new(false)),
            release: Arc::new(AtomicBool::new(false)),
            threads: Vec::new(),
        }
    }

    fn start_recorder(&mut self) {
        self.start_recorder_with(&[]);
    }

    /// Starts the recorder with `args` added to `--output`.
    pub(crate) fn start_recorder_with(&mut self, args: &[&std::ffi::OsStr]) {
        let child = Command::new(env!("CARGO_BIN_EXE_cairn-recorder"))
            .args(args)
            .arg("--output")
            .arg(&self.output)
            .env("CAIRN_DEPLOYMENT", self.deployment.name())
            .env("CAIRN_LOG", "info")
            .stdout(Stdio::null())
            .stderr(File::create(&self.log).unwrap())
            .spawn()
            .unwrap();
        self.recorder = Some(child);
    }

    /// Starts one thread per pulse channel, each with its own Runtime. A thread publishes at its
    /// channel's rate from `go` on, for `duration` or until `stop` is set, then reports what it
    /// sent and keeps its publisher until `release` is set.
    fn start_publishers(&mut self, duration: Option<Duration>) -> Publishers {
        let (ready_tx, ready) = mpsc::channel();
        let (done_tx, done) = mpsc::channel();
        let mut go = Vec::new();
        for (i, channel) in PULSES.into_iter().enumerate() {
            let (go_tx, go_rx) = mpsc::channel::<()>();
            go.push(go_tx);
            let (deployment, ready, done, stop, release) = (self.deployment.clone(), ready_tx.clone(), done_tx.clone(), self.stop.clone(), self.release.clone());
            self.threads.push(std::thread::spawn(move || {
                // iceoryx2 ports are not Send: the publisher lives and dies in this thread.
                let rt = Runtime::new(deployment, &format!("pulse{i}")).unwrap();
                let mut publisher = rt.publisher(&channel).unwrap();
                let _ = ready.send(i);
                let mut sent = Sent::new();
                if go_rx.recv().is_ok() {
                    let end = duration.map(|d| monotonic_ns() + d.as_nanos() as u64);
                    let mut timer = PeriodicTimer::from_rate_hz(channel.spec.rate_hz);
                    while !stop.load(Ordering::Relaxed) {
                        let tick = timer.wait();
                        if end.is_some_and(|e| tick.scheduled_ns >= e) {
                            break;
                        }
                        let h = publisher.publish(|p| p.counter = sent.len() as u64 + 1).unwrap();
                        sent.push((h.seq, h.stamp_ns));
                    }
                }
                let _ = done.send((i, sent));
                // A subscriber reads samples only while their publisher lives: hold on.
                while !release.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }));
        }
        Publishers { ready, go, done }
    }

    /// Stops the recorder with SIGTERM, as systemd or the supervisor would, and checks that it
    /// exits with success.
    pub(crate) fn terminate_recorder(&mut self) {
        let pid = self.recorder.as_ref().unwrap().id() as i32;
        // SAFETY: sending a signal to our own child process.
        assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
        assert!(self.wait_recorder(Duration::from_secs(10)), "the recorder failed; log:\n{}", self.recorder_log());
    }

    /// Waits for the recorder to exit; returns whether it exited with success.
    fn wait_recorder(&mut self, timeout: Duration) -> bool {
        let child = self.recorder.as_mut().unwrap();
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if let Some(status) = child.try_wait().unwrap() {
                self.recorder = None;
                return status.success();
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("the recorder did not exit within {timeout:?}");
    }

    fn release_publishers(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        self.release.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            t.join().unwrap();
        }
    }

    pub(crate) fn recorder_log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        if let Some(mut child) = self.recorder.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        self.stop.store(true, Ordering::Relaxed);
        self.release.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.output);
        let _ = std::fs::remove_file(&self.log);
        let _ = self.deployment.remove_all_files();
    }
}

/// Waits until `pred` holds for the newest recorder stats, or `timeout` passes.
pub(crate) fn wait_stats(stats: &Subscriber<RecorderStats>, timeout: Duration, mut pred: impl FnMut(&RecorderStats) -> bool) -> Option<RecorderStats> {
    let deadline = Instant::now() + timeout;
    let mut last = None;
    while Instant::now() < deadline {
        if let Some(s) = stats.latest() {
            last = Some(*s);
        }
        if let Some(s) = last.filter(|s| pred(s)) {
            return Some(s);
        }
        stats.wait(Duration::from_millis(100));
    }
    None
}

fn lists_all_pulses(s: &RecorderStats) -> bool {
    PULSES.iter().all(|c| s.channel(c.spec.name).is_some())
}

/// Starts the recorder and the publishers, and lets them publish once the recorder has
/// subscribed to every pulse channel (their history is 0: earlier samples would never reach it).
fn start(fx: &mut Fixture, stats: &Subscriber<RecorderStats>, duration: Option<Duration>) -> Publishers {
    fx.start_recorder();
    let publishers = fx.start_publishers(duration);
    for _ in 0..PULSES.len() {
        publishers.ready.recv_timeout(Duration::from_secs(10)).expect("a publisher thread did not start");
    }
    let up = wait_stats(stats, Duration::from_secs(10), lists_all_pulses);
    assert!(up.is_some(), "the recorder never subscribed to all pulse channels; its log:\n{}", fx.recorder_log());
    for g in &publishers.go {
        g.send(()).unwrap();
    }
    publishers
}

/// Whether python3 can import `modules`, after `pip install`ing `packages` when it cannot.
/// `Err` says why not (no python3, or pip failed: the registry may be out of reach).
pub(crate) fn python_with(modules: &str, packages: &[&str]) -> Result<(), String> {
    let has = |args: &[&str]| Command::new("python3").args(args).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
    if !has(&["--version"]) {
        return Err("python3 is not installed".to_string());
    }
    let import = format!("import {modules}");
    if has(&["-c", &import]) {
        return Ok(());
    }
    let out = Command::new("python3").args(["-m", "pip", "install", "--quiet"]).args(packages).output().map_err(|e| format!("cannot run pip: {e}"))?;
    if out.status.success() && has(&["-c", &import]) {
        Ok(())
    } else {
        Err(format!("`python3 -m pip install {}` failed (is the package registry reachable?): {}", packages.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

/// The official Python reader's view of `path`, or why it cannot be had here.
fn python_counts(path: &Path) -> Result<serde_json::Value, String> {
    static READY: OnceLock<Result<(), String>> = OnceLock::new();
    READY.get_or_init(|| python_with("mcap", &["mcap"])).clone()?;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mcap_counts.py");
    let out = Command::new("python3").arg(script).arg(path).output().map_err(|e| format!("cannot run python3: {e}"))?;
    assert!(out.status.success(), "mcap_counts.py failed: {}", String::from_utf8_lossy(&out.stderr));
    Ok(serde_json::from_slice(&out.stdout).expect("mcap_counts.py prints JSON"))
}

/// Header sequence numbers of a channel as the crate's reader decoded them, in file order.
fn decoded_seqs(ch: &cairn_recorder::RecordedChannel) -> Vec<u64> {
    ch.messages.iter().map(|m| m.decoded.as_ref().expect("decoded")["header"]["seq"].as_u64().expect("a u64 seq")).collect()
}

/// Header sequence numbers of `topic` as the Python reader decoded them.
fn python_seqs(py: &serde_json::Value, topic: &str) -> BTreeSet<u64> {
    py["topics"][topic]["seqs"].as_array().map(|a| a.iter().filter_map(|v| v.as_u64()).collect()).unwrap_or_default()
}

#[test]
fn three_channels_for_ten_seconds_are_recorded_complete_and_read_back_by_both_readers() {
    let mut fx = Fixture::new("three");
    let rt = Runtime::new(fx.deployment.clone(), "rec-test").unwrap();
    let stats = rt.subscriber(&RECORDER_STATS).unwrap();
    let publishers = start(&mut fx, &stats, Some(Duration::from_secs(10)));
    let sent = publishers.sent(Duration::from_secs(20));
    let last = wait_stats(&stats, Duration::from_secs(10), |s| {
        PULSES.iter().zip(&sent).all(|(c, sent)| s.channel(c.spec.name).is_some_and(|st| st.received == sent.len() as u64))
    });
    let last = last.unwrap_or_else(|| panic!("the recorder stats never showed every sample received; log:\n{}", fx.recorder_log()));

    fx.terminate_recorder();
    fx.release_publishers();

    for (c, s) in PULSES.iter().zip(&sent) {
        let stat = last.channel(c.spec.name).unwrap();
        assert_eq!((stat.received, stat.written, stat.dropped), (s.len() as u64, s.len() as u64, 0), "{}", c.spec.name);
    }

    let rec = read_recording(&fx.output).unwrap();
    assert_eq!(rec.end, RecordingEnd::Complete);
    let mut figures = BTreeMap::new();
    for (c, s) in PULSES.iter().zip(&sent) {
        let ch = &rec.channels[c.spec.name];
        assert_eq!(decoded_seqs(ch), s.iter().map(|(q, _)| *q).collect::<Vec<_>>(), "{}: sequence numbers in the file", c.spec.name);
        let counters: Vec<u64> = ch.messages.iter().map(|m| m.decoded.as_ref().unwrap()["counter"].as_u64().unwrap()).collect();
        assert_eq!(counters, (1..=s.len() as u64).collect::<Vec<_>>());
        figures.insert(c.spec.name, (s.len(), ch.messages.len()));
    }
    println!("published vs read (crate reader): {figures:?}");
    assert!(rec.channels.contains_key(RECORDER_STATS.spec.name), "the recorder's own stats are recorded too");

    match python_counts(&fx.output) {
        Ok(py) => {
            assert_eq!(py["end"], "complete");
            for (c, s) in PULSES.iter().zip(&sent) {
                assert_eq!(py["topics"][c.spec.name]["count"].as_u64(), Some(s.len() as u64), "{} (python)", c.spec.name);
                assert_eq!(python_seqs(&py, c.spec.name), s.iter().map(|(q, _)| *q).collect(), "{} (python)", c.spec.name);
            }
            let py_counts: BTreeMap<&str, u64> = PULSES.iter().map(|c| (c.spec.name, py["topics"][c.spec.name]["count"].as_u64().unwrap())).collect();
            println!("python mcap reader counts: {py_counts:?}");
        }
        Err(why) => println!("SKIPPED the Python half: {why}"),
    }
}

#[test]
fn kill_9_after_five_seconds_loses_nothing_older_than_a_second_before_the_kill() {
    let mut fx = Fixture::new("kill");
    let rt = Runtime::new(fx.deployment.clone(), "rec-test").unwrap();
    let stats = rt.subscriber(&RECORDER_STATS).unwrap();
    let publishers = start(&mut fx, &stats, None);
    std::thread::sleep(Duration::from_secs(5));
    let kill_ns = monotonic_ns();
    fx.recorder.as_mut().unwrap().kill().unwrap();
    assert!(!fx.wait_recorder(Duration::from_secs(5)), "SIGKILL cannot end in success");
    fx.stop.store(true, Ordering::Relaxed);
    let sent = publishers.sent(Duration::from_secs(5));
    fx.release_publishers();

    // Bound: every sample stamped more than 1 s before the kill is in the file.
    let bound_ns = kill_ns - 1_000_000_000;
    let rec = read_recording(&fx.output).unwrap();
    assert!(matches!(rec.end, RecordingEnd::Truncated { .. } | RecordingEnd::SummaryDamaged { .. }), "a killed recorder leaves no footer: {:?}", rec.end);
    let python = python_counts(&fx.output);
    let mut figures = Vec::new();
    for (c, s) in PULSES.iter().zip(&sent) {
        let required: BTreeSet<u64> = s.iter().filter(|(_, stamp)| *stamp < bound_ns).map(|(q, _)| *q).collect();
        let before_kill = s.iter().filter(|(_, stamp)| *stamp < kill_ns).count();
        let ch = &rec.channels[c.spec.name];
        let in_file: BTreeSet<u64> = decoded_seqs(ch).into_iter().collect();
        let missing: Vec<u64> = required.difference(&in_file).copied().collect();
        assert!(missing.is_empty(), "{}: {} samples older than 1 s before the kill are missing: {missing:?}", c.spec.name, missing.len());
        let newest = ch.messages.iter().map(|m| m.publish_time_ns).max().unwrap_or(0);
        figures.push(format!(
            "{}: sent before kill {before_kill}, required {}, in file {}, lost {} (newest kept {:.0} ms before the kill)",
            c.spec.name,
            required.len(),
            in_file.len(),
            before_kill - in_file.len(),
            (kill_ns - newest) as f64 / 1e6
        ));
        if let Ok(py) = &python {
            let py_seqs = python_seqs(py, c.spec.name);
            assert!(required.is_subset(&py_seqs), "{} (python): samples older than 1 s before the kill are missing", c.spec.name);
            assert_eq!(py_seqs, in_file, "{}: both readers see the same samples", c.spec.name);
        }
    }
    println!("crate reader ended: {:?}\n{}", rec.end, figures.join("\n"));
    match python {
        Ok(py) => println!("python reader ended: {}", py["end"]),
        Err(why) => println!("SKIPPED the Python half: {why}"),
    }
}

#[test]
fn a_channel_outside_the_registry_is_recorded_and_an_unknown_type_is_reported_once() {
    use cairn_runtime::iceoryx2::prelude::ServiceName;
    use shared_types::{ChannelSpec, Sample};

    let mut fx = Fixture::new("found");
    let rt = Runtime::new(fx.deployment.clone(), "rec-test").unwrap();
    let stats = rt.subscriber(&RECORDER_STATS).unwrap();
    let extra = ChannelSpec { name: "lab/extra_pulse", type_name: Pulse::TYPE_NAME, rate_hz: 0.0, deadline_ns: 0, history: 0, buffer: 64, description: "" };
    let mut extra_pub = rt.publisher_for_spec::<Pulse>(extra).unwrap();
    // A payload no Cairn build describes: a bare u64.
    let raw = rt.node().service_builder(&ServiceName::new("lab/raw_u64").unwrap()).publish_subscribe::<u64>().open_or_create().unwrap();
    let _raw_pub = raw.publisher_builder().create().unwrap();

    fx.start_recorder();
    let up = wait_stats(&stats, Duration::from_secs(10), |s| s.channel(extra.name).is_some());
    assert!(up.is_some(), "the recorder never subscribed to {}; log:\n{}", extra.name, fx.recorder_log());
    for i in 0..50u64 {
        extra_pub.publish(|p| p.counter = i + 1).unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let got = wait_stats(&stats, Duration::from_secs(5), |s| s.channel(extra.name).is_some_and(|c| c.received == 50));
    assert!(got.is_some(), "not every sample of {} was received; log:\n{}", extra.name, fx.recorder_log());
    fx.terminate_recorder();

    let rec = read_recording(&fx.output).unwrap();
    let ch = &rec.channels[extra.name];
    assert_eq!(ch.messages.len(), 50);
    assert_eq!((ch.metadata["source"].as_str(), ch.metadata["history"].as_str(), ch.metadata["buffer"].as_str()), ("discovered", "0", "64"));
    assert!(!rec.channels.contains_key("lab/raw_u64"));
    let notes: Vec<_> = rec.metadata.iter().filter(|(name, _)| name == "cairn.unrecorded_service").map(|(_, m)| m).collect();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert_eq!((notes[0]["service"].as_str(), notes[0]["reason"].as_str()), ("lab/raw_u64", "unknown type"));
    let log = fx.recorder_log();
    assert_eq!(log.matches("not recorded").count(), 1, "reported once:\n{log}");
}
