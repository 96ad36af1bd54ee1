//! `cairn-controller`: runs the controller of the deployment named by `CAIRN_DEPLOYMENT` until
//! SIGTERM or SIGINT. Exits 2 on a bad config or robot, 1 on a failure while running (the
//! workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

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
    cairn_runtime::process::exit_with(cairn_controller::run::run_process(&args.config))
}
