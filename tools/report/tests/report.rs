//! The run report of synthetic recordings whose figures are known by construction
//! (tests/common), and of damaged ones.

mod common;

use cairn_recorder::{parse_recording, ReadOptions};
use cairn_report::report::{FallCause, PositionSource};
use cairn_report::{DataError, FailureReason, Outcome, ReportConfig, ReportError, RunGoal, RunReport};
use common::*;

fn report(spec: &Synthetic, goal: Option<&RunGoal>) -> RunReport {
    RunReport::from_recording(&recording(spec), &ReportConfig::default(), goal).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn a_straight_walk_gives_its_distance_speed_steps_and_tracking() {
    let r = report(&Synthetic::default(), None);
    assert_eq!((r.recording.end, r.recording.clock), ("complete", "ticks"));
    assert!(close(r.recording.duration_s, 2.499, 1e-9), "{}", r.recording.duration_s);
    assert_eq!(r.recording.missing_channels, vec!["supervisor/estop", "controller/joint_command"]);
    let m = r.motion.unwrap();
    let walked_s = (TICKS - 1 - WALK_FROM) as f64 * 1e-3;
    assert_eq!(m.source, PositionSource::GroundTruth);
    assert!(close(m.walk_start_s, 0.5, 1e-9) && close(m.duration_s, walked_s, 1e-9), "{m:?}");
    assert!(close(m.distance_m, SPEED_M_S * walked_s, 1e-9), "{m:?}");
    assert!(close(m.displacement_m, SPEED_M_S * walked_s, 1e-9));
    assert!(close(m.average_speed_m_s.unwrap(), SPEED_M_S, 1e-9));
    let s = r.steps.unwrap();
    assert_eq!((s.touchdowns, s.touchdowns_per_leg, s.timed_touchdowns), (16, [4, 4, 4, 4], 16));
    assert_eq!((s.late_touchdowns, s.early_touchdowns, s.step_adjustments), (1, 1, 6));
    assert_eq!(s.max_abs_touchdown_error_s, Some(LATE_S));
    let d = r.dcm_tracking.unwrap();
    assert!(close(d.rms_m, 0.05, 1e-12) && close(d.max_m, 0.05, 1e-12) && d.ticks == TICKS as usize, "{d:?}");
    assert_eq!((r.plans, r.joint_commands), (1, 0));
    assert!(r.outcome.is_none());
}

#[test]
fn drift_is_the_change_of_the_estimate_against_the_truth_not_the_frame_offset() {
    let r = report(&Synthetic::default(), None);
    let d = r.drift.unwrap();
    let w = (TICKS - 1 - WALK_FROM) as f64 * 1e-3;
    assert_eq!(d.pairs, (TICKS - WALK_FROM) as usize);
    assert!(close(d.horizontal_end_m, DRIFT_M_S[0] * w, 1e-9) && close(d.horizontal_max_m, DRIFT_M_S[0] * w, 1e-9), "{d:?}");
    assert!(close(d.vertical_end_m, -DRIFT_M_S[2] * w, 1e-9) && close(d.vertical_max_m, -DRIFT_M_S[2] * w, 1e-9), "{d:?}");
}

#[test]
fn tick_timing_health_and_faults_are_counted() {
    let r = report(&Synthetic::default(), None);
    let t = r.tick.unwrap();
    let c = t.compute.unwrap();
    // 200..299 us, each 25 times: by nearest rank the median is 249 us and the p99 298 us.
    assert!(close(c.median_s, 249e-6, 1e-12) && close(c.p99_s, 298e-6, 1e-12) && close(c.max_s, 299e-6, 1e-12) && c.count == TICKS as usize, "{c:?}");
    let p = t.period.unwrap();
    assert!(close(p.median_s, 1e-3, 1e-12) && close(p.p99_s, 1e-3, 1e-12) && close(p.max_s, 3e-3, 1e-12), "{p:?}");
    assert_eq!((p.count, t.overruns, t.qp_failures), (TICKS as usize - 1, 3, 3));
    let h = r.health.unwrap();
    let restarts: Vec<(&str, u32)> = h.processes.iter().map(|(n, p)| (n.as_str(), p.restarts)).collect();
    assert_eq!(restarts, vec![("controller", 0), ("planner", 2), ("sim", 0)]);
    assert_eq!(h.channel_deadline_misses.get("controller/status"), Some(&4));
    assert_eq!(h.channel_deadline_misses.get("driver/joint_state"), Some(&0));
    assert!(!h.estop_engaged && h.critical_restarts.is_empty(), "a restarted planner is not critical");
    let f = r.fall.unwrap();
    assert!(!f.fallen && f.cause.is_none());
    assert!(close(f.standing_height_m.unwrap(), HEIGHT_M, 1e-12));
}

#[test]
fn a_restarted_controller_is_a_process_fault_and_its_counters_add_up() {
    let spec = Synthetic { restart: true, ..Synthetic::default() };
    let goal = RunGoal { goal_xy_m: [5.0, 0.0], tolerance_m: 0.1, timeout_s: 60.0 };
    let r = report(&spec, Some(&goal));
    let t = r.tick.unwrap();
    assert_eq!((t.overruns, t.period.unwrap().count), (4, TICKS as usize - 2), "the restart is not a period");
    assert!(close(r.recording.duration_s, 2.499, 1e-9), "the tick clock goes on across the restart");
    assert_eq!(r.steps.unwrap().touchdowns, 16);
    assert_eq!(r.health.as_ref().unwrap().critical_restarts, vec!["controller".to_string()]);
    match r.outcome.unwrap() {
        Outcome::Failure(FailureReason::ProcessFault { estop, restarted, at_s }) => {
            assert!(!estop && restarted == vec!["controller".to_string()]);
            assert!(close(at_s.unwrap(), 2.099, 1e-9), "{at_s:?}");
        }
        o => panic!("{o:?}"),
    }
}

#[test]
fn outcomes_follow_the_goal_falls_estops_and_plans() {
    let near = RunGoal { goal_xy_m: [0.6, 0.0], tolerance_m: 0.05, timeout_s: 60.0 };
    match report(&Synthetic::default(), Some(&near)).outcome.unwrap() {
        Outcome::Success { time_to_goal_s, source } => assert!(close(time_to_goal_s, 1.375, 0.0011) && source == PositionSource::GroundTruth, "{time_to_goal_s}"),
        o => panic!("{o:?}"),
    }
    let short = RunGoal { timeout_s: 1.0, ..near };
    assert!(matches!(report(&Synthetic::default(), Some(&short)).outcome, Some(Outcome::Failure(FailureReason::Timeout { .. }))));
    let far = RunGoal { goal_xy_m: [5.0, 0.0], tolerance_m: 0.1, timeout_s: 60.0 };
    match report(&Synthetic::default(), Some(&far)).outcome.unwrap() {
        Outcome::Failure(FailureReason::Timeout { closest_m }) => assert!(close(closest_m.unwrap(), 5.0 - 0.4 * 1.999, 1e-9)),
        o => panic!("{o:?}"),
    }
    let fall = Synthetic { fall_at: Some(2000), ..Synthetic::default() };
    let r = report(&fall, Some(&far));
    assert_eq!(r.fall.unwrap().cause, Some(FallCause::SimulatorDetector));
    assert_eq!(r.outcome, Some(Outcome::Failure(FailureReason::Fall { at_s: Some(2.0) })));
    let before_fall = RunGoal { goal_xy_m: [0.3, 0.0], ..far };
    assert!(report(&fall, Some(&before_fall)).outcome.unwrap().is_success(), "the goal was reached before the fall");
    let estop = Synthetic { estop_at: Some(1500), ..Synthetic::default() };
    match report(&estop, Some(&far)).outcome.unwrap() {
        Outcome::Failure(FailureReason::ProcessFault { estop: true, at_s, .. }) => assert!(close(at_s.unwrap(), 1.599, 1e-9)),
        o => panic!("{o:?}"),
    }
    let estop_then_fall = Synthetic { estop_at: Some(1500), fall_at: Some(2000), ..Synthetic::default() };
    assert!(matches!(report(&estop_then_fall, Some(&far)).outcome, Some(Outcome::Failure(FailureReason::ProcessFault { estop: true, .. }))), "the e-stop came first");
    let fall_then_estop = Synthetic { estop_at: Some(2100), fall_at: Some(2000), ..Synthetic::default() };
    assert_eq!(report(&fall_then_estop, Some(&far)).outcome, Some(Outcome::Failure(FailureReason::Fall { at_s: Some(2.0) })));
    let no_plan = Synthetic { plan: false, ..Synthetic::default() };
    assert_eq!(report(&no_plan, Some(&far)).outcome, Some(Outcome::Failure(FailureReason::NoPlan)));
}

#[test]
fn a_detector_tripped_during_the_stand_up_is_ignored_and_one_tripped_after_is_a_fall() {
    let during = Synthetic { stand_up_ticks: 300, detector_at: Some(100), ..Synthetic::default() };
    let f = report(&during, None).fall.unwrap();
    assert!(!f.fallen && f.detector_fired_before_balancing, "{f:?}");
    let after = Synthetic { stand_up_ticks: 300, detector_at: Some(1200), ..Synthetic::default() };
    let f = report(&after, None).fall.unwrap();
    assert_eq!((f.fallen, f.cause, f.detector_fired_before_balancing), (true, Some(FallCause::SimulatorDetector), false));
    assert!(close(f.at_s.unwrap(), 1.2, 1e-9));
}

#[test]
fn without_ground_truth_the_estimate_measures_and_a_collapse_is_a_fall() {
    let spec = Synthetic { ground_truth: false, fall_at: Some(2000), ..Synthetic::default() };
    let r = report(&spec, None);
    assert!(r.recording.missing_channels.contains(&"sim/ground_truth"));
    assert!(r.drift.is_none(), "no drift without ground truth");
    let m = r.motion.unwrap();
    let estimated_speed = SPEED_M_S + DRIFT_M_S[0];
    assert_eq!(m.source, PositionSource::Estimate);
    assert!(close(m.average_speed_m_s.unwrap(), estimated_speed, 1e-9), "{m:?}");
    let f = r.fall.unwrap();
    assert_eq!((f.cause, f.height_source), (Some(FallCause::BaseCollapse), Some(PositionSource::Estimate)));
    assert!(close(f.at_s.unwrap(), 2.0, 1e-9));
}

#[test]
fn without_controller_status_its_figures_are_absent_not_made_up() {
    let spec = Synthetic { status: false, ..Synthetic::default() };
    let r = report(&spec, None);
    assert!(r.motion.is_none() && r.steps.is_none() && r.tick.is_none() && r.dcm_tracking.is_none());
    assert_eq!(r.recording.clock, "wall");
    assert!(r.drift.is_some() && r.health.is_some());
    let text = r.to_string();
    assert!(text.contains("no controller status"), "{text}");
}

#[test]
fn a_truncated_recording_is_reported_as_far_as_it_goes() {
    let full = bytes(&Synthetic::default());
    for k in 1..20 {
        let cut = full.len() * k / 20;
        let Ok(rec) = parse_recording(&full[..cut], ReadOptions { decode: false }) else { continue };
        let r = RunReport::from_recording(&rec, &ReportConfig::default(), None).unwrap();
        assert_eq!(r.recording.end, "truncated", "cut at {cut}");
        // A cut after the last chunk (in its message indexes) loses no message.
        let read = rec.channels.get("controller/status").map_or(0, |c| c.messages.len());
        assert_eq!(r.tick.map_or(0, |t| t.ticks), read, "cut at {cut}: the figures cover what was read");
        assert!(r.recording.duration_s <= 2.499 + 1e-9 && (read == TICKS as usize || r.recording.duration_s < 2.499), "cut at {cut}: {}", r.recording.duration_s);
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["recording"]["end"], "truncated");
        assert!(r.to_string().contains("figures cover the complete chunks read"));
    }
    let half = parse_recording(&full[..full.len() / 2], ReadOptions { decode: false }).unwrap();
    let r = RunReport::from_recording(&half, &ReportConfig::default(), None).unwrap();
    assert!(r.steps.unwrap().touchdowns < 16);
}

#[test]
fn a_channel_of_another_layout_is_a_typed_error() {
    let mut rec = recording(&Synthetic::default());
    rec.channels.get_mut("controller/status").unwrap().layout_matches = false;
    let e = RunReport::from_recording(&rec, &ReportConfig::default(), None).unwrap_err();
    assert!(matches!(e, ReportError::Data(DataError::LayoutMismatch { ref channel, .. }) if channel == "controller/status"), "{e}");
    let bad = ReportConfig { late_touchdown_threshold_s: -1.0, ..ReportConfig::default() };
    assert!(matches!(RunReport::from_recording(&recording(&Synthetic::default()), &bad, None), Err(ReportError::Config(_))));
}

#[test]
fn the_table_and_the_json_carry_the_figures() {
    let goal = RunGoal { goal_xy_m: [0.6, 0.0], tolerance_m: 0.05, timeout_s: 60.0 };
    let r = report(&Synthetic::default(), Some(&goal));
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["steps"]["late_touchdowns"], 1);
    assert_eq!(json["outcome"]["result"], "success");
    assert_eq!(json["motion"]["source"], "ground_truth");
    let text = r.to_string();
    for needle in ["distance travelled", "0.800 m", "1 / 1 (|error| > 0.050 s", "RMS 0.0500 m", "planner 2", "controller/status 4", "success"] {
        assert!(text.contains(needle), "`{needle}` not in\n{text}");
    }
    // Aligned: every value starts in the same column.
    let cols: std::collections::BTreeSet<usize> = text.lines().map(|l| l.find("  ").unwrap() + l[l.find("  ").unwrap()..].chars().take_while(|c| *c == ' ').count()).collect();
    assert_eq!(cols.len(), 1, "{text}");
}

#[test]
fn a_recording_file_is_read_without_decoding_and_a_missing_one_is_refused() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cairn-report-synthetic.mcap");
    std::fs::write(&path, bytes(&Synthetic::default())).unwrap();
    let rec = cairn_report::read(&path).unwrap();
    let status = &rec.channels["controller/status"];
    assert_eq!(status.messages.len(), TICKS as usize);
    assert!(status.messages.iter().all(|m| m.decoded.is_none()), "no JSON per sample");
    assert!(cairn_report::read(std::path::Path::new("/nonexistent/run.mcap")).is_err());
}
