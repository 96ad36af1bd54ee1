//! The viewer channels: what a person looks at in the Foxglove app, made from the raw samples
//! as they are recorded, in Foxglove's published schemas (protobuf) and as JSON plots.
//!
//! Owns [`Viewer`], the pure converter: a sample's bytes and receive time in, zero or more
//! encoded messages out (through a callback, each with its [`ViewerTopic`]). It opens no shared
//! memory and reads no clock; the recorder loop hands it each sample right after writing the
//! raw one, and the [`RecordingWriter`](crate::RecordingWriter) adds each topic to the file when
//! its first message comes. A sample that fails its type's validation (NaN, a length over
//! capacity) or does not fit the robot is skipped and counted ([`SourceCounts::skipped`]),
//! never written; the raw sample is in the file regardless. (The recorder's subscribers already
//! refuse invalid samples; the viewer validates again because it takes any bytes, e.g. a file
//! read back.)
//!
//! The 1 kHz sources ([`Source::decimated`]) are converted at `rate_hz` by their sample stamps;
//! every sample of the others is converted. Frames: `world` (fixed), the robot's base link
//! (`base` without a robot) from the estimator, the robot's links under it, and `base_truth`
//! from the simulator. Topics and what they show: [`topics`] and the crate docs.

pub mod cloud;
pub mod plot;
mod sample;
pub mod scene;
pub mod tf;
pub mod topics;

use std::collections::BTreeMap;

use cairn_robots::config::Robot;
use foxglove::messages::{FrameTransforms, Timestamp};
use foxglove::Encode;
use shared_types::channels;
use shared_types::{ChannelSpec, MAX_JOINTS};

pub use sample::ViewerSkip;
pub use tf::{RobotFrames, RobotFramesError};
pub use topics::ViewerTopic;

use crate::config::FoxgloveConfig;

/// The fixed frame everything else hangs from.
pub const WORLD_FRAME: &str = "world";
/// The base frame's name when no robot is given (with one, its base link's name).
pub const DEFAULT_BASE_FRAME: &str = "base";
/// The simulator's true base frame.
pub const TRUTH_FRAME: &str = "base_truth";
/// How often the robot's skeleton is written again, by joint-state stamp, ns: the app shows a
/// scene entity from its last message before the playback time, so a seek needs a recent one.
const SKELETON_PERIOD_NS: u64 = 1_000_000_000;

/// A Cairn channel the viewer converts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Source {
    /// `driver/joint_state`: `/tf` and `/scene/robot` (with a robot), `/plot/joints`.
    JointState,
    /// `controller/estimator_state`: `/tf/base`, `/plot/estimator`.
    EstimatorState,
    /// `sim/ground_truth`: `/tf/truth`.
    GroundTruth,
    /// `controller/status`: `/scene/controller`, `/plot/controller`.
    ControllerStatus,
    /// `perception/planar_regions`: `/scene/regions`.
    PlanarRegions,
    /// `perception/height_map`: `/scene/terrain`.
    HeightMap,
    /// `planner/footstep_plan`: `/scene/footsteps`.
    FootstepPlan,
    /// `sensors/point_cloud`: `/lidar`.
    PointCloud,
}

impl Source {
    /// Every source.
    pub const ALL: [Source; 8] = [
        Source::JointState,
        Source::EstimatorState,
        Source::GroundTruth,
        Source::ControllerStatus,
        Source::PlanarRegions,
        Source::HeightMap,
        Source::FootstepPlan,
        Source::PointCloud,
    ];

    /// The registry channel.
    pub fn channel(self) -> &'static ChannelSpec {
        match self {
            Source::JointState => &channels::JOINT_STATE.spec,
            Source::EstimatorState => &channels::ESTIMATOR_STATE.spec,
            Source::GroundTruth => &channels::GROUND_TRUTH.spec,
            Source::ControllerStatus => &channels::CONTROLLER_STATUS.spec,
            Source::PlanarRegions => &channels::PLANAR_REGIONS.spec,
            Source::HeightMap => &channels::HEIGHT_MAP.spec,
            Source::FootstepPlan => &channels::FOOTSTEP_PLAN.spec,
            Source::PointCloud => &channels::POINT_CLOUD.spec,
        }
    }

    /// The source recorded as `spec`: same channel name and type.
    pub fn of(spec: &ChannelSpec) -> Option<Source> {
        Source::ALL.into_iter().find(|s| s.channel().name == spec.name && s.channel().type_name == spec.type_name)
    }

    /// Whether the source is decimated to `rate_hz`: the 1 kHz channels. Plans, regions, maps
    /// and sweeps come seldom and each one matters.
    pub fn decimated(self) -> bool {
        matches!(self, Source::JointState | Source::EstimatorState | Source::GroundTruth | Source::ControllerStatus)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// What happened to the samples of one source.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SourceCounts {
    /// Samples handed to the viewer.
    pub received: u64,
    /// Samples left out by decimation.
    pub decimated: u64,
    /// Samples skipped as invalid or not fitting the robot ([`ViewerSkip`]).
    pub skipped: u64,
    /// Samples converted.
    pub converted: u64,
    /// Messages produced from them.
    pub messages: u64,
}

/// The viewer's counts, per source.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ViewerCounts {
    sources: [SourceCounts; 8],
}

impl ViewerCounts {
    /// The counts of `source`.
    pub fn of(&self, source: Source) -> &SourceCounts {
        &self.sources[source.index()]
    }

    /// Samples skipped over every source.
    pub fn skipped(&self) -> u64 {
        self.sources.iter().map(|c| c.skipped).sum()
    }

    /// Messages produced over every source.
    pub fn messages(&self) -> u64 {
        self.sources.iter().map(|c| c.messages).sum()
    }
}

/// One encoded viewer message.
#[derive(Debug, Clone, Copy)]
pub struct ViewerMessage<'a> {
    /// Its topic.
    pub topic: &'static ViewerTopic,
    /// The raw sample's receive time (the MCAP log time), `CLOCK_MONOTONIC` ns.
    pub log_time_ns: u64,
    /// The raw sample's stamp (the MCAP publish time and the message's own timestamp), ns.
    pub publish_time_ns: u64,
    /// The encoded message (protobuf or JSON).
    pub data: &'a [u8],
}

/// The viewer's tunables, from `[foxglove]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewerSettings {
    /// Rate of the decimated sources, Hz.
    pub rate_hz: f64,
    /// Height-map cells per terrain vertex, in x and y.
    pub height_map_stride: usize,
}

impl From<&FoxgloveConfig> for ViewerSettings {
    fn from(c: &FoxgloveConfig) -> Self {
        Self { rate_hz: c.rate_hz, height_map_stride: c.height_map_stride as usize }
    }
}

/// A `CLOCK_MONOTONIC` time in ns as a Foxglove timestamp (saturated past 2106).
pub(crate) fn timestamp(ns: u64) -> Timestamp {
    const NS: u64 = 1_000_000_000;
    u32::try_from(ns / NS).map_or(Timestamp::MAX, |s| Timestamp::new(s, (ns % NS) as u32))
}

/// The converter. See the module docs.
pub struct Viewer {
    settings: ViewerSettings,
    robot: Option<RobotFrames>,
    joint_names: Vec<String>,
    base_frame: String,
    /// Per source: stamp from which the next sample is converted, and the last stamp seen.
    next_due_ns: [Option<u64>; 8],
    next_skeleton_ns: Option<u64>,
    counts: ViewerCounts,
    tf: FrameTransforms,
    buf: Vec<u8>,
}

impl Viewer {
    /// A viewer; with `robot`, the link frames and the skeleton are written too.
    pub fn new(settings: ViewerSettings, robot: Option<&Robot>) -> Result<Self, RobotFramesError> {
        let frames = robot.map(RobotFrames::new).transpose()?;
        let joint_names = match robot {
            Some(r) => r.config.bus_joint_order.clone(),
            None => (0..MAX_JOINTS).map(|i| format!("j{i}")).collect(),
        };
        let base_frame = frames.as_ref().map_or(DEFAULT_BASE_FRAME.to_string(), |f| f.base_link().to_string());
        Ok(Self { settings, robot: frames, joint_names, base_frame, next_due_ns: [None; 8], next_skeleton_ns: None, counts: ViewerCounts::default(), tf: FrameTransforms::default(), buf: Vec::new() })
    }

    /// The robot's frames, if a robot was given.
    pub fn robot(&self) -> Option<&RobotFrames> {
        self.robot.as_ref()
    }

    /// The base frame (child of `/tf/base`).
    pub fn base_frame(&self) -> &str {
        &self.base_frame
    }

    /// The counts so far.
    pub fn counts(&self) -> &ViewerCounts {
        &self.counts
    }

    /// The MCAP channel metadata of `topic`: its source and description, and for the robot's
    /// topics the robot and the link frames of every `/tf` message.
    pub fn metadata(&self, topic: &ViewerTopic) -> BTreeMap<String, String> {
        let mut m = BTreeMap::from([
            (topics::META_SOURCE_CHANNEL.to_string(), topic.source_channel.to_string()),
            (topics::META_DESCRIPTION.to_string(), topic.description.to_string()),
        ]);
        if let Some(r) = &self.robot {
            if std::ptr::eq(topic, &topics::TF_LINKS) || std::ptr::eq(topic, &topics::SCENE_ROBOT) {
                m.insert(topics::META_ROBOT.to_string(), r.robot_name().to_string());
            }
            if std::ptr::eq(topic, &topics::TF_LINKS) {
                m.insert(topics::META_LINKS.to_string(), r.link_names().collect::<Vec<_>>().join(","));
            }
        }
        m
    }

    /// Whether a sample of `source` stamped `stamp_ns` is converted; advances the schedule.
    fn due(&mut self, source: Source, stamp_ns: u64) -> bool {
        if !source.decimated() {
            return true;
        }
        // A rate of 0 or NaN (refused by the config, but this is a library) converts one sample.
        let period = (1e9 / self.settings.rate_hz) as u64;
        let next = &mut self.next_due_ns[source.index()];
        match *next {
            // A stamp far behind the schedule is a restarted writer (or another clock): start over.
            Some(due) if stamp_ns < due && due - stamp_ns <= period => false,
            Some(due) if stamp_ns >= due => {
                let n = due.saturating_add(period);
                *next = Some(if n <= stamp_ns { stamp_ns.saturating_add(period) } else { n });
                true
            }
            _ => {
                *next = Some(stamp_ns.saturating_add(period));
                true
            }
        }
    }

    /// Converts one sample of `source`, received at `receive_ns`, handing each message to
    /// `out`. Returns why the sample was skipped, if it was (also counted).
    pub fn convert(&mut self, source: Source, bytes: &[u8], receive_ns: u64, out: &mut dyn FnMut(&ViewerMessage<'_>)) -> Result<(), ViewerSkip> {
        let i = source.index();
        self.counts.sources[i].received += 1;
        let stamp_ns = sample::header(bytes).map_or(0, |h| h.stamp_ns);
        if !self.due(source, stamp_ns) {
            self.counts.sources[i].decimated += 1;
            return Ok(());
        }
        let mut emitted = 0u64;
        let mut emit = |buf: &mut Vec<u8>, topic: &'static ViewerTopic| {
            out(&ViewerMessage { topic, log_time_ns: receive_ns, publish_time_ns: stamp_ns, data: buf });
            buf.clear();
            emitted += 1;
        };
        let result = self.convert_sample(source, bytes, stamp_ns, &mut emit);
        let c = &mut self.counts.sources[i];
        c.messages += emitted;
        match &result {
            Ok(()) => c.converted += 1,
            Err(_) => c.skipped += 1,
        }
        result
    }

    fn convert_sample(&mut self, source: Source, bytes: &[u8], stamp_ns: u64, emit: &mut dyn FnMut(&mut Vec<u8>, &'static ViewerTopic)) -> Result<(), ViewerSkip> {
        let stamp = timestamp(stamp_ns);
        let buf = &mut self.buf;
        buf.clear();
        match source {
            Source::JointState => {
                let js = sample::read::<shared_types::JointState>(bytes)?;
                if let Some(robot) = &mut self.robot {
                    robot.transforms(&js, &mut self.tf)?;
                    proto(buf, &self.tf, &topics::TF_LINKS, emit);
                    if self.next_skeleton_ns.is_none_or(|t| stamp_ns >= t || t - stamp_ns > SKELETON_PERIOD_NS) {
                        self.next_skeleton_ns = Some(stamp_ns + SKELETON_PERIOD_NS);
                        proto(buf, &robot.skeleton(stamp), &topics::SCENE_ROBOT, emit);
                    }
                }
                json(buf, &plot::JointsPlot { names: &self.joint_names, state: &js }, &topics::PLOT_JOINTS, emit);
            }
            Source::EstimatorState => {
                let s = sample::read::<shared_types::EstimatorState>(bytes)?;
                proto(buf, &tf::world_transform(stamp, &self.base_frame, &s.world_pose_base), &topics::TF_BASE, emit);
                json(buf, &plot::EstimatorPlot::from(&*s), &topics::PLOT_ESTIMATOR, emit);
            }
            Source::GroundTruth => {
                let s = sample::read::<shared_types::GroundTruth>(bytes)?;
                proto(buf, &tf::world_transform(stamp, TRUTH_FRAME, &s.world_pose_base), &topics::TF_TRUTH, emit);
            }
            Source::ControllerStatus => {
                let s = sample::read::<shared_types::ControllerStatus>(bytes)?;
                proto(buf, &scene::controller(&s, stamp), &topics::SCENE_CONTROLLER, emit);
                json(buf, &plot::ControllerPlot::from(&*s), &topics::PLOT_CONTROLLER, emit);
            }
            Source::PlanarRegions => {
                let r = sample::read::<shared_types::PlanarRegions>(bytes)?;
                proto(buf, &scene::regions(&r, stamp), &topics::SCENE_REGIONS, emit);
            }
            Source::HeightMap => {
                let m = sample::read::<shared_types::HeightMap>(bytes)?;
                proto(buf, &scene::terrain(&m, self.settings.height_map_stride, stamp), &topics::SCENE_TERRAIN, emit);
            }
            Source::FootstepPlan => {
                let p = sample::read::<shared_types::FootstepPlan>(bytes)?;
                proto(buf, &scene::footsteps(&p, stamp), &topics::SCENE_FOOTSTEPS, emit);
            }
            Source::PointCloud => {
                let c = sample::read::<shared_types::PointCloud>(bytes)?;
                proto(buf, &cloud::point_cloud(&c, stamp), &topics::LIDAR, emit);
            }
        }
        Ok(())
    }
}

/// Encodes a Foxglove message into `buf` and emits it. Encoding into a `Vec` cannot run out
/// of room, prost's only encode error.
fn proto<M: Encode>(buf: &mut Vec<u8>, msg: &M, topic: &'static ViewerTopic, emit: &mut dyn FnMut(&mut Vec<u8>, &'static ViewerTopic)) {
    if let Some(n) = msg.encoded_len() {
        buf.reserve(n);
    }
    if msg.encode(buf).is_ok() {
        emit(buf, topic);
    }
    buf.clear();
}

/// Serializes a plot as JSON into `buf` and emits it.
fn json<T: serde::Serialize>(buf: &mut Vec<u8>, value: &T, topic: &'static ViewerTopic, emit: &mut dyn FnMut(&mut Vec<u8>, &'static ViewerTopic)) {
    // Plots hold only numbers and joint names: serializing them cannot fail.
    if serde_json::to_writer(&mut *buf, value).is_ok() {
        emit(buf, topic);
    }
    buf.clear();
}

#[cfg(test)]
mod tests;
