//! `cairn-supervisor LAUNCH.toml`: runs a deployment until SIGTERM or SIGINT.

use std::path::PathBuf;
use std::process::ExitCode;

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
    cairn_runtime::process::init_logging();
    let args = Args::parse();
    let shutdown = match cairn_runtime::process::Shutdown::install() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cairn-supervisor: cannot install signal handlers: {e}");
            return ExitCode::FAILURE;
        }
    };
    match cairn_supervisor::main_with(&args.launch, args.deployment.as_deref(), &shutdown, &mut |_| {}) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cairn-supervisor: {e}");
            ExitCode::from(2)
        }
    }
}
