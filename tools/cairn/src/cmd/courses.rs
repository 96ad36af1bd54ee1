//! `cairn courses`: every course of the paper, each in K variants (the nominal layout, then
//! K-1 randomised layouts from the seed), each run a `cairn demo` child process of its own
//! (its own deployment, its own run folder), `--jobs` at a time; then per course the success
//! rate and the average speed beside the paper's.

use std::path::PathBuf;
use std::process::{Command, Stdio};

use anyhow::{bail, Context};
use serde::Serialize;

use super::demo::DemoOutcome;

/// Arguments of `cairn courses`.
#[derive(clap::Args, Debug)]
pub struct CoursesArgs {
    /// Runs per course: the nominal layout, then randomised variants.
    #[arg(long, default_value_t = 1)]
    pub variants: u64,
    /// The simulator's seed; variant i is randomised with seed + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Runs at a time (default: one per two cores, since a run keeps about two busy: the 1 kHz
    /// loop and the perception).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Only these courses (default: all six).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Where run folders are made.
    #[arg(long, default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Print the table as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Some runs of `cairn courses` did not succeed (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("{failed} of {runs} runs did not reach their goal")]
pub struct CoursesFailedError {
    /// Runs that failed.
    pub failed: usize,
    /// Runs made.
    pub runs: usize,
}

/// One course's figures.
#[derive(Debug, Clone, Serialize)]
pub struct CourseRow {
    /// Course name.
    pub course: String,
    /// Runs made.
    pub runs: usize,
    /// Runs that reached the goal.
    pub successes: usize,
    /// `successes / runs`.
    pub success_rate: f64,
    /// Mean average speed of the successful runs, m/s.
    pub mean_speed_m_s: Option<f64>,
    /// The nominal layout's run reached the goal at least at the paper's speed.
    pub nominal_meets_paper: bool,
    /// The paper's average speed here, m/s.
    pub paper_speed_m_s: f64,
    /// Why the failed runs failed.
    pub failures: Vec<String>,
}

/// Runs `cairn courses`.
pub fn run(args: CoursesArgs) -> anyhow::Result<()> {
    if args.variants == 0 {
        bail!("--variants must be at least 1");
    }
    let courses: Vec<String> = if args.only.is_empty() { cairn_sim::course::NAMED_COURSES.iter().map(|s| s.to_string()).collect() } else { args.only.clone() };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or((cores / 2).max(1)).max(1);
    let work: Vec<(String, Option<u64>)> = courses.iter().flat_map(|c| (0..args.variants).map(move |i| (c.clone(), (i > 0).then_some(args.seed + i)))).collect();
    eprintln!("cairn courses: {} runs ({} courses x {} variants), {jobs} at a time", work.len(), courses.len(), args.variants);
    let exe = std::env::current_exe().context("finding the cairn executable")?;
    let mut outcomes: Vec<(String, Result<DemoOutcome, String>)> = Vec::new();
    for chunk in work.chunks(jobs) {
        let children: Vec<_> = chunk.iter().map(|(course, variant)| (course.clone(), spawn(&exe, course, *variant, &args))).collect();
        for (course, child) in children {
            let outcome = child.and_then(collect);
            match &outcome {
                Ok(o) => eprintln!("  {course}{}: {} in {:.1} s, {:.3} m/s", variant_text(o.variant), o.failure.as_ref().map_or("success".to_string(), |f| f.to_string()), o.walk_s, o.average_speed_m_s),
                Err(e) => eprintln!("  {course}: the run could not be made: {e}"),
            }
            outcomes.push((course, outcome));
        }
    }
    let rows: Vec<CourseRow> = courses.iter().map(|c| row(c, &outcomes)).collect();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print!("{}", table(&rows));
    }
    let failed = outcomes.iter().filter(|(_, o)| !o.as_ref().is_ok_and(|o| o.success)).count();
    if failed > 0 {
        return Err(CoursesFailedError { failed, runs: outcomes.len() }.into());
    }
    Ok(())
}

fn variant_text(v: Option<u64>) -> String {
    v.map_or(" (nominal)".to_string(), |v| format!(" (variant {v})"))
}

fn spawn(exe: &std::path::Path, course: &str, variant: Option<u64>, args: &CoursesArgs) -> Result<std::process::Child, String> {
    let mut cmd = Command::new(exe);
    cmd.args(["demo", course, "--quiet", "--json", "--seed", &args.seed.to_string(), "--runs-dir"]).arg(&args.runs_dir);
    if let Some(v) = variant {
        cmd.args(["--variant", &v.to_string()]);
    }
    cmd.stdout(Stdio::piped()).stderr(Stdio::null()).spawn().map_err(|e| format!("cannot start {}: {e}", exe.display()))
}

/// The child's outcome: its JSON line (a failed run still prints one and exits 1).
fn collect(child: std::process::Child) -> Result<DemoOutcome, String> {
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().rev().find(|l| l.starts_with('{')).ok_or_else(|| format!("no outcome printed (exit {:?})", out.status.code()))?;
    serde_json::from_str(line).map_err(|e| format!("unreadable outcome: {e}"))
}

fn row(course: &str, outcomes: &[(String, Result<DemoOutcome, String>)]) -> CourseRow {
    let mine: Vec<&Result<DemoOutcome, String>> = outcomes.iter().filter(|(c, _)| c == course).map(|(_, o)| o).collect();
    let ok: Vec<&DemoOutcome> = mine.iter().filter_map(|o| o.as_ref().ok()).filter(|o| o.success).collect();
    let paper = mine.iter().find_map(|o| o.as_ref().ok().map(|o| o.paper_speed_m_s)).unwrap_or(0.0);
    let nominal = mine.iter().filter_map(|o| o.as_ref().ok()).find(|o| o.variant.is_none());
    let failures = mine
        .iter()
        .filter_map(|o| match o {
            Ok(o) => o.failure.as_ref().map(|f| format!("{}{}", f, variant_text(o.variant))),
            Err(e) => Some(e.clone()),
        })
        .collect();
    CourseRow {
        course: course.to_string(),
        runs: mine.len(),
        successes: ok.len(),
        success_rate: if mine.is_empty() { 0.0 } else { ok.len() as f64 / mine.len() as f64 },
        mean_speed_m_s: (!ok.is_empty()).then(|| ok.iter().map(|o| o.average_speed_m_s).sum::<f64>() / ok.len() as f64),
        nominal_meets_paper: nominal.is_some_and(|o| o.success && o.average_speed_m_s >= o.paper_speed_m_s),
        paper_speed_m_s: paper,
        failures,
    }
}

fn table(rows: &[CourseRow]) -> String {
    let mut s = format!("{:<16} {:>5} {:>8} {:>10} {:>10} {:>8}  {}\n", "course", "runs", "success", "speed m/s", "paper m/s", "nominal", "failures");
    for r in rows {
        let speed = r.mean_speed_m_s.map_or("-".to_string(), |v| format!("{v:.3}"));
        s.push_str(&format!("{:<16} {:>5} {:>7.0}% {:>10} {:>10.3} {:>8}  {}\n", r.course, r.runs, 100.0 * r.success_rate, speed, r.paper_speed_m_s, if r.nominal_meets_paper { "meets" } else { "short" }, r.failures.join("; ")));
    }
    s
}
