//! `cairn-sim`: the simulated robot on the deployment named by `CAIRN_DEPLOYMENT`, until SIGTERM
//! or SIGINT (or the config's `clock.max_steps`). See the library docs.

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_runtime::process::{self, Shutdown, Systemd};
use cairn_runtime::Runtime;
use cairn_sim::{Course, Sim, SimConfig};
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
    process::exit_with(run(Args::parse()))
}

fn run(args: Args) -> Result<(), String> {
    let mut config = match &args.config {
        Some(path) => SimConfig::load(path).map_err(|e| e.to_string())?,
        None => SimConfig::default(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    let mut course = match &args.course {
        Some(name) => Course::find(name).map_err(|e| e.to_string())?,
        None => Course::flat(0.8),
    };
    if let Some(v) = args.variant {
        course = course.randomized(v);
    }
    let robot = cairn_robots::config::load_robot(&config.robot_config, None).map_err(|e| e.to_string())?;
    let mut sim = Sim::new(&config, &robot, &course).map_err(|e| e.to_string())?;
    let runtime = Runtime::from_env("cairn-sim").map_err(|e| e.to_string())?;
    let shutdown = Shutdown::install().map_err(|e| format!("cannot install signal handlers: {e}"))?;
    let mut systemd = Systemd::from_env();
    tracing::info!(course = %course.name, clock = ?config.clock.mode, seed = config.seed, "simulating");
    let s = cairn_sim::run::run(&runtime, &mut sim, &config.clock, &shutdown, &mut systemd).map_err(|e| e.to_string())?;
    systemd.stopping();
    tracing::info!(steps = s.steps, timeouts = s.timeouts, clouds = s.clouds, fallen = s.fallen, bus = ?s.bus, "stopped");
    Ok(())
}
