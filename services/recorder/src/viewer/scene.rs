//! Scene updates: the planar regions, the height map as terrain, the footstep plan and the
//! controller's points, each a pure function of one sample.
//!
//! Everything is drawn in the `world` frame (regions at their own region pose) and is not
//! frame-locked. The regions and the plan replace the whole previous set (a deletion of all
//! entities first), since a region or step that is gone from the sample must vanish too.

use foxglove::messages::line_primitive::Type as LineType;
use foxglove::messages::scene_entity_deletion::Type as DeletionType;
use foxglove::messages::{Color, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive, Vector3};
use shared_types::{ControllerStatus, FootstepPlan, HeightMap, PlanarRegions, HEIGHT_MAP_CELLS, LEGS};

use super::tf::pose_from;
use super::WORLD_FRAME;

/// Leg colours, by quadrant code (front left, front right, hind left, hind right).
const LEG_COLORS: [Color; LEGS] = [rgb(0.9, 0.2, 0.2), rgb(0.2, 0.8, 0.2), rgb(0.2, 0.4, 1.0), rgb(0.9, 0.8, 0.1)];
/// Diameter of a footstep or foothold marker, m.
const STEP_DIAMETER_M: f64 = 0.05;
/// Diameter of a DCM, CoM or VRP marker, m.
const POINT_DIAMETER_M: f64 = 0.04;
/// Regions are lifted this far along their normal, so the triangles do not flicker in the
/// terrain mesh under them, m.
const REGION_LIFT_M: f64 = 0.002;

const fn rgb(r: f64, g: f64, b: f64) -> Color {
    Color { r, g, b, a: 1.0 }
}

const IDENTITY: Pose = Pose { position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) };

fn at(p: [f64; 3]) -> Pose {
    Pose { position: Some(Vector3 { x: p[0], y: p[1], z: p[2] }), ..IDENTITY }
}

fn sphere(p: [f64; 3], diameter_m: f64, color: Color) -> SpherePrimitive {
    SpherePrimitive { pose: Some(at(p)), size: Some(Vector3 { x: diameter_m, y: diameter_m, z: diameter_m }), color: Some(color) }
}

fn entity(stamp: Timestamp, id: String) -> SceneEntity {
    SceneEntity { timestamp: Some(stamp), frame_id: WORLD_FRAME.to_string(), id, ..Default::default() }
}

fn delete_all(stamp: Timestamp) -> SceneEntityDeletion {
    SceneEntityDeletion { timestamp: Some(stamp), r#type: DeletionType::All as i32, id: String::new() }
}

/// A colour per region id, spread around the hue circle so neighbours differ.
fn region_color(id: u32) -> Color {
    let h = (f64::from(id) * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    Color { r: 0.25 + 0.6 * r, g: 0.25 + 0.6 * g, b: 0.25 + 0.6 * b, a: 0.8 }
}

/// One entity per region, `region/<id>`: its convex polygons as triangle fans and its concave
/// hull as a line loop, in the region frame.
pub fn regions(r: &PlanarRegions, stamp: Timestamp) -> SceneUpdate {
    let n = r.len as usize;
    let mut entities = Vec::with_capacity(n);
    for region in &r.regions[..n] {
        let pose = pose_from(&region.world_pose_region);
        let lift = |v: &[f32; 2]| Point3 { x: f64::from(v[0]), y: f64::from(v[1]), z: REGION_LIFT_M };
        let mut points = Vec::new();
        for poly in &region.polygons[..region.polygon_count as usize] {
            let v = &poly.vertices_region_m[..poly.len as usize];
            for k in 1..v.len().saturating_sub(1) {
                points.extend([lift(&v[0]), lift(&v[k]), lift(&v[k + 1])]);
            }
        }
        let color = region_color(region.id);
        let mut e = entity(stamp, format!("region/{}", region.id));
        e.metadata = vec![
            KeyValuePair { key: "polygons".to_string(), value: region.polygon_count.to_string() },
            KeyValuePair { key: "hull_vertices".to_string(), value: region.hull_len.to_string() },
        ];
        if !points.is_empty() {
            e.triangles.push(TriangleListPrimitive { pose: Some(pose), points, color: Some(color), ..Default::default() });
        }
        let hull: Vec<Point3> = region.hull_region_m[..region.hull_len as usize].iter().map(lift).collect();
        if !hull.is_empty() {
            e.lines.push(LinePrimitive { r#type: LineType::LineLoop as i32, pose: Some(pose), thickness: 0.01, points: hull, color: Some(Color { a: 1.0, ..color }), ..Default::default() });
        }
        entities.push(e);
    }
    SceneUpdate { deletions: vec![delete_all(stamp)], entities }
}

/// Foothold score 0 (red) to 1 (green).
fn score_color(score: f32) -> Color {
    let s = f64::from(score.clamp(0.0, 1.0));
    Color { r: 1.0 - s, g: s, b: 0.1, a: 1.0 }
}

/// The height map as one mesh, entity `terrain`: a vertex at every `stride`-th known cell
/// centre at its height, coloured by foothold score, and two triangles per grid square whose
/// four corners are known.
pub fn terrain(m: &HeightMap, stride: usize, stamp: Timestamp) -> SceneUpdate {
    const N: usize = HEIGHT_MAP_CELLS;
    let stride = stride.max(1);
    let side = N.div_ceil(stride);
    let res = m.resolution_m;
    let origin = m.center_world_m.map(|c| c - res * N as f64 / 2.0);
    let mut index = vec![u32::MAX; side * side];
    let mut points = Vec::new();
    let mut colors = Vec::new();
    for gy in 0..side {
        for gx in 0..side {
            let k = gy * stride * N + gx * stride;
            if m.known[k] == 0 {
                continue;
            }
            index[gy * side + gx] = points.len() as u32;
            let cell = |g: usize, o: f64| o + (g * stride) as f64 * res + res / 2.0;
            points.push(Point3 { x: cell(gx, origin[0]), y: cell(gy, origin[1]), z: f64::from(m.height_world_m[k]) });
            colors.push(score_color(m.foothold_score[k]));
        }
    }
    let mut indices = Vec::new();
    for gy in 0..side.saturating_sub(1) {
        for gx in 0..side - 1 {
            let [a, b, c, d] = [index[gy * side + gx], index[gy * side + gx + 1], index[(gy + 1) * side + gx], index[(gy + 1) * side + gx + 1]];
            if [a, b, c, d].contains(&u32::MAX) {
                continue;
            }
            indices.extend([a, b, d, a, d, c]);
        }
    }
    let mut e = entity(stamp, "terrain".to_string());
    e.metadata = vec![KeyValuePair { key: "vertices".to_string(), value: points.len().to_string() }];
    if !indices.is_empty() {
        e.triangles.push(TriangleListPrimitive { pose: Some(IDENTITY), points, color: None, colors, indices });
    }
    SceneUpdate { deletions: Vec::new(), entities: vec![e] }
}

/// The plan, entity `footsteps`: a sphere per touchdown coloured by leg, and a line through
/// each leg's touchdowns in lift-off order.
pub fn footsteps(p: &FootstepPlan, stamp: Timestamp) -> SceneUpdate {
    let steps = &p.steps[..p.len as usize];
    let mut e = entity(stamp, "footsteps".to_string());
    e.metadata = vec![
        KeyValuePair { key: "plan_id".to_string(), value: p.plan_id.to_string() },
        KeyValuePair { key: "steps".to_string(), value: steps.len().to_string() },
    ];
    // Validation bounds the quadrant code; `min` only keeps the index in range regardless.
    let leg = |s: &shared_types::Footstep| usize::from(s.quadrant).min(LEGS - 1);
    e.spheres = steps.iter().map(|s| sphere(s.touchdown_world_m, STEP_DIAMETER_M, LEG_COLORS[leg(s)])).collect();
    for (q, color) in LEG_COLORS.iter().enumerate() {
        let points: Vec<Point3> = steps.iter().filter(|s| leg(s) == q).map(|s| Point3 { x: s.touchdown_world_m[0], y: s.touchdown_world_m[1], z: s.touchdown_world_m[2] }).collect();
        if points.len() >= 2 {
            e.lines.push(LinePrimitive { r#type: LineType::LineStrip as i32, pose: Some(IDENTITY), thickness: 0.01, points, color: Some(*color), ..Default::default() });
        }
    }
    SceneUpdate { deletions: vec![delete_all(stamp)], entities: vec![e] }
}

/// Colours of the controller's points.
const PLANNED: Color = rgb(1.0, 1.0, 1.0);
const ADJUSTED: Color = rgb(1.0, 0.55, 0.0);
const DCM_REFERENCE: Color = rgb(0.1, 0.3, 1.0);
const DCM_ESTIMATE: Color = rgb(0.0, 0.9, 0.9);
const COM: Color = rgb(1.0, 0.9, 0.0);
const VRP: Color = rgb(0.9, 0.0, 0.9);

/// The controller's points, entity `controller`: planned and adjusted footholds per leg, DCM
/// reference and estimate, CoM and VRP.
pub fn controller(s: &ControllerStatus, stamp: Timestamp) -> SceneUpdate {
    let mut e = entity(stamp, "controller".to_string());
    e.spheres.extend(s.planned_foothold_world_m.iter().map(|p| sphere(*p, STEP_DIAMETER_M, PLANNED)));
    e.spheres.extend(s.adjusted_foothold_world_m.iter().map(|p| sphere(*p, STEP_DIAMETER_M * 0.8, ADJUSTED)));
    for (p, c) in [(s.dcm_reference_world_m, DCM_REFERENCE), (s.dcm_estimate_world_m, DCM_ESTIMATE), (s.com_world_m, COM), (s.vrp_world_m, VRP)] {
        e.spheres.push(sphere(p, POINT_DIAMETER_M, c));
    }
    SceneUpdate { deletions: Vec::new(), entities: vec![e] }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use shared_types::{ConvexPolygon, PlanarRegion, Pose as CairnPose};

    fn stamp() -> Timestamp {
        Timestamp::new(3, 0)
    }

    pub(crate) fn square_region(id: u32, z: f64) -> PlanarRegion {
        let mut r: PlanarRegion = bytemuck::Zeroable::zeroed();
        r.id = id;
        r.world_pose_region = CairnPose { position_m: [1.0, 2.0, z], ..CairnPose::IDENTITY };
        let square = [[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]];
        r.hull_len = 4;
        r.hull_region_m[..4].copy_from_slice(&square);
        r.polygon_count = 1;
        let mut p: ConvexPolygon = bytemuck::Zeroable::zeroed();
        p.len = 4;
        p.vertices_region_m[..4].copy_from_slice(&square);
        r.polygons[0] = p;
        r
    }

    #[test]
    fn each_region_is_a_fan_of_its_polygons_and_a_loop_of_its_hull_in_its_own_frame() {
        let mut r: Box<PlanarRegions> = bytemuck::zeroed_box();
        r.len = 2;
        r.regions[0] = square_region(7, 0.0);
        r.regions[1] = square_region(9, 0.3);
        r.regions[1].polygons[0].len = 5;
        r.regions[1].polygons[0].vertices_region_m[4] = [-0.1, 0.25];
        let u = regions(&r, stamp());
        assert_eq!(u.deletions[0].r#type, DeletionType::All as i32);
        assert_eq!(u.entities.iter().map(|e| e.id.as_str()).collect::<Vec<_>>(), ["region/7", "region/9"]);
        let tri = &u.entities[1].triangles[0];
        assert_eq!(tri.points.len(), 3 * 3, "a pentagon is three triangles");
        assert_eq!(tri.pose.unwrap().position.unwrap().z, 0.3);
        assert_eq!(u.entities[0].lines[0].points.len(), 4);
        assert_eq!(u.entities[0].lines[0].r#type, LineType::LineLoop as i32);
    }

    #[test]
    fn the_terrain_mesh_covers_the_known_cells_at_their_heights() {
        let mut m: Box<HeightMap> = bytemuck::zeroed_box();
        m.resolution_m = 0.1;
        m.center_world_m = [1.0, -1.0];
        // A 4 x 3 patch of known cells from cell (10, 20).
        for gy in 20..23 {
            for gx in 10..14 {
                let k = gy * HEIGHT_MAP_CELLS + gx;
                m.known[k] = 1;
                m.height_world_m[k] = 0.25;
                m.foothold_score[k] = 1.0;
            }
        }
        let u = terrain(&m, 1, stamp());
        let t = &u.entities[0].triangles[0];
        assert_eq!((t.points.len(), t.indices.len() / 3), (12, 2 * 3 * 2), "(4-1) x (3-1) squares, two triangles each");
        let first = t.points[0];
        assert!((first.x - (1.0 - 6.4 + 1.05)).abs() < 1e-9 && (first.y - (-1.0 - 6.4 + 2.05)).abs() < 1e-9 && first.z == 0.25, "{first:?}");
        assert_eq!(t.colors[0], Color { r: 0.0, g: 1.0, b: 0.1, a: 1.0 });
        // Every second cell: a 2 x 2 patch, one square.
        assert_eq!(terrain(&m, 2, stamp()).entities[0].triangles[0].indices.len(), 6);
        // Nothing known: an entity with no mesh, which clears the last one.
        let empty: Box<HeightMap> = bytemuck::zeroed_box();
        assert!(terrain(&empty, 2, stamp()).entities[0].triangles.is_empty());
    }

    #[test]
    fn the_plan_draws_each_step_in_its_legs_colour_and_replaces_the_last_plan() {
        let mut p: Box<FootstepPlan> = bytemuck::zeroed_box();
        p.len = 5;
        for (i, s) in p.steps[..5].iter_mut().enumerate() {
            s.quadrant = (i % 2) as u8;
            s.touchdown_world_m = [0.1 * i as f64, 0.0, 0.0];
        }
        let u = footsteps(&p, stamp());
        assert_eq!(u.deletions.len(), 1);
        let e = &u.entities[0];
        assert_eq!(e.spheres.len(), 5);
        assert_eq!(e.spheres[1].color, Some(LEG_COLORS[1]));
        assert_eq!(e.lines.iter().map(|l| l.points.len()).collect::<Vec<_>>(), [3, 2]);
    }

    #[test]
    fn the_controller_scene_has_eight_footholds_and_four_points() {
        let mut s: ControllerStatus = bytemuck::Zeroable::zeroed();
        s.com_world_m = [0.1, 0.2, 0.55];
        let e = &controller(&s, stamp()).entities[0];
        assert_eq!(e.spheres.len(), 2 * LEGS + 4);
        assert_eq!(e.spheres[2 * LEGS + 2].pose.unwrap().position.unwrap(), Vector3 { x: 0.1, y: 0.2, z: 0.55 });
    }
}
