//! `cairn-planner`: runs the planner named by `--planner` on the deployment named by
//! `CAIRN_DEPLOYMENT` until SIGTERM or SIGINT. Exits 2 on a bad config or robot, 1 on a failure
//! while running (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, ValueEnum};

/// Which planner the process runs.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum Kind {
    /// Streams X-Gait steps from the operator's velocity command (paper section 4.1).
    Xgait,
    /// Plans A* footsteps over planar regions to the operator's goal (paper section 4.2).
    Astar,
}

/// Cairn's footstep planner.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// The planner config (TOML); its `robot_config` is relative to it.
    #[arg(long, default_value = "services/planner/planner.toml")]
    config: PathBuf,
    /// The planner to run.
    #[arg(long, value_enum)]
    planner: Kind,
}

fn main() -> ExitCode {
    let args = Args::parse();
    cairn_runtime::process::init_logging();
    match args.planner {
        Kind::Xgait => cairn_runtime::process::exit_with(cairn_planner::run::run_xgait_process(&args.config)),
        Kind::Astar => cairn_runtime::process::exit_with(cairn_planner::run_astar::run_astar_process(&args.config)),
    }
}
