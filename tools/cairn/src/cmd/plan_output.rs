//! `cairn plan`'s report: the table of steps and the search's statistics, or the same as JSON.

use nalgebra::Vector3;
use serde::Serialize;

use super::{NoPlanError, PlanInput, QUADRANT_NAMES};
use cairn_planner::xgait::LEGS;

/// One planned step as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanRow {
    /// Quadrant index (FL, FR, HL, HR).
    pub quadrant: usize,
    /// Lift-off, s from the first lift-off.
    pub lift_off_s: f64,
    /// Touchdown, s from the first lift-off.
    pub touchdown_s: f64,
    /// Touchdown, world, m.
    pub touchdown_world_m: [f64; 3],
    /// The region stepped on.
    pub region_id: u32,
}

/// The search's figures.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PlanStats {
    /// Nodes expanded.
    pub expanded: usize,
    /// Candidates that entered (or improved) the graph.
    pub generated: usize,
    /// Candidates rejected, by check name (only checks that rejected any).
    pub rejected: Vec<(String, usize)>,
    /// Wall-clock time of the search, s.
    pub elapsed_s: f64,
}

/// A plan as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanOutcome {
    /// The steps in order.
    pub steps: Vec<PlanRow>,
    /// True when the time limit ended the search (the steps lead to the node nearest the goal).
    pub partial: bool,
    /// The search's figures.
    pub stats: PlanStats,
}

#[derive(Serialize)]
struct JsonStep<'a> {
    index: usize,
    /// FL, FR, HL, HR (the row's `quadrant` is its index).
    leg: &'a str,
    #[serde(flatten)]
    row: &'a PlanRow,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    source: &'a str,
    gait: &'a str,
    swing_s: f64,
    double_support_s: f64,
    start: [f64; 3],
    goal: [f64; 3],
    start_feet_world_m: [[f64; 3]; LEGS],
    #[serde(skip_serializing_if = "Option::is_none")]
    partial: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    steps: Option<Vec<JsonStep<'a>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    no_plan: Option<&'a str>,
    stats: Option<&'a PlanStats>,
}

fn report<'a>(input: &'a PlanInput, feet: &[Vector3<f64>; LEGS]) -> JsonReport<'a> {
    JsonReport {
        source: &input.source,
        gait: input.gait.name(),
        swing_s: input.xgait.swing_s,
        double_support_s: input.xgait.double_support_s,
        start: input.start,
        goal: input.goal,
        start_feet_world_m: feet.map(|f| [f.x, f.y, f.z]),
        partial: None,
        steps: None,
        no_plan: None,
        stats: None,
    }
}

/// The plan as JSON (one object).
pub fn to_json(input: &PlanInput, feet: &[Vector3<f64>; LEGS], outcome: &PlanOutcome) -> serde_json::Result<String> {
    let steps = outcome.steps.iter().enumerate().map(|(index, row)| JsonStep { index, leg: QUADRANT_NAMES[row.quadrant % LEGS], row }).collect();
    serde_json::to_string_pretty(&JsonReport { partial: Some(outcome.partial), steps: Some(steps), stats: Some(&outcome.stats), ..report(input, feet) })
}

/// The plan as a table with a header and the statistics.
pub fn to_table(input: &PlanInput, feet: &[Vector3<f64>; LEGS], outcome: &PlanOutcome) -> String {
    let mut out = header(input, feet);
    out.push_str(&format!("{:>4} {:>4} {:>10} {:>11} {:>8} {:>8} {:>8} {:>6}\n", "step", "leg", "lift-off s", "touchdown s", "x m", "y m", "z m", "region"));
    for (i, r) in outcome.steps.iter().enumerate() {
        let [x, y, z] = r.touchdown_world_m;
        out.push_str(&format!("{i:>4} {:>4} {:>10.3} {:>11.3} {x:>8.3} {y:>8.3} {z:>8.3} {:>6}\n", QUADRANT_NAMES[r.quadrant % LEGS], r.lift_off_s, r.touchdown_s, r.region_id));
    }
    let duration = outcome.steps.last().map_or(0.0, |r| r.touchdown_s);
    let end = if outcome.partial { "partial: the time limit ended the search nearest the goal" } else { "reaches the goal" };
    out.push_str(&format!("plan: {} steps over {duration:.2} s, {end}\n", outcome.steps.len()));
    out.push_str(&stats_line(&outcome.stats));
    out
}

fn header(input: &PlanInput, feet: &[Vector3<f64>; LEGS]) -> String {
    let [sx, sy, syaw] = input.start;
    let [gx, gy, gyaw] = input.goal;
    let mut out = format!(
        "{}: {} (swing {:.2} s, double support {:.2} s), start ({sx:.3}, {sy:.3}, {syaw:.3} rad) -> goal ({gx:.3}, {gy:.3}, {gyaw:.3} rad)\nstart stance:",
        input.source,
        input.gait.name(),
        input.xgait.swing_s,
        input.xgait.double_support_s
    );
    for (q, f) in feet.iter().enumerate() {
        out.push_str(&format!(" {} ({:.3}, {:.3}, {:.3})", QUADRANT_NAMES[q], f.x, f.y, f.z));
    }
    out.push('\n');
    out
}

/// The search's figures on one line.
pub fn stats_line(stats: &PlanStats) -> String {
    let rejected: Vec<String> = stats.rejected.iter().map(|(name, n)| format!("{name} {n}")).collect();
    let rejected = if rejected.is_empty() { "none".to_string() } else { rejected.join(", ") };
    format!("search: {} expanded, {} generated, {:.1} ms; rejected: {rejected}\n", stats.expanded, stats.generated, 1e3 * stats.elapsed_s)
}

/// Prints the plan, as a table or JSON.
pub fn print(input: &PlanInput, feet: &[Vector3<f64>; LEGS], outcome: &PlanOutcome, json: bool) -> serde_json::Result<()> {
    if json {
        println!("{}", to_json(input, feet, outcome)?);
    } else {
        print!("{}", to_table(input, feet, outcome));
    }
    Ok(())
}

/// The failure as JSON on stdout (the reason also goes to stderr as the error).
pub fn print_failure_json(input: &PlanInput, feet: &[Vector3<f64>; LEGS], e: &NoPlanError) -> serde_json::Result<()> {
    println!("{}", serde_json::to_string_pretty(&JsonReport { no_plan: Some(&e.reason), stats: e.stats.as_ref(), ..report(input, feet) })?);
    Ok(())
}
