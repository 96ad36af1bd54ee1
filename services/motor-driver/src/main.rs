//! `cairn-motor-driver`: runs the motor driver of the deployment named by `CAIRN_DEPLOYMENT`
//! until SIGTERM or SIGINT.

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_motor_driver::run::{run_process, DriverRunError};
use clap::Parser;

/// Cairn's motor driver.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// The driver config (TOML); its `robot_config` is relative to it.
    #[arg(long, default_value = "services/motor-driver/driver.toml")]
    config: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    cairn_runtime::process::init_logging();
    match run_process(&args.config) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            // 2: fix the config; 3: the motors refused to start; 1: anything else.
            ExitCode::from(match e {
                DriverRunError::Config(_) => 2,
                DriverRunError::Start(_) => 3,
                _ => 1,
            })
        }
    }
}
