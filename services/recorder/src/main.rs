//! `cairn-recorder`: records every channel of the deployment named by `CAIRN_DEPLOYMENT` to an
//! MCAP file until SIGTERM or SIGINT, then finishes the file. See the library docs.

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_recorder::{RecordOptions, RecorderConfig};
use cairn_runtime::process::{self, Shutdown, Systemd};
use cairn_runtime::Deployment;
use clap::Parser;

/// Records every channel of the deployment to MCAP.
#[derive(Debug, Parser)]
#[command(name = "cairn-recorder", version)]
struct Args {
    /// MCAP file to write (replaced if it exists); overrides `output_path` of the config.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
    /// TOML config (flush, discovery and stats periods, compression); defaults if absent.
    #[arg(short, long, value_name = "FILE")]
    config: Option<PathBuf>,
}

fn main() -> ExitCode {
    process::init_logging();
    process::exit_with(run(Args::parse()))
}

fn run(args: Args) -> Result<(), String> {
    let mut config = match &args.config {
        Some(path) => cairn_runtime::config::load::<RecorderConfig>(path).map_err(|e| e.to_string())?,
        None => RecorderConfig::default(),
    };
    if let Some(output) = args.output {
        config.output_path = output;
    }
    let deployment = Deployment::from_env().map_err(|e| e.to_string())?;
    let shutdown = Shutdown::install().map_err(|e| format!("cannot install signal handlers: {e}"))?;
    let systemd = Systemd::from_env();
    systemd.ready();
    let summary = cairn_recorder::run(&RecordOptions::new(deployment, config), &shutdown).map_err(|e| e.to_string())?;
    systemd.stopping();
    for ch in &summary.channels {
        tracing::info!(channel = %ch.name, received = ch.counts.received, written = ch.counts.written, dropped = ch.counts.dropped(), "channel");
    }
    Ok(())
}
