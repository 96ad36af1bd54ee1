//! `cairn`: run a deployment and look inside it. Conventions follow the ros2 CLI where they fit
//! (`topics`, `echo`, `hz`, `record`, `info`); every listing has `--json` for scripts.

mod cmd;

use std::process::ExitCode;

use cairn_runtime::process::{ClassifyExit, ExitClass};
use clap::{Parser, Subcommand};

/// Cairn: autonomous quadruped locomotion over rough terrain.
#[derive(Parser, Debug)]
#[command(name = "cairn", version, about)]
struct Cli {
    /// Deployment to talk to (default: $CAIRN_DEPLOYMENT, else "default").
    #[arg(long, global = true)]
    deployment: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job: the whole stack walks a course on the simulated robot, end to end, and
    /// reports how it went (run folder with the MCAP recording); exits 1 when the run fails.
    Demo(cmd::demo::DemoArgs),
    /// Every course of the paper in K variants (`cairn demo` runs); success rate and speed per
    /// course beside the paper's; exits 1 when a run does not succeed.
    Courses(cmd::courses::CoursesArgs),
    /// The fault-injection suite: runs of the stack walking in real time, each with one fault
    /// (kill -9 or SIGSTOP of a process, bus frames lost and corrupted, broken samples),
    /// judged against ground truth; a table of runs and passes per fault; exits 1 when a run
    /// fails.
    Faults(cmd::faults::FaultsArgs),
    /// Run a launch file under the supervisor in the foreground, with a health view.
    Up(cmd::up::UpArgs),
    /// Show the supervisor's health of every process and channel.
    Status(cmd::status::StatusArgs),
    /// Ask the supervisor to start, stop or hot-swap a process, or to re-arm.
    Request(cmd::request::RequestArgs),
    /// Hot-swap a role's active process while the robot runs: `cairn swap planner --to xgait`.
    Swap(cmd::request::SwapArgs),
    /// List the channels of the deployment with type, rate, publishers and subscribers.
    Topics(cmd::topics::TopicsArgs),
    /// Print the samples of a channel as JSON lines.
    Echo(cmd::echo::EchoArgs),
    /// Measure the rate of a channel.
    Hz(cmd::hz::HzArgs),
    /// Record every channel of the deployment to an MCAP file.
    Record(cmd::record::RecordArgs),
    /// Summarise an MCAP recording: channels, counts, duration.
    Info(cmd::info::InfoArgs),
    /// Replay a recording's controller inputs through this build's controller and compare its
    /// joint commands with the recorded ones bit for bit; exits 1 when one differs.
    ///
    /// Reports the ticks replayed and identical, the first difference (controller instance,
    /// tick, joint, field, recorded and replayed value) and the largest difference per field.
    /// Exits 2 when the recording cannot be replayed (truncated, a channel missing or of another
    /// layout, statuses with a gap, a status naming a sample not recorded).
    Replay(cmd::replay::ReplayArgs),
    /// The run report of a recording: distance, steps, DCM tracking, drift, tick timing, health, outcome.
    Report(cmd::report::ReportArgs),
    /// The PNG plots of a recording: top view, gait timing, DCM/CoM and base height.
    Plot(cmd::plot::PlotArgs),
    /// Benchmarks.
    Bench(cmd::bench::BenchArgs),
    /// The simulator's courses: `cairn sim show COURSE` renders one from above.
    Sim(cmd::sim::SimArgs),
    /// The controller's trials on terrain (slopes, turns, speed, pushes) over seeds, in the
    /// lockstep loop; exits 1 when a run does not succeed.
    Trial(cmd::trial::TrialArgs),
    /// Plan footsteps offline with A* on a course's terrain or a saved regions file; prints
    /// the steps with their timing and the search's statistics; exits 1 with no plan.
    Plan(cmd::plan::PlanArgs),
    /// Run the perception pipeline once on a recorded cloud (.pcd, .ply, .xyz); prints the
    /// planar regions found and the time per stage.
    Segment(cmd::segment::SegmentArgs),
    /// Rigid-body dynamics of a URDF at given states, as JSON.
    Dyn(cmd::dyn_cmd::DynArgs),
    /// Print a URDF's tree, masses, limits and validation findings.
    CheckUrdf(cmd::check_urdf::CheckUrdfArgs),
}

fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of our output goes away
    // (`cairn echo ... | head`) instead of panicking on a broken pipe.
    // SAFETY: restoring the default disposition of a signal; no handler is involved.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cairn_runtime::process::init_logging();
    let cli = Cli::parse();
    let deployment = cli.deployment.as_deref();
    let result = match cli.command {
        Command::Demo(a) => cmd::demo::run(a, deployment),
        Command::Faults(a) => cmd::faults::run(a),
        Command::Courses(a) => cmd::courses::run(a),
        Command::Up(a) => cmd::up::run(a, deployment),
        Command::Status(a) => cmd::status::run(a, deployment),
        Command::Request(a) => cmd::request::run(a, deployment),
        Command::Swap(a) => cmd::request::run_swap(a, deployment),
        Command::Topics(a) => cmd::topics::run(a, deployment),
        Command::Echo(a) => cmd::echo::run(a, deployment),
        Command::Hz(a) => cmd::hz::run(a, deployment),
        Command::Record(a) => cmd::record::run(a, deployment),
        Command::Info(a) => cmd::info::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Plot(a) => cmd::plot::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Sim(a) => cmd::sim::run(a),
        Command::Trial(a) => cmd::trial::run(a),
        Command::Plan(a) => cmd::plan::run(a),
        Command::Segment(a) => cmd::segment::run(a),
        Command::Dyn(a) => cmd::dyn_cmd::run(a),
        Command::CheckUrdf(a) => cmd::check_urdf::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cairn: {}", error_chain(&e));
            ExitCode::from(exit_class(&e).code())
        }
    }
}

/// The class of a subcommand's failure (the README's exit rule): that of the first error in the
/// chain that knows its class, else [`ExitClass::Config`], since what `cairn` refuses by itself
/// is an argument (an unknown channel, a file that does not load, a request the supervisor
/// refused).
fn exit_class(e: &anyhow::Error) -> ExitClass {
    e.chain().find_map(class_of).unwrap_or(ExitClass::Config)
}

fn class_of(cause: &(dyn std::error::Error + 'static)) -> Option<ExitClass> {
    use cairn_runtime::{config::ConfigLoadError, AnySubscriberOpenError, DeploymentNameError, PublishError, PublisherOpenError, RuntimeInitError, SubscriberOpenError};
    let classify = |e: &dyn ClassifyExit| Some(e.exit_class());
    if let Some(e) = cause.downcast_ref::<cairn_supervisor::SupervisorStartError>() {
        classify(e)
    } else if let Some(e) = cause.downcast_ref::<cairn_recorder::RecorderRunError>() {
        classify(e)
    } else if let Some(e) = cause.downcast_ref::<cairn_recorder::RecordingReadError>() {
        classify(e)
    } else if let Some(e) = cause.downcast_ref::<ConfigLoadError>() {
        classify(e)
    } else if let Some(e) = cause.downcast_ref::<DeploymentNameError>() {
        classify(e)
    } else if let Some(e) = cause.downcast_ref::<RuntimeInitError>() {
        classify(e)
    } else if cause.is::<PublisherOpenError>()
        || cause.is::<SubscriberOpenError>()
        || cause.is::<AnySubscriberOpenError>()
        || cause.is::<PublishError>()
        || cause.is::<cmd::SupervisorSilentError>()
        || cause.is::<cmd::trial::TrialsFailedError>()
        || cause.is::<cmd::demo::DemoFailedError>()
        || cause.is::<cmd::faults::FaultsFailedError>()
        || cause.is::<cmd::courses::CoursesFailedError>()
        || cause.is::<cmd::replay::ReplayDiffersError>()
        || cause.is::<cmd::report::GoalNotReachedError>()
        || cause.is::<cmd::echo::NoSampleError>()
        || cause.is::<cmd::plan::NoPlanError>()
        || cause.is::<cmd::segment::SegmentPngError>()
    {
        Some(ExitClass::Runtime)
    } else {
        None
    }
}

/// The error and its causes, `: `-joined, skipping a cause its parent's message already quotes
/// (our error types put their cause in the message, which `anyhow`'s `{:#}` would repeat).
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !out.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
    }
    out
}
