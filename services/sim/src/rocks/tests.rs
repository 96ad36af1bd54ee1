use super::*;

fn field(seed: u64) -> RockField {
    RockField {
        area_min_m: [0.7, -0.8],
        area_max_m: [2.5, 0.8],
        base_z_m: 0.0,
        count: 10,
        min_gap_m: 0.0,
        height_range_m: [0.13, 0.18],
        footprint_range_m: [0.30, 0.45],
        points: 16,
        top_fraction: 0.7,
        top_tilt_max_deg: 5.0,
        seed,
        friction: 0.8,
        randomized: true,
    }
}

fn rocks(f: &RockField) -> Vec<Rock> {
    f.rocks().unwrap_or_else(|e| panic!("{e}"))
}

/// A vertex in the rock's own frame (base centre, x along its length).
fn local(r: &Rock, p: &Vector3<f64>) -> Vector3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), -r.yaw_rad) * (p - r.base_center_m)
}

#[test]
fn the_same_seed_gives_the_same_rocks_and_another_seed_others() {
    let a = rocks(&field(7));
    assert_eq!(a, rocks(&field(7)), "a function of the values");
    assert_eq!(a.len(), 10);
    let b = rocks(&field(8));
    assert_eq!(b.len(), 10);
    for (x, y) in a.iter().zip(&b) {
        assert_ne!(x.vertices_m, y.vertices_m, "another seed, other rocks");
    }
}

#[test]
fn heights_footprints_and_cells_are_within_their_ranges() {
    for seed in 0..20 {
        let f = field(seed);
        let rs = rocks(&f);
        for (k, r) in rs.iter().enumerate() {
            let top = r.vertices_m.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
            let bottom = r.vertices_m.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
            assert!((top - f.base_z_m - r.height_m).abs() < 1e-12, "seed {seed} rock {k}: its highest point is its height");
            assert!(bottom.abs() < 1e-12, "seed {seed} rock {k}: it stands on its base");
            assert!((f.height_range_m[0]..=f.height_range_m[1]).contains(&r.height_m), "seed {seed} rock {k}: {}", r.height_m);
            let [l, w] = r.footprint_m;
            assert!(l >= w && w >= f.footprint_range_m[0] && l <= f.footprint_range_m[1], "seed {seed} rock {k}: {l} x {w}");
            for p in &r.vertices_m {
                let q = local(r, p);
                assert!((q.x / (0.5 * l)).powi(2) + (q.y / (0.5 * w)).powi(2) <= 1.0 + 1e-9, "seed {seed} rock {k}: {q} outside its footprint");
            }
            let [x0, y0, x1, y1] = f.extent_xy();
            assert!(r.vertices_m.iter().all(|p| p.x >= x0 - 1e-9 && p.x <= x1 + 1e-9 && p.y >= y0 - 1e-9 && p.y <= y1 + 1e-9), "seed {seed} rock {k} in the area");
        }
    }
}

#[test]
fn the_faces_close_a_convex_hull_with_a_flat_top_at_the_rocks_height() {
    let f = field(3);
    for (k, r) in rocks(&f).iter().enumerate() {
        // A closed surface: the faces' area-weighted normals cancel.
        let sum: Vector3<f64> = r.faces.iter().map(|x| x.normal * x.area_m2).sum();
        assert!(sum.norm() < 1e-9, "rock {k}: {sum}");
        for face in &r.faces {
            assert!((face.normal.norm() - 1.0).abs() < 1e-12);
            for p in &face.vertices_m {
                assert!((face.normal.dot(p) - face.offset_m).abs() < 1e-9, "rock {k}: a corner off its face's plane");
            }
            for p in &r.vertices_m {
                assert!(face.normal.dot(p) - face.offset_m <= 1e-9, "rock {k}: a vertex outside a face");
            }
        }
        // Euler's formula for a convex polyhedron: V - E + F = 2.
        let edges: usize = r.faces.iter().map(|x| x.vertices_m.len()).sum::<usize>() / 2;
        assert_eq!(r.vertices_m.len() + r.faces.len(), edges + 2, "rock {k}");
        let top = r.faces.iter().max_by(|a, b| a.normal.z.total_cmp(&b.normal.z)).unwrap();
        assert!(top.vertices_m.len() >= 3 && top.vertices_m.iter().any(|p| (p.z - r.height_m).abs() < 1e-12), "rock {k}: the top face holds the highest point");
        assert!(top.normal.z >= f.top_tilt_max_deg.to_radians().cos() - 1e-12, "rock {k}: the top tilts at most top_tilt_max_deg");
        let [l, w] = r.footprint_m;
        assert!(top.area_m2 > 0.3 * std::f64::consts::FRAC_PI_4 * l * w * f.top_fraction.powi(2), "rock {k}: the top is a slab's ({} m^2)", top.area_m2);
    }
}

#[test]
fn footprints_never_overlap_and_keep_the_gap() {
    for (seed, gap) in [(1, 0.0), (2, 0.0), (3, 0.05)] {
        let f = RockField { min_gap_m: gap, ..field(seed) };
        let rs = rocks(&f);
        let outlines: Vec<Vec<Vector2<f64>>> = rs.iter().map(|r| layout::footprint(&r.vertices_m)).collect();
        for (k, a) in outlines.iter().enumerate() {
            for b in &outlines[k + 1..] {
                assert!(layout::separation_m(a, b) >= gap - 1e-12, "seed {seed}: two rocks closer than {gap}");
            }
        }
        // Independently of the separation: no point of a fine grid lies in two footprints.
        for i in 0..180 {
            for j in 0..160 {
                let p = Vector2::new(0.7 + 0.01 * i as f64 + 0.005, -0.8 + 0.01 * j as f64 + 0.005);
                assert!(outlines.iter().filter(|o| layout::contains(o, p)).count() <= 1, "seed {seed}: {p} in two rocks");
            }
        }
    }
    let crowded = RockField { count: 60, ..field(1) };
    assert!(matches!(crowded.rocks(), Err(RockFieldError::Invalid { key: "count", .. })), "60 rocks do not fit in 2.9 m^2");
}

/// A change to a valid field.
type Change = Box<dyn Fn(&mut RockField)>;

#[test]
fn bad_values_are_refused_with_their_key() {
    let cases: Vec<(&str, Change)> = vec![
        ("height_range_m", Box::new(|f| f.height_range_m = [0.2, 0.1])),
        ("height_range_m", Box::new(|f| f.height_range_m = [f64::NAN, 0.1])),
        ("footprint_range_m", Box::new(|f| f.footprint_range_m = [0.0, 0.3])),
        ("min_gap_m", Box::new(|f| f.min_gap_m = f64::NAN)),
        ("count", Box::new(|f| f.count = MAX_ROCKS + 1)),
        ("points", Box::new(|f| f.points = 5)),
        ("points", Box::new(|f| f.points = 41)),
        ("top_fraction", Box::new(|f| f.top_fraction = 1.5)),
        ("top_tilt_max_deg", Box::new(|f| f.top_tilt_max_deg = 45.0)),
        ("friction", Box::new(|f| f.friction = -1.0)),
        ("area_min_m", Box::new(|f| f.area_min_m = [f64::INFINITY, 0.0])),
        ("area_max_m", Box::new(|f| f.area_max_m = [1.0, 0.8])),
        ("base_z_m", Box::new(|f| f.base_z_m = f64::NAN)),
    ];
    for (key, change) in cases {
        let mut f = field(1);
        change(&mut f);
        match f.rocks() {
            Err(RockFieldError::Invalid { key: k, .. }) => assert_eq!(k, key),
            other => panic!("{key}: {other:?}"),
        }
    }
}
