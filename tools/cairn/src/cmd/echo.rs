//! `cairn echo CHANNEL`: samples as JSON lines, decoded with the type's layout description (the
//! same schema the recorder writes, so what you see is what a replay tool reads).
//!
//! `cairn echo perception/planar_regions --save FILE.json` instead takes one sample of the map
//! and writes it in the planner's regions format (`cairn_planner::regions_file`), the input of
//! `cairn plan --regions`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use cairn_runtime::process::Shutdown;

/// Arguments of `cairn echo`.
#[derive(clap::Args, Debug)]
pub struct EchoArgs {
    /// Channel name (see `cairn topics`).
    pub channel: String,
    /// Stop after this many samples.
    #[arg(short = 'n', long, conflicts_with = "save")]
    pub count: Option<u64>,
    /// Save one sample of `perception/planar_regions` to this JSON file (the planner's
    /// regions format) instead of printing.
    #[arg(long, value_name = "FILE.json")]
    pub save: Option<PathBuf>,
    /// With `--save`: give up when no sample arrives within this time, s (default: wait until
    /// interrupted).
    #[arg(long, requires = "save")]
    pub timeout_s: Option<f64>,
}

/// `--save` on a channel that does not carry planar regions.
#[derive(Debug, thiserror::Error)]
#[error("--save writes planar regions: `{channel}` carries {type_name}; use it with `{}`", shared_types::channels::PLANAR_REGIONS.spec.name)]
pub struct SaveChannelError {
    /// The channel asked.
    pub channel: String,
    /// What it carries.
    pub type_name: &'static str,
}

/// No planar-regions sample arrived to save: a failure of the run (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum NoRegionsSampleError {
    /// The timeout passed.
    #[error("no sample on {channel} within {timeout_s} s (is perception or the terrain-truth publisher running?)")]
    Timeout {
        /// The channel.
        channel: &'static str,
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
        return save_regions(spec, path, args.timeout_s, deployment);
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

/// Takes one valid sample of the planar-regions channel and saves it to `path`.
fn save_regions(spec: &shared_types::ChannelSpec, path: &std::path::Path, timeout_s: Option<f64>, deployment: Option<&str>) -> anyhow::Result<()> {
    let channel = &shared_types::channels::PLANAR_REGIONS;
    if spec.name != channel.spec.name {
        return Err(SaveChannelError { channel: spec.name.to_string(), type_name: spec.type_name }.into());
    }
    if let Some(t) = timeout_s {
        anyhow::ensure!(t.is_finite() && t >= 0.0, "--timeout-s must be a number of seconds, zero or more");
    }
    let rt = super::join(deployment, "echo")?;
    let sub = rt.subscriber(channel)?;
    let shutdown = Shutdown::install()?;
    let deadline = timeout_s.map(|t| Instant::now() + Duration::from_secs_f64(t));
    loop {
        // The subscriber validates: an invalid sample is skipped, never saved.
        if let Some(sample) = sub.receive() {
            cairn_planner::regions_file::save_json(&sample, path)?;
            eprintln!("cairn echo: saved {} planar regions to {}", sample.len, path.display());
            return Ok(());
        }
        if shutdown.requested() {
            return Err(NoRegionsSampleError::Interrupted { channel: channel.spec.name }.into());
        }
        if let (Some(end), Some(t)) = (deadline, timeout_s) {
            if Instant::now() >= end {
                return Err(NoRegionsSampleError::Timeout { channel: channel.spec.name, timeout_s: t }.into());
            }
        }
        sub.wait(Duration::from_millis(100));
    }
}
