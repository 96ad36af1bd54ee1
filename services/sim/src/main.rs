//! `cairn-sim`: the simulated robot on the deployment named by `CAIRN_DEPLOYMENT`, until SIGTERM
//! or SIGINT (or the config's `clock.max_steps`). See the library docs. Exits 2 on a bad config,
//! course or robot, 1 on a failure while running (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_runtime::process;
use cairn_sim::run::SimProcessOptions;
use clap::Parser;

/// Simulates the robot, its motors and sensors on the deployment's channels.
#[derive(Debug, Parser)]
#[command(name = "cairn-sim", version)]
struct Args {
    /// TOML config (clock, physics, sensors, robot); built-in defaults (as `services/sim/sim.toml`) if absent.
    #[arg(short, long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Course: one of the six named courses or a course file; a flat floor if absent.
    #[arg(long, value_name = "NAME|FILE")]
    course: Option<String>,
    /// Seed of all noise; overrides the config's `seed`.
    #[arg(long)]
    seed: Option<u64>,
    /// Run the course's randomised variant with this seed.
    #[arg(long, value_name = "SEED")]
    variant: Option<u64>,
}

fn main() -> ExitCode {
    process::init_logging();
    let args = Args::parse();
    let options = SimProcessOptions { config: args.config, course: args.course, seed: args.seed, variant: args.variant };
    process::exit_with(cairn_sim::run::run_process(&options))
}
