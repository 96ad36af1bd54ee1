//! The height-map terrain on a synthetic grid: a floor with a raised box and a gap.

use nalgebra::{Vector2, Vector3};
use shared_types::{HeightMap, HEIGHT_MAP_CELLS, NO_REGION};

use super::*;
use crate::stream::{Blind, Stance, StreamCommand, StreamConfig, StreamPlanner, StreamStep};
use crate::xgait::{XGaitRectangle, XGaitTiming, LEGS};

const N: usize = HEIGHT_MAP_CELLS;
const RES: f64 = 0.04;

/// The box, world x-y (low and high corners) and top height: ahead of a stance at the origin.
pub(crate) const BOX: ([f64; 2], [f64; 2], f64) = ([1.3, -0.6], [2.9, 0.6], 0.1);
/// The gap across the floor (no return: nothing seen), world x range.
pub(crate) const GAP_X: [f64; 2] = [0.5, 0.7];

/// The world centre of cell `k` of a grid centred at `centre`.
fn cell_centre(centre: [f64; 2], k: usize) -> Vector2<f64> {
    Vector2::new(centre[0] + ((k % N) as f64 + 0.5 - N as f64 / 2.0) * RES, centre[1] + ((k / N) as f64 + 0.5 - N as f64 / 2.0) * RES)
}

/// The floor at z = 0 with [`BOX`] and [`GAP_X`], 4 cm cells centred at `centre`; each known
/// cell scores as perception's edge term on level ground would: its distance to the nearest
/// edge (the box's rim, the gap's sides, the map's border), over 0.10 m, capped at 1.
pub(crate) fn floor_box_gap(centre: [f64; 2]) -> Box<HeightMap> {
    let mut m: Box<HeightMap> = bytemuck::zeroed_box();
    m.center_world_m = centre;
    m.resolution_m = RES;
    let half = RES * N as f64 / 2.0;
    for k in 0..N * N {
        let p = cell_centre(centre, k);
        if p.x > GAP_X[0] && p.x < GAP_X[1] {
            continue;
        }
        let (lo, hi, top) = BOX;
        let on_box = p.x > lo[0] && p.x < hi[0] && p.y > lo[1] && p.y < hi[1];
        // Distance to the box's rim: inside, to its nearest side; outside, to the box.
        let to_box = if on_box { (p.x - lo[0]).min(hi[0] - p.x).min(p.y - lo[1]).min(hi[1] - p.y) } else { Vector2::new((lo[0] - p.x).max(p.x - hi[0]).max(0.0), (lo[1] - p.y).max(p.y - hi[1]).max(0.0)).norm() };
        let to_gap = (p.x - GAP_X[1]).abs().min((p.x - GAP_X[0]).abs());
        let to_border = (half - (p.x - centre[0]).abs()).min(half - (p.y - centre[1]).abs());
        let edge = to_box.min(to_gap).min(to_border) - 0.5 * RES;
        m.known[k] = 1;
        m.height_world_m[k] = if on_box { top as f32 } else { 0.0 };
        m.foothold_score[k] = (edge / 0.10).clamp(0.0, 1.0) as f32;
    }
    m
}

fn terrain() -> HeightMapTerrain {
    HeightMapTerrain::new(&floor_box_gap([1.5, 0.0]), 0.5).expect("valid")
}

#[test]
fn projection_uses_the_cell_height_and_only_foothold_cells() {
    let t = terrain();
    let p = t.project(Vector2::new(1.7, 0.0)).expect("the box's middle");
    assert!((p.point_world_m - Vector3::new(1.7, 0.0, 0.1)).norm() < 1e-6, "{:?}", p.point_world_m);
    assert_eq!(p.region_id, NO_REGION);
    assert!((p.normal_world - Vector3::z()).norm() < 1e-9);
    // The box's rim is 0.4 m away, and the foothold cells end 0.05 m inside it; the distance
    // transform is within 8 % of the Euclidean distance.
    assert!(p.distance_inside_m > 0.3 && p.distance_inside_m < 0.4, "{}", p.distance_inside_m);
    assert!(t.project(Vector2::new(0.6, 0.0)).is_none(), "in the gap");
    assert!(t.project(Vector2::new(1.31, 0.0)).is_none(), "on the box's rim: scores under 0.5");
    assert!(t.project(Vector2::new(9.0, 0.0)).is_none() && t.project(Vector2::new(f64::NAN, 0.0)).is_none());
    // The height field still holds the rim and the gap knows nothing.
    assert_eq!(t.height_at(Vector2::new(1.31, 0.0)), Some(f64::from(0.1f32)));
    assert_eq!(t.height_at(Vector2::new(0.6, 0.0)), None);
    assert_eq!(t.max_height_in_box(Vector2::new(1.0, -0.1), Vector2::new(1.32, 0.1)), Some(f64::from(0.1f32)));
    assert_eq!(t.max_height_in_box(Vector2::new(1.0, -0.1), Vector2::new(1.25, 0.1)), Some(0.0));
    assert_eq!(t.max_height_in_box(Vector2::new(0.55, -0.1), Vector2::new(0.65, 0.1)), None, "only the gap");
    assert_eq!(t.max_height_in_box(Vector2::new(20.0, 0.0), Vector2::new(21.0, 1.0)), None, "off the grid");
}

#[test]
fn a_point_off_the_footholds_moves_to_the_nearest_foothold_cell_within_reach() {
    let t = terrain();
    // In the gap 0.03 m from its far side: the nearest foothold cells (score at least 0.5, the
    // third cell beyond the side) lie ahead.
    let p = t.project_inside(Vector2::new(0.67, 0.0), 0.0, 0.2).expect("moved");
    assert!(p.point_world_m.x > 0.75 && p.point_world_m.x < 0.85 && p.point_world_m.z.abs() < 1e-9, "{:?}", p.point_world_m);
    assert!(t.is_foothold(p.point_world_m.xy()));
    // Near side: back onto the floor before the gap.
    let b = t.project_inside(Vector2::new(0.52, 0.0), 0.0, 0.2).expect("moved");
    assert!(b.point_world_m.x < 0.45 && b.point_world_m.x > 0.35, "{:?}", b.point_world_m);
    // Too far to reach with a small radius.
    assert!(t.project_inside(Vector2::new(0.6, 0.0), 0.0, 0.03).is_none());
    // A margin pushes the foothold deeper in.
    let deep = t.project_inside(Vector2::new(0.67, 0.0), 0.1, 0.3).expect("moved");
    assert!(deep.distance_inside_m >= 0.1 - 1e-6 && deep.point_world_m.x > p.point_world_m.x);
    // Deep inside: untouched.
    assert_eq!(t.project_inside(Vector2::new(0.0, 0.3), 0.02, 0.15), t.project(Vector2::new(0.0, 0.3)));
}

#[test]
fn bad_samples_are_refused_and_bad_cells_skipped_without_panicking() {
    let mut m = floor_box_gap([0.0, 0.0]);
    m.resolution_m = 0.0;
    assert_eq!(HeightMapTerrain::new(&m, 0.5), Err(HeightMapTerrainError::Resolution(0.0)));
    m.resolution_m = f64::NAN;
    assert!(HeightMapTerrain::new(&m, 0.5).is_err());
    m.resolution_m = RES;
    m.center_world_m[1] = f64::INFINITY;
    assert_eq!(HeightMapTerrain::new(&m, 0.5), Err(HeightMapTerrainError::Centre));
    m.center_world_m[1] = 0.0;
    assert!(HeightMapTerrain::new(&m, f64::NAN).is_err() && HeightMapTerrain::new(&m, 0.0).is_err());
    let k = N / 2 * N + N / 2;
    m.height_world_m[k] = f32::NAN;
    m.foothold_score[k + 1] = f32::NAN;
    let t = HeightMapTerrain::new(&m, 0.5).expect("usable");
    assert_eq!(t.skipped(), 1);
    let (a, b) = (cell_centre([0.0, 0.0], k), cell_centre([0.0, 0.0], k + 1));
    assert!(t.height_at(a).is_none() && t.project(a).is_none() && t.project(b).is_none());
    assert!(t.max_height_in_box(Vector2::new(f64::NAN, 0.0), Vector2::zeros()).is_none());
    // An all-unknown map has nothing anywhere.
    let mut empty: Box<HeightMap> = bytemuck::zeroed_box();
    empty.resolution_m = RES;
    let t = HeightMapTerrain::new(&empty, 0.5).expect("usable");
    assert!(t.project_inside(Vector2::zeros(), 0.0, 0.5).is_none() && t.height_at(Vector2::zeros()).is_none());
}

/// Trots `v` m/s forward from the X-Gait stance at the origin for `until_s`, updating every
/// 0.1 s, each foot where its last step landed; every step that started.
fn stream_walk(surface: &dyn StepSurface, v: f64, until_s: f64) -> Vec<StreamStep> {
    let rect = XGaitRectangle { length_m: 1.04, width_m: 0.55 };
    let timing = XGaitTiming { phase_rad: std::f64::consts::PI, swing_s: 0.35, double_support_s: 0.05 };
    let mut p = StreamPlanner::new(StreamConfig::default(), timing, None, rect);
    let feet = std::array::from_fn(|q| Vector3::new(rect.vertex_body(q).x, rect.vertex_body(q).y, 0.0));
    let mut stance = Stance { feet_world_m: feet, contacts: [true; LEGS], heading_rad: 0.0 };
    let command = StreamCommand { linear_body_m_s: Vector2::new(v, 0.0), yaw_rate_rad_s: 0.0 };
    let (mut started, mut window): (Vec<StreamStep>, Vec<StreamStep>) = (Vec::new(), Vec::new());
    for i in 0..=(until_s / 0.1).round() as usize {
        let t = i as f64 * 0.1;
        let new: Vec<_> = window.iter().filter(|w| w.lift_off_s < t && !started.contains(w)).copied().collect();
        started.extend(new);
        for st in started.iter().filter(|st| st.touchdown_s <= t) {
            stance.feet_world_m[st.quadrant] = st.touchdown_world_m;
        }
        window = p.update(t, command, &stance, surface);
    }
    started
}

#[test]
fn streamed_steps_cross_the_gap_and_climb_the_box_on_foothold_cells_only() {
    let t = terrain();
    let config = HeightMapConfig::default();
    let steps = stream_walk(&OnHeightMap::new(&t, &config), 0.3, 10.0);
    assert!(steps.len() >= 40, "{} steps", steps.len());
    for s in &steps {
        let xy = s.touchdown_world_m.xy();
        let p = t.project(xy).unwrap_or_else(|| panic!("step at {xy:?} is on no foothold cell"));
        assert!(p.distance_inside_m >= config.margin_m - 1e-6, "step at {xy:?} is {} m inside", p.distance_inside_m);
        assert!(!(GAP_X[0] - 0.05..=GAP_X[1] + 0.05).contains(&xy.x), "step at {xy:?} by the gap");
        assert_eq!(s.touchdown_world_m.z, p.point_world_m.z);
        assert_eq!(s.region_id, NO_REGION);
    }
    let on_box = steps.iter().filter(|s| (s.touchdown_world_m.z - 0.1).abs() < 1e-6).count();
    assert!(on_box >= 8, "{on_box} steps on the box");
    assert!(steps.iter().any(|s| s.touchdown_world_m.x > 2.9), "the walk went past the box's far end");
    // Blind, the same walk puts steps in the gap or on its rims: the terrain moved them.
    let blind = stream_walk(&Blind, 0.3, 10.0);
    assert!(blind.iter().any(|s| !t.is_foothold(s.touchdown_world_m.xy())), "a blind step needs no moving");
}

/// The score the sample gives the cell under `xy` (0 off the grid or unknown).
fn score_at(m: &HeightMap, xy: Vector2<f64>) -> f32 {
    // As the terrain finds a cell: from the grid's low corner.
    let c = (xy - (Vector2::from(m.center_world_m) - Vector2::repeat(m.resolution_m * N as f64 / 2.0))) / m.resolution_m;
    let (x, y) = (c.x.floor(), c.y.floor());
    if x < 0.0 || y < 0.0 || x >= N as f64 || y >= N as f64 {
        return 0.0;
    }
    let k = y as usize * N + x as usize;
    if m.known[k] == 0 { 0.0 } else { m.foothold_score[k] }
}

#[test]
fn astar_plans_across_the_gap_onto_the_box_on_cells_above_the_threshold() {
    use crate::astar::{check_plan, AstarConfig, AstarPlanner, AstarRequest, StepModel};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
    let robot = cairn_robots::config::load_robot(&path, None).expect("LLAMA loads");
    let xgait = crate::xgait::XGaitConfig::default();
    let mut planner = AstarPlanner::new(AstarConfig::default(), &xgait, StepModel::of(&robot, &xgait).expect("model")).expect("planner");
    let sample = floor_box_gap([1.5, 0.0]);
    let t = HeightMapTerrain::new(&sample, 0.5).expect("valid");
    let rect = planner.model_ref().rectangle;
    // Standing 0.3 m back, the front feet 0.28 m before the gap.
    let feet = std::array::from_fn(|q| Vector3::new(rect.vertex_body(q).x - 0.3, rect.vertex_body(q).y, 0.0));
    let goal = Vector2::new(2.1, 0.0);
    let plan = planner.plan(&t, &AstarRequest::new(feet, 0.0, goal, 0.0)).expect("a plan");
    assert!(!plan.partial && plan.steps.len() >= 8, "{} steps, partial {}", plan.steps.len(), plan.partial);
    let config = planner.config().clone();
    check_plan(&config, &t, planner.model_mut(), &plan.start_feet_world_m, 0.0, &plan.steps).expect("the plan passes its own checks on the height map");
    for s in &plan.steps {
        let xy = s.touchdown_world_m.xy();
        assert!(score_at(&sample, xy) >= 0.5, "step at {xy:?} scores {}", score_at(&sample, xy));
        assert!(!(GAP_X[0]..=GAP_X[1]).contains(&xy.x), "step at {xy:?} in the gap");
        assert_eq!(s.region_id, NO_REGION);
    }
    let mut last = plan.start_feet_world_m;
    for s in &plan.steps {
        last[s.quadrant] = s.touchdown_world_m;
    }
    let centre = last.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / 4.0;
    assert!((centre - goal).norm() < 0.15, "the last stance at {centre:?}");
    assert!(last.iter().all(|f| (f.z - 0.1).abs() < 1e-6), "all four feet on the box: {last:?}");
    eprintln!("A* on the height map: {} steps, {} expanded, {:?}", plan.steps.len(), plan.stats.expanded, plan.stats.elapsed);
}

#[test]
fn the_config_names_its_keys() {
    assert_eq!(HeightMapConfig::default().validate(), Ok(()));
    let bad = |c: HeightMapConfig| c.validate().unwrap_err().to_string();
    assert!(bad(HeightMapConfig { min_score: 1.5, ..Default::default() }).contains("height_map.min_score"));
    assert!(bad(HeightMapConfig { search_radius_m: f64::NAN, ..Default::default() }).contains("height_map.search_radius_m"));
    assert!(bad(HeightMapConfig { margin_m: -0.01, ..Default::default() }).contains("height_map.margin_m"));
}
