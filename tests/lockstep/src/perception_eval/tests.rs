use nalgebra::{UnitQuaternion, Vector3};
use shared_types::{PlanarRegion, PlanarRegions};

use super::*;

/// A rectangular region: frame at `centre` rotated by `rotation`, half sides `half` in it.
fn rect(id: u32, centre: [f64; 3], rotation: UnitQuaternion<f64>, half: [f64; 2]) -> PlanarRegion {
    let mut r: PlanarRegion = bytemuck::Zeroable::zeroed();
    r.id = id;
    let q = rotation.quaternion();
    r.world_pose_region = shared_types::Pose { position_m: centre, orientation_xyzw: [q.i, q.j, q.k, q.w] };
    let [hx, hy] = [half[0] as f32, half[1] as f32];
    let v = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
    r.hull_len = 4;
    r.hull_region_m[..4].copy_from_slice(&v);
    r.polygon_count = 1;
    r.polygons[0].len = 4;
    r.polygons[0].vertices_region_m[..4].copy_from_slice(&v);
    r
}

fn level(id: u32, centre: [f64; 3], size: [f64; 2]) -> PlanarRegion {
    rect(id, centre, UnitQuaternion::identity(), [size[0] / 2.0, size[1] / 2.0])
}

fn regions(list: &[PlanarRegion]) -> Box<PlanarRegions> {
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    out.regions[..list.len()].copy_from_slice(list);
    out.len = list.len() as u32;
    out
}

/// The ground (id 0), two 40 x 40 cm blocks 10 cm apart (1, 2), a 8 cm wide curb too small
/// to judge (3) and a block tilted 8 deg (4).
fn scene() -> Vec<PlanarRegion> {
    vec![
        level(0, [1.0, 0.0, 0.0], [4.0, 4.0]),
        level(1, [0.5, 0.0, 0.1], [0.4, 0.4]),
        level(2, [1.0, 0.0, 0.1], [0.4, 0.4]),
        level(3, [1.5, 0.0, 0.05], [0.08, 0.3]),
        rect(4, [0.5, 1.0, 0.12], UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 8f64.to_radians()), [0.2, 0.2]),
    ]
}

fn all(_: [f64; 3]) -> bool {
    true
}

fn eval(perceived: &[PlanarRegion]) -> EvalReport {
    evaluate_regions(&regions(perceived), &regions(&scene()), &all, &EvalConfig::default()).unwrap()
}

fn failures(report: &EvalReport) -> Vec<String> {
    report.failures(&Criteria::default()).unwrap()
}

fn face(report: &EvalReport, id: u32) -> &FaceRow {
    report.faces.iter().find(|f| f.id == id).unwrap()
}

fn region(report: &EvalReport, id: u32) -> &RegionRow {
    report.regions.iter().find(|r| r.id == id).unwrap()
}

#[test]
fn truth_against_itself_is_exact_whole_and_clean() {
    let report = eval(&scene());
    assert_eq!(report.small_faces, 1);
    assert_eq!(report.faces.iter().map(|f| f.id).collect::<Vec<_>>(), [0, 1, 2, 4]);
    for f in &report.faces {
        let m = f.matched.as_ref().unwrap();
        assert_eq!(m.id, f.id);
        assert!(m.normal_error_deg < 1e-4 && m.height_error_max_m < 1e-6, "{f:?}");
        assert_eq!((f.coverage, f.coverage_observed, f.coverage_any), (1.0, 1.0, 1.0));
    }
    // A block's samples: (0.40 - 2 x 0.02)^2 at 1 cm.
    assert_eq!(face(&report, 1).samples, 36 * 36);
    assert!(face(&report, 0).ground);
    // The ground under the blocks and the curb (3 x 0.16 + 0.024 m^2) and along their feet
    // is left out of its 16 m^2 (on its 5 cm grid).
    assert!((15.3..15.5).contains(&face(&report, 0).area_m2), "{report}");
    for r in &report.regions {
        assert!(!r.spans_gap && !r.spurious && r.gap_area_m2 == 0.0, "{r:?}");
    }
    assert_eq!(region(&report, 1).touches, [1]);
    assert_eq!(failures(&report), Vec::<String>::new());
    // The table names every face and region.
    let table = report.to_string();
    assert!(table.contains("truth faces (1 too small to judge)") && table.lines().count() == 2 + 4 + 2 + 5, "{table}");
}

#[test]
fn a_region_2_cm_high_fails_on_height_alone() {
    let mut perceived = scene();
    perceived[1] = level(1, [0.5, 0.0, 0.12], [0.4, 0.4]);
    let report = eval(&perceived);
    let m = face(&report, 1).matched.clone().unwrap();
    assert!((m.height_error_m - 0.02).abs() < 1e-6 && m.normal_error_deg < 1e-4);
    assert_eq!(face(&report, 1).coverage, 1.0);
    let f = failures(&report);
    assert_eq!(f.len(), 1, "{f:?}");
    assert!(f[0].starts_with("face 1: region 1 height error 20.0 mm"), "{f:?}");
}

#[test]
fn a_region_tilted_3_deg_fails_on_the_normal() {
    let mut perceived = scene();
    perceived[2] = rect(2, [1.0, 0.0, 0.1], UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 3f64.to_radians()), [0.2, 0.2]);
    let report = eval(&perceived);
    let m = face(&report, 2).matched.clone().unwrap();
    assert!((m.normal_error_deg - 3.0).abs() < 1e-3, "{m:?}");
    // Tilted about the face's centre: no height error there, 0.18 tan 3 deg at the inset edge.
    assert!(m.height_error_m < 1e-6 && (m.height_error_max_m - 0.18 * 3f64.to_radians().tan()).abs() < 1e-3, "{m:?}");
    let f = failures(&report);
    assert!(f.len() == 1 && f[0].starts_with("face 2: region 2 normal error 3.00 deg"), "{f:?}");
}

#[test]
fn a_region_bridging_two_blocks_spans_the_gap_and_an_overhang_does_not() {
    // One region from x 0.3 to 1.2 over both blocks and the 10 cm between them.
    let mut perceived = scene();
    perceived[1] = level(7, [0.75, 0.0, 0.1], [0.9, 0.4]);
    perceived.remove(2);
    let report = eval(&perceived);
    let r = region(&report, 7);
    assert_eq!((r.touches.clone(), r.gap_between, r.spans_gap, r.spurious), (vec![1, 2], Some((1, 2)), true, false));
    // The 10 cm gap less the 2 cm taken as unresolved (1 cm off each block).
    assert!((r.gap_between_area_m2 - 0.08 * 0.40).abs() < 0.002, "{r:?}");
    // Both blocks are found, by the same region.
    assert_eq!((face(&report, 1).coverage, face(&report, 2).coverage), (1.0, 1.0));
    let f = failures(&report);
    assert!(f.len() == 1 && f[0].starts_with("region 7: spans the gap between faces 1 and 2"), "{f:?}");
    // A block's region 3 cm too wide on every side: over the gap's edge, between nothing.
    let mut perceived = scene();
    perceived[1] = level(1, [0.5, 0.0, 0.1], [0.46, 0.46]);
    let report = eval(&perceived);
    let r = region(&report, 1);
    // Over the gap beyond 1 cm from the block's edges.
    assert!(!r.spans_gap && (r.gap_area_m2 - (0.46 * 0.46 - 0.42 * 0.42)).abs() < 0.003 && r.gap_between_area_m2 == 0.0, "{r:?}");
    assert_eq!(failures(&report), Vec::<String>::new());
}

#[test]
fn a_vertical_sheet_of_flying_points_is_spurious() {
    // 50 x 50 cm standing on the ground at x = 2: its normal along x.
    let mut perceived = scene();
    perceived.push(rect(9, [2.0, 0.0, 0.25], UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2), [0.25, 0.25]));
    let report = eval(&perceived);
    let r = region(&report, 9);
    assert!(r.spurious && (r.tilt_deg - 90.0).abs() < 1e-6, "{r:?}");
    // Its bottom 3 cm lie on the ground.
    assert!((r.on_face_fraction - 0.03 / 0.5).abs() < 0.025, "{r:?}");
    let f = failures(&report);
    assert!(f.len() == 1 && f[0].starts_with("region 9: spurious"), "{f:?}");
}

#[test]
fn a_region_over_half_a_block_fails_coverage_unless_the_rest_was_unseen() {
    // Block 1 spans x 0.3 to 0.7; the region only 0.3 to 0.5.
    let mut perceived = scene();
    perceived[1] = level(1, [0.4, 0.0, 0.1], [0.2, 0.4]);
    let report = eval(&perceived);
    assert!((face(&report, 1).coverage - 0.5).abs() < 0.03, "{:?}", face(&report, 1));
    let f = failures(&report);
    assert!(f.len() == 1 && f[0].starts_with("face 1: region 1 covers 50.0 %"), "{f:?}");
    // Seen only where x < 0.5: what was seen is covered.
    let near = |p: [f64; 3]| p[0] < 0.5;
    let report = evaluate_regions(&regions(&perceived), &regions(&scene()), &near, &EvalConfig::default()).unwrap();
    let row = face(&report, 1);
    assert!(row.coverage_observed > 0.99 && (row.observed_fraction() - 0.5).abs() < 0.03, "{row:?}");
    assert!(!failures(&report).iter().any(|l| l.starts_with("face 1")));
}

#[test]
fn a_missing_face_fails_only_when_it_was_observed() {
    let mut perceived = scene();
    perceived.remove(2);
    let report = eval(&perceived);
    assert_eq!(face(&report, 2).matched, None);
    assert_eq!(failures(&report), ["face 2: not found (0.130 m^2 observed, no region on it)"]);
    let unseen = |p: [f64; 3]| !(0.8..1.2).contains(&p[0]) || p[2] < 0.05;
    let report = evaluate_regions(&regions(&perceived), &regions(&scene()), &unseen, &EvalConfig::default()).unwrap();
    assert_eq!(failures(&report), Vec::<String>::new());
    // The ground alone: nothing else is judged, and its coverage is not by default.
    let report = eval(&[level(0, [1.0, 0.0, 0.0], [1.0, 1.0])]);
    assert_eq!(failures(&report).len(), 3);
    let strict = Criteria { judge_ground_coverage: true, ..Criteria::default() };
    assert_eq!(report.failures(&strict).unwrap().len(), 4);
}

#[test]
fn bad_input_is_refused() {
    let truth = regions(&scene());
    let bad_grid = EvalConfig { grid_m: 0.0, ..EvalConfig::default() };
    assert!(matches!(evaluate_regions(&truth, &truth, &all, &bad_grid), Err(EvalError::Config(EvalConfigError::NotPositive("grid_m")))));
    let mut nan = scene();
    nan[1].world_pose_region.position_m[2] = f64::NAN;
    assert!(matches!(evaluate_regions(&regions(&nan), &truth, &all, &EvalConfig::default()), Err(EvalError::Perceived(_))));
    assert!(matches!(evaluate_regions(&truth, &regions(&nan), &all, &EvalConfig::default()), Err(EvalError::Truth(_))));
    let report = evaluate_regions(&truth, &truth, &all, &EvalConfig::default()).unwrap();
    assert_eq!(report.failures(&Criteria { min_coverage: 1.5, ..Criteria::default() }), Err(CriteriaError::Coverage));
    // A degenerate polygon (all vertices equal) is no area, and no failure.
    let mut degenerate = scene();
    degenerate[1].polygons[0].vertices_region_m = [[0.0; 2]; shared_types::MAX_POLYGON_VERTICES];
    let report = evaluate_regions(&regions(&degenerate), &truth, &all, &EvalConfig::default()).unwrap();
    assert_eq!(region(&report, 1).area_m2, 0.0);
    assert_eq!(failures(&report), ["face 1: not found (0.130 m^2 observed, no region on it)"]);
}

#[test]
fn what_the_start_of_the_gym_course_sees() {
    let course = Course::find("gym-platform").unwrap();
    let truth = cairn_sim::course_planar_regions(&course).unwrap();
    assert!(visible_from(&course, &[], f64::NAN).is_err());
    let seen = visible_from(&course, &[[0.0, 0.0, 0.8]], 30.0).unwrap();
    let report = evaluate_regions(&truth, &truth, &seen, &EvalConfig::default()).unwrap();
    assert_eq!(report.failures(&Criteria::default()).unwrap(), Vec::<String>::new());
    // Boxes in file order get ids 1..: the first cinder block in full view, the blocks behind
    // the 28 cm pallets (ids 12-14) hidden by them.
    assert!(face(&report, 1).observed_fraction() > 0.99, "{}", report);
    for id in 12..=14 {
        assert_eq!(face(&report, id).observed_samples, 0, "{report}");
    }
}


#[test]
fn a_face_running_into_a_higher_one_is_judged_where_it_is_a_surface() {
    // A 40 cm block at 10 cm whose far half lies inside a pallet 14 cm high from x = 1.0 on
    // (as the gym course's tilted blocks run into its first pallet).
    let truth = [level(0, [1.0, 0.0, 0.0], [4.0, 4.0]), level(1, [1.0, 0.0, 0.1], [0.4, 0.4]), level(2, [1.5, 0.0, 0.14], [1.0, 1.0])];
    let report = evaluate_regions(&regions(&truth), &regions(&truth), &all, &EvalConfig::default()).unwrap();
    // Samples from x 0.82 to 0.98 (the inset from the pallet's edge too): 16 x 36.
    assert_eq!(report.faces.iter().find(|f| f.id == 1).unwrap().samples, 16 * 36);
    assert_eq!(failures(&report), Vec::<String>::new());
}


#[test]
fn gaps_the_scanner_cannot_resolve_are_not_gaps() {
    // The gym course's first two blocks of a row stand 1 cm apart (y -0.645 to -0.255 and
    // -0.245 to 0.145): one region over both spans no gap; 6 cm apart, it does.
    let course = Course::find("gym-platform").unwrap();
    let truth = cairn_sim::course_planar_regions(&course).unwrap();
    let mut merged = truth.clone();
    merged.regions[1] = level(1, [0.85, -0.25, 0.08], [0.19, 0.79]);
    merged.regions[2] = level(2, [0.85, -0.25, -5.0], [0.19, 0.19]);
    let report = evaluate_regions(&merged, &truth, &all, &EvalConfig::default()).unwrap();
    let r = region(&report, 1);
    assert!(r.touches == [1, 2] && r.gap_area_m2 == 0.0 && !r.spans_gap, "{r:?}");
    let mut apart = truth.clone();
    apart.regions[2] = level(2, [0.85, 0.0, 0.08], [0.19, 0.39]);
    let mut merged = apart.clone();
    merged.regions[1] = level(1, [0.85, -0.225, 0.08], [0.19, 0.84]);
    merged.regions[2] = level(2, [0.85, -0.25, -5.0], [0.19, 0.19]);
    let report = evaluate_regions(&merged, &apart, &all, &EvalConfig::default()).unwrap();
    let r = region(&report, 1);
    // 6 cm less the unresolved 2 cm, along the blocks' 19 cm.
    assert!(r.spans_gap && (r.gap_between_area_m2 - 0.04 * 0.19).abs() < 0.001, "{r:?}");
}
