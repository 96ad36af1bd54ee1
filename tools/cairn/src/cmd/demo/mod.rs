//! `cairn demo [COURSE]`: the main job. The whole stack under the supervisor (sim, motor-driver,
//! controller, perception, planner, recorder) on its own deployment; the robot stands up, then
//! walks the course to its goal (A* over the perceived regions, or X-Gait streaming on the
//! courses the paper walked blind); a live line shows the progress; the run ends in success,
//! a fall, a timeout, no plan or a process fault; its folder (`runs/<time>-<course>-s<seed>/`)
//! holds the MCAP recording, the configs that ran, `outcome.json`, the run report
//! (`report.json`, `cairn report`'s) and its plots (`plots/`, `cairn plot`'s).
//!
//! Lockstep by default: the simulator steps once per command batch and the driver once per
//! controller command, so the loop runs as fast as the machine allows and simulated time
//! never depends on scheduling (`--realtime`: the robot's timing).

mod judge;
pub(crate) mod setup;
mod swaps;
mod watch;

use std::path::PathBuf;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context;
use cairn_runtime::process::Shutdown;
use cairn_runtime::{Deployment, Runtime};
use serde::Serialize;

pub use judge::{Failure, JudgeConfig};
use setup::{PlannerTiming, RunPlan};

/// Arguments of `cairn demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Course: a name (stepping-stones, slope-trot, gym-platform, rock-field, blind-rocks,
    /// flat-trot) or a course file.
    #[arg(default_value = "gym-platform")]
    pub course: String,
    /// The simulator's seed (sensor noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Walk the course's randomised variant with this seed (default: its nominal layout).
    #[arg(long)]
    pub variant: Option<u64>,
    /// Run in real time (the robot's timing) instead of lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Gait (default: the course's).
    #[arg(long, value_enum)]
    pub gait: Option<GaitArg>,
    /// Speed of the streamed X-Gait, m/s (default: the speed that averages the paper's on the
    /// course, speeding up and slowing down included; A* walks at its gait's timing).
    #[arg(long)]
    pub speed: Option<f64>,
    /// Planner (default: the course's).
    #[arg(long, value_enum)]
    pub planner: Option<PlannerArg>,
    /// Launch file the run's deployment is built from.
    #[arg(long, default_value = "deploy/launch/demo.toml")]
    pub launch: PathBuf,
    /// Where run folders are made.
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// The longest walk, s of simulated time (default: three times the course's length at the
    /// paper's speed, at least 60 s).
    #[arg(long)]
    pub timeout_s: Option<f64>,
    /// No live progress line.
    #[arg(long)]
    pub quiet: bool,
    /// Print the outcome as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Hot-swap the A* planner with its standby every S seconds of wall time while the robot
    /// walks (`cairn swap planner --to astar-standby`, then back); A* runs only.
    #[arg(long, value_name = "S")]
    pub swap_every: Option<f64>,
}

/// `--gait`.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum GaitArg {
    /// Diagonal pairs.
    Trot,
    /// Four-beat walk.
    Amble,
    /// Lateral pairs.
    Pace,
}

/// `--planner`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlannerArg {
    /// A* to the course's goal over the perceived terrain.
    Astar,
    /// X-Gait streaming at `--speed` towards the goal.
    Xgait,
}

/// A demo run ended without success: a failure of the run (exit 1), not of the arguments.
#[derive(Debug, thiserror::Error)]
#[error("the run failed: {failure} (run folder {})", folder.display())]
pub struct DemoFailedError {
    /// Why.
    pub failure: Failure,
    /// The run's folder.
    pub folder: PathBuf,
}

/// What a demo run did, for `outcome.json` and the summary.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct DemoOutcome {
    /// Course name.
    pub course: String,
    /// Simulator seed.
    pub seed: u64,
    /// Course variant, if any.
    pub variant: Option<u64>,
    /// `astar` or `xgait`.
    pub planner: String,
    /// Gait name.
    pub gait: String,
    /// Lockstep or real time.
    pub clock: String,
    /// Reached the goal.
    pub success: bool,
    /// Why not.
    pub failure: Option<Failure>,
    /// Simulated time of the walk (goal sent to end), s.
    pub walk_s: f64,
    /// True distance covered by the stance centre from the walk's start, straight line, m.
    pub distance_m: f64,
    /// `distance_m / walk_s`, m/s.
    pub average_speed_m_s: f64,
    /// The true stance centre's distance to the goal at the end, m.
    pub goal_error_m: f64,
    /// The paper's average speed on this course, m/s (the course's hint).
    pub paper_speed_m_s: f64,
    /// Wall time of the whole run (start-up, walk, shutdown), s.
    pub wall_s: f64,
    /// Simulated time of the whole run, s.
    pub sim_s: f64,
    /// Touchdowns counted from the controller's contact flags, as the report counts them.
    pub touchdowns: u64,
    /// Plans received from the planner.
    pub plans: u64,
    /// Sweeps the perception integrated.
    pub sweeps: u64,
    /// Deadline misses the supervisor counted, all processes.
    pub deadline_misses: u64,
    /// Restarts the supervisor made, all processes.
    pub restarts: u64,
    /// The run folder.
    pub folder: PathBuf,
    /// The MCAP recording.
    pub recording: PathBuf,
    /// The planner hot-swaps of `--swap-every`, if asked for.
    #[serde(default)]
    pub swaps: Option<swaps::SwapTally>,
}

/// Runs `cairn demo` on `deployment` (default: `demo-<pid>`, a deployment of the run's own).
pub fn run(args: DemoArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let outcome = run_demo(&args, deployment)?;
    std::fs::write(outcome.folder.join("outcome.json"), serde_json::to_string_pretty(&outcome)?).context("writing outcome.json")?;
    let report = write_report(&outcome);
    if let Err(e) = &report {
        eprintln!("cairn demo: no report from {}: {e:#}", outcome.recording.display());
    }
    if args.json {
        println!("{}", serde_json::to_string(&outcome)?);
    } else {
        print!("{}", summary_table(&outcome));
        if let Ok((r, plots)) = &report {
            println!("\n{r}\nplots: {}", plots.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
        }
    }
    match outcome.failure {
        None => Ok(()),
        Some(failure) => Err(DemoFailedError { failure, folder: outcome.folder }.into()),
    }
}

/// The run report of `outcome`'s recording (`cairn report`'s) into `report.json` and its plots
/// into `plots/` of the run folder. The outcome is the judge's (`outcome.json`), so the report
/// is made without a goal of its own.
fn write_report(outcome: &DemoOutcome) -> anyhow::Result<(cairn_report::RunReport, Vec<PathBuf>)> {
    let rec = cairn_report::read(&outcome.recording)?;
    let report = cairn_report::RunReport::from_recording(&rec, &cairn_report::ReportConfig::default(), None)?;
    std::fs::write(outcome.folder.join("report.json"), serde_json::to_string_pretty(&report)?).context("writing report.json")?;
    let plots = cairn_report::write_plots(&rec, &outcome.folder.join("plots"))?;
    Ok((report, plots))
}

/// Runs one demo (the module docs), returning its outcome; errors are a run that could not
/// be set up.
pub fn run_demo(args: &DemoArgs, deployment: Option<&str>) -> anyhow::Result<DemoOutcome> {
    let wall = Instant::now();
    let gait = args.gait.map(|g| match g {
        GaitArg::Trot => shared_types::Gait::Trot,
        GaitArg::Amble => shared_types::Gait::Amble,
        GaitArg::Pace => shared_types::Gait::Pace,
    });
    let planner = PlannerTiming::of_launch(&args.launch)?;
    let plan = RunPlan::new(&args.course, args.seed, args.variant, args.realtime, gait, args.speed, args.planner.map(|p| p == PlannerArg::Astar), &planner)?;
    match args.swap_every {
        Some(s) if !(s.is_finite() && s > 0.0) => anyhow::bail!("--swap-every must be a positive number of seconds, got {s}"),
        Some(_) if !plan.astar => anyhow::bail!("--swap-every swaps the A* planner with its standby: this run plans with X-Gait"),
        _ => {}
    }
    let unix_s = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let folder = std::path::absolute(args.runs_dir.join(plan.folder_name(unix_s)))?;
    let deployment = deployment.map_or_else(|| format!("demo-{}", std::process::id()), str::to_string);
    let search: Vec<PathBuf> = std::env::current_exe().ok().and_then(|p| p.parent().map(|d| d.to_path_buf())).into_iter().collect();
    let run = setup::prepare(&plan, &args.launch, &folder, &deployment, &search)?;
    eprintln!("cairn demo: {} ({}), {} with {}, seed {}{}; run folder {}", plan.course.name, plan.course.description, gait_name(plan.gait), if plan.astar { "A*" } else { "X-Gait streaming" }, plan.seed, plan.variant.map(|v| format!(", variant {v}")).unwrap_or_default(), folder.display());
    let shutdown = Shutdown::install()?;
    let runtime = Runtime::new(Deployment::new(&deployment)?, "supervisor")?;
    let swapper = args.swap_every.map(|every_s| {
        let (deployment, stop) = (deployment.clone(), shutdown.clone());
        std::thread::spawn(move || swaps::swap_loop(&deployment, every_s, &stop))
    });
    let launch = run.launch;
    let supervisor_stop = shutdown.clone();
    let supervisor = std::thread::spawn(move || cairn_supervisor::run(&launch, &runtime, &supervisor_stop, &mut |_| {}));
    let watched = watch::watch(&deployment, &plan, judge_config(&plan, args.timeout_s), &shutdown, !args.quiet, &|| supervisor.is_finished());
    shutdown.request();
    let stopped = supervisor.join().map_err(|_| anyhow::anyhow!("the supervisor thread panicked"))?;
    let swaps = swapper.map(|s| s.join().map_err(|_| anyhow::anyhow!("the swap thread panicked"))?.context("the planner hot-swaps")).transpose()?;
    let w = watched?;
    stopped.context("the supervisor")?;
    // Every process of the run has stopped: nothing of its shared memory may stay behind.
    Deployment::new(&deployment)?.remove_all_files().context("removing the run's shared memory")?;
    let walk_s = w.walk_s;
    Ok(DemoOutcome {
        course: plan.course.name.clone(),
        seed: plan.seed,
        variant: plan.variant,
        planner: if plan.astar { "astar" } else { "xgait" }.to_string(),
        gait: gait_name(plan.gait).to_string(),
        clock: if plan.realtime { "realtime" } else { "lockstep" }.to_string(),
        success: w.result.is_ok(),
        failure: w.result.err(),
        walk_s,
        distance_m: w.distance_m,
        average_speed_m_s: if walk_s > 0.0 { w.distance_m / walk_s } else { 0.0 },
        goal_error_m: w.goal_error_m,
        paper_speed_m_s: plan.course.hints.speed_m_s,
        wall_s: wall.elapsed().as_secs_f64(),
        sim_s: w.sim_s,
        touchdowns: w.touchdowns,
        plans: w.plans,
        sweeps: w.sweeps,
        deadline_misses: w.deadline_misses,
        restarts: w.restarts,
        folder,
        recording: run.recording,
        swaps,
    })
}

fn gait_name(g: shared_types::Gait) -> &'static str {
    match g {
        shared_types::Gait::Trot => "trot",
        shared_types::Gait::Amble => "amble",
        shared_types::Gait::Pace => "pace",
    }
}

/// The judge's limits for `plan`: the walk may take three times the course at the paper's
/// speed (at least 60 s), or `timeout_s`.
fn judge_config(plan: &RunPlan, timeout_s: Option<f64>) -> JudgeConfig {
    let c = &plan.course;
    let length_m = (c.goal.xy_m[0] - c.start.xy_m[0]).hypot(c.goal.xy_m[1] - c.start.xy_m[1]);
    let paper = if c.hints.speed_m_s > 0.0 { c.hints.speed_m_s } else { 0.1 };
    JudgeConfig {
        goal_xy_m: c.goal.xy_m,
        tolerance_m: judge::GOAL_TOLERANCE_M,
        settle_s: 1.0,
        timeout_s: timeout_s.unwrap_or((3.0 * length_m / paper).max(60.0)),
        no_plan_s: if plan.astar { 30.0 } else { 0.0 },
        stand_s: 2.0,
        stand_timeout_s: 60.0,
    }
}

/// The summary printed at the end.
fn summary_table(o: &DemoOutcome) -> String {
    let result = match &o.failure {
        None => "success".to_string(),
        Some(f) => format!("FAILED: {f}"),
    };
    let rows: Vec<(&str, String)> = vec![
        ("course", format!("{} (seed {}{})", o.course, o.seed, o.variant.map(|v| format!(", variant {v}")).unwrap_or_default())),
        ("planner, gait, clock", format!("{}, {}, {}", o.planner, o.gait, o.clock)),
        ("result", result),
        ("distance", format!("{:.2} m in {:.1} s (goal error {:.2} m)", o.distance_m, o.walk_s, o.goal_error_m)),
        ("average speed", format!("{:.3} m/s (paper: {:.3} m/s)", o.average_speed_m_s, o.paper_speed_m_s)),
        ("touchdowns, plans, sweeps", format!("{}, {}, {}", o.touchdowns, o.plans, o.sweeps)),
        ("deadline misses, restarts", format!("{}, {}", o.deadline_misses, o.restarts)),
        ("planner hot-swaps", o.swaps.as_ref().map_or("none asked".into(), |s| format!("{} of {} done{}", s.done, s.asked, s.refused.first().map(|r| format!(" (first refusal: {r})")).unwrap_or_default()))),
        ("time", format!("{:.1} s simulated in {:.1} s wall ({:.2}x real time)", o.sim_s, o.wall_s, if o.wall_s > 0.0 { o.sim_s / o.wall_s } else { 0.0 })),
        ("recording", o.recording.display().to_string()),
        ("run folder", o.folder.display().to_string()),
    ];
    let w = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    rows.iter().map(|(k, v)| format!("{k:<w$}  {v}\n")).collect()
}
