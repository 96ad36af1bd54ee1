//! `cairn report RUN.mcap`: the run report of a recording (`cairn_report::RunReport`) as an
//! aligned table or JSON, judged against a goal when one is given; exits 1 when the run did not
//! reach it.

use std::path::PathBuf;

use cairn_report::{Outcome, ReportConfig, RunGoal, RunReport};

/// Arguments of `cairn report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// The recording.
    pub file: PathBuf,
    /// Print JSON (the `report.json` format) instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report to this file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Goal position `X,Y` (m, frame of the position used: ground truth's when recorded); with
    /// it the report has an outcome and `cairn` exits 1 unless it is a success.
    #[arg(long, value_name = "X,Y", value_parser = parse_xy)]
    pub goal: Option<[f64; 2]>,
    /// With `--goal`: reached within this horizontal distance, m.
    #[arg(long, default_value_t = 0.3, requires = "goal")]
    pub tolerance_m: f64,
    /// With `--goal`: longest the walk may take from its first walking tick, s.
    #[arg(long, default_value_t = 120.0, requires = "goal")]
    pub timeout_s: f64,
    /// |touchdown error| above which a touchdown is late or early, s.
    #[arg(long, default_value_t = ReportConfig::default().late_touchdown_threshold_s)]
    pub late_threshold_s: f64,
}

fn parse_xy(text: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = text.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|e| format!("`{text}`: {e}"))?;
    <[f64; 2]>::try_from(v).map_err(|_| format!("`{text}`: give X,Y"))
}

/// The run did not reach its goal (a failure of the run: exit 1).
#[derive(Debug, thiserror::Error)]
#[error("the run did not reach its goal: {0:?}")]
pub struct GoalNotReachedError(pub cairn_report::FailureReason);

/// Runs `cairn report`.
pub fn run(args: ReportArgs) -> anyhow::Result<()> {
    let rec = cairn_report::read(&args.file)?;
    let config = ReportConfig { late_touchdown_threshold_s: args.late_threshold_s, ..ReportConfig::default() };
    let goal = args.goal.map(|goal_xy_m| RunGoal { goal_xy_m, tolerance_m: args.tolerance_m, timeout_s: args.timeout_s });
    let report = RunReport::from_recording(&rec, &config, goal.as_ref())?;
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(path) = &args.out {
        std::fs::write(path, format!("{json}\n")).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    }
    if args.json {
        println!("{json}");
    } else {
        println!("file  {}", args.file.display());
        print!("{report}");
    }
    match report.outcome {
        Some(Outcome::Failure(reason)) => Err(GoalNotReachedError(reason).into()),
        _ => Ok(()),
    }
}
