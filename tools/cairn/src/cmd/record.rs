//! `cairn record -o FILE`: a standalone recorder of every channel of the deployment, until
//! Ctrl-C (or `--duration-s`).

use std::path::PathBuf;
use std::time::Duration;

use cairn_recorder::{RecordOptions, RecorderConfig};
use cairn_runtime::process::Shutdown;

/// Arguments of `cairn record`.
#[derive(clap::Args, Debug)]
pub struct RecordArgs {
    /// MCAP file to write (replaced if it exists).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Recorder config (TOML); `--output` overrides its `output_path`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration_s: Option<f64>,
}

/// Runs `cairn record`.
pub fn run(args: RecordArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let mut config = match &args.config {
        // `load` resolves `[foxglove] robot_config` against the config file, as the service does.
        Some(p) => RecorderConfig::load(p)?,
        None => RecorderConfig::default(),
    };
    config.output_path = args.output;
    let mut options = RecordOptions::new(super::deployment(deployment)?, config);
    options.node_name = format!("cairn-record-{}", std::process::id());
    options.duration = args.duration_s.map(Duration::from_secs_f64);
    // The recorder service owns `recorder/stats`; an ad-hoc recording beside it stays quiet.
    options.publish_stats = false;
    let shutdown = Shutdown::install()?;
    let summary = cairn_recorder::run(&options, &shutdown)?;
    println!("{}: {} samples on {} channels in {:.1} s ({} dropped), {} bytes", summary.path.display(), summary.total().written, summary.channels.len(), summary.duration_s, summary.total().dropped(), summary.bytes_written);
    for u in &summary.unrecorded {
        println!("not recorded: {} ({}): {}", u.name, u.type_name, u.reason);
    }
    Ok(())
}
