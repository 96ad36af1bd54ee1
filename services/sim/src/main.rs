//! `cairn-sim`: the simulated robot on the deployment named by `CAIRN_DEPLOYMENT`, until SIGTERM
//! or SIGINT (or the config's `clock.max_steps`). See the library docs. Exits 2 on a bad config,
//! course or robot, 1 on a failure while running (the workspace README's rule).

use std::path::PathBuf;
use std::process::ExitCode;

use cairn_robots::config::RobotLoadError;
use cairn_runtime::config::ConfigLoadError;
use cairn_runtime::process::{self, ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{Runtime, RuntimeInitError};
use cairn_sim::course::CourseLoadError;
use cairn_sim::run::SimRunError;
use cairn_sim::{Course, Sim, SimBuildError, SimConfig};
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

/// Why the simulator process stopped with an error.
#[derive(Debug, thiserror::Error)]
enum SimProcessError {
    /// The config file is unreadable or invalid.
    #[error(transparent)]
    Config(#[from] ConfigLoadError),
    /// The course is unknown, unreadable or invalid.
    #[error(transparent)]
    Course(#[from] CourseLoadError),
    /// The robot config or URDF is invalid.
    #[error(transparent)]
    Robot(#[from] RobotLoadError),
    /// The robot, course and config do not make a simulator.
    #[error(transparent)]
    Build(#[from] SimBuildError),
    /// The deployment could not be joined.
    #[error(transparent)]
    Runtime(#[from] RuntimeInitError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// The loop stopped with an error.
    #[error(transparent)]
    Run(#[from] SimRunError),
}

impl ClassifyExit for SimProcessError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Config(_) | Self::Course(_) | Self::Robot(_) | Self::Build(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Signals(_) | Self::Run(_) => ExitClass::Runtime,
        }
    }
}

fn main() -> ExitCode {
    process::init_logging();
    process::exit_with(run(Args::parse()))
}

fn run(args: Args) -> Result<(), SimProcessError> {
    let mut config = match &args.config {
        Some(path) => SimConfig::load(path)?,
        None => SimConfig::default(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    let mut course = match &args.course {
        Some(name) => Course::find(name)?,
        None => Course::flat(0.8),
    };
    if let Some(v) = args.variant {
        course = course.randomized(v);
    }
    let robot = cairn_robots::config::load_robot(&config.robot_config, None)?;
    let mut sim = Sim::new(&config, &robot, &course)?;
    let runtime = Runtime::from_env("cairn-sim")?;
    let shutdown = Shutdown::install().map_err(SimProcessError::Signals)?;
    let mut systemd = Systemd::from_env();
    tracing::info!(course = %course.name, clock = ?config.clock.mode, seed = config.seed, "simulating");
    let s = cairn_sim::run::run(&runtime, &mut sim, &config.clock, &shutdown, &mut systemd)?;
    systemd.stopping();
    tracing::info!(steps = s.steps, timeouts = s.timeouts, clouds = s.clouds, fallen = s.fallen, bus = ?s.bus, "stopped");
    Ok(())
}
