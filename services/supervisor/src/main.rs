//! `cairn-supervisor LAUNCH.toml`: runs a deployment until SIGTERM or SIGINT. Exits 2 on a bad
//! launch file or deployment name, 1 on a failure while running (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_runtime::process::{self, Shutdown};
use cairn_supervisor::SupervisorStartError;
use clap::Parser;

/// Launches, watches and restarts the processes of a Cairn deployment.
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// Launch file (deploy/launch/*.toml).
    launch: PathBuf,
    /// Deployment name; overrides the launch file and CAIRN_DEPLOYMENT.
    #[arg(long)]
    deployment: Option<String>,
}

fn main() -> ExitCode {
    process::init_logging();
    process::exit_with(run(&Args::parse()))
}

fn run(args: &Args) -> Result<(), SupervisorStartError> {
    let shutdown = Shutdown::install().map_err(SupervisorStartError::Signals)?;
    cairn_supervisor::main_with(&args.launch, args.deployment.as_deref(), &shutdown, &mut |_| {})
}
