//! The recording loop: the shell around [`RecordingWriter`] that owns the shared memory.
//!
//! One thread, one iceoryx2 node. It sleeps in a `WaitSet` on one listener per recorded channel
//! plus an interval at the discovery period, and wakes for whichever comes first: a sample, the
//! open chunk's flush deadline, the stats period, a discovery scan, the end of the run. Each
//! wake drains every subscriber (so a channel whose publisher never notifies is still read at
//! the discovery period) and stamps each sample with its receive time. Each sample is written
//! raw first; then, for a viewer source, the [`Viewer`] converts it and its messages are
//! written beside it, in the same wake (the conversion costs microseconds for the 1 kHz
//! sources, under a millisecond for a sweep, a map or the regions, as
//! `viewer::tests::per_sample_conversion_cost_is_printed` measures).
//!
//! The `WaitSet` borrows the subscribers whose listeners it watches (they are read through
//! `&self`), so a new channel cannot be added while it waits: discovery only decides what to
//! open, the loop then leaves the `WaitSet`, opens the new subscribers and builds a new one.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Duration;

use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{monotonic_ns, AnySubscriber, Deployment, PublisherOpenError, Runtime, RuntimeInitError};
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError, WaitSetRunError};
use shared_types::{channels, ChannelSpec, Header};

use crate::discovery::{self, Plan, ServicesListError};
use crate::format::ChannelSource;
use crate::viewer::{topics, RobotFramesError, Source, Viewer, ViewerCounts, ViewerSettings};
use crate::writer::{ChannelCounts, RecordedChannelInfo, RecordingWriteError, RecordingWriter, ViewerWriteCounts, WriterSettings};
use crate::RecorderConfig;

/// How often a progress line is logged, ns.
const PROGRESS_PERIOD_NS: u64 = 5_000_000_000;

/// What a recording run needs.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// File, periods, compression.
    pub config: RecorderConfig,
    /// The deployment whose channels are recorded.
    pub deployment: Deployment,
    /// iceoryx2 node name. Default `recorder`.
    pub node_name: String,
    /// Stop after this long; `None` runs until shutdown is requested.
    pub duration: Option<Duration>,
    /// Publish counts on `recorder/stats`. Default true; an ad-hoc recording next to the
    /// recorder service (`cairn record`) turns it off so the channel has one writer.
    pub publish_stats: bool,
}

impl RecordOptions {
    /// Options recording `deployment` with `config`, as the `cairn-recorder` service does.
    pub fn new(deployment: Deployment, config: RecorderConfig) -> Self {
        Self { config, deployment, node_name: "recorder".to_string(), duration: None, publish_stats: true }
    }
}

/// A service that was found but is not recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnrecordedService {
    /// Service name.
    pub name: String,
    /// Payload type name.
    pub type_name: String,
    /// Why not: an unknown type, or the reason the subscriber could not be opened.
    pub reason: String,
}

/// What a run recorded.
#[derive(Debug, Clone)]
pub struct RecordSummary {
    /// The file written.
    pub path: PathBuf,
    /// Recorded channels with their final counts, in the order they were found.
    pub channels: Vec<RecordedChannelInfo>,
    /// Services found but not recorded (each reported once).
    pub unrecorded: Vec<UnrecordedService>,
    /// Size of the finished file, bytes.
    pub bytes_written: u64,
    /// Chunks flushed to disk.
    pub flushes: u64,
    /// Length of the run, s.
    pub duration_s: f64,
    /// What the viewer channels got, when they were on.
    pub viewer: Option<ViewerSummary>,
}

/// What the viewer channels of a run got.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewerSummary {
    /// Per source: converted, decimated, skipped.
    pub counts: ViewerCounts,
    /// Messages written and failed.
    pub written: ViewerWriteCounts,
}

impl RecordSummary {
    /// The counts of all channels together.
    pub fn total(&self) -> ChannelCounts {
        ChannelCounts::total(self.channels.iter().map(|c| &c.counts))
    }
}

/// A recording run failed. Failures to record a single channel or sample are not errors: they
/// are counted and reported in the [`RecordSummary`] and on `recorder/stats`.
#[derive(Debug, thiserror::Error)]
pub enum RecorderRunError {
    /// The node could not join the deployment.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// `foxglove.robot_config` (or `--robot`) names no loadable robot.
    #[error("cannot load the robot for the viewer channels: {0}")]
    Robot(#[from] cairn_robots::config::RobotLoadError),
    /// The robot's config and model disagree on a joint.
    #[error("cannot use the robot for the viewer channels: {0}")]
    RobotFrames(#[from] RobotFramesError),
    /// The output file could not be created.
    #[error("cannot create {path}: {source}")]
    CreateFile {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The output file existed and could not be renamed out of the way.
    #[error("cannot keep the existing {path} (renaming it to a free `.N` name): {source}")]
    KeepExisting {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Starting or finishing the MCAP file failed.
    #[error("recording to {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        source: RecordingWriteError,
    },
    /// The finished file could not be written out to disk.
    #[error("cannot close {path}: {source}")]
    CloseFile {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The stats publisher could not be opened.
    #[error(transparent)]
    StatsChannel(#[from] PublisherOpenError),
    /// The deployment's services could not be listed.
    #[error(transparent)]
    Discovery(#[from] ServicesListError),
    /// iceoryx2 could not create the `WaitSet`.
    #[error("cannot create the wait set: {0}")]
    WaitSetCreate(WaitSetCreateError),
    /// The discovery interval or a channel's listener could not be attached to the `WaitSet`.
    #[error("cannot attach {what} to the wait set: {source}")]
    WaitSetAttach {
        /// The discovery interval, or the channel.
        what: &'static str,
        /// iceoryx2's reason.
        source: WaitSetAttachmentError,
    },
    /// A recorded channel was opened without a listener, so it could never wake the recorder.
    #[error("`{channel}` was opened without a listener")]
    NoListener {
        /// The channel.
        channel: &'static str,
    },
    /// Waiting on the `WaitSet` failed.
    #[error("waiting for samples failed: {0}")]
    Wait(WaitSetRunError),
}

impl ClassifyExit for RecorderRunError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Runtime(e) => e.exit_class(),
            // `output_path` names a file that cannot be created (a missing directory, no
            // permission): the configuration's to fix.
            Self::CreateFile { .. } | Self::KeepExisting { .. } => ExitClass::Config,
            // A robot path or robot files that do not load: also the configuration's to fix.
            Self::Robot(_) | Self::RobotFrames(_) => ExitClass::Config,
            _ => ExitClass::Runtime,
        }
    }
}

/// What discovery has seen. The subscribers themselves are kept apart, index for index with
/// the writer's channels, because the `WaitSet` borrows them while this is updated.
struct Found {
    /// Every service name already recorded or reported as unknown.
    handled: BTreeSet<String>,
    /// Services whose subscriber could not be opened, by name, with the spec retried at every
    /// scan (kept, so a discovered channel's leaked name is not leaked again).
    failed: BTreeMap<String, (ChannelSpec, ChannelSource, UnrecordedService)>,
    unknown: Vec<UnrecordedService>,
}

impl Found {
    /// Every registry channel but the synthetic `test/` and `bench/` ones, marked handled (see
    /// `RecorderConfig::subscribe_registry_at_start`).
    fn take_registry(&mut self) -> Vec<(ChannelSpec, ChannelSource)> {
        let specs = shared_types::channels::ALL.iter().filter(|c| !c.name.starts_with("test/") && !c.name.starts_with("bench/"));
        specs.filter(|c| self.handled.insert(c.name.to_string())).map(|c| (**c, ChannelSource::Registry)).collect()
    }
}

/// What the loop does next, with time injected: pure, so the schedule is testable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Schedule {
    next_stats_ns: u64,
    next_discovery_ns: u64,
    next_progress_ns: u64,
    stop_ns: Option<u64>,
}

impl Schedule {
    /// How long the `WaitSet` may sleep at `now_ns`, given the writer's flush deadline.
    fn timeout(&self, now_ns: u64, flush_deadline_ns: Option<u64>) -> Duration {
        let next = [Some(self.next_stats_ns), Some(self.next_discovery_ns), flush_deadline_ns, self.stop_ns].into_iter().flatten().min();
        Duration::from_nanos(next.unwrap_or(now_ns).saturating_sub(now_ns))
    }
}

/// The next deadline of a periodic task that was due at `due_ns` and ran at `now_ns`: one
/// period on, or one period from now after a stall (no burst of catch-up runs).
fn next_period(due_ns: u64, period_ns: u64, now_ns: u64) -> u64 {
    let next = due_ns + period_ns;
    if next <= now_ns { now_ns + period_ns } else { next }
}

fn unix_now_ns() -> u128 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0)
}

/// Records every publish-subscribe channel of `options.deployment` to `options.config.output_path`
/// until `shutdown` is requested or `options.duration` has passed, then finishes the file.
pub fn run(options: &RecordOptions, shutdown: &Shutdown) -> Result<RecordSummary, RecorderRunError> {
    let mut rec = Recording::start(options)?;
    let mut subs = Subscribers::default();
    let mut to_open: Vec<(ChannelSpec, ChannelSource)> = if options.config.subscribe_registry_at_start { rec.found.take_registry() } else { Vec::new() };
    loop {
        // Channels found by the last scan join before the next WaitSet is built.
        let added = open_channels(&rec.runtime, &mut rec.writer, &mut rec.found, &mut subs, to_open.drain(..), monotonic_ns()).map_err(write_error(&rec.path))?;
        if added {
            publish_stats(&mut rec.stats_pub, &rec.writer, &rec.path);
        }
        match rec.record_until_rescan(&subs, shutdown)? {
            LoopExit::Stop => break,
            LoopExit::Open(found) => to_open = found,
        }
    }
    rec.finish(subs)
}

/// Channel metadata by viewer topic.
type TopicMetadata = BTreeMap<&'static str, BTreeMap<String, String>>;

/// The open subscribers, and the viewer source of each (index for index).
#[derive(Default)]
struct Subscribers {
    subs: Vec<Box<dyn AnySubscriber>>,
    sources: Vec<Option<Source>>,
}

/// What the loop has already said once, so a full disk or a stream of bad samples does not
/// flood the log.
#[derive(Default)]
struct Warned {
    write: bool,
    viewer_write: bool,
    skipped: BTreeSet<Source>,
}

/// Why [`Recording::record_until_rescan`] returned.
enum LoopExit {
    /// Shutdown was requested or the run's duration has passed.
    Stop,
    /// Discovery found these channels: open them and build a new `WaitSet`.
    Open(Vec<(ChannelSpec, ChannelSource)>),
}

/// The error of starting or finishing the MCAP file at `path`.
fn write_error(path: &std::path::Path) -> impl Fn(RecordingWriteError) -> RecorderRunError + '_ {
    |source| RecorderRunError::Write { path: path.to_path_buf(), source }
}

/// What a recording run owns apart from its subscribers (which a `WaitSet` borrows while this
/// is updated).
struct Recording<'a> {
    cfg: &'a RecorderConfig,
    path: PathBuf,
    writer: RecordingWriter<BufWriter<File>>,
    stats_pub: Option<cairn_runtime::Publisher<shared_types::RecorderStats>>,
    start_ns: u64,
    found: Found,
    sched: Schedule,
    /// The Foxglove converter, when `[foxglove] enabled`.
    viewer: Option<Viewer>,
    /// The channel metadata of each viewer topic, computed once (the writer needs it while
    /// the viewer is busy converting).
    viewer_meta: TopicMetadata,
    warned: Warned,
    // Under systemd with `WatchdogSec=` the loop pings the watchdog; elsewhere a no-op.
    systemd: Systemd,
    // Last, so that it is dropped after the publisher and the subscribers it opened.
    runtime: Runtime,
}

impl<'a> Recording<'a> {
    /// Joins the deployment, creates the file and starts the MCAP writer.
    fn start(options: &'a RecordOptions) -> Result<Self, RecorderRunError> {
        let cfg = &options.config;
        let path = cfg.output_path.clone();
        let runtime = Runtime::new(options.deployment.clone(), &options.node_name)?;
        if let Some(kept) = keep_existing(&path).map_err(|source| RecorderRunError::KeepExisting { path: path.clone(), source })? {
            tracing::warn!(path = %path.display(), kept = %kept.display(), "the output file existed (a restart?): kept it under a new name");
        }
        let file = File::create(&path).map_err(|source| RecorderRunError::CreateFile { path: path.clone(), source })?;
        let settings = WriterSettings { flush_period_ns: cfg.flush_period_ns(), compression_level: cfg.compression_level, chunk_size_bytes: cfg.chunk_size_bytes };
        let start_ns = monotonic_ns();
        let writer = RecordingWriter::create(BufWriter::new(file), settings, start_ns, unix_now_ns()).map_err(write_error(&path))?;
        let stats_pub = if options.publish_stats { Some(runtime.publisher(&channels::RECORDER_STATS)?) } else { None };
        let viewer = start_viewer(cfg)?;
        let viewer_meta = viewer.as_ref().map(|v| topics::ALL.iter().map(|t| (t.topic, v.metadata(t))).collect()).unwrap_or_default();
        tracing::info!(path = %path.display(), deployment = options.deployment.name(), "recording");
        let found = Found { handled: BTreeSet::new(), failed: BTreeMap::new(), unknown: Vec::new() };
        let sched = Schedule {
            next_stats_ns: start_ns + cfg.stats_period_ns(),
            next_discovery_ns: start_ns,
            next_progress_ns: start_ns + PROGRESS_PERIOD_NS,
            stop_ns: options.duration.map(|d| start_ns + d.as_nanos() as u64),
        };
        Ok(Self { cfg, path, writer, stats_pub, start_ns, found, sched, viewer, viewer_meta, warned: Warned::default(), systemd: Systemd::from_env(), runtime })
    }

    /// Sleeps in a `WaitSet` on the listeners of `subs` and the discovery interval, recording
    /// what each wake brings, until the run ends or discovery finds channels to open.
    fn record_until_rescan(&mut self, subs: &Subscribers, shutdown: &Shutdown) -> Result<LoopExit, RecorderRunError> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(RecorderRunError::WaitSetCreate)?;
        let _tick = waitset
            .attach_interval(Duration::from_nanos(self.cfg.discovery_period_ns()))
            .map_err(|source| RecorderRunError::WaitSetAttach { what: "the discovery interval", source })?;
        let guards = subs
            .subs
            .iter()
            .map(|s| {
                let channel = s.spec().name;
                let l = s.listener().ok_or(RecorderRunError::NoListener { channel })?;
                waitset.attach_notification(l).map_err(|source| RecorderRunError::WaitSetAttach { what: channel, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut fired: Vec<usize> = Vec::with_capacity(guards.len());
        loop {
            let timeout = self.sched.timeout(monotonic_ns(), self.writer.flush_deadline_ns());
            fired.clear();
            let woke = waitset.wait_and_process_once_with_timeout(
                |id| {
                    fired.extend(guards.iter().enumerate().filter(|(_, g)| id.has_event_from(g)).map(|(i, _)| i));
                    CallbackProgression::Continue
                },
                timeout,
            );
            woke.map_err(RecorderRunError::Wait)?;
            // An unconsumed wake-up would leave its listener readable and the WaitSet spinning.
            for &i in &fired {
                subs.subs[i].drain_wakeups();
            }
            self.drain_all(subs);
            if let Some(exit) = self.run_due_tasks(monotonic_ns(), shutdown)? {
                return Ok(exit);
            }
        }
    }

    /// After a wake at `now`: the watchdog, then whichever of flush, stats, progress, the end of
    /// the run and discovery is due. Returns why the `WaitSet` must be left, if it must.
    fn run_due_tasks(&mut self, now: u64, shutdown: &Shutdown) -> Result<Option<LoopExit>, RecorderRunError> {
        let cfg = self.cfg;
        self.systemd.keep_alive(now);
        if self.writer.flush_due(now) {
            if let Err(e) = self.writer.flush(now) {
                tracing::error!("flush failed: {e}");
            }
        }
        let sched = &mut self.sched;
        if now >= sched.next_stats_ns {
            sched.next_stats_ns = next_period(sched.next_stats_ns, cfg.stats_period_ns(), now);
            publish_stats(&mut self.stats_pub, &self.writer, &self.path);
        }
        if now >= sched.next_progress_ns {
            sched.next_progress_ns = next_period(sched.next_progress_ns, PROGRESS_PERIOD_NS, now);
            log_progress(&self.writer, now - self.start_ns);
        }
        if shutdown.requested() || sched.stop_ns.is_some_and(|t| now >= t) {
            return Ok(Some(LoopExit::Stop));
        }
        if now >= sched.next_discovery_ns {
            sched.next_discovery_ns = next_period(sched.next_discovery_ns, cfg.discovery_period_ns(), now);
            let to_open = discover(&self.runtime, &mut self.writer, &mut self.found, now)?;
            if !to_open.is_empty() {
                return Ok(Some(LoopExit::Open(to_open)));
            }
        }
        Ok(None)
    }

    /// Records what arrived since the last wake-up, writes the summary and footer, syncs the
    /// file and logs what the run recorded.
    fn finish(mut self, subs: Subscribers) -> Result<RecordSummary, RecorderRunError> {
        self.drain_all(&subs);
        let viewer = self.viewer.as_ref().map(|v| ViewerSummary { counts: v.counts().clone(), written: self.writer.viewer_counts() });
        let path = self.path;
        let channels = self.writer.channels().to_vec();
        let flushes = self.writer.flushes();
        let out = self.writer.finish().map_err(write_error(&path))?;
        let file = out.into_inner().map_err(|e| RecorderRunError::CloseFile { path: path.clone(), source: e.into_error() })?;
        file.sync_all().map_err(|source| RecorderRunError::CloseFile { path: path.clone(), source })?;
        let bytes_written = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let mut unrecorded = self.found.unknown;
        unrecorded.extend(self.found.failed.into_values().map(|(_, _, u)| u));
        let summary = RecordSummary { path, channels, unrecorded, bytes_written, flushes, duration_s: (monotonic_ns() - self.start_ns) as f64 / 1e9, viewer };
        tracing::info!(
            path = %summary.path.display(),
            channels = summary.channels.len(),
            written = summary.total().written,
            dropped = summary.total().dropped(),
            unrecorded = summary.unrecorded.len(),
            bytes = summary.bytes_written,
            "recording finished"
        );
        if let Some(v) = &summary.viewer {
            tracing::info!(messages = v.written.written, bytes = v.written.bytes, failed = v.written.failed, skipped = v.counts.skipped(), "viewer channels");
        }
        // The subscribers go before the node that opened them.
        drop(subs);
        Ok(summary)
    }
}

impl Recording<'_> {
    /// Drains every subscriber into the writer, each raw sample first and then what the viewer
    /// makes of it, and refreshes the loss counts.
    fn drain_all(&mut self, subs: &Subscribers) {
        let (writer, warned, meta) = (&mut self.writer, &mut self.warned, &self.viewer_meta);
        for (i, (sub, source)) in subs.subs.iter().zip(&subs.sources).enumerate() {
            let mut viewer = self.viewer.as_mut().zip(*source);
            let mut sink = |header: &Header, bytes: &[u8]| {
                let now = monotonic_ns();
                if let Err(e) = writer.record(i, header, bytes, now) {
                    // Counted per sample; said once, or a full disk would flood the log.
                    if !std::mem::replace(&mut warned.write, true) {
                        tracing::error!("writing a sample failed, further failures are only counted: {e}");
                    }
                }
                if let Some((viewer, source)) = viewer.as_mut() {
                    convert(viewer, *source, writer, warned, meta, bytes, now);
                }
            };
            while sub.receive_raw(&mut sink) {}
            // Sequence jumps of a writer, and samples refused by `validate()`.
            let stats = sub.stats();
            writer.set_lost_before_receive(i, stats.gaps + stats.invalid);
        }
    }
}

/// Hands one raw sample of `source` to the viewer and writes what it makes.
fn convert(viewer: &mut Viewer, source: Source, writer: &mut RecordingWriter<BufWriter<File>>, warned: &mut Warned, meta: &TopicMetadata, bytes: &[u8], now: u64) {
    let mut out = |msg: &crate::viewer::ViewerMessage<'_>| {
        if let Err(e) = writer.record_viewer(msg, |t| meta.get(t.topic).cloned().unwrap_or_default()) {
            if !std::mem::replace(&mut warned.viewer_write, true) {
                tracing::error!("writing a viewer message failed, further failures are only counted: {e}");
            }
        }
    };
    if let Err(e) = viewer.convert(source, bytes, now, &mut out) {
        if warned.skipped.insert(source) {
            tracing::warn!(channel = source.channel().name, "a sample gave no viewer message, further ones are only counted: {e}");
        }
    }
}

/// Loads the robot named by `[foxglove] robot_config` and builds the viewer, when enabled.
fn start_viewer(cfg: &RecorderConfig) -> Result<Option<Viewer>, RecorderRunError> {
    let fx = &cfg.foxglove;
    if !fx.enabled {
        return Ok(None);
    }
    let robot = fx.robot_config.as_deref().map(|p| cairn_robots::config::load_robot(p, None)).transpose()?;
    let viewer = Viewer::new(ViewerSettings::from(fx), robot.as_ref())?;
    match viewer.robot() {
        Some(r) => tracing::info!(robot = r.robot_name(), links = r.link_names().count(), rate_hz = fx.rate_hz, "viewer channels on"),
        None => tracing::info!(rate_hz = fx.rate_hz, "viewer channels on, without a robot: no link frames"),
    }
    Ok(Some(viewer))
}

/// Lists the services and returns those to open now; unknown types are reported once.
fn discover(
    runtime: &Runtime,
    writer: &mut RecordingWriter<BufWriter<File>>,
    found: &mut Found,
    now_ns: u64,
) -> Result<Vec<(ChannelSpec, ChannelSource)>, RecorderRunError> {
    let mut to_open = Vec::new();
    for service in discovery::list_services(runtime.deployment().config())? {
        if found.handled.contains(&service.name) {
            continue;
        }
        if let Some((spec, source, _)) = found.failed.get(&service.name) {
            found.handled.insert(service.name.clone());
            to_open.push((*spec, *source));
            continue;
        }
        match discovery::classify(&service) {
            Plan::Record { spec, source } => {
                found.handled.insert(service.name.clone());
                to_open.push((spec, source));
            }
            Plan::UnknownType => {
                tracing::warn!(service = %service.name, type_name = %service.type_name, "not recorded: this build does not know the type");
                found.handled.insert(service.name.clone());
                let reason = "unknown type".to_string();
                if let Err(e) = writer.note_unrecorded(&service.name, &service.type_name, &reason, now_ns) {
                    tracing::error!("cannot note the unrecorded service in the file: {e}");
                }
                found.unknown.push(UnrecordedService { name: service.name, type_name: service.type_name, reason });
            }
        }
    }
    Ok(to_open)
}

/// Renames an existing `path` (`run.mcap`) to the first free `run.N.mcap` (N from 1), so a
/// recorder restarted onto the same output (systemd, the supervisor) never destroys the
/// recording of the instance before it; returns the new name. Nothing to do (`None`) when
/// `path` does not exist.
pub fn keep_existing(path: &Path) -> std::io::Result<Option<PathBuf>> {
    if !path.try_exists()? {
        return Ok(None);
    }
    let stem = path.file_stem().map_or_else(Default::default, |s| s.to_string_lossy().into_owned());
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    for n in 1..=u32::MAX {
        let kept = path.with_file_name(format!("{stem}.{n}{ext}"));
        if !kept.try_exists()? {
            std::fs::rename(path, &kept)?;
            return Ok(Some(kept));
        }
    }
    Err(std::io::Error::new(std::io::ErrorKind::AlreadyExists, "every `.N` name is taken"))
}

/// Opens a subscriber and a listener for each planned channel and adds it to the file. A
/// channel that cannot be opened is reported once and retried at the next scan. Returns whether
/// any channel was added.
fn open_channels(
    runtime: &Runtime,
    writer: &mut RecordingWriter<BufWriter<File>>,
    found: &mut Found,
    subs: &mut Subscribers,
    plans: impl Iterator<Item = (ChannelSpec, ChannelSource)>,
    now_ns: u64,
) -> Result<bool, RecordingWriteError> {
    let mut added = false;
    for (spec, source) in plans {
        match runtime.any_subscriber(spec, spec.buffer) {
            Ok(sub) => {
                writer.add_channel(&spec, source)?;
                subs.subs.push(sub);
                subs.sources.push(Source::of(&spec));
                found.failed.remove(spec.name);
                added = true;
                tracing::info!(channel = spec.name, type_name = spec.type_name, source = source.as_str(), buffer = spec.buffer, "recording channel");
            }
            Err(e) => {
                // Let the next scan try again.
                found.handled.remove(spec.name);
                if !found.failed.contains_key(spec.name) {
                    tracing::warn!("not recorded for now: {e}");
                    let reason = e.to_string();
                    if let Err(e) = writer.note_unrecorded(spec.name, spec.type_name, &reason, now_ns) {
                        tracing::error!("cannot note the unrecorded service in the file: {e}");
                    }
                    let unrecorded = UnrecordedService { name: spec.name.to_string(), type_name: spec.type_name.to_string(), reason };
                    found.failed.insert(spec.name.to_string(), (spec, source, unrecorded));
                }
            }
        }
    }
    Ok(added)
}

fn publish_stats(publisher: &mut Option<cairn_runtime::Publisher<shared_types::RecorderStats>>, writer: &RecordingWriter<BufWriter<File>>, path: &std::path::Path) {
    let Some(publisher) = publisher else { return };
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    if let Err(e) = publisher.publish(|s| writer.fill_stats(bytes, s)) {
        tracing::warn!("cannot publish recorder stats: {e}");
    }
}

fn log_progress(writer: &RecordingWriter<BufWriter<File>>, elapsed_ns: u64) {
    let chans = writer.channels();
    let t = ChannelCounts::total(chans.iter().map(|c| &c.counts));
    tracing::info!(elapsed_s = elapsed_ns / 1_000_000_000, channels = chans.len(), written = t.written, dropped = t.dropped(), flushes = writer.flushes(), "recording");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_sleeps_until_the_earliest_deadline() {
        let s = Schedule { next_stats_ns: 1_000, next_discovery_ns: 400, next_progress_ns: 5_000, stop_ns: None };
        assert_eq!(s.timeout(100, None), Duration::from_nanos(300));
        assert_eq!(s.timeout(100, Some(250)), Duration::from_nanos(150));
        assert_eq!(s.timeout(500, None), Duration::ZERO);
    }

    #[test]
    fn a_stalled_periodic_task_runs_once_and_not_in_a_burst() {
        assert_eq!(next_period(1_000, 100, 1_050), 1_100);
        assert_eq!(next_period(1_000, 100, 1_950), 2_050);
    }

    #[test]
    fn an_existing_output_is_kept_under_the_first_free_number_and_a_new_one_is_left_alone() {
        let dir = std::env::temp_dir().join(format!("cairn-keep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("run.mcap");
        assert_eq!(keep_existing(&out).unwrap(), None, "nothing to keep");
        for (n, text) in [(1, "first"), (2, "second")] {
            std::fs::write(&out, text).unwrap();
            let kept = keep_existing(&out).unwrap().unwrap();
            assert_eq!(kept, dir.join(format!("run.{n}.mcap")));
            assert_eq!(std::fs::read_to_string(&kept).unwrap(), text);
            assert!(!out.exists());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
