use super::*;
use crate::course::NAMED_COURSES;
use crate::world;
use cairn_robots::model::quaternion_xyzw;
use rapier3d_f64::prelude::PhysicsWorld;

fn course(name: &str) -> Course {
    Course::find(name).unwrap_or_else(|e| panic!("{e}"))
}

fn regions_of(c: &Course) -> Box<PlanarRegions> {
    course_planar_regions(c).unwrap_or_else(|e| panic!("{e}"))
}

fn valid(r: &PlanarRegions) -> &[PlanarRegion] {
    &r.regions[..r.len as usize]
}

/// The region's rotation and origin in the world.
fn frame(r: &PlanarRegion) -> (UnitQuaternion<f64>, Vector3<f64>) {
    (quaternion_xyzw(r.world_pose_region.orientation_xyzw), Vector3::from(r.world_pose_region.position_m))
}

fn normal(r: &PlanarRegion) -> Vector3<f64> {
    frame(r).0 * Vector3::z()
}

fn to_world(r: &PlanarRegion, p: [f32; 2]) -> Vector3<f64> {
    let (q, o) = frame(r);
    o + q * Vector3::new(f64::from(p[0]), f64::from(p[1]), 0.0)
}

fn polygon(r: &PlanarRegion) -> &[[f32; 2]] {
    &r.polygons[0].vertices_region_m[..r.polygons[0].len as usize]
}

/// Area in the region's plane, positive when counter-clockwise.
fn area(p: &[[f32; 2]]) -> f64 {
    let n = p.len();
    (0..n).map(|i| f64::from(p[i][0]) * f64::from(p[(i + 1) % n][1]) - f64::from(p[(i + 1) % n][0]) * f64::from(p[i][1])).sum::<f64>() * 0.5
}

/// The centroid and the vertices pulled 80 % of the way out from it: points inside the face.
fn interior_points(r: &PlanarRegion) -> Vec<[f32; 2]> {
    let p = polygon(r);
    let c = p.iter().fold([0.0f32; 2], |a, v| [a[0] + v[0] / p.len() as f32, a[1] + v[1] / p.len() as f32]);
    std::iter::once(c).chain(p.iter().map(|v| [c[0] + 0.8 * (v[0] - c[0]), c[1] + 0.8 * (v[1] - c[1])])).collect()
}

fn physics(c: &Course) -> PhysicsWorld {
    let mut w = PhysicsWorld::new();
    world::add_terrain(&mut w, c).unwrap();
    w.integration_parameters.dt = 0.0;
    w.step();
    w
}

/// How far a height-field region may be off the triangulated surface at world (x, y): the
/// merge tolerance, or a quarter of the twist of the cell holding the point.
fn height_field_bound(c: &Course, x: f64, y: f64) -> Option<f64> {
    let tol = CourseRegionsConfig::default().height_field_tolerance_m;
    c.height_fields.iter().find_map(|h| {
        let (fi, fj) = ((x - h.origin_m[0]) / h.cell_m, (y - h.origin_m[1]) / h.cell_m);
        let (i, j) = (fi.floor() as isize, fj.floor() as isize);
        let inside = i >= 0 && j >= 0 && (i as usize) < h.heights_m.len() - 1 && (j as usize) < h.heights_m[0].len() - 1;
        inside.then(|| {
            let (i, j) = (i as usize, j as usize);
            let m = &h.heights_m;
            tol.max(0.25 * (m[i][j] - m[i + 1][j] - m[i][j + 1] + m[i + 1][j + 1]).abs())
        })
    })
}

/// The height of region `r`'s plane over world (x, y) when (x, y) lies within its polygon.
fn region_height_at(r: &PlanarRegion, x: f64, y: f64) -> Option<f64> {
    let (q, o) = frame(r);
    let n = q * Vector3::z();
    if n.z < 1e-6 {
        return None;
    }
    let z = o.z - (n.x * (x - o.x) + n.y * (y - o.y)) / n.z;
    let p = q.inverse() * (Vector3::new(x, y, z) - o);
    let v = polygon(r);
    let inside = (0..v.len()).all(|i| {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        f64::from(b[0] - a[0]) * (p.y - f64::from(a[1])) - f64::from(b[1] - a[1]) * (p.x - f64::from(a[0])) >= 0.0
    });
    inside.then_some(z)
}

/// Every region's interior points, taken to the world, lie on the simulator's terrain: a ray
/// cast down from 1 mm above hits at the point's height, with the region's normal.
fn assert_regions_on_terrain(c: &Course) {
    let regions = regions_of(c);
    let w = physics(c);
    let mut checked = 0;
    for r in valid(&regions) {
        assert!(area(polygon(r)) > 0.0, "{}: region {} counter-clockwise", c.name, r.id);
        assert_eq!(&r.hull_region_m[..r.hull_len as usize], polygon(r), "hull = polygon");
        let n = normal(r);
        // The ground runs under everything: check it only at its corners, far from the rest.
        let points: Vec<[f32; 2]> = if r.id == 0 { polygon(r).to_vec() } else { interior_points(r) };
        for p in points {
            let pw = to_world(r, p);
            // Where the course's elements overlap (gym-platform's tilted blocks run into the
            // pallet) the higher surface is the terrain; a planner takes the highest region.
            let occluded = valid(&regions).iter().any(|o| o.id != r.id && region_height_at(o, pw.x, pw.y).is_some_and(|z| z > pw.z + 1e-4));
            if occluded {
                continue;
            }
            checked += 1;
            let (bound, normal_bound) = match height_field_bound(c, pw.x, pw.y) {
                Some(b) if r.id as usize > c.boxes.len() + c.ramps.len() => (b + 1e-6, 1.0),
                _ => (1e-5, 1e-6),
            };
            // From just above the highest the surface may be.
            let (z, hit_normal) = world::terrain_surface(&w, pw.x, pw.y, pw.z + bound + 1e-3).unwrap_or_else(|| panic!("{}: nothing under {pw}", c.name));
            assert!((z - pw.z).abs() <= bound, "{}: region {} point {pw}: terrain at {z}", c.name, r.id);
            let hn = Vector3::new(hit_normal.x, hit_normal.y, hit_normal.z);
            assert!((hn - n).norm() <= normal_bound, "{}: region {} normal {n} vs terrain {hn}", c.name, r.id);
        }
    }
    // Occlusion is the exception: most points are checked.
    let total: usize = valid(&regions).iter().map(|r| if r.id == 0 { 4 } else { 5 }).sum();
    assert!(checked * 10 >= total * 9, "{}: {checked} of {total} points on the terrain", c.name);
}

#[test]
fn the_flat_course_is_one_level_region_over_its_extent_plus_the_margin() {
    let c = Course::flat(0.8);
    let r = regions_of(&c);
    assert_eq!(r.len, 1);
    let g = &r.regions[0];
    assert_eq!(g.id, 0);
    assert!((normal(g) - Vector3::z()).norm() < 1e-12);
    let corners: Vec<Vector3<f64>> = polygon(g).iter().map(|p| to_world(g, *p)).collect();
    let [x0, y0, x1, y1] = c.extent_xy();
    let m = CourseRegionsConfig::default().ground_margin_m;
    for v in &corners {
        assert!(v.z.abs() < 1e-9);
        assert!(((v.x - (x0 - m)).abs() < 1e-5 || (v.x - (x1 + m)).abs() < 1e-5) && ((v.y - (y0 - m)).abs() < 1e-5 || (v.y - (y1 + m)).abs() < 1e-5), "{v}");
    }
    assert!((area(polygon(g)) - (x1 - x0 + 2.0 * m) * (y1 - y0 + 2.0 * m)).abs() < 1e-4);
}

#[test]
fn stepping_stones_are_eighteen_box_tops_and_the_ground() {
    let c = course("stepping-stones");
    let r = regions_of(&c);
    assert_eq!(r.len as usize, 1 + c.boxes.len());
    assert_eq!(c.boxes.len(), 18);
    for (k, b) in c.boxes.iter().enumerate() {
        let region = &r.regions[k + 1];
        assert_eq!(region.id as usize, k + 1, "ids in file order after the ground");
        let o = frame(region).1;
        assert!((o - Vector3::new(b.center_m[0], b.center_m[1], b.center_m[2] + 0.5 * b.size_m[2])).norm() < 1e-12, "box {k}");
        assert!((area(polygon(region)) - b.size_m[0] * b.size_m[1]).abs() < 1e-6);
    }
    assert_regions_on_terrain(&c);
}

#[test]
fn a_tilted_box_has_the_normal_of_its_rpy_and_a_box_rolled_past_45_deg_its_side_on_top() {
    let c = course("gym-platform");
    let r = regions_of(&c);
    let (k, b) = c.boxes.iter().enumerate().find(|(_, b)| b.rpy_rad[1] != 0.0).expect("gym-platform has tilted blocks");
    let pitch = b.rpy_rad[1];
    let n = normal(&r.regions[k + 1]);
    assert!((n - Vector3::new(pitch.sin(), 0.0, pitch.cos())).norm() < 1e-9, "{n}");
    let mut rolled = Course::flat(0.8);
    let roll = 100f64.to_radians();
    rolled.boxes.push(BoxElement { center_m: [0.0, 0.0, 0.3], size_m: [0.4, 0.3, 0.2], rpy_rad: [roll, 0.0, 0.3], friction: 0.8, randomized: false });
    let r = regions_of(&rolled);
    let top = &r.regions[1];
    let expected = rpy([roll, 0.0, 0.3]) * Vector3::y();
    assert!((normal(top) - expected).norm() < 1e-9, "the +y face is up: {}", normal(top));
    assert!((area(polygon(top)) - 0.4 * 0.2).abs() < 1e-6, "the face is x by z");
    assert_regions_on_terrain(&rolled);
}

#[test]
fn a_ramp_is_tilted_by_its_angle_about_its_yaw() {
    let c = course("slope-trot");
    let r = regions_of(&c);
    let ramp = &r.regions[1 + c.boxes.len()];
    let a = c.ramps[0].angle_deg.to_radians();
    assert!((normal(ramp) - Vector3::new(-a.sin(), 0.0, a.cos())).norm() < 1e-9, "{}", normal(ramp));
    assert!((normal(ramp).z.acos() - a).abs() < 1e-9);
    let mut turned = Course::flat(0.8);
    turned.ramps.push(Ramp { bottom_center_m: [0.5, 1.0, 0.3], length_m: 2.0, width_m: 1.0, angle_deg: -5.0, yaw_rad: std::f64::consts::FRAC_PI_2, friction: 0.8, randomized: false });
    let r = regions_of(&turned);
    let n = normal(&r.regions[1]);
    let a = (-5f64).to_radians();
    assert!((n - Vector3::new(0.0, -a.sin(), a.cos())).norm() < 1e-9, "descending along +y: {n}");
    assert_regions_on_terrain(&turned);
}

#[test]
fn every_named_course_and_its_seeded_variants_lie_on_the_simulated_terrain() {
    for name in NAMED_COURSES {
        let c = course(name);
        assert_regions_on_terrain(&c);
        let base = regions_of(&c);
        for seed in 1..=5 {
            let v = c.randomized(seed);
            let r = regions_of(&v);
            // A variant's rocks are new rocks, with as many upward faces as they happen to have.
            assert_eq!(r.len as usize - rock_faces(&v).len(), base.len as usize - rock_faces(&c).len(), "{name}@{seed}: the same surfaces but the rocks'");
            if v.boxes != c.boxes || v.rock_fields != c.rock_fields {
                assert!(valid(&r) != valid(&base), "{name}@{seed}: moved boxes and new rocks move their regions");
            }
            assert_regions_on_terrain(&v);
        }
    }
}

#[test]
fn the_region_rotation_is_the_simulators_rpy() {
    for r in [[0.0, 0.0, 0.0], [0.3, -0.2, 1.1], [-1.2, 0.7, -2.5]] {
        let ours = UnitQuaternion::from_rotation_matrix(&rpy(r));
        let sim = world::rpy(r);
        let dot = ours.i * sim.x + ours.j * sim.y + ours.k * sim.z + ours.w * sim.w;
        assert!((dot.abs() - 1.0).abs() < 1e-12, "{r:?}");
    }
}

fn field(heights_m: Vec<Vec<f64>>) -> Course {
    let mut c = Course::flat(0.8);
    c.height_fields.push(HeightField { origin_m: [1.0, -0.5, 0.05], cell_m: 0.1, heights_m, friction: 0.8, randomized: false });
    c
}

/// The height-field regions' world x-y rectangles.
fn field_rects(c: &Course) -> Vec<[f64; 4]> {
    let r = regions_of(c);
    valid(&r)[1..]
        .iter()
        .map(|region| {
            let ws: Vec<Vector3<f64>> = polygon(region).iter().map(|p| to_world(region, *p)).collect();
            let (xs, ys): (Vec<f64>, Vec<f64>) = ws.iter().map(|v| (v.x, v.y)).unzip();
            [xs.iter().copied().fold(f64::INFINITY, f64::min), ys.iter().copied().fold(f64::INFINITY, f64::min), xs.iter().copied().fold(f64::NEG_INFINITY, f64::max), ys.iter().copied().fold(f64::NEG_INFINITY, f64::max)]
        })
        .collect()
}

#[test]
fn a_planar_height_field_is_one_region_on_its_plane() {
    let c = field((0..10).map(|i| (0..8).map(|j| 0.1 * (i as f64 * 0.1) + 0.05 * (j as f64 * 0.1)).collect()).collect());
    let r = regions_of(&c);
    assert_eq!(r.len, 2, "the ground and one region");
    let n = normal(&r.regions[1]);
    assert!((n - Vector3::new(-0.1, -0.05, 1.0).normalize()).norm() < 1e-9, "{n}");
    let rect = field_rects(&c)[0];
    assert!((rect[2] - rect[0] - 0.9).abs() < 1e-5 && (rect[3] - rect[1] - 0.7).abs() < 1e-5, "{rect:?}");
    assert_regions_on_terrain(&c);
}

#[test]
fn a_bump_splits_a_flat_field_into_rectangles_that_tile_it_once() {
    let mut h = vec![vec![0.0; 9]; 9];
    h[4][4] = 0.05;
    let c = field(h);
    let rects = field_rects(&c);
    // The four cells around the bump are twisted; the flat rest merges.
    assert!(rects.len() > 4 && rects.len() < 64, "{}", rects.len());
    let total: f64 = rects.iter().map(|r| (r[2] - r[0]) * (r[3] - r[1])).sum();
    assert!((total - 0.64).abs() < 1e-5, "covers the grid: {total}");
    for (a, ra) in rects.iter().enumerate() {
        for rb in &rects[a + 1..] {
            let overlap = (ra[2].min(rb[2]) - ra[0].max(rb[0])).max(0.0) * (ra[3].min(rb[3]) - ra[1].max(rb[1])).max(0.0);
            assert!(overlap < 1e-7, "{ra:?} {rb:?}");
        }
    }
    assert_regions_on_terrain(&c);
}

#[test]
fn more_surfaces_than_a_sample_carries_are_refused_with_the_count() {
    // A checkerboard: every cell twisted, none merges: 19 x 19 cells and the ground.
    let c = field((0..20).map(|i| (0..20).map(|j| if (i + j) % 2 == 0 { 0.05 } else { 0.0 }).collect()).collect());
    match course_planar_regions(&c) {
        Err(CourseRegionsError::TooManyRegions { count, max, .. }) => assert_eq!((count, max), (1 + 19 * 19, MAX_REGIONS)),
        other => panic!("{other:?}"),
    }
    let mut boxes = Course::flat(0.8);
    boxes.ground = None;
    for k in 0..=MAX_REGIONS {
        boxes.boxes.push(BoxElement { center_m: [k as f64, 0.0, 0.1], size_m: [0.5, 0.5, 0.2], rpy_rad: [0.0; 3], friction: 0.8, randomized: false });
    }
    let e = course_planar_regions(&boxes).unwrap_err();
    assert!(e.to_string().contains(&format!("{} planar regions", MAX_REGIONS + 1)), "{e}");
    boxes.boxes.pop();
    assert_eq!(regions_of(&boxes).len as usize, MAX_REGIONS, "exactly full fits");
}

#[test]
fn bad_geometry_is_an_error_not_a_panic() {
    let mut c = field(vec![vec![0.0, 0.0], vec![0.0]]);
    assert!(matches!(course_planar_regions(&c), Err(CourseRegionsError::BadHeightField { index: 0, .. })));
    c.height_fields.clear();
    c.boxes.push(BoxElement { center_m: [f64::NAN, 0.0, 0.1], size_m: [0.5, 0.5, 0.2], rpy_rad: [0.0; 3], friction: 0.8, randomized: false });
    assert!(matches!(course_planar_regions(&c), Err(CourseRegionsError::Invalid { .. })), "{:?}", course_planar_regions(&c));
    let bad = CourseRegionsConfig { ground_margin_m: -1.0, ..Default::default() };
    let e = course_planar_regions_with(&Course::flat(0.8), &bad).unwrap_err();
    assert!(e.to_string().contains("ground_margin_m"), "{e}");
    let none = Course { ground: None, ..Course::flat(0.8) };
    assert_eq!(regions_of(&none).len, 0);
}

/// The course's rock faces that become regions with the default config, in region order.
fn rock_faces(c: &Course) -> Vec<RockFace> {
    let config = CourseRegionsConfig::default();
    let min_up = config.rock_face_max_tilt_deg.to_radians().cos();
    c.rock_fields.iter().flat_map(|f| f.rocks().unwrap()).flat_map(|r| r.faces).filter(|f| f.normal.z >= min_up && f.area_m2 >= config.rock_face_min_area_m2).collect()
}

#[test]
fn rock_regions_are_the_rocks_upward_hull_faces_and_lie_on_them() {
    for name in ["rock-field", "blind-rocks"] {
        let c = course(&crate::config::courses_dir().join("rocks").join(format!("{name}.toml")).display().to_string());
        assert!(!c.rock_fields.is_empty(), "{name} has rocks");
        let r = regions_of(&c);
        let faces = rock_faces(&c);
        let rocks: Vec<_> = c.rock_fields.iter().flat_map(|f| f.rocks().unwrap()).collect();
        let first = r.len as usize - faces.len();
        assert!(rocks.iter().all(|k| k.faces.iter().any(|f| faces.contains(f))), "{name}: every rock has a region");
        for (region, face) in valid(&r)[first..].iter().zip(&faces) {
            assert!((normal(region) - face.normal).norm() < 1e-9, "{name}: region {} has its face's normal", region.id);
            let poly = polygon(region);
            assert_eq!(poly.len(), face.vertices_m.len(), "{name}: region {}: the face's corners", region.id);
            assert!((area(poly) - face.area_m2).abs() < 1e-5 * face.area_m2.max(1e-2), "{name}: region {}: area {} vs the face's {}", region.id, area(poly), face.area_m2);
            let rock = rocks.iter().find(|k| k.faces.contains(face)).expect("a face of one rock");
            for p in poly {
                let w = to_world(region, *p);
                assert!((face.normal.dot(&w) - face.offset_m).abs() < 1e-5, "{name}: region {}: a corner off the face's plane", region.id);
                let out = rock.faces.iter().map(|f| f.normal.dot(&w) - f.offset_m).fold(f64::NEG_INFINITY, f64::max);
                assert!(out < 1e-5, "{name}: region {}: a corner {out} m outside the rock", region.id);
            }
        }
        // A steep limit of 0 deg keeps none of them (every top is tilted a little).
        let level_only = CourseRegionsConfig { rock_face_max_tilt_deg: 0.0, ..Default::default() };
        assert_eq!(course_planar_regions_with(&c, &level_only).unwrap().len as usize, first, "{name}");
    }
}
