//! A demo run's folder and deployment: the configs of the launch file's processes, copied into
//! `runs/<time>-<course>/config/` with the run's course, seed, gait and clock applied, and the
//! launch file's processes pointed at them (so the folder records exactly what ran), and a
//! deployment name of the run's own, so runs in parallel never share a channel.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use cairn_planner::config::PlannerConfig;
use cairn_planner::stream::StreamConfig;
use cairn_planner::xgait::XGaitConfig;
use cairn_sim::course::Course;
use cairn_supervisor::launch::{Launch, LaunchFile};
use shared_types::Gait;

/// What a run is asked to do: the demo's arguments after defaults from the course.
#[derive(Debug, Clone)]
pub struct RunPlan {
    /// The course name or file as given.
    pub course_arg: String,
    /// The course, its variant applied.
    pub course: Course,
    /// The simulator's seed.
    pub seed: u64,
    /// The course's randomised variant, if any.
    pub variant: Option<u64>,
    /// Real time instead of lockstep.
    pub realtime: bool,
    /// The gait.
    pub gait: Gait,
    /// The commanded speed (the streaming planner's), m/s: by default the one that averages
    /// the paper's speed over the course ([`command_for_average`]).
    pub speed_m_s: f64,
    /// Swing duration, s.
    pub swing_s: f64,
    /// Double-support duration, s.
    pub double_support_s: f64,
    /// Plan with A* to the goal (true) or stream X-Gait at `speed_m_s` (false).
    pub astar: bool,
    /// Run the perception (false on the courses the paper walked blind).
    pub perception: bool,
    /// The streaming planner's timing as the run's planner config sets it: its start delay
    /// and acceleration limit decide the command speed and where streaming stops.
    pub stream: StreamConfig,
    /// More config edits, each for the process named (`sim`, `motor-driver`, `controller`):
    /// `cairn faults`' bus faults and real-time settings.
    pub extra_edits: Vec<(&'static str, Edit)>,
}

/// The paper's swing for an amble (the lockstep trials' gym platform and rock field), s.
const AMBLE_SWING_S: f64 = 0.4;
/// The paper's double support for an amble, s.
const AMBLE_DOUBLE_SUPPORT_S: f64 = 0.1;

impl RunPlan {
    /// The plan for `course`: the given choices, else the course's hints (gait, speed, swing,
    /// planner, blind), else an amble with A*; a trot without hints takes the swing and double
    /// support of `planner`'s `[xgait]`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(course_arg: &str, seed: u64, variant: Option<u64>, realtime: bool, gait: Option<Gait>, speed_m_s: Option<f64>, astar: Option<bool>, planner: &PlannerTiming) -> anyhow::Result<Self> {
        let mut course = Course::find(course_arg)?;
        if let Some(v) = variant {
            course = course.randomized(v);
        }
        let h = &course.hints;
        let gait = gait.or_else(|| gait_named(&h.gait)).unwrap_or(Gait::Amble);
        let (swing, ds) = if gait == Gait::Amble { (AMBLE_SWING_S, AMBLE_DOUBLE_SUPPORT_S) } else { (planner.xgait.swing_s, planner.xgait.double_support_s) };
        let swing_s = if h.swing_duration_s > 0.0 { h.swing_duration_s } else { swing };
        let double_support_s = if h.double_support_s > 0.0 { h.double_support_s } else { ds };
        let length_m = (course.goal.xy_m[0] - course.start.xy_m[0]).hypot(course.goal.xy_m[1] - course.start.xy_m[1]);
        let paper_m_s = if h.speed_m_s > 0.0 { h.speed_m_s } else { 0.3 };
        let stream = planner.stream;
        let speed_m_s = speed_m_s.unwrap_or_else(|| command_for_average(length_m, paper_m_s, &stream));
        if !(speed_m_s.is_finite() && speed_m_s > 0.0 && speed_m_s <= shared_types::MAX_SPEED_M_S) {
            bail!("--speed must be in (0, {}] m/s, got {speed_m_s}", shared_types::MAX_SPEED_M_S);
        }
        let astar = astar.unwrap_or(h.planner != "xgait");
        let perception = !h.blind || astar;
        Ok(Self { course_arg: course_arg.to_string(), course, seed, variant, realtime, gait, speed_m_s, swing_s, double_support_s, astar, perception, stream, extra_edits: Vec::new() })
    }

    /// The run folder's name: `<UTC time>-<course>[-v<variant>]-s<seed>`.
    pub fn folder_name(&self, unix_s: u64) -> String {
        let variant = self.variant.map(|v| format!("-v{v}")).unwrap_or_default();
        format!("{}-{}{variant}-s{}", utc_stamp(unix_s), self.course.name, self.seed)
    }
}

/// The commanded speed at which a streamed walk of `length_m` averages `average_m_s` from the
/// command to the stop: the walk takes `L / v + v / a` (speeding up and slowing down at the
/// planner's `a`) plus the start delay, so `v` is the smaller root of
/// `v^2 / a - (L / average - delay) v + L = 0`; the average itself when no command reaches it.
fn command_for_average(length_m: f64, average_m_s: f64, stream: &StreamConfig) -> f64 {
    let a = stream.max_linear_acceleration_m_s2;
    let b = length_m / average_m_s - stream.start_delay_s;
    let disc = b * b - 4.0 * length_m / a;
    if !(length_m > 0.0 && average_m_s > 0.0 && disc >= 0.0) {
        return average_m_s;
    }
    ((b - disc.sqrt()) * a / 2.0).min(shared_types::MAX_SPEED_M_S)
}

fn gait_named(name: &str) -> Option<Gait> {
    match name {
        "trot" => Some(Gait::Trot),
        "amble" => Some(Gait::Amble),
        "pace" => Some(Gait::Pace),
        _ => None,
    }
}

/// The X-Gait phase of `gait`, rad (paper section 4).
fn phase_rad(gait: Gait) -> f64 {
    match gait {
        Gait::Trot => std::f64::consts::PI,
        Gait::Amble => std::f64::consts::FRAC_PI_2,
        Gait::Pace => 0.0,
    }
}

/// `YYYYmmdd-HHMMSS` in UTC.
pub fn utc_stamp(unix_s: u64) -> String {
    let (days, secs) = ((unix_s / 86_400) as i64, unix_s % 86_400);
    // Civil-from-days (Howard Hinnant's algorithm): no date crate for one folder name.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", secs / 3600, secs / 60 % 60, secs % 60)
}

/// What a run plan takes from the streaming planner's config: the trot's timing, and the
/// start delay and acceleration limit that decide the command speed and where streaming stops.
#[derive(Debug, Clone, Default)]
pub struct PlannerTiming {
    /// `[xgait]`.
    pub xgait: XGaitConfig,
    /// `[stream]`.
    pub stream: StreamConfig,
}

impl PlannerTiming {
    /// From the config the launch file's streaming planner (`planner-xgait`) reads, its
    /// `--config` (relative to the working directory, as the launched processes read it); the
    /// planner's defaults when it has none.
    pub fn of_launch(launch_path: &Path) -> anyhow::Result<Self> {
        let file: LaunchFile = cairn_runtime::config::load(launch_path)?;
        let config = file.processes.iter().find(|p| p.name == "planner-xgait").and_then(|p| flag_value(&p.args, "--config"));
        let Some(path) = config else { return Ok(Self::default()) };
        let c = PlannerConfig::load(Path::new(path)).with_context(|| format!("the streaming planner's config in {}", launch_path.display()))?;
        Ok(Self { xgait: c.xgait, stream: c.stream })
    }
}

/// A run's deployment, ready for the supervisor.
pub struct RunSetup {
    /// The launch, every process pointed at the run's configs.
    pub launch: Launch,
    /// The MCAP recording the recorder writes.
    pub recording: PathBuf,
}

/// Writes the run's configs into `dir/config/` and builds its launch from `launch_path`;
/// commands are looked up in `search_dirs` first.
pub fn prepare(plan: &RunPlan, launch_path: &Path, dir: &Path, deployment: &str, search_dirs: &[PathBuf]) -> anyhow::Result<RunSetup> {
    let config_dir = dir.join("config");
    std::fs::create_dir_all(&config_dir).with_context(|| format!("creating {}", config_dir.display()))?;
    let mut file: LaunchFile = cairn_runtime::config::load(launch_path)?;
    file.deployment = deployment.to_string();
    let recording = dir.join("run.mcap");
    for p in &mut file.processes {
        let config = flag_value(&p.args, "--config").map(PathBuf::from);
        match p.name.as_str() {
            "recorder" => {
                if config.is_some() {
                    let out = derive(config.as_deref(), &config_dir.join("recorder.toml"), &[])?;
                    set_flag(&mut p.args, "--config", &out);
                }
                set_flag(&mut p.args, "--output", &recording.display().to_string());
            }
            "sim" => {
                let out = derive(config.as_deref(), &config_dir.join("sim.toml"), &sim_edits(plan))?;
                set_flag(&mut p.args, "--config", &out);
                set_flag(&mut p.args, "--course", &plan.course_arg);
                set_flag(&mut p.args, "--seed", &plan.seed.to_string());
                if let Some(v) = plan.variant {
                    set_flag(&mut p.args, "--variant", &v.to_string());
                }
            }
            "motor-driver" => {
                let out = derive(config.as_deref(), &config_dir.join("driver.toml"), &driver_edits(plan))?;
                set_flag(&mut p.args, "--config", &out);
            }
            "controller" | "perception" => {
                let edits = if p.name == "controller" { controller_edits(plan) } else { Vec::new() };
                let out = derive(config.as_deref(), &config_dir.join(format!("{}.toml", p.name)), &edits)?;
                set_flag(&mut p.args, "--config", &out);
                if p.name == "perception" {
                    p.autostart = plan.perception;
                }
            }
            "planner-astar" | "planner-xgait" | "planner-astar-standby" => {
                let out = derive(config.as_deref(), &config_dir.join(format!("{}.toml", p.name)), &planner_edits(plan))?;
                set_flag(&mut p.args, "--config", &out);
                p.autostart = match p.name.as_str() {
                    "planner-astar" => plan.astar,
                    "planner-xgait" => !plan.astar,
                    _ => false,
                };
            }
            _ => {}
        }
    }
    std::fs::write(dir.join("launch.toml"), toml::to_string_pretty(&launch_summary(&file))?).context("writing the run's launch summary")?;
    let launch = Launch::resolve(file, launch_path, search_dirs)?;
    Ok(RunSetup { launch, recording })
}

/// The processes as launched, for the run folder (`launch.toml`).
fn launch_summary(file: &LaunchFile) -> toml::Table {
    let mut t = toml::Table::new();
    t.insert("deployment".into(), file.deployment.clone().into());
    let procs: Vec<toml::Value> = file
        .processes
        .iter()
        .map(|p| {
            let mut e = toml::Table::new();
            e.insert("name".into(), p.name.clone().into());
            e.insert("command".into(), p.command.clone().into());
            e.insert("args".into(), toml::Value::Array(p.args.iter().cloned().map(Into::into).collect()));
            e.insert("autostart".into(), p.autostart.into());
            toml::Value::Table(e)
        })
        .collect();
    t.insert("process".into(), toml::Value::Array(procs));
    t
}

/// A config edit: a dotted key and its value.
pub type Edit = (&'static str, toml::Value);

fn sim_edits(plan: &RunPlan) -> Vec<Edit> {
    let mut e = vec![("seed", (plan.seed as i64).into())];
    if plan.realtime {
        e.push(("clock.mode", "realtime".into()));
    }
    e.extend(extra_edits(plan, "sim"));
    e
}

/// The plan's extra edits of `process`'s config.
fn extra_edits<'a>(plan: &'a RunPlan, process: &'a str) -> impl Iterator<Item = Edit> + 'a {
    plan.extra_edits.iter().filter(move |(p, _)| *p == process).map(|(_, e)| e.clone())
}

fn driver_edits(plan: &RunPlan) -> Vec<Edit> {
    let mut e = if plan.realtime {
        // The robot's timing: a periodic cycle, replies within the period.
        vec![("pacing", "timer".into()), ("reply_timeout_us", 800.into())]
    } else {
        vec![("pacing", "lockstep".into())]
    };
    e.extend(extra_edits(plan, "motor-driver"));
    e
}

/// The course's ground friction for the contact cones, if it names one.
fn controller_edits(plan: &RunPlan) -> Vec<Edit> {
    let friction = plan.course.hints.contact_friction.map(|mu| ("inverse_dynamics_qp.friction_coefficient", mu.into()));
    friction.into_iter().chain(extra_edits(plan, "controller")).collect()
}

fn planner_edits(plan: &RunPlan) -> Vec<Edit> {
    vec![("xgait.phase_rad", phase_rad(plan.gait).into()), ("xgait.swing_s", plan.swing_s.into()), ("xgait.double_support_s", plan.double_support_s.into())]
}

/// The value after `flag` in `args`.
fn flag_value<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).map(String::as_str)
}

/// Sets the value after `flag` in `args`, appending both when absent.
fn set_flag(args: &mut Vec<String>, flag: &str, value: &str) {
    match args.iter().position(|a| a == flag) {
        Some(i) if i + 1 < args.len() => args[i + 1] = value.to_string(),
        _ => {
            args.push(flag.to_string());
            args.push(value.to_string());
        }
    }
}

/// Writes `base` (a TOML config; an empty one when `None`) to `out` with `edits` applied (dotted
/// keys) and its `robot_config` made absolute, so the copy reads the same robot from anywhere.
/// Returns `out` as text, for a command line.
fn derive(base: Option<&Path>, out: &Path, edits: &[Edit]) -> anyhow::Result<String> {
    let mut table: toml::Table = match base {
        Some(b) => {
            let text = std::fs::read_to_string(b).with_context(|| format!("reading {}", b.display()))?;
            text.parse().with_context(|| format!("parsing {}", b.display()))?
        }
        None => toml::Table::new(),
    };
    if let (Some(b), Some(toml::Value::String(robot))) = (base, table.get("robot_config").cloned()) {
        let dir = b.parent().unwrap_or(Path::new("."));
        let abs = std::path::absolute(dir.join(&robot)).with_context(|| format!("resolving robot_config of {}", b.display()))?;
        table.insert("robot_config".into(), abs.display().to_string().into());
    }
    for (key, value) in edits {
        set_dotted(&mut table, key, value.clone());
    }
    let header = format!("# Written by `cairn demo` from {} for this run.\n", base.map_or("the defaults".to_string(), |b| b.display().to_string()));
    std::fs::write(out, header + &toml::to_string_pretty(&table)?).with_context(|| format!("writing {}", out.display()))?;
    Ok(std::path::absolute(out)?.display().to_string())
}

fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) {
    match key.split_once('.') {
        Some((head, rest)) => {
            let sub = table.entry(head.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if !sub.is_table() {
                *sub = toml::Value::Table(toml::Table::new());
            }
            if let toml::Value::Table(t) = sub {
                set_dotted(t, rest, value);
            }
        }
        None => {
            table.insert(key.to_string(), value);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    /// A fresh scratch folder of this test process, `tag` naming the test.
    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("cairn-demo-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn the_timing_is_the_launched_streaming_planners() {
        let dir = scratch("timing");
        let planner = dir.join("planner.toml");
        std::fs::write(&planner, "robot_config = \"x.toml\"\n[xgait]\nswing_s = 0.3\n[stream]\nstart_delay_s = 1.5\nmax_linear_acceleration_m_s2 = 0.5\n").unwrap();
        let shipped = std::fs::read_to_string(repo().join("deploy/launch/demo.toml")).unwrap();
        assert!(shipped.contains("\"services/planner/planner.toml\""));
        let launch = dir.join("launch.toml");
        std::fs::write(&launch, shipped.replace("\"services/planner/planner.toml\"", &format!("{:?}", planner.display().to_string()))).unwrap();
        let t = PlannerTiming::of_launch(&launch).unwrap();
        assert_eq!((t.xgait.swing_s, t.stream.start_delay_s, t.stream.max_linear_acceleration_m_s2), (0.3, 1.5, 0.5));
        let p = RunPlan::new("slope-trot", 1, None, false, None, None, None, &t).unwrap();
        let walk_s = 7.0 / p.speed_m_s + p.speed_m_s / 0.5 + 1.5;
        assert!((7.0 / walk_s - 0.25).abs() < 1e-9, "the command averages the paper's speed under this planner's timing");
        std::fs::write(&planner, "robot_config = \"x.toml\"\n[stream]\nstart_delay_s = -1.0\n").unwrap();
        let e = format!("{:#}", PlannerTiming::of_launch(&launch).unwrap_err());
        assert!(e.contains("start_delay_s"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn utc_stamps_are_calendar_dates() {
        assert_eq!(utc_stamp(0), "19700101-000000");
        // 2026-12-17 08:28:57 UTC.
        assert_eq!(utc_stamp(1_797_496_137), "20261217-082857");
        assert_eq!(utc_stamp(951_782_400), "20000229-000000", "a leap day");
    }

    #[test]
    fn a_flag_is_replaced_or_appended() {
        let mut a: Vec<String> = ["--config", "a.toml", "--course", "flat"].map(String::from).to_vec();
        set_flag(&mut a, "--course", "gym-platform");
        set_flag(&mut a, "--seed", "3");
        assert_eq!(a, ["--config", "a.toml", "--course", "gym-platform", "--seed", "3"]);
        assert_eq!(flag_value(&a, "--config"), Some("a.toml"));
        assert_eq!(flag_value(&a, "--variant"), None);
    }

    #[test]
    fn dotted_edits_reach_nested_tables_and_the_robot_path_becomes_absolute() {
        let dir = scratch("setup");
        let base = dir.join("base.toml");
        std::fs::write(&base, "robot_config = \"../robots/x.toml\"\n[clock]\nmode = \"lockstep\"\nlockstep_timeout_ms = 5\n").unwrap();
        let out = dir.join("out.toml");
        derive(Some(&base), &out, &[("clock.mode", "realtime".into()), ("seed", 4.into())]).unwrap();
        let t: toml::Table = std::fs::read_to_string(&out).unwrap().parse().unwrap();
        assert_eq!(t["clock"]["mode"].as_str(), Some("realtime"));
        assert_eq!(t["clock"]["lockstep_timeout_ms"].as_integer(), Some(5), "other keys kept");
        assert_eq!(t["seed"].as_integer(), Some(4));
        let robot = PathBuf::from(t["robot_config"].as_str().unwrap());
        assert!(robot.is_absolute() && robot.ends_with("robots/x.toml"), "{}", robot.display());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_plan_takes_the_courses_hints_unless_told_otherwise() {
        let shipped = PlannerConfig::load(&repo().join("services/planner/planner.toml")).unwrap();
        let planner = PlannerTiming { xgait: shipped.xgait, stream: shipped.stream };
        let p = RunPlan::new("gym-platform", 1, None, false, None, None, None, &planner).unwrap();
        assert!(p.astar && p.perception && p.gait == Gait::Amble);
        assert_eq!((p.swing_s, p.double_support_s), (AMBLE_SWING_S, AMBLE_DOUBLE_SUPPORT_S));
        let s = RunPlan::new("slope-trot", 1, None, false, None, None, None, &planner).unwrap();
        assert!(!s.astar && !s.perception && s.gait == Gait::Trot, "the paper trotted the slope blind with streamed steps");
        assert_eq!((s.swing_s, s.double_support_s), (0.33, 0.1));
        // 7 m at 0.25 m/s on average: a little faster while cruising.
        let t = 7.0 / s.speed_m_s + s.speed_m_s / s.stream.max_linear_acceleration_m_s2 + s.stream.start_delay_s;
        assert!(s.speed_m_s > 0.25 && (7.0 / t - 0.25).abs() < 1e-9, "{} m/s averages {} m/s", s.speed_m_s, 7.0 / t);
        let x = RunPlan::new("gym-platform", 1, None, false, Some(Gait::Trot), Some(0.2), Some(false), &planner).unwrap();
        assert!(!x.astar && x.gait == Gait::Trot && x.speed_m_s == 0.2);
        assert!(RunPlan::new("gym-platform", 1, None, false, None, Some(f64::NAN), None, &planner).is_err());
        assert!(RunPlan::new("no-such-course", 1, None, false, None, None, None, &planner).is_err());
        // The rock field's sand reaches the controller's friction cones; the gym keeps its own.
        let r = RunPlan::new("rock-field", 1, None, false, None, None, None, &planner).unwrap();
        assert_eq!(controller_edits(&r), vec![("inverse_dynamics_qp.friction_coefficient", toml::Value::from(0.55))]);
        assert!(controller_edits(&p).is_empty());
    }
}
