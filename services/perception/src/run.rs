//! The perception process's shell: reads sweeps and the estimator's states, runs the pipeline
//! on each sweep, publishes the regions, the height map and a status sample.
//!
//! A sweep is placed with the estimator's base pose at the sweep's stamp times the sensor
//! mount (or with the cloud's own pose, `sensor.pose_source = "cloud"`). A sweep that cannot be
//! used (refused by the sample's validation: NaN points, a length over capacity, a non-unit
//! quaternion; or without an estimator pose near its stamp; or rejected by the pipeline) is
//! reported in the status with the reason, and nothing is published from it; the process goes
//! on with the next. Every regions sample also holds the stance the robot first stood on
//! ([`crate::stance`]), and carries the sweep's stamp.

use std::path::Path;
use std::time::{Duration, Instant};

use cairn_runtime::clock::monotonic_ns;
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{Publisher, Runtime, RuntimeInitError, Subscriber, PublisherOpenError, SubscriberOpenError, Wake};
use nalgebra::Vector3;
use shared_types::channels::{ESTIMATOR_STATE, HEIGHT_MAP, PERCEPTION_STATUS, PLANAR_REGIONS, POINT_CLOUD};
use shared_types::{EstimatorState, HeightMap, PerceptionStatus, PlanarRegions, PointCloud};
use tracing::{info, warn};

use crate::config::{PerceptionConfig, PerceptionConfigError, PoseSource};
use crate::filter::Body;
use crate::pipeline::{isometry_of, Perception, Sweep, SweepReport};
use crate::pose_history::PoseHistory;
use crate::localise::RegistrationRefused;
use crate::stance::{append_stance, StanceSeeder};

/// Why the perception process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionRunError {
    /// The config file is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The deployment could not be joined.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// An output channel could not be opened.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// An input channel could not be opened.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// The settings contradict each other.
    #[error(transparent)]
    Settings(#[from] PerceptionConfigError),
}

impl ClassifyExit for PerceptionRunError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Config(_) | Self::Settings(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Publisher(_) | Self::Subscriber(_) | Self::Signals(_) => ExitClass::Runtime,
        }
    }
}

/// What a run did, for the log.
#[derive(Debug, Clone, Copy, Default)]
pub struct PerceptionRunSummary {
    /// Sweeps integrated.
    pub sweeps: u64,
    /// Sweeps rejected.
    pub rejected: u64,
    /// Samples that could not be published.
    pub publish_errors: u64,
}

/// Loads `config_path`, joins the deployment of `CAIRN_DEPLOYMENT` and perceives until SIGTERM.
pub fn run_perception_process(config_path: &Path) -> Result<PerceptionRunSummary, PerceptionRunError> {
    let config = PerceptionConfig::load(config_path)?;
    let shutdown = Shutdown::install().map_err(PerceptionRunError::Signals)?;
    let runtime = Runtime::from_env("perception")?;
    let perception = Perception::new(&config)?;
    info!("perception ready: {} m cells, pose from {:?}", config.map.resolution_m, config.sensor.pose_source);
    run(&runtime, perception, &shutdown)
}

struct Channels {
    clouds: Subscriber<PointCloud>,
    estimates: Subscriber<EstimatorState>,
    regions: Publisher<PlanarRegions>,
    height_map: Publisher<HeightMap>,
    status: Publisher<PerceptionStatus>,
}

/// What the loop carries between sweeps.
struct Loop {
    perception: Perception,
    history: PoseHistory,
    status: PerceptionStatus,
    recent: [u64; 5],
    invalid_seen: u64,
    summary: PerceptionRunSummary,
    last_base: Option<Body>,
    /// The stance region added to every regions sample.
    stance: StanceSeeder,
    /// Stamp of the first estimate that stood: sweeps stamped before it are not placed.
    stood_at_ns: Option<u64>,
}

/// Runs `perception` on the channels of `runtime` until `shutdown`.
pub fn run(runtime: &Runtime, perception: Perception, shutdown: &Shutdown) -> Result<PerceptionRunSummary, PerceptionRunError> {
    let mut ch = Channels {
        clouds: runtime.subscriber_with(&POINT_CLOUD, POINT_CLOUD.spec.buffer, Wake::OnPublish)?,
        estimates: runtime.subscriber_with(&ESTIMATOR_STATE, ESTIMATOR_STATE.spec.buffer, Wake::Poll)?,
        regions: runtime.publisher(&PLANAR_REGIONS)?,
        height_map: runtime.publisher(&HEIGHT_MAP)?,
        status: runtime.publisher(&PERCEPTION_STATUS)?,
    };
    let mut systemd = Systemd::from_env();
    systemd.ready();
    let stance = StanceSeeder::new(perception.config().stance.clone());
    let mut l = Loop { stance, stood_at_ns: None, perception, history: PoseHistory::default(), status: bytemuck::Zeroable::zeroed(), recent: [0; 5], invalid_seen: 0, summary: PerceptionRunSummary::default(), last_base: None };
    let mut last_status = Instant::now();
    while !shutdown.requested() {
        // Short waits: the estimator's queue (256 samples at 1 kHz) is drained between them.
        ch.clouds.wait(Duration::from_millis(20));
        l.drain_estimates(&ch.estimates);
        while let Some(cloud) = ch.clouds.receive() {
            l.on_cloud(&cloud, &mut ch);
            last_status = Instant::now();
        }
        // The subscriber refuses invalid samples as it receives; each is reported.
        let stats = ch.clouds.stats();
        if stats.invalid > l.invalid_seen {
            l.invalid_seen = stats.invalid;
            let why = stats.last_invalid.map_or_else(|| "invalid sample".to_string(), |e| e.to_string());
            l.rejected(&format!("sensors/point_cloud sample refused: {why}"), 0, &mut ch);
            last_status = Instant::now();
        }
        if last_status.elapsed() >= Duration::from_secs(1) {
            l.publish_status(&mut ch);
            last_status = Instant::now();
        }
        systemd.keep_alive(monotonic_ns());
    }
    systemd.stopping();
    info!("perception stopped: {:?}", l.summary);
    Ok(l.summary)
}

impl Loop {
    fn drain_estimates(&mut self, estimates: &Subscriber<EstimatorState>) {
        while let Some(est) = estimates.receive() {
            let Ok(world_pose_base) = isometry_of(&est.world_pose_base) else { continue };
            let body = Body { world_pose_base, feet_world_m: est.foot_pos_world_m.map(Vector3::from) };
            self.history.push(est.header.stamp_ns, body);
            self.stance.observe(&world_pose_base, &body.feet_world_m, &est.contact, &self.perception.map_offset_m());
            if self.stance.stood() && self.stood_at_ns.is_none() {
                self.stood_at_ns = Some(est.header.stamp_ns);
            }
            self.last_base = Some(body);
        }
    }

    fn on_cloud(&mut self, cloud: &PointCloud, ch: &mut Channels) {
        let stamp = cloud.header.stamp_ns;
        let config = self.perception.config().sensor.clone();
        let body = self.history.at(stamp, (config.max_pose_gap_ms * 1e6) as u64);
        let (world_pose_sensor, body) = match (config.pose_source, body) {
            (PoseSource::Estimator, Ok(_)) if self.stood_at_ns.is_none_or(|t| stamp < t) => {
                return self.rejected("the estimate has not stood yet (four feet in contact, the base stance.min_base_height_m over them): a sweep placed with it would map the ground where it is not", stamp, ch);
            }
            (PoseSource::Estimator, Ok(b)) => (b.world_pose_base * config.base_pose_mount(), Some(b)),
            (PoseSource::Estimator, Err(e)) => return self.rejected(&format!("no pose for the sweep: {e}"), stamp, ch),
            (PoseSource::Cloud, b) => match isometry_of(&cloud.world_pose_sensor) {
                Ok(p) => (p, b.ok()),
                Err(e) => return self.rejected(&format!("the cloud's pose: {e}"), stamp, ch),
            },
        };
        let n = (cloud.len as usize).min(cloud.points_sensor.len());
        let sweep = Sweep { points_sensor: &cloud.points_sensor[..n], ordered: true, world_pose_sensor, body, register: true };
        match self.perception.process(&sweep) {
            Ok(report) => self.publish(stamp, &report, ch),
            Err(e) => self.rejected(&e.to_string(), stamp, ch),
        }
    }

    fn rejected(&mut self, why: &str, stamp_ns: u64, ch: &mut Channels) {
        self.reject(why, stamp_ns);
        self.publish_status(ch);
    }

    fn reject(&mut self, why: &str, stamp_ns: u64) {
        self.summary.rejected += 1;
        if self.summary.rejected.is_power_of_two() {
            warn!("sweep rejected ({} so far): {why}", self.summary.rejected);
        }
        let s = &mut self.status;
        s.cloud_stamp_ns = stamp_ns;
        s.sweeps_rejected = self.summary.rejected;
        s.rejected = 1;
        shared_types::text::set(&mut s.error, why);
    }

    fn publish(&mut self, stamp_ns: u64, report: &SweepReport, ch: &mut Channels) {
        self.summary.sweeps += 1;
        let t = Instant::now();
        let center = self.last_base.map_or([0.0; 2], |b| [b.world_pose_base.translation.x, b.world_pose_base.translation.y]);
        let p = &self.perception;
        let stance = self.stance.stance();
        // Stamped with the sweep's stamp: the regions are the terrain as of that sweep.
        let mut ok = ch.regions.publish_stamped(stamp_ns, |out| {
            p.write_regions(out);
            append_stance(out, stance, &-p.map_offset_m());
        }).is_ok();
        ok &= ch.height_map.publish_stamped(stamp_ns, |out| p.write_height_map(center, out)).is_ok();
        let height_map_us = t.elapsed().as_secs_f64() * 1e6;
        if !ok {
            self.summary.publish_errors += 1;
        }
        self.recent.rotate_left(1);
        self.recent[4] = monotonic_ns();
        fill_status(&mut self.status, report, height_map_us, &self.recent);
        self.status.cloud_stamp_ns = stamp_ns;
        self.status.sweeps_integrated = self.summary.sweeps;
        self.publish_status(ch);
    }

    fn publish_status(&mut self, ch: &mut Channels) {
        let s = self.status;
        if ch.status.publish(|out| *out = s).is_err() {
            self.summary.publish_errors += 1;
        }
    }
}

/// The status fields of one integrated sweep: counts, stage times (the last two: the height
/// map with the publishing, and the total) and the rate over the `recent` integration times.
pub fn fill_status(s: &mut PerceptionStatus, report: &SweepReport, height_map_us: f64, recent_ns: &[u64; 5]) {
    s.stage_latency_us[..5].copy_from_slice(&report.stage_us);
    s.stage_latency_us[5] = height_map_us;
    s.stage_latency_us[6] = report.total_us() + height_map_us;
    s.map_offset_m = report.map_offset_m;
    s.registration_matched = report.registration.matched as u32;
    s.registration_refused = match report.registration.refused {
        None => 0,
        Some(RegistrationRefused::NotRun) => 1,
        Some(RegistrationRefused::TooFewMatches) => 2,
        Some(RegistrationRefused::StepTooLarge) => 3,
    };
    let known: Vec<u64> = recent_ns.iter().copied().filter(|&t| t > 0).collect();
    s.rate_hz = match (known.first(), known.last()) {
        (Some(a), Some(b)) if b > a => (known.len() - 1) as f64 / ((b - a) as f64 * 1e-9),
        _ => 0.0,
    };
    s.points_in = report.points_in as u32;
    s.points_kept = report.points_kept as u32;
    s.map_cells = report.map_cells as u32;
    s.cells_updated = report.cells_updated as u32;
    s.cells_evicted = report.cells_evicted as u32;
    s.regions = report.regions as u32;
    s.regions_updated = report.regions_updated as u32;
    s.rejected = 0;
    s.error.fill(0);
}
