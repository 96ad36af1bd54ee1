//! `cairn echo CHANNEL`: samples as JSON lines, decoded with the type's layout description (the
//! same schema the recorder writes, so what you see is what a replay tool reads).
//!
//! `--save FILE` instead takes one valid sample and writes it to a file:
//! - `perception/planar_regions`: the planner's regions format (`cairn_planner::regions_file`),
//!   the input of `cairn plan --regions`;
//! - `sensors/point_cloud`: binary PCD (`cairn_perception::io::write_pcd`, the file name must end
//!   in `.pcd`): x, y, z of its `len` points in the sensor frame (intensity is not written), and
//!   its `world_pose_sensor` as the PCD `VIEWPOINT`, so that a reader can place them in the world.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use cairn_runtime::process::Shutdown;
use shared_types::{Channel, Sample};

/// Arguments of `cairn echo`.
#[derive(clap::Args, Debug)]
pub struct EchoArgs {
    /// Channel name (see `cairn topics`).
    pub channel: String,
    /// Stop after this many samples.
    #[arg(short = 'n', long, conflicts_with = "save")]
    pub count: Option<u64>,
    /// Save one sample to this file instead of printing: `perception/planar_regions` as JSON
    /// (the planner's regions format), `sensors/point_cloud` as binary PCD (FILE.pcd).
    #[arg(long, value_name = "FILE")]
    pub save: Option<PathBuf>,
    /// With `--save`: give up when no sample arrives within this time, s (default: wait until
    /// interrupted).
    #[arg(long, requires = "save")]
    pub timeout_s: Option<f64>,
}

/// `--save` on a channel it cannot save.
#[derive(Debug, thiserror::Error)]
#[error("--save writes planar regions (JSON) and point clouds (PCD): `{channel}` carries {type_name}; use it with `{}` or `{}`", shared_types::channels::PLANAR_REGIONS.spec.name, shared_types::channels::POINT_CLOUD.spec.name)]
pub struct SaveChannelError {
    /// The channel asked.
    pub channel: String,
    /// What it carries.
    pub type_name: &'static str,
}

/// `--save` of a point cloud to a file not named `.pcd`.
#[derive(Debug, thiserror::Error)]
#[error("--save {}: `{}` is saved as PCD, name the file FILE.pcd", .path.display(), shared_types::channels::POINT_CLOUD.spec.name)]
pub struct SaveExtensionError {
    /// The file asked.
    pub path: PathBuf,
}

/// No sample arrived to save: a failure of the run (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum NoSampleError {
    /// The timeout passed.
    #[error("no sample on {channel} within {timeout_s} s (is {publisher} running?)")]
    Timeout {
        /// The channel.
        channel: &'static str,
        /// Who would publish it.
        publisher: &'static str,
        /// The timeout, s.
        timeout_s: f64,
    },
    /// Interrupted before one arrived.
    #[error("interrupted before a sample arrived on {channel}")]
    Interrupted {
        /// The channel.
        channel: &'static str,
    },
}

/// Runs `cairn echo`.
pub fn run(args: EchoArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let spec = super::channel(&args.channel)?;
    if let Some(path) = &args.save {
        return save(spec, path, args.timeout_s, deployment);
    }
    let desc = shared_types::describe_type(spec.type_name).ok_or_else(|| anyhow::anyhow!("no layout for {}", spec.type_name))?;
    let rt = super::join(deployment, "echo")?;
    let sub = rt.any_subscriber(*spec, spec.buffer)?;
    let shutdown = Shutdown::install()?;
    let mut printed = 0u64;
    let mut failure = None;
    while !shutdown.requested() && args.count.is_none_or(|n| printed < n) {
        let got = sub.receive_raw(&mut |_, bytes| match shared_types::schema::decode_json(&desc, bytes) {
            Ok(v) => println!("{v}"),
            Err(e) => failure = Some(e),
        });
        if let Some(e) = failure.take() {
            return Err(e.into());
        }
        if got {
            printed += 1;
        } else {
            sub.wait(Duration::from_millis(100));
        }
    }
    let stats = sub.stats();
    if stats.invalid > 0 {
        eprintln!("cairn echo: {} invalid sample(s) refused; last: {}", stats.invalid, stats.last_invalid.map(|e| e.to_string()).unwrap_or_default());
    }
    Ok(())
}

/// Takes one valid sample of a channel `--save` knows and saves it to `path`.
fn save(spec: &shared_types::ChannelSpec, path: &Path, timeout_s: Option<f64>, deployment: Option<&str>) -> anyhow::Result<()> {
    use shared_types::channels::{PLANAR_REGIONS, POINT_CLOUD};
    if let Some(t) = timeout_s {
        anyhow::ensure!(t.is_finite() && t >= 0.0, "--timeout-s must be a number of seconds, zero or more");
    }
    if spec.name == PLANAR_REGIONS.spec.name {
        return save_one(&PLANAR_REGIONS, "perception or the terrain-truth publisher", timeout_s, deployment, |sample| {
            cairn_planner::regions_file::save_json(sample, path)?;
            eprintln!("cairn echo: saved {} planar regions to {}", sample.len, path.display());
            Ok(())
        });
    }
    if spec.name == POINT_CLOUD.spec.name {
        if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("pcd")) {
            return Err(SaveExtensionError { path: path.to_path_buf() }.into());
        }
        return save_one(&POINT_CLOUD, "the simulator or a LIDAR driver", timeout_s, deployment, |sample| {
            let points = cloud_points(sample);
            cairn_perception::io::write_pcd(path, &points, Some(&sample.world_pose_sensor))?;
            eprintln!("cairn echo: saved {} points to {}", points.len(), path.display());
            Ok(())
        });
    }
    Err(SaveChannelError { channel: spec.name.to_string(), type_name: spec.type_name }.into())
}

/// x, y, z of the cloud's `len` points (sensor frame).
fn cloud_points(cloud: &shared_types::PointCloud) -> Vec<[f32; 3]> {
    let n = (cloud.len as usize).min(cloud.points_sensor.len());
    cloud.points_sensor[..n].iter().map(|p| [p[0], p[1], p[2]]).collect()
}

/// Waits for one valid sample on `channel` (at most `timeout_s`, or until interrupted) and
/// hands it to `write`.
fn save_one<T: Sample>(
    channel: &Channel<T>,
    publisher: &'static str,
    timeout_s: Option<f64>,
    deployment: Option<&str>,
    write: impl FnOnce(&T) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let rt = super::join(deployment, "echo")?;
    let sub = rt.subscriber(channel)?;
    let shutdown = Shutdown::install()?;
    let deadline = timeout_s.map(|t| Instant::now() + Duration::from_secs_f64(t));
    loop {
        // The subscriber validates: an invalid sample is skipped, never saved.
        if let Some(sample) = sub.receive() {
            return write(&sample);
        }
        if shutdown.requested() {
            return Err(NoSampleError::Interrupted { channel: channel.spec.name }.into());
        }
        if let (Some(end), Some(t)) = (deadline, timeout_s) {
            if Instant::now() >= end {
                return Err(NoSampleError::Timeout { channel: channel.spec.name, publisher, timeout_s: t }.into());
            }
        }
        sub.wait(Duration::from_millis(100));
    }
}
