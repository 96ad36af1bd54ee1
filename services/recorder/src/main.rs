//! `cairn-recorder`: records every channel of the deployment named by `CAIRN_DEPLOYMENT` to an
//! MCAP file until SIGTERM or SIGINT, then finishes the file. See the library docs. Exits 2 on
//! a bad config or deployment name, 1 on a failure while recording (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_recorder::{RecordOptions, RecorderConfig, RecorderRunError};
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{self, ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{Deployment, DeploymentNameError};
use clap::Parser;

/// Records every channel of the deployment to MCAP.
#[derive(Debug, Parser)]
#[command(name = "cairn-recorder", version)]
struct Args {
    /// MCAP file to write; overrides `output_path` of the config. An existing file is kept,
    /// renamed to the first free `NAME.N.mcap` (a restarted recorder never overwrites one).
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// TOML config (flush, discovery and stats periods, compression, `[foxglove]`); defaults
    /// if absent.
    #[arg(short, long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Robot config (e.g. `robots/llama/llama.toml`) for the viewer's link frames; overrides
    /// `foxglove.robot_config` of the config.
    #[arg(long, value_name = "FILE")]
    robot: Option<PathBuf>,
}

/// Why the recorder process stopped with an error.
#[derive(Debug, thiserror::Error)]
enum RecorderProcessError {
    /// The config file is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// `CAIRN_DEPLOYMENT` is not a usable deployment name.
    #[error(transparent)]
    Deployment(#[from] DeploymentNameError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// Recording failed.
    #[error(transparent)]
    Run(#[from] RecorderRunError),
}

impl ClassifyExit for RecorderProcessError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Config(_) | Self::Deployment(_) => ExitClass::Config,
            Self::Signals(_) => ExitClass::Runtime,
            Self::Run(e) => e.exit_class(),
        }
    }
}

fn main() -> ExitCode {
    process::init_logging();
    process::exit_with(run(Args::parse()))
}

fn run(args: Args) -> Result<(), RecorderProcessError> {
    let mut config = match &args.config {
        Some(path) => RecorderConfig::load(path)?,
        None => RecorderConfig::default(),
    };
    if let Some(output) = args.output {
        config.output_path = output;
    }
    if let Some(robot) = args.robot {
        config.foxglove.robot_config = Some(robot);
    }
    let deployment = Deployment::from_env()?;
    let shutdown = Shutdown::install().map_err(RecorderProcessError::Signals)?;
    let systemd = Systemd::from_env();
    systemd.ready();
    let summary = cairn_recorder::run(&RecordOptions::new(deployment, config), &shutdown)?;
    systemd.stopping();
    for ch in &summary.channels {
        tracing::info!(channel = %ch.name, received = ch.counts.received, written = ch.counts.written, dropped = ch.counts.dropped(), "channel");
    }
    Ok(())
}
