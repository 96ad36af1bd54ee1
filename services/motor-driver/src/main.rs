//! `cairn-motor-driver`: runs the motor driver of the deployment named by `CAIRN_DEPLOYMENT`
//! until SIGTERM or SIGINT. Exits 2 on a bad config, 1 on a failure while running, motors that
//! do not answer at start included (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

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
    cairn_runtime::process::exit_with(cairn_motor_driver::run::run_process(&args.config))
}
