//! Issue 6's closed-loop acceptance: stand-up from lying and standing, walking the planner's
//! streamed steps (trot, amble), and push recovery with and without step adjustment. The simulator, the
//! motor-driver's core and the controller run in lockstep in this process
//! (`cairn_lockstep`); the controller sees only joint states and the IMU, the
//! assertions use ground truth. Each test prints its figures (`-- --nocapture`).


use cairn_lockstep::closed_loop::*;
use cairn_lockstep::drive::{squares_around_stance, Drive, Footholds};
use shared_types::Gait;
use cairn_lockstep::walk::{stand_up, WalkReport};
use cairn_sim::config::StartConfig;
use cairn_sim::course::Course;

fn base(l: &ClosedLoop) -> [f64; 3] {
    l.truth().world_pose_base.position_m
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn stands_up_from_lying_then_stands_thirty_seconds_without_drift_or_slip() {
    let mut sim = sim_config(seed());
    sim.start = StartConfig::llama_lying();
    let mut l = ClosedLoop::new(&Course::flat(1.0), sim, controller_config());
    l.run_for(0.5, |_| {});
    let lying = base(&l);
    assert!(lying[2] < 0.3, "starts lying: base at {:.3} m", lying[2]);
    stand_up(&mut l);
    // The DCM settles onto the support polygon's centre within a few LIP time constants.
    l.run_for(3.0, |_| {});
    l.watch_for_fall();
    let start = base(&l);
    let feet_start = l.truth().foot_pos_world_m;
    l.run_for(30.0, |_| {});
    let end = base(&l);
    let drift = distance(start, end);
    let slip = (0..4).map(|k| distance(feet_start[k], l.truth().foot_pos_world_m[k])).fold(0.0, f64::max);
    let (median, p99) = l.tick_percentiles_us();
    eprintln!(
        "lying base z {:.3} m -> standing {:.3} m; base drift over 30 s {:.2} mm, largest foot slip {:.2} mm; tick median {median:.0} us p99 {p99:.0} us",
        lying[2],
        end[2],
        drift * 1e3,
        slip * 1e3
    );
    assert!(!l.fell());
    assert!(end[2] > 0.55, "standing height {:.3}", end[2]);
    assert!(drift < 0.01, "base drift {drift} m over 30 s");
    assert!(slip < 0.005, "foot slip {slip} m");
}

/// Stands up, streams a straight `gait` drive (cycle, swing, speed; stopping after
/// `distance_m` or `duration_s`) through the planner, and stands 2 s after the last step.
/// `during` runs after every period (pushes).
#[allow(clippy::too_many_arguments)]
fn walk(gait: Gait, cycle_s: f64, swing_s: f64, speed_m_s: f64, distance_m: f64, duration_s: f64, adjust: bool, during: impl FnMut(&mut ClosedLoop, f64)) -> (ClosedLoop, WalkReport) {
    walk_with(controller_config(), seed(), gait, cycle_s, swing_s, speed_m_s, distance_m, duration_s, adjust, |_, _| {}, during)
}

/// [`walk`] with a given controller config; `setup` may change the drive and the loop before
/// the first plan is sent. A zero speed steps in place until the duration.
#[allow(clippy::too_many_arguments)]
fn walk_with(
    config: cairn_controller::config::ControllerConfig,
    seed: u64,
    gait: Gait,
    cycle_s: f64,
    swing_s: f64,
    speed_m_s: f64,
    distance_m: f64,
    duration_s: f64,
    adjust: bool,
    setup: impl FnOnce(&mut ClosedLoop, &mut Drive),
    during: impl FnMut(&mut ClosedLoop, f64),
) -> (ClosedLoop, WalkReport) {
    let mut l = ClosedLoop::new(&Course::flat(1.0), sim_config(seed), config);
    stand_up(&mut l);
    l.run_for(1.5, |_| {});
    let mut drive = Drive::straight(gait, cycle_s, swing_s, speed_m_s);
    drive.distance_m = distance_m;
    drive.duration_s = duration_s;
    drive.step_adjustment = adjust;
    drive.step_in_place = speed_m_s == 0.0;
    setup(&mut l, &mut drive);
    let (_, report) = cairn_lockstep::walk::walk(&mut l, drive, during);
    eprintln!("{gait:?} {speed_m_s} m/s (adjust {adjust}): {report}; {:?}", l.controller.counters());
    (l, report)
}

#[test]
fn trots_ten_metres_at_0_45_m_s() {
    let (_, r) = walk(Gait::Trot, 0.8, 0.35, 0.45, 10.0, f64::INFINITY, true, |_, _| {});
    assert!(!r.fell);
    assert!(r.distance_m > 9.5, "walked {:.2} m of 10", r.distance_m);
    assert!(r.dcm_rms_m < 0.05, "DCM RMS {:.3} m", r.dcm_rms_m);
}

#[test]
fn ambles_five_metres_at_0_25_m_s() {
    let (_, r) = walk(Gait::Amble, 1.2, 0.3, 0.25, 5.0, f64::INFINITY, true, |_, _| {});
    assert!(!r.fell);
    assert!(r.distance_m > 4.5, "walked {:.2} m of 5", r.distance_m);
    assert!(r.dcm_rms_m < 0.05, "DCM RMS {:.3} m", r.dcm_rms_m);
}

/// Lateral push while trotting at `speed_m_s`: `force_n` for 0.1 s, 3 s into the walk.
fn pushed_trot(seed: u64, speed_m_s: f64, adjust: bool, force_n: f64) -> (WalkReport, f64) {
    let (_, r, peak_error) = pushed_trot_with(seed, speed_m_s, adjust, force_n, |_, _| {}, |_| {});
    (r, peak_error)
}

/// [`pushed_trot`] with a `setup` for [`walk_with`] and a check run after every period.
fn pushed_trot_with(
    seed: u64,
    speed_m_s: f64,
    adjust: bool,
    force_n: f64,
    setup: impl FnOnce(&mut ClosedLoop, &mut Drive),
    mut check: impl FnMut(&ClosedLoop),
) -> (ClosedLoop, WalkReport, f64) {
    let mut peak_error = 0.0f64;
    let (l, r) = walk_with(controller_config(), seed, Gait::Trot, 0.8, 0.35, speed_m_s, f64::INFINITY, 8.0, adjust, setup, |l, t| {
        check(l);
        if (t - 3.0).abs() < 0.0005 {
            l.sim.push_base([0.0, force_n, 0.0], 0.1).expect("push");
        }
        if t > 3.0 && t < 4.0 {
            let s = l.out.status;
            peak_error = peak_error.max(((s.dcm_estimate_world_m[0] - s.dcm_reference_world_m[0]).powi(2) + (s.dcm_estimate_world_m[1] - s.dcm_reference_world_m[1]).powi(2)).sqrt());
        }
    });
    eprintln!("seed {seed}: push {force_n} N x 0.1 s at {speed_m_s} m/s, step adjustment {adjust}: peak DCM error {:.0} mm, fell {}", peak_error * 1e3, r.fell);
    (l, r, peak_error)
}

/// 300 N for 0.1 s (30 N s on 72 kg: 0.42 m/s, a DCM offset of about 10 cm at omega 4.04 1/s).
const PUSH_N: f64 = 300.0;

/// The push of `force_n` at `speed_m_s` with and without step adjustment, on three noise seeds:
/// recovered with every time, fallen without on most seeds.
fn push_needs_step_adjustment(speed_m_s: f64, force_n: f64) {
    push_is_recovered_better_with_step_adjustment(speed_m_s, force_n, |without, _, _| without.fell);
}

/// The push of `force_n` at `speed_m_s` on seeds 1-3: recovered with step adjustment every time,
/// and worse without it (`worse(without, its peak DCM error, the peak with)`) on most seeds.
fn push_is_recovered_better_with_step_adjustment(speed_m_s: f64, force_n: f64, worse: impl Fn(&WalkReport, f64, f64) -> bool) {
    let mut worse_without = 0;
    for seed in 1..=3 {
        let (with, error_with) = pushed_trot(seed, speed_m_s, true, force_n);
        let (without, error_without) = pushed_trot(seed, speed_m_s, false, force_n);
        assert!(error_with > 0.07, "seed {seed}: the push puts the DCM about 10 cm off ({error_with:.3} m)");
        assert!(!with.fell, "seed {seed}: recovered with step adjustment");
        worse_without += usize::from(worse(&without, error_without, error_with));
    }
    assert!(worse_without >= 2, "without step adjustment the same push does worse on most seeds (on {worse_without} of 3)");
}

#[test]
fn trots_in_place_for_eight_seconds_on_three_seeds() {
    for seed in 1..=3 {
        let (l, r) = walk_with(controller_config(), seed, Gait::Trot, 0.8, 0.35, 0.0, f64::INFINITY, 8.0, true, |_, _| {}, |_, _| {});
        let drift = l.truth().world_pose_base.position_m;
        eprintln!("seed {seed}: trot in place: fell {}, DCM RMS {:.1} mm, base at ({:.3}, {:.3}) m", r.fell, r.dcm_rms_m * 1e3, drift[0], drift[1]);
        assert!(!r.fell, "seed {seed}");
        assert!(r.dcm_rms_m < 0.03, "seed {seed}: DCM RMS {:.3} m", r.dcm_rms_m);
    }
}

#[test]
fn a_lateral_push_while_trotting_at_0_45_m_s_is_recovered_by_step_adjustment_and_worse_without() {
    // At speed the trot's own steps now stand even 450 N without adjustment on some seeds
    // (300 N on seeds 1-3; 450 N on seeds 1 and 3, seed 2 falls): without it the DCM error
    // peaks higher, or the robot falls, on most seeds.
    push_is_recovered_better_with_step_adjustment(0.45, 450.0, |without, peak_without, peak_with| without.fell || peak_without > peak_with);
}

#[test]
fn a_lateral_push_while_trotting_in_place_is_recovered_by_step_adjustment_and_falls_without() {
    push_needs_step_adjustment(0.0, PUSH_N);
}

/// The largest distance (per axis) of an adjusted touchdown from its planned one during the
/// in-place push, with each leg's steps on a 5 cm square region around where it stands when
/// `regions` is true.
fn largest_adjustment_in_place(regions: bool) -> f64 {
    let mut largest = 0.0f64;
    pushed_trot_with(
        1,
        0.0,
        true,
        PUSH_N,
        |l, plan| {
            if regions {
                plan.footholds = Footholds::Regions;
                l.regions = Some(squares_around_stance(l, 0.025));
            }
        },
        |l| {
            let s = &l.out.status;
            for (adjusted, planned) in s.adjusted_foothold_world_m.iter().zip(&s.planned_foothold_world_m) {
                largest = largest.max((adjusted[0] - planned[0]).abs()).max((adjusted[1] - planned[1]).abs());
            }
        },
    );
    largest
}

#[test]
fn adjusted_steps_stay_on_the_planar_regions_they_were_planned_on() {
    let margin = controller_config().step_adjustment.region_margin_m;
    let free = largest_adjustment_in_place(false);
    let constrained = largest_adjustment_in_place(true);
    eprintln!("largest step adjustment after the in-place push: {:.0} mm free, {:.1} mm on 5 cm regions (margin {margin} m)", free * 1e3, constrained * 1e3);
    assert!(free > 0.05, "the push moves steps well beyond the regions when free ({free:.3} m)");
    assert!(constrained <= 0.025 - margin + 1e-9, "adjusted steps stay {margin} m inside their regions ({constrained:.4} m)");
}
