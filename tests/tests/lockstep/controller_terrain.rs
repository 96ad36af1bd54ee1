//! Issue 13's trials of the controller on terrain, a representative few on one seed
//! (`CAIRN_TEST_SEED`, default 1): the whole sweep over seeds 1-5 is `cairn trial`. Each runs
//! the lockstep loop (`cairn_lockstep`) and prints its report (`-- --nocapture`).

use cairn_lockstep::closed_loop::seed;
use cairn_lockstep::trial::{trial, TrialOutcome};

fn run(name: &str) -> TrialOutcome {
    let o = trial(name).expect("a named trial").run(seed()).expect("the trial runs");
    eprintln!("{name} seed {}: {}", o.seed, o.report);
    o
}

#[test]
fn a_plan_turning_ninety_degrees_in_place_turns_the_body_with_it() {
    let o = run("turn-90-in-place");
    assert!(o.success, "{}", o.report);
    assert!((o.report.turned_rad.to_degrees() - 90.0).abs() < 5.0, "turned {:.1} deg", o.report.turned_rad.to_degrees());
    assert!(o.report.distance_m < 0.15, "in place: the base moved {:.3} m", o.report.distance_m);
}

#[test]
fn trots_blind_up_the_eight_degree_slope_at_half_a_metre_a_second() {
    // The ground plane tilts the body and the joint-limit bound keeps the swing hips off their
    // stops: without either the robot fell on this ramp.
    let o = run("slope8-up-0.5");
    assert!(o.success, "{}", o.report);
    assert_eq!(o.report.qp_failures, 0, "{}", o.report);
}

#[test]
fn ambles_up_the_fifteen_degree_slope() {
    let o = run("slope15-amble-up");
    assert!(o.success, "{}", o.report);
}

#[test]
fn a_450_n_lateral_push_at_0_45_m_s_is_recovered() {
    let o = run("push-lateral-0.45-450");
    assert!(o.success, "{}", o.report);
}

#[test]
fn trots_twenty_metres_at_one_and_a_half_metres_a_second() {
    // The body sinks as far as the legs' reach at lift-off needs (`cairn_controller::
    // leg_reach`): at the nominal height the feet lift off behind the hips with the knees nearly
    // straight, drag, and the trot falls within 8 m.
    let o = run("flat-trot-1.5");
    assert!(o.success, "{}", o.report);
    assert!(o.report.distance_m > 19.5, "{}", o.report);
}
