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
