use super::*;
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    plan: PlanArgs,
}

fn args(list: &[&str]) -> PlanArgs {
    Cli::try_parse_from(std::iter::once("plan").chain(list.iter().copied())).unwrap_or_else(|e| panic!("{e}")).plan
}

fn nominal_feet() -> [Vector2<f64>; LEGS] {
    let robot = cairn_robots::config::load_robot(&cairn_sim::config::default_robot_config(), None).unwrap();
    let feet = cairn_robots::nominal::nominal_feet_base_m(&robot);
    std::array::from_fn(|q| feet[q].xy())
}

#[test]
fn poses_parse_as_three_finite_numbers() {
    assert_eq!(parse_pose("1.5,-2,0.25"), Ok(PoseArg([1.5, -2.0, 0.25])));
    assert_eq!(parse_pose(" 0, 0 , 2.5 "), Ok(PoseArg([0.0, 0.0, 2.5])));
    for bad in ["1,2", "1,2,3,4", "a,0,0", "nan,0,0", "1,inf,0", ""] {
        assert!(parse_pose(bad).is_err(), "{bad}");
    }
    let a = args(&["--regions", "x.json", "--start", "-1,-2,-0.5", "--goal", "3,0,0"]);
    assert_eq!(a.start, Some(PoseArg([-1.0, -2.0, -0.5])), "negative numbers are values");
}

#[test]
fn a_course_gives_its_start_goal_gait_and_swing() {
    let input = load_input(&args(&["--course", "stepping-stones"])).unwrap();
    let course = cairn_sim::Course::find("stepping-stones").unwrap();
    assert_eq!(input.start, [course.start.xy_m[0], course.start.xy_m[1], course.start.yaw_rad]);
    assert_eq!(input.goal, [course.goal.xy_m[0], course.goal.xy_m[1], course.goal.yaw_rad]);
    assert_eq!(input.gait, GaitArg::Amble, "the course's hint");
    assert_eq!(input.xgait.phase_rad, std::f64::consts::FRAC_PI_2);
    assert_eq!(input.xgait.swing_s, course.hints.swing_duration_s);
    assert_eq!(input.regions.len, 19);
    let trot = load_input(&args(&["--course", "stepping-stones", "--gait", "trot", "--goal", "2,0.1,0.3"])).unwrap();
    assert_eq!((trot.gait, trot.xgait.phase_rad, trot.goal), (GaitArg::Trot, std::f64::consts::PI, [2.0, 0.1, 0.3]));
    let varied = load_input(&args(&["--course", "stepping-stones", "--seed", "3"])).unwrap();
    // Region 2 is the first stone (the platforms are not randomised).
    assert!(bytemuck::bytes_of(&varied.regions.regions[2]) != bytemuck::bytes_of(&input.regions.regions[2]), "the seeded variant");
    let e = load_input(&args(&["--course", "no-such-course"])).unwrap_err();
    assert!(e.to_string().contains("no-such-course"), "{e}");
}

#[test]
fn a_regions_file_needs_both_poses() {
    let path = std::env::temp_dir().join(format!("cairn-plan-input-{}.json", std::process::id()));
    let course = cairn_sim::Course::find("stepping-stones").unwrap();
    cairn_planner::regions_file::save_json(&cairn_sim::course_planar_regions(&course).unwrap(), &path).unwrap();
    let p = path.to_str().unwrap();
    let e = load_input(&args(&["--regions", p, "--goal", "1,0,0"])).unwrap_err();
    assert!(matches!(e.downcast_ref::<PlanInputError>(), Some(PlanInputError::PoseMissing)), "{e}");
    let input = load_input(&args(&["--regions", p, "--start", "0,0,0", "--goal", "4.9,0,0"])).unwrap();
    assert_eq!((input.regions.len, input.gait), (19, GaitArg::Trot), "no hints: trot");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn the_start_stance_is_the_rectangle_around_the_start_pose_on_the_regions() {
    let input = load_input(&args(&["--course", "stepping-stones"])).unwrap();
    let map = RegionMap::new(&input.regions);
    let body = nominal_feet();
    let rect = XGaitRectangle::of(&input.xgait, &body);
    let centre_x = body.iter().map(|f| f.x).sum::<f64>() / 4.0;
    let feet = start_stance(&map, &input.xgait, &body, [0.0, 0.0, 0.0]).unwrap();
    for (q, f) in feet.iter().enumerate() {
        let v = rect.vertex_body(q);
        assert!((f.x - (centre_x + v.x)).abs() < 1e-9 && (f.y - v.y).abs() < 1e-9, "{q}: {f}");
        assert!((f.z - 0.19).abs() < 1e-6, "on the start platform: {f}");
    }
    // Turned a quarter: FL (front, left) goes to -y... front along +y, left along -x.
    let turned = start_stance(&map, &input.xgait, &body, [0.2, 0.1, std::f64::consts::FRAC_PI_2]).unwrap();
    let v = rect.vertex_body(0);
    assert!((turned[0].x - (0.2 - v.y)).abs() < 1e-9 && (turned[0].y - (0.1 + centre_x + v.x)).abs() < 1e-9, "{}", turned[0]);
    let e = start_stance(&map, &input.xgait, &body, [50.0, 50.0, 0.0]).unwrap_err();
    assert!(matches!(e, PlanInputError::StartFootOffMap { quadrant: "FL", .. }), "{e}");
}

#[test]
fn step_times_follow_the_x_gait_delays() {
    // Amble, t_sw 0.5 and t_ds 0.05: T = 1.1 s, a step every T / 4.
    let amble = XGaitTiming { phase_rad: std::f64::consts::FRAC_PI_2, swing_s: 0.5, double_support_s: 0.05 };
    let times = step_times(&[2, 0, 3, 1, 2], &amble);
    for (k, (lift, touch)) in times.iter().enumerate() {
        assert!((lift - 0.275 * k as f64).abs() < 1e-12 && (touch - lift - 0.5).abs() < 1e-12, "{k}: {lift} {touch}");
    }
    // Trot: HL and FR together, then HR and FL half a cycle later.
    let trot = XGaitTiming { phase_rad: std::f64::consts::PI, swing_s: 0.35, double_support_s: 0.05 };
    let times = step_times(&[2, 1, 3, 0], &trot);
    let lifts: Vec<f64> = times.iter().map(|t| t.0).collect();
    assert!(lifts.iter().zip([0.0, 0.0, 0.4, 0.4]).all(|(a, b)| (a - b).abs() < 1e-12), "{lifts:?}");
    // A leg stepping again waits a whole cycle.
    assert!((step_times(&[2, 2], &trot)[1].0 - 0.8).abs() < 1e-12);
}

#[test]
fn the_report_lists_every_step_and_the_statistics() {
    let input = load_input(&args(&["--course", "stepping-stones"])).unwrap();
    let feet = [Vector3::new(0.5, 0.3, 0.19); LEGS];
    let steps = vec![
        PlanRow { quadrant: 2, lift_off_s: 0.0, touchdown_s: 0.5, touchdown_world_m: [0.1, 0.275, 0.19], region_id: 1 },
        PlanRow { quadrant: 0, lift_off_s: 0.275, touchdown_s: 0.775, touchdown_world_m: [1.1, 0.275, 0.19], region_id: 3 },
    ];
    let stats = PlanStats { expanded: 12, generated: 40, rejected: vec![("step height".into(), 7)], elapsed_s: 0.0123 };
    let outcome = PlanOutcome { steps, partial: true, stats };
    let table = output::to_table(&input, &feet, &outcome);
    let rows: Vec<&str> = table.lines().filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit())).collect();
    assert_eq!(rows.len(), 2, "{table}");
    assert!(rows[1].contains("FL") && rows[1].contains("1.100") && rows[1].trim_end().ends_with('3'), "{}", rows[1]);
    assert!(table.contains("12 expanded, 40 generated, 12.3 ms; rejected: step height 7") && table.contains("partial"), "{table}");
    let json: serde_json::Value = serde_json::from_str(&output::to_json(&input, &feet, &outcome).unwrap()).unwrap();
    assert_eq!((json["steps"][1]["leg"].as_str(), json["steps"][1]["quadrant"].as_u64()), (Some("FL"), Some(0)));
    assert_eq!(json["steps"][1]["touchdown_world_m"][0], 1.1);
    assert_eq!(json["steps"][0]["lift_off_s"], 0.0);
    assert_eq!((json["partial"].as_bool(), json["stats"]["expanded"].as_u64(), json["gait"].as_str()), (Some(true), Some(12), Some("amble")));
}

#[test]
fn the_planners_steps_get_their_x_gait_times_in_order() {
    let amble = XGaitTiming { phase_rad: std::f64::consts::FRAC_PI_2, swing_s: 0.5, double_support_s: 0.05 };
    let step = |quadrant, x| UntimedStep { quadrant, touchdown_world_m: [x, 0.0, 0.19], region_id: 7 };
    let planned = PlannerSteps { steps: vec![step(2, 0.1), step(0, 1.1), step(3, 0.2)], partial: false, stats: PlanStats::default() };
    let outcome = timed(planned, &amble);
    let lifts: Vec<f64> = outcome.steps.iter().map(|r| r.lift_off_s).collect();
    assert!(lifts.iter().zip([0.0, 0.275, 0.55]).all(|(a, b)| (a - b).abs() < 1e-12), "{lifts:?}");
    assert_eq!((outcome.steps[1].quadrant, outcome.steps[1].touchdown_world_m[0], outcome.steps[2].region_id), (0, 1.1, 7));
}
