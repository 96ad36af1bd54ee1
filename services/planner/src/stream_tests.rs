use std::f64::consts::PI;

use super::*;

const LENGTH: f64 = 1.04;
const WIDTH: f64 = 0.55;

fn planner(config: StreamConfig) -> StreamPlanner {
    let timing = XGaitTiming { phase_rad: PI, swing_s: 0.35, double_support_s: 0.05 };
    StreamPlanner::new(config, timing, None, XGaitRectangle { length_m: LENGTH, width_m: WIDTH })
}

/// The rectangle's stance around `centre`, facing `yaw`, on the plane `z = slope x`.
fn stance(centre: Vector2<f64>, yaw: f64, slope: f64) -> Stance {
    let r = XGaitRectangle { length_m: LENGTH, width_m: WIDTH };
    let feet = std::array::from_fn(|q| {
        let xy = centre + Rotation2::new(yaw) * r.vertex_body(q);
        Vector3::new(xy.x, xy.y, slope * xy.x)
    });
    Stance { feet_world_m: feet, contacts: [true; LEGS], heading_rad: yaw }
}

fn forward(v: f64) -> StreamCommand {
    StreamCommand { linear_body_m_s: Vector2::new(v, 0.0), yaw_rate_rad_s: 0.0 }
}

/// Streams `command` from t = 0 to `until_s`, updating every `every_s`, the stance following
/// the plan (each foot where its last step landed); returns every step that started.
fn walk(p: &mut StreamPlanner, command: StreamCommand, until_s: f64, every_s: f64, slope: f64) -> Vec<StreamStep> {
    let mut s = stance(Vector2::zeros(), 0.0, slope);
    let mut started: Vec<StreamStep> = Vec::new();
    let mut window: Vec<StreamStep> = Vec::new();
    let mut t = 0.0;
    while t <= until_s + 1e-9 {
        let new: Vec<_> = window.iter().filter(|w| w.lift_off_s < t && !started.contains(w)).copied().collect();
        started.extend(new);
        for st in &started {
            if st.touchdown_s <= t {
                s.feet_world_m[st.quadrant] = st.touchdown_world_m;
            }
        }
        window = p.update(t, command, &s, &Blind);
        t += every_s;
    }
    started
}

#[test]
fn a_forward_command_trots_in_x_gait_order_with_the_rectangles_geometry() {
    let mut p = planner(StreamConfig::default());
    let w = p.update(0.0, forward(0.45), &stance(Vector2::zeros(), 0.0, 0.0), &Blind);
    assert_eq!(w.len(), 16, "nothing in progress yet: the preview alone");
    assert!((w[0].lift_off_s - 0.5).abs() < 1e-12, "the start delay");
    // Trot: HL with FR, then HR with FL, half a cycle later.
    let order: Vec<usize> = w.iter().take(4).map(|s| s.quadrant).collect();
    assert_eq!(order, [2, 1, 3, 0]);
    assert_eq!(w[0].lift_off_s, w[1].lift_off_s);
    assert!((w[2].lift_off_s - w[0].lift_off_s - 0.4).abs() < 1e-12);
    assert!(w.iter().all(|s| (s.touchdown_s - s.lift_off_s - 0.35).abs() < 1e-12));
    // Once at speed: each leg's strides are v T = 0.36 m, and the feet keep the rectangle.
    let started = walk(&mut planner(StreamConfig::default()), forward(0.45), 8.0, 0.1, 0.0);
    let late: Vec<_> = started.iter().filter(|s| s.lift_off_s > 4.0).collect();
    assert!(late.len() >= 8);
    for pair in late.windows(4) {
        let a = pair[0];
        if let Some(b) = pair.iter().skip(1).find(|b| b.quadrant == a.quadrant) {
            let stride = b.touchdown_world_m - a.touchdown_world_m;
            assert!((stride.x - 0.36).abs() < 1e-9 && stride.y.abs() < 1e-9, "stride {stride:?}");
        }
    }
    for s in &late {
        let y = s.touchdown_world_m.y;
        assert!((y.abs() - 0.5 * WIDTH).abs() < 1e-9 && (y > 0.0) == crate::xgait::is_left(s.quadrant));
        assert!(s.touchdown_world_m.z.abs() < 1e-12 && s.region_id == NO_REGION);
    }
    // Front and hind feet of a side landing together are a stance length apart, once the
    // body moves at a constant speed between their keyframes.
    let fl = late.iter().find(|s| s.quadrant == 0).unwrap();
    let hr = late.iter().find(|s| s.quadrant == 3 && s.lift_off_s == fl.lift_off_s).unwrap();
    assert!((fl.touchdown_world_m.x - hr.touchdown_world_m.x - LENGTH).abs() < 1e-9);
}

#[test]
fn blind_steps_on_an_8_degree_plane_lie_on_the_plane() {
    let slope = 8f64.to_radians().tan();
    let mut p = planner(StreamConfig::default());
    let started = walk(&mut p, forward(0.25), 6.0, 0.1, slope);
    assert!(started.len() > 20);
    for s in &started {
        assert!((s.touchdown_world_m.z - slope * s.touchdown_world_m.x).abs() < 1e-9, "{s:?}");
        let tilt = s.normal_world.z.acos().to_degrees();
        assert!((tilt - 8.0).abs() < 1e-9 && s.normal_world.x < 0.0, "normal {:?}", s.normal_world);
    }
}

#[test]
fn a_changed_command_changes_only_the_steps_not_yet_started() {
    let mut p = planner(StreamConfig::default());
    let s = stance(Vector2::zeros(), 0.0, 0.0);
    let first = p.update(0.0, forward(0.45), &s, &Blind);
    let second = p.update(1.3, forward(0.45), &s, &Blind);
    // The same command: the same plan for the steps it shares.
    for b in &second {
        let Some(a) = first.iter().find(|a| a.quadrant == b.quadrant && a.lift_off_s == b.lift_off_s) else {
            assert!(b.lift_off_s > first[first.len() - 1].lift_off_s, "same schedule: {b:?}");
            continue;
        };
        assert!((a.touchdown_world_m - b.touchdown_world_m).norm() < 1e-9, "{a:?} {b:?}");
    }
    let turned = p.update(2.1, StreamCommand { linear_body_m_s: Vector2::new(0.2, 0.1), yaw_rate_rad_s: 0.3 }, &s, &Blind);
    for t in turned.iter().filter(|t| t.lift_off_s < 2.1) {
        assert!(t.touchdown_s > 2.1 && second.contains(t), "a step in progress is sent again unchanged: {t:?}");
    }
    let started_before: Vec<_> = second.iter().filter(|s| s.lift_off_s < 2.1 && s.touchdown_s >= 2.1).collect();
    assert!(!started_before.is_empty());
    for s in &started_before {
        assert!(p.steps.iter().any(|k| k == *s), "a started step is kept as it was: {s:?}");
    }
    let moved = turned.iter().filter(|t| second.iter().any(|s| s.quadrant == t.quadrant && s.lift_off_s == t.lift_off_s && (s.touchdown_world_m - t.touchdown_world_m).norm() > 1e-3)).count();
    assert!(moved > 0, "the new command moves the steps not yet started");
}

#[test]
fn a_yaw_rate_turns_the_body_and_the_stance() {
    let mut p = planner(StreamConfig::default());
    let turn = StreamCommand { linear_body_m_s: Vector2::zeros(), yaw_rate_rad_s: 0.3 };
    let started = walk(&mut p, turn, 10.0, 0.1, 0.0);
    let body = p.body().expect("streaming");
    // From the first lift-off at 0.5 s: a 2 s ramp (0.3 rad), then 7.5 s at 0.3 rad/s.
    assert!((body.yaw_rad - (0.3 + 0.3 * 7.5)).abs() < 0.01, "yaw {}", body.yaw_rad);
    assert!(body.xy_world_m.norm() < 1e-9, "turning in place");
    let last_fl = started.iter().rev().find(|s| s.quadrant == 0).unwrap();
    let yaw_of_fl = last_fl.touchdown_world_m.y.atan2(last_fl.touchdown_world_m.x);
    let nominal = (0.5 * WIDTH).atan2(0.5 * LENGTH);
    assert!((yaw_of_fl - nominal).rem_euclid(std::f64::consts::TAU) > 1.0, "the feet turned with the body");
}

/// Holds a zero command from `t_s` (the window `window` just planned), updating every 0.1 s
/// with the feet where their started steps landed, until the stream ends or 20 s: the last
/// window and its time.
fn stop(p: &mut StreamPlanner, feet: &mut Stance, started: &mut Vec<StreamStep>, mut window: Vec<StreamStep>, mut t: f64) -> (Vec<StreamStep>, f64) {
    while !window.is_empty() && t < 20.0 {
        t += 0.1;
        let new: Vec<_> = window.iter().filter(|w| w.lift_off_s < t && !started.contains(w)).copied().collect();
        started.extend(new);
        for s in started.iter().filter(|s| s.touchdown_s <= t) {
            feet.feet_world_m[s.quadrant] = s.touchdown_world_m;
        }
        window = p.update(t, StreamCommand::default(), feet, &Blind);
    }
    (window, t)
}

#[test]
fn a_zero_command_squares_up_and_ends_the_stream() {
    let mut p = planner(StreamConfig::default());
    let mut started = walk(&mut p, forward(0.3), 4.0, 0.1, 0.0);
    let mut feet = stance(Vector2::zeros(), 0.0, 0.0);
    for s in &started {
        feet.feet_world_m[s.quadrant] = s.touchdown_world_m;
    }
    let window = p.update(4.1, StreamCommand::default(), &feet, &Blind);
    let (window, t) = stop(&mut p, &mut feet, &mut started, window, 4.1);
    assert!(window.is_empty() && t < 10.0, "the stream ends after the stop ({t} s)");
    for s in &started {
        feet.feet_world_m[s.quadrant] = s.touchdown_world_m;
    }
    let f = feet.feet_world_m;
    assert!(((f[0] - f[2]).x - LENGTH).abs() < 0.021 && ((f[0] - f[1]).y - WIDTH).abs() < 0.021, "squared up: {f:?}");
    // And restarts from the stance on the next command.
    let again = p.update(t + 1.0, forward(0.3), &feet, &Blind);
    assert!((again[0].lift_off_s - (t + 1.5)).abs() < 1e-9);
}

#[test]
fn a_stop_with_the_first_pair_squared_steps_the_other_pair_and_ends() {
    // HL and FR (the trot's first pair) on the rectangle already, FL 5 cm ahead and HR 5 cm
    // back: only FL and HR must step, and they must lift (a squared foot's slot taking time
    // put their lift-off a slot later at every replan, so it never came).
    let mut p = planner(StreamConfig::default());
    let mut feet = stance(Vector2::zeros(), 0.0, 0.0);
    feet.feet_world_m[0].x += 0.05;
    feet.feet_world_m[3].x -= 0.05;
    let window = p.update(0.0, forward(0.3), &feet, &Blind);
    let mut started: Vec<StreamStep> = Vec::new();
    let (window, t) = stop(&mut p, &mut feet, &mut started, window, 0.0);
    assert!(window.is_empty() && t < 3.0, "the stream ends after the square-up ({t} s)");
    let mut legs: Vec<usize> = started.iter().map(|s| s.quadrant).collect();
    legs.sort_unstable();
    assert_eq!(legs, [0, 3], "{started:?}");
    let square = stance(Vector2::zeros(), 0.0, 0.0).feet_world_m;
    assert!((0..LEGS).all(|q| (feet.feet_world_m[q] - square[q]).norm() < 1e-9), "{:?}", feet.feet_world_m);
}

#[test]
fn steps_in_place_under_a_zero_command_when_configured() {
    let mut p = planner(StreamConfig { step_in_place: true, ..Default::default() });
    let started = walk(&mut p, StreamCommand::default(), 6.0, 0.1, 0.0);
    assert!(started.len() >= 20, "{} steps", started.len());
    assert!(started.iter().all(|s| (s.touchdown_world_m.xy() - stance(Vector2::zeros(), 0.0, 0.0).feet_world_m[s.quadrant].xy()).norm() < 1e-9));
}

struct Block;

impl StepSurface for Block {
    fn project(&self, xy: Vector2<f64>) -> Option<SurfacePoint> {
        (xy.x > 0.8).then(|| SurfacePoint { point_world_m: Vector3::new(xy.x, xy.y, 0.1), normal_world: Vector3::z(), region_id: 7 })
    }
}

#[test]
fn steps_go_onto_the_surface_where_it_has_terrain() {
    let mut p = planner(StreamConfig::default());
    let w = p.update(0.0, forward(0.45), &stance(Vector2::zeros(), 0.0, 0.0), &Block);
    assert!(w.iter().any(|s| s.region_id == 7) && w.iter().any(|s| s.region_id == NO_REGION));
    for s in &w {
        let on_block = s.touchdown_world_m.x > 0.8;
        assert_eq!(s.region_id == 7, on_block);
        assert_eq!(s.touchdown_world_m.z, if on_block { 0.1 } else { 0.0 });
    }
}

#[test]
fn a_fast_trot_shortens_its_cycle_with_trot_timing() {
    let timing = XGaitTiming { phase_rad: PI, swing_s: 0.35, double_support_s: 0.05 };
    let p = StreamPlanner::new(StreamConfig::default(), timing, Some(TrotTimingConfig::default()), XGaitRectangle { length_m: LENGTH, width_m: WIDTH });
    let t = p.timing_for(&forward(1.2));
    assert!((t.period_s() - 0.5).abs() < 1e-12 && (t.swing_s - 0.25).abs() < 1e-12, "{t:?}");
    assert!((p.timing_for(&forward(0.3)).period_s() - 0.8).abs() < 1e-12);
    let amble = StreamPlanner::new(StreamConfig::default(), XGaitTiming { phase_rad: 0.5 * PI, ..timing }, Some(TrotTimingConfig::default()), XGaitRectangle { length_m: LENGTH, width_m: WIDTH });
    assert!((amble.timing_for(&forward(1.2)).period_s() - 0.8).abs() < 1e-12, "only a trot follows the speed");
}

#[test]
fn the_plan_sample_counts_from_its_start() {
    let mut p = planner(StreamConfig::default());
    let w = p.update(10.0, forward(0.45), &stance(Vector2::zeros(), 0.0, 0.0), &Blind);
    let plan = plan_sample(&w, 3, 10_000_000_000, shared_types::Gait::Trot as u8, true);
    assert_eq!((plan.plan_id, plan.len, plan.step_adjustment), (3, 16, 1));
    assert!((plan.steps[0].start_time_s - 0.5).abs() < 1e-9);
    use shared_types::Validate;
    assert!(plan.validate().is_ok());
}

#[test]
fn a_bad_key_is_named() {
    assert_eq!(StreamConfig { preview_steps: 0, ..Default::default() }.validate(), Err(StreamConfigError::PreviewSteps { max: shared_types::MAX_STEPS }));
    let e = StreamConfig { start_delay_s: f64::NAN, ..Default::default() }.validate().unwrap_err();
    assert_eq!(e.to_string(), "stream.start_delay_s must be a positive number");
    assert_eq!(StreamConfig { keyframe_stance_fraction: 1.5, ..Default::default() }.validate(), Err(StreamConfigError::KeyframeFraction));
    assert_eq!(StreamConfig::default().validate(), Ok(()));
}



#[test]
fn a_window_is_resent_only_when_a_step_changes_or_the_preview_runs_low() {
    let mut p = planner(StreamConfig::default());
    let s = stance(Vector2::zeros(), 0.0, 0.0);
    let sent = p.update(0.0, forward(0.45), &s, &Blind);
    assert!(needs_resend(&[], &sent, 0.0, 16), "nothing sent yet");
    let same = p.update(0.1, forward(0.45), &s, &Blind);
    assert!(!needs_resend(&sent, &same, 0.1, 16), "the same steps");
    let turned = p.update(0.2, StreamCommand { linear_body_m_s: Vector2::new(0.45, 0.0), yaw_rate_rad_s: 0.3 }, &s, &Blind);
    assert!(needs_resend(&sent, &turned, 0.2, 16), "a new command moves steps");
    let mut q = planner(StreamConfig::default());
    let first = q.update(0.0, forward(0.45), &s, &Blind);
    assert_eq!(q.body().unwrap().time_s, 0.5, "the body waits for the first step");
    let later = q.update(2.5, forward(0.45), &s, &Blind);
    assert!(needs_resend(&first, &later, 2.5, 16), "six of sixteen left to start");
    let sooner = q.update(2.6, forward(0.45), &s, &Blind);
    assert!(!needs_resend(&later, &sooner, 2.6, 16));
}

#[test]
fn a_fast_trot_keeps_its_short_cycle_while_it_slows_down() {
    let timing = XGaitTiming { phase_rad: PI, swing_s: 0.35, double_support_s: 0.05 };
    let config = StreamConfig { max_linear_acceleration_m_s2: 0.5, ..Default::default() };
    let mut p = StreamPlanner::new(config, timing, Some(TrotTimingConfig::default()), XGaitRectangle { length_m: LENGTH, width_m: WIDTH });
    let s = stance(Vector2::zeros(), 0.0, 0.0);
    for k in 0..=60 {
        p.update(k as f64 * 0.1, forward(1.2), &s, &Blind);
    }
    let stop = p.update(6.1, StreamCommand::default(), &s, &Blind);
    let gaps: Vec<f64> = stop.windows(2).map(|w| w[1].lift_off_s - w[0].lift_off_s).filter(|g| *g > 1e-9).collect();
    assert!((gaps[0] - 0.25).abs() < 1e-9, "half of the 0.5 s cycle of 1.2 m/s while still fast: {gaps:?}");
}
