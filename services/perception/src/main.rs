//! `cairn-perception`: builds planar regions and the height map from the LIDAR's sweeps on the
//! deployment named by `CAIRN_DEPLOYMENT` until SIGTERM or SIGINT. Exits 2 on a bad config, 1
//! on a failure while running (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Cairn's perception: LIDAR sweeps to planar regions and a foothold height map.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// The perception config (TOML).
    #[arg(long, default_value = "services/perception/perception.toml")]
    config: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    cairn_runtime::process::init_logging();
    cairn_runtime::process::exit_with(cairn_perception::run::run_perception_process(&args.config))
}
