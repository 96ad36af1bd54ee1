//! `cairn-controller`: runs the controller of the deployment named by `CAIRN_DEPLOYMENT` until
//! SIGTERM or SIGINT.

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_controller::run::{run_process, ControllerRunError};
use clap::Parser;

/// Cairn's whole-body controller.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// The controller config (TOML); its `robot_config` is relative to it.
    #[arg(long, default_value = "services/controller/controller.toml")]
    config: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    cairn_runtime::process::init_logging();
    match run_process(&args.config) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            // 2: fix the config; 1: anything else.
            ExitCode::from(match e {
                ControllerRunError::Config(_) | ControllerRunError::Robot(_) | ControllerRunError::Create(_) => 2,
                _ => 1,
            })
        }
    }
}
