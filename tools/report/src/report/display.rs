//! The report as an aligned two-column table for a terminal; absent figures say what was
//! missing.

use std::fmt;

use super::{FailureReason, Outcome, RunReport};
use crate::stats::Spread;

struct Rows(Vec<(String, String)>);

impl Rows {
    fn add(&mut self, label: impl Into<String>, value: impl Into<String>) {
        self.0.push((label.into(), value.into()));
    }
}

fn ms(s: &Option<Spread>, what: &str) -> String {
    s.map_or("-".to_string(), |s| format!("median {:.3} ms, p99 {:.3} ms, max {:.3} ms ({} {what})", s.median_s * 1e3, s.p99_s * 1e3, s.max_s * 1e3, s.count))
}

fn opt_s(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.3} s"))
}

fn recording_rows(r: &RunReport, rows: &mut Rows) {
    let rec = &r.recording;
    let end = match &rec.end_reason {
        Some(why) if rec.end == "truncated" => format!("truncated ({why}): figures cover the complete chunks read"),
        Some(why) => format!("{} ({why}): every message present", rec.end),
        None => rec.end.to_string(),
    };
    rows.add("recording", end);
    rows.add("duration", format!("{:.3} s ({} clock)", rec.duration_s, rec.clock));
    if !rec.missing_channels.is_empty() {
        rows.add("missing channels", rec.missing_channels.join(", "));
    }
    if rec.undecodable_messages > 0 {
        rows.add("undecodable messages", rec.undecodable_messages.to_string());
    }
}

fn motion_rows(r: &RunReport, rows: &mut Rows) {
    match &r.motion {
        Some(m) => {
            rows.add("position source", format!("{:?}", m.source));
            rows.add("walk start", format!("{:.3} s", m.walk_start_s));
            rows.add("walk duration", format!("{:.3} s", m.duration_s));
            rows.add("distance travelled", format!("{:.3} m (displacement {:.3} m)", m.distance_m, m.displacement_m));
            rows.add("average speed", m.average_speed_m_s.map_or("-".to_string(), |v| format!("{v:.3} m/s")));
        }
        None => rows.add("distance travelled", "- (never walked, or no base position)"),
    }
}

fn steps_rows(r: &RunReport, rows: &mut Rows) {
    let Some(s) = &r.steps else {
        rows.add("steps", "- (no controller status)");
        return;
    };
    let [fl, fr, hl, hr] = s.touchdowns_per_leg;
    rows.add("touchdowns", format!("{} (FL {fl}, FR {fr}, HL {hl}, HR {hr}; {} timed)", s.touchdowns, s.timed_touchdowns));
    rows.add("late / early touchdowns", format!("{} / {} (|error| > {:.3} s; max {})", s.late_touchdowns, s.early_touchdowns, s.threshold_s, opt_s(s.max_abs_touchdown_error_s)));
    rows.add("step adjustments", s.step_adjustments.to_string());
}

fn tracking_rows(r: &RunReport, rows: &mut Rows) {
    rows.add("DCM tracking", r.dcm_tracking.map_or("- (no balancing ticks)".to_string(), |d| format!("RMS {:.4} m, max {:.4} m ({} ticks)", d.rms_m, d.max_m, d.ticks)));
    match &r.drift {
        Some(d) => {
            rows.add("drift horizontal", format!("end {:.4} m, max {:.4} m ({} pairs)", d.horizontal_end_m, d.horizontal_max_m, d.pairs));
            rows.add("drift vertical", format!("end {:.4} m, max {:.4} m", d.vertical_end_m, d.vertical_max_m));
        }
        None => rows.add("estimator drift", "- (no ground truth paired with estimates)"),
    }
}

fn timing_rows(r: &RunReport, rows: &mut Rows) {
    let Some(t) = &r.tick else {
        rows.add("tick timing", "- (no controller status)");
        return;
    };
    rows.add("tick compute", ms(&t.compute, "ticks"));
    rows.add("tick period", ms(&t.period, "periods"));
    rows.add("overruns", t.overruns.to_string());
    rows.add("QP failures", t.qp_failures.to_string());
}

fn health_rows(r: &RunReport, rows: &mut Rows) {
    match &r.health {
        Some(h) => {
            let restarts: Vec<String> = h.processes.iter().map(|(n, p)| format!("{n} {}", p.restarts)).collect();
            rows.add("restarts", if restarts.is_empty() { "-".to_string() } else { restarts.join(", ") });
            let misses: Vec<String> = h.channel_deadline_misses.iter().filter(|(_, &m)| m > 0).map(|(n, m)| format!("{n} {m}")).collect();
            rows.add("missed deadlines", if misses.is_empty() { "none".to_string() } else { misses.join(", ") });
            let estop = match (h.estop_engaged, &h.estop_reason) {
                (false, _) => "never engaged".to_string(),
                (true, Some(why)) => format!("engaged at {} ({why})", opt_s(h.estop_first_s)),
                (true, None) => format!("engaged at {}", opt_s(h.estop_first_s)),
            };
            rows.add("e-stop", estop);
        }
        None => rows.add("health", "- (no supervisor health)"),
    }
    let fall = r.fall.map_or("-".to_string(), |f| match f.cause {
        Some(c) => format!("yes: {c:?} at {}", opt_s(f.at_s)),
        None => "no".to_string(),
    });
    rows.add("fallen", fall);
    rows.add("footstep plans", r.plans.to_string());
}

fn outcome_row(r: &RunReport, rows: &mut Rows) {
    let Some(o) = &r.outcome else { return };
    let text = match o {
        Outcome::Success { time_to_goal_s, .. } => format!("success: goal reached {time_to_goal_s:.3} s after the walk started"),
        Outcome::Failure(FailureReason::Fall { at_s }) => format!("failure: fall at {}", opt_s(*at_s)),
        Outcome::Failure(FailureReason::Timeout { closest_m }) => format!("failure: timeout (closest {})", closest_m.map_or("-".to_string(), |d| format!("{d:.3} m"))),
        Outcome::Failure(FailureReason::NoPlan) => "failure: no footstep plan recorded".to_string(),
        Outcome::Failure(FailureReason::ProcessFault { estop, restarted, at_s }) => {
            format!("failure: process fault at {} (e-stop {}, restarted: {})", opt_s(*at_s), if *estop { "engaged" } else { "not engaged" }, if restarted.is_empty() { "none".to_string() } else { restarted.join(", ") })
        }
    };
    rows.add("outcome", text);
}

impl fmt::Display for RunReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut rows = Rows(Vec::new());
        recording_rows(self, &mut rows);
        motion_rows(self, &mut rows);
        steps_rows(self, &mut rows);
        tracking_rows(self, &mut rows);
        timing_rows(self, &mut rows);
        health_rows(self, &mut rows);
        outcome_row(self, &mut rows);
        let width = rows.0.iter().map(|(l, _)| l.chars().count()).max().unwrap_or(0);
        for (label, value) in &rows.0 {
            writeln!(f, "{label:<width$}  {value}")?;
        }
        Ok(())
    }
}
