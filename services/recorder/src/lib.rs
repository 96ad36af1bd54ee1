//! # cairn-recorder: every channel of a deployment, to MCAP, bit-exact
//!
//! ## What it records
//! Every publish-subscribe service of the deployment (`CAIRN_DEPLOYMENT`), found by listing the
//! deployment's services at start and again every `discovery_period_s` (0.2 s), so a channel
//! whose first publisher appears later is picked up within that period. Nothing is hard-coded:
//! - a channel in the registry (`shared_types::channels::ALL`) is subscribed with its registry
//!   spec, whose `buffer` is deep enough for its rate;
//! - a channel outside the registry whose type this build knows is recorded too, with the
//!   history and queue depth read from the service (rate and deadline unknown, stored as 0);
//! - a service whose type this build does not know has no layout to store: it is logged once,
//!   listed in [`RecordSummary::unrecorded`], and noted in the file as a
//!   `cairn.unrecorded_service` metadata record. A subscriber that cannot be opened is reported
//!   the same way and retried at every scan.
//!
//! The recorder publishes its counts on `recorder/stats` every `stats_period_s` (and at once when
//! a channel is added), per channel: received, written, and dropped (sequence jumps of a writer
//! and samples refused by `validate()`, as its subscriber counts them, plus failed writes).
//! It records its own stats channel like any other; that adds one sample per period and does
//! not feed back, since stats are sent on a timer, never per sample.
//!
//! ## The file
//! MCAP, chunked, each chunk zstd-compressed (`compression_level`, default 3). The open chunk is
//! closed and written through to the file at the latest `flush_period_s` (1 s) after its oldest
//! sample arrived, less [`FLUSH_HEADROOM_NS`] of margin for scheduling delay, so `kill -9` loses
//! at most the last second. On SIGTERM/SIGINT the file is finished: last chunk, summary
//! (schemas, channels, statistics, chunk and message indexes), footer.
//!
//! | MCAP field | content |
//! | --- | --- |
//! | profile | `cairn` |
//! | schema name | the iceoryx2 type name, e.g. `cairn/Pulse/v1` |
//! | schema encoding | `cairn-layout+json` ([`format::SCHEMA_ENCODING`]) |
//! | schema data | `serde_json` of the type's `shared_types::schema::TypeDesc` |
//! | channel topic | the channel (service) name, e.g. `test/pulse_fast` |
//! | channel metadata | `type_name`, `rate_hz`, `deadline_ns`, `history`, `buffer`, `sample_size_bytes`, `source` (`registry` or `discovered`), `description` ([`mod@format`]) |
//! | message encoding | `cairn-raw-le` ([`format::MESSAGE_ENCODING`]): the `#[repr(C)]` bytes as they crossed shared memory |
//! | log_time | when the recorder received the sample, `CLOCK_MONOTONIC` ns |
//! | publish_time | the sample header's `stamp_ns` (the writer's `CLOCK_MONOTONIC`) |
//! | sequence | the low 32 bits of the header's `seq` (all 64 bits are in the data) |
//!
//! The first record after the header is a `cairn.clock` metadata record pairing a
//! `CLOCK_MONOTONIC` time with the Unix time at the same instant, so tools that expect Unix
//! times can shift the log times.
//!
//! ## Decoding a sample
//! Parse the schema data as JSON. It is a tree of `kind`s: `struct` (`name`, `size`, `align`,
//! `fields`: each `name`, `offset` in bytes, `type`), `prim` (`name` among
//! `u8 u16 u32 u64 i32 i64 f32 f64`, little-endian, and `size`), `array` (`elem`, `count`
//! stored, and `len_field`: the sibling field that holds how many elements are valid, or null),
//! and `text` (`capacity` bytes of NUL-terminated UTF-8). Read each field at its offset; that is
//! all. Every sample starts with the header struct `stamp_ns`, `seq`, `writer_id` (three
//! `u64`). In Rust, [`read_recording`] does this with `shared_types::schema::decode_json`;
//! `tests/mcap_counts.py` reads the same files with the official Python `mcap` package.
//!
//! ## What is hand-written, and why
//! The MCAP container comes from the `mcap` crate (writer, chunking, compression, and the
//! record-by-record reader). Hand-written here: the schema and message encodings (no
//! well-known MCAP encoding describes raw `#[repr(C)]` layouts; `TypeDesc` already exists and
//! is tested to cover every byte of every type), the flush deadline (the crate only closes
//! chunks by size), and the tolerant reader's bookkeeping ([`reader`]): the crate's message
//! stream stops at a truncation with an error and no account of what it kept, while a crash
//! recording needs "everything in complete chunks, and how it ended".
//!
//! ## What a person looks at: the viewer channels
//! Beside the raw channels, the recorder writes what the Foxglove app shows, in Foxglove's own
//! published schemas (protobuf, schema and types from the `foxglove` SDK crate) and as JSON
//! plots ([`viewer`]; `[foxglove]` in the config, `--robot` on the command line). Each is made
//! from the raw sample right after that sample is written, so a conversion can never cost a raw
//! sample its place in the file; a sample the viewer cannot use (invalid, or a joint count that
//! is not the robot's) is skipped and counted, and said once in the log. The 1 kHz sources are
//! decimated to `foxglove.rate_hz` (50 Hz) by their stamps; the others are converted whole. A
//! topic joins the file with its first message. Times: log and publish time as for the raw
//! sample; the message's own `timestamp` is the sample's stamp (`CLOCK_MONOTONIC`).
//!
//! | topic | schema | from | shows |
//! | --- | --- | --- | --- |
//! | `/tf` | `foxglove.FrameTransforms` | `driver/joint_state` | parent link to child link for every link but the base (forward kinematics; needs the robot); channel metadata `links` lists the child frames in order |
//! | `/tf/base` | `foxglove.FrameTransforms` | `controller/estimator_state` | `world` to the base link (`base` without a robot) |
//! | `/tf/truth` | `foxglove.FrameTransforms` | `sim/ground_truth` | `world` to `base_truth` |
//! | `/scene/robot` | `foxglove.SceneUpdate` | `driver/joint_state` | the skeleton, each entity locked to its link frame, written again every second (needs the robot) |
//! | `/scene/regions` | `foxglove.SceneUpdate` | `perception/planar_regions` | entity `region/<id>` per region: convex polygons as triangles, hull as a line loop |
//! | `/scene/terrain` | `foxglove.SceneUpdate` | `perception/height_map` | the height map as a mesh, red (unusable) to green (ideal foothold) |
//! | `/scene/footsteps` | `foxglove.SceneUpdate` | `planner/footstep_plan` | a sphere per touchdown coloured by leg, each leg's steps joined |
//! | `/scene/controller` | `foxglove.SceneUpdate` | `controller/status` | planned and adjusted footholds, DCM reference and estimate, CoM, VRP |
//! | `/lidar` | `foxglove.PointCloud` | `sensors/point_cloud` | the sweep, x y z intensity (`f32`), at the sensor's world pose |
//! | `/plot/controller` | JSON `cairn.plot.Controller` | `controller/status` | DCM, CoM, VRP, tick compute time and period, QP, contacts |
//! | `/plot/estimator` | JSON `cairn.plot.Estimator` | `controller/estimator_state` | base position, height, velocities, contacts |
//! | `/plot/joints` | JSON `cairn.plot.Joints` | `driver/joint_state` | angles, speeds, torques by joint name |
//!
//! Every viewer channel has the metadata `source_channel` and `description`. The crate reader
//! ([`read_recording`]) lists them like any channel, with `layout_matches` false and nothing
//! decoded; `tests/foxglove_check.py` decodes them with the official Python packages.
//!
//! ## Layout
//! [`writer`] is the pure core (samples and times in, MCAP and counts out), [`viewer`] the pure
//! converter to the Foxglove channels, [`discovery`]
//! classifies services, [`reader`] reads files back, [`run`](mod@run) is the shell that owns the
//! shared memory, and `main.rs` only parses arguments. `cairn record` calls [`run()`] too.
#![warn(missing_docs)]

pub mod config;
pub mod discovery;
pub mod format;
pub mod reader;
pub mod run;
pub mod viewer;
pub mod writer;

pub use config::{FoxgloveConfig, RecorderConfig};
pub use reader::{parse_recording, read_recording, read_recording_with, ReadOptions, RecordingParseError, RecordedChannel, RecordedMessage, Recording, RecordingEnd, RecordingReadError};
pub use run::{run, RecordOptions, RecordSummary, RecorderRunError, UnrecordedService, ViewerSummary};
pub use viewer::{Source, Viewer, ViewerCounts, ViewerMessage, ViewerSettings, ViewerSkip, ViewerTopic};
pub use writer::{ChannelCounts, RecordedChannelInfo, RecordingWriteError, RecordingWriter, ViewerWriteCounts, WriterSettings, FLUSH_HEADROOM_NS};
