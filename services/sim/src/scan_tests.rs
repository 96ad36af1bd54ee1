use super::*;

fn gym() -> Course {
    Course::find("gym-platform").unwrap()
}

/// The robot's view at the start of a course: 0.8 m up, spin axis forward (+x).
fn start_mount(x: f64, z: f64) -> Pose {
    Pose::from_parts(Vector::new(x, 0.0, z), Rotation::from_rotation_y(std::f64::consts::FRAC_PI_2))
}

/// Range beyond which the tests do not judge points: at 28-30 m the centre of a grazing beam
/// passes `range_max_m` (30) while the near edge of its footprint returns, and the simulator
/// reports that edge's range along the centre (up to 6 cm above the floor, measured).
const JUDGED_RANGE_M: f64 = 25.0;

/// The sweep's points in the world, those within [`JUDGED_RANGE_M`] of the sensor.
fn world_points(s: &Sweep) -> impl Iterator<Item = [f64; 3]> + '_ {
    let [x, y, z, w] = s.world_pose_sensor.orientation_xyzw;
    let pose = Pose::from_parts(Vector::from(s.world_pose_sensor.position_m), Rotation::from_xyzw(x, y, z, w));
    s.points_sensor
        .iter()
        .map(|p| Vector::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .filter(|p| p.length() < JUDGED_RANGE_M)
        .map(move |p| (pose * p).to_array())
}

/// Horizontal distance from (x, y) to a box's footprint (its axis-aligned bound in x-y).
fn to_footprint_m(b: &crate::course::BoxElement, x: f64, y: f64) -> f64 {
    let dx = ((x - b.center_m[0]).abs() - b.size_m[0] / 2.0).max(0.0);
    let dy = ((y - b.center_m[1]).abs() - b.size_m[1] / 2.0).max(0.0);
    dx.hypot(dy)
}

#[test]
fn sweeps_are_deterministic_per_seed_and_sized_as_the_lidar_gives() {
    let course = gym();
    let lidar = LidarConfig::default();
    let mounts = [start_mount(0.0, 0.8), start_mount(1.5, 1.0)];
    let a = scan_course(&course, &lidar, &mounts, 7).unwrap();
    let b = scan_course(&course, &lidar, &mounts, 7).unwrap();
    let c = scan_course(&course, &lidar, &mounts, 8).unwrap();
    assert_eq!(a, b);
    assert_ne!(a[0].points_sensor, c[0].points_sensor);
    assert_eq!(a.len(), 2);
    let scanner = Lidar::new(&lidar, SimConfig::default().control_period_ns);
    assert_eq!((scanner.lines_per_sweep(), scanner.beams_per_line()), (40, 1081));
    for (s, m) in a.iter().zip(&mounts) {
        assert_eq!(s.world_pose_sensor.position_m, m.translation.to_array());
        // The lower half of the sphere hits the floor, the upper half the sky: about half of
        // the 43 240 beams return.
        let n = s.points_sensor.len();
        assert!((18_000..26_000).contains(&n), "{n} points");
    }
}

#[test]
fn unmixed_returns_lie_on_the_terrain_within_the_range_noise() {
    let course = gym();
    let scene = TerrainScene::new(&course).unwrap();
    // A gap no footprint reaches: no mixed returns, only the range noise.
    let lidar = LidarConfig { mixed_pixel_gap_m: 1.0e3, ..LidarConfig::default() };
    let sweeps = scene.scan(&lidar, &[start_mount(0.0, 0.8)], 3).unwrap();
    let sigma = lidar.range_noise_std_m;
    let (mut n, mut beyond_3s) = (0usize, 0usize);
    for p in world_points(&sweeps[0]) {
        // A point off its surface along the beam is at most that far from any surface.
        let d = scene.distance_to_terrain_m(p, 1.0).unwrap_or(f64::INFINITY);
        assert!(d < 5.0 * sigma, "{p:?} is {d} m off the terrain");
        beyond_3s += usize::from(d > 3.0 * sigma);
        n += 1;
    }
    // 0.27 % of a Gaussian lies beyond 3 sigma (less here: the distance is at most the noise).
    assert!(n > 15_000 && (beyond_3s as f64) < 0.006 * n as f64, "{beyond_3s} of {n} beyond 3 sigma");
}

#[test]
fn flying_points_appear_at_box_edges_and_nowhere_else() {
    let lidar = LidarConfig::default();
    let course = gym();
    let scene = TerrainScene::new(&course).unwrap();
    let sweeps = scene.scan(&lidar, &[start_mount(0.0, 0.8)], 5).unwrap();
    let mut flying = 0;
    for p in world_points(&sweeps[0]) {
        let d = scene.distance_to_terrain_m(p, 1.0).unwrap_or(f64::INFINITY);
        if d > 0.05 {
            flying += 1;
            // A mixed return lies on a beam grazing a box edge, between the edge and what is
            // behind it: near a box in x-y.
            let near = course.boxes.iter().map(|b| to_footprint_m(b, p[0], p[1])).fold(f64::INFINITY, f64::min);
            assert!(near < 0.5, "{p:?} is {d} m off the terrain and {near} m from any box");
        }
    }
    // Measured: 15 of the 20 000 returns from 0.8 m at the start (seed 5).
    assert!(flying >= 10, "{flying} flying points");
    // The same scanner over a bare floor: no depth edge, no flying point.
    let flat = Course::flat(0.8);
    let flat_scene = TerrainScene::new(&flat).unwrap();
    let sweeps = flat_scene.scan(&lidar, &[start_mount(0.0, 0.8)], 5).unwrap();
    let off = world_points(&sweeps[0]).filter(|&p| flat_scene.distance_to_terrain_m(p, 1.0).is_none_or(|d| d > 0.05)).count();
    assert_eq!(off, 0);
}

#[test]
fn line_of_sight_is_blocked_by_the_pallets() {
    let scene = TerrainScene::new(&gym()).unwrap();
    let sensor = [0.0, 0.0, 0.8];
    // The top of the first cinder block, in plain view.
    assert!(scene.reaches(sensor, [0.85, -0.05, 0.08], 0.01));
    // The floor just behind the 28 cm double pallet (x 2.7 to 3.7), hidden by it.
    assert!(!scene.reaches(sensor, [3.75, 0.0, 0.0], 0.01));
    // A point inside a block is not reached either: the block's face comes first.
    assert!(!scene.reaches(sensor, [0.85, -0.05, 0.04], 0.01));
    assert!(!scene.reaches([f64::NAN, 0.0, 0.0], [0.85, -0.05, 0.08], 0.01));
    assert_eq!(scene.height_m(2.2, 0.0).map(|h| (h * 1e3).round()), Some(140.0));
}

#[test]
fn bad_input_is_refused_with_its_cause() {
    let course = gym();
    let lidar = LidarConfig::default();
    let bad = Pose::from_parts(Vector::new(f64::NAN, 0.0, 1.0), Rotation::IDENTITY);
    assert!(matches!(scan_course(&course, &lidar, &[start_mount(0.0, 1.0), bad], 1), Err(ScanError::BadMount { index: 1 })));
    let unnormalised = Pose::from_parts(Vector::ZERO, Rotation::from_xyzw(0.0, 0.0, 0.0, 2.0));
    assert!(matches!(scan_course(&course, &lidar, &[unnormalised], 1), Err(ScanError::BadMount { index: 0 })));
    let zero_step = LidarConfig { step_deg: 0.0, ..LidarConfig::default() };
    assert!(matches!(scan_course(&course, &zero_step, &[], 1), Err(ScanError::Config(e)) if e.key == "lidar.step_deg"));
    let crawling = LidarConfig { mount_rev_per_s: 1e-6, ..LidarConfig::default() };
    assert!(matches!(scan_course(&course, &crawling, &[], 1), Err(ScanError::SweepTooLarge { .. })));
    assert_eq!(scan_course(&course, &lidar, &[], 1).unwrap().len(), 0);
}

#[test]
fn mounts_follow_the_start_goal_line_above_the_terrain() {
    let course = gym();
    let scene = TerrainScene::new(&course).unwrap();
    let mounts = mounts_along(&scene, course.start.xy_m, course.goal.xy_m, 0.8, 1.0).unwrap();
    // Start (0, 0) to goal (2.91, 0): mounts at x = 0, 1, 2.
    let xs: Vec<f64> = mounts.iter().map(|m| m.translation.x).collect();
    assert_eq!(xs, [0.0, 1.0, 2.0]);
    // Over the floor, over the floor between the block rows, over the first pallet (14 cm).
    let zs: Vec<i64> = mounts.iter().map(|m| (m.translation.z * 1e3).round() as i64).collect();
    assert_eq!(zs, [800, 800, 940]);
    let axis = mounts[0].rotation * Vector::Z;
    assert!((axis - Vector::X).length() < 1e-12);
    assert!(matches!(mounts_along(&scene, [0.0; 2], [1.0, 0.0], f64::NAN, 1.0), Err(ScanError::BadArgument { what: "height_m", .. })));
    assert!(matches!(mounts_along(&scene, [0.0; 2], [f64::INFINITY, 0.0], 0.8, 1.0), Err(ScanError::BadArgument { what: "to_xy", .. })));
    // From a point to itself: one mount there, looking along +x.
    assert_eq!(mounts_along(&scene, [0.5, 0.5], [0.5, 0.5], 0.8, 1.0).unwrap().len(), 1);
}


/// How far `p` is outside rock `r` (negative inside): the largest of its face planes.
fn outside_rock_m(r: &crate::rocks::Rock, p: [f64; 3]) -> f64 {
    let p = ::nalgebra::Vector3::from(p);
    r.faces.iter().map(|f| f.normal.dot(&p) - f.offset_m).fold(f64::NEG_INFINITY, f64::max)
}

/// Where the ray `o + t d` enters rock `r`, by clipping it with the faces' half-spaces (not
/// parry's cast): `None` when it misses.
fn enters_rock_at(r: &crate::rocks::Rock, o: &::nalgebra::Vector3<f64>, d: &::nalgebra::Vector3<f64>) -> Option<f64> {
    let (mut enter, mut exit) = (0.0f64, f64::INFINITY);
    for f in &r.faces {
        let (along, out) = (f.normal.dot(d), f.normal.dot(o) - f.offset_m);
        if along.abs() < 1e-15 {
            if out > 0.0 {
                return None;
            }
        } else if along < 0.0 {
            enter = enter.max(-out / along);
        } else {
            exit = exit.min(-out / along);
        }
    }
    (enter <= exit).then_some(enter)
}

#[test]
fn a_ray_cast_on_a_rock_hits_its_hull_and_the_lidar_sees_the_rocks() {
    let course = Course::find(&crate::config::courses_dir().join("rocks/rock-field.toml").display().to_string()).unwrap();
    let scene = TerrainScene::new(&course).unwrap();
    let rocks: Vec<_> = course.rock_fields.iter().flat_map(|f| f.rocks().unwrap()).collect();
    let query = scene.world().query_pipeline_with_filter(crate::world::terrain_only());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut own, mut rays) = (0, 0);
    for (k, r) in rocks.iter().enumerate() {
        let centre = r.vertices_m.iter().sum::<::nalgebra::Vector3<f64>>() / r.vertices_m.len() as f64;
        for _ in 0..20 {
            // From 0.3 m away (beyond the rock), aimed at its centroid, from above the ground.
            let dir = ::nalgebra::Vector3::new(rand::Rng::random_range(&mut rng, -1.0..1.0), rand::Rng::random_range(&mut rng, -1.0..1.0), rand::Rng::random_range(&mut rng, 0.2..1.0)).normalize();
            let (from, down) = (centre + dir * 0.3, -dir);
            if from.x > 2.55 {
                // Over the curb (from x = 2.6), which the clipping below leaves out.
                continue;
            }
            let (_, t) = query.cast_ray(&Ray::new(crate::world::vec3(&from), crate::world::vec3(&down)), 2.0, true).unwrap_or_else(|| panic!("rock {k}: the ray misses"));
            // The nearest rock the clipped ray enters, or the ground; a neighbour may come first.
            let ground = -from.z / down.z;
            let (nearest, which) = rocks.iter().enumerate().filter_map(|(j, o)| enters_rock_at(o, &from, &down).map(|t| (t, j))).fold((ground, usize::MAX), |a, b| if b.0 < a.0 { b } else { a });
            assert!((t - nearest).abs() < 1e-6, "rock {k}: parry hits at {t:.6} m, the hulls at {nearest:.6} m");
            let hit = from + down * t;
            if which == k {
                assert!(outside_rock_m(r, hit.into()).abs() < 1e-6, "rock {k}: the hit {hit} is off its hull");
                own += 1;
            }
            rays += 1;
        }
    }
    assert!(own * 10 >= rays * 9, "{own} of {rays} rays hit the rock they were aimed at");
    // The LIDAR at the start, 0.8 m up: returns on the rocks' surfaces (within the noise).
    let lidar = LidarConfig { mixed_pixel_gap_m: 1.0e3, ..LidarConfig::default() };
    let sweeps = scene.scan(&lidar, &[start_mount(0.0, 0.8)], 3).unwrap();
    let on_rocks = world_points(&sweeps[0]).filter(|&p| p[2] > 0.02 && rocks.iter().any(|r| outside_rock_m(r, p).abs() < 5.0 * lidar.range_noise_std_m)).count();
    assert!(on_rocks > 200, "{on_rocks} returns on the rocks");
}
