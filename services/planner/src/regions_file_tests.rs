use super::*;
use proptest::prelude::*;

/// A sample exercising the limits: region 0 has the most hull vertices, polygons and polygon
/// vertices a sample carries; the rest turn about tilted axes at various heights.
fn sample(count: usize) -> Box<PlanarRegions> {
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    for k in 0..count {
        let r = &mut out.regions[k];
        r.id = 3 * k as u32 + 1;
        let angle = 0.37 * k as f64;
        let axis = [0.1 * (k % 3) as f64, 0.2, 1.0];
        let norm = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        let s = (0.5 * angle).sin() / norm;
        r.world_pose_region = Pose { position_m: [0.1 * k as f64, -0.05 * k as f64, 0.01 * k as f64], orientation_xyzw: [axis[0] * s, axis[1] * s, axis[2] * s, (0.5 * angle).cos()] };
        let hull = if k == 0 { MAX_HULL_VERTICES } else { 3 + k % 7 };
        r.hull_len = hull as u32;
        for (i, p) in r.hull_region_m[..hull].iter_mut().enumerate() {
            let t = i as f32 / hull as f32 * std::f32::consts::TAU;
            *p = [0.3 * t.cos() + 0.001 * k as f32, 0.2 * t.sin()];
        }
        let polygons = if k == 0 { MAX_CONVEX_POLYGONS } else { 1 + k % 3 };
        r.polygon_count = polygons as u32;
        for (j, poly) in r.polygons[..polygons].iter_mut().enumerate() {
            let n = if k == 0 { MAX_POLYGON_VERTICES } else { 3 + j };
            poly.len = n as u32;
            for (i, p) in poly.vertices_region_m[..n].iter_mut().enumerate() {
                let t = i as f32 / n as f32 * std::f32::consts::TAU;
                *p = [0.1 * t.cos() + 0.05 * j as f32, 0.1 * t.sin() - 1.0 / 3.0];
            }
        }
    }
    out.len = count as u32;
    out
}

/// Equal in every valid field, bit for bit (Debug prints floats in their shortest exact form,
/// -0 included); unused slots are not part of a sample.
fn same(a: &PlanarRegions, b: &PlanarRegions) -> bool {
    a.len == b.len && (0..a.len as usize).all(|k| format!("{:?}", region_json(&a.regions[k])) == format!("{:?}", region_json(&b.regions[k])))
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("cairn-regions-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn a_sample_round_trips_through_a_file_bit_for_bit() {
    let path = temp("round.json");
    let original = sample(40);
    save_json(&original, &path).unwrap();
    let loaded = load_json(&path).unwrap();
    assert!(same(&original, &loaded));
    // Readable: one key a line, each region's arrays on theirs.
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().filter(|l| l.trim_start().starts_with("\"hull_region_m\": [[")).count(), 40, "{}", &text[..400]);
    let empty: Box<PlanarRegions> = bytemuck::zeroed_box();
    save_json(&empty, &path).unwrap();
    assert_eq!(load_json(&path).unwrap().len, 0);
}

proptest! {
    #[test]
    fn any_finite_coordinates_round_trip(xs in prop::collection::vec(-1.0e3f32..1.0e3, 6..40), origin in prop::array::uniform3(-1.0e4f64..1.0e4)) {
        let mut s = sample(2);
        s.regions[1].world_pose_region.position_m = origin;
        let n = xs.len() / 2;
        s.regions[1].hull_len = n as u32;
        for (i, p) in s.regions[1].hull_region_m[..n].iter_mut().enumerate() {
            *p = [xs[2 * i], xs[2 * i + 1]];
        }
        let text = to_json_string(&s, "mem").unwrap();
        let back = from_json_str(&text, "mem").unwrap();
        prop_assert!(same(&s, &back));
    }
}

/// The sample's JSON with `edit` applied to its text.
fn edited(edit: impl Fn(&str) -> String) -> Result<Box<PlanarRegions>, RegionsFileError> {
    let text = to_json_string(&sample(3), "mem").unwrap();
    from_json_str(&edit(&text), "bad.json")
}

#[test]
fn syntax_and_unknown_keys_are_refused_with_the_file_line_and_column() {
    let e = edited(|t| t.replacen("\"frame\": \"world\",", "\"frame\": \"world\"", 1)).unwrap_err();
    match &e {
        RegionsFileError::Json { path, line, column, .. } => assert_eq!((path.as_str(), *line, *column > 0), ("bad.json", 3, true), "{e}"),
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().starts_with("bad.json:3:"), "{e}");
    let e = edited(|t| t.replacen("\"id\"", "\"identifier\"", 1)).unwrap_err();
    assert!(matches!(e, RegionsFileError::Json { line: 5, .. }) && e.to_string().contains("identifier"), "{e}");
    let e = edited(|t| t.replacen("\"origin_world_m\": [", "\"origin_world_m\": [\"x\", ", 1)).unwrap_err();
    assert!(matches!(e, RegionsFileError::Json { line: 6, .. }), "{e}");
    let e = edited(|t| t.replacen("\"frame\": \"world\"", "\"frame\": \"body\"", 1)).unwrap_err();
    assert!(matches!(&e, RegionsFileError::Frame { frame, .. } if frame == "body"), "{e}");
    let e = from_json_str("", "empty.json").unwrap_err();
    assert!(matches!(e, RegionsFileError::Json { line: 1, .. }), "{e}");
}

#[test]
fn counts_over_the_sample_limits_are_refused_with_the_limit() {
    let point = "[0.0, 0.0]";
    let points = |n: usize| format!("[{}]", vec![point; n].join(","));
    let region = |id: usize, hull: usize, polygons: &str| {
        format!("{{\"id\": {id}, \"origin_world_m\": [0,0,0], \"orientation_world_xyzw\": [0,0,0,1], \"hull_region_m\": {}, \"convex_polygons_region_m\": {polygons}}}", points(hull))
    };
    let file = |regions: Vec<String>| format!("{{\"frame\": \"world\", \"regions\": [{}]}}", regions.join(","));
    let check = |text: String, what: &str, region: Option<usize>, count: usize, max: usize| {
        match from_json_str(&text, "big.json") {
            Err(RegionsFileError::TooMany { what: w, region: r, count: c, max: m, .. }) => assert_eq!((w, r, c, m), (what, region, count, max)),
            other => panic!("{what}: {other:?}"),
        }
    };
    let one = points(3);
    check(file((0..=MAX_REGIONS).map(|k| region(k, 3, "[]")).collect()), "regions", None, MAX_REGIONS + 1, MAX_REGIONS);
    check(file(vec![region(0, 3, "[]"), region(1, MAX_HULL_VERTICES + 1, "[]")]), "hull vertices", Some(1), MAX_HULL_VERTICES + 1, MAX_HULL_VERTICES);
    check(file(vec![region(0, 3, &format!("[{}]", vec![one.as_str(); MAX_CONVEX_POLYGONS + 1].join(",")))]), "convex polygons", Some(0), MAX_CONVEX_POLYGONS + 1, MAX_CONVEX_POLYGONS);
    check(file(vec![region(0, 3, &format!("[{}]", points(MAX_POLYGON_VERTICES + 1)))]), "polygon vertices", Some(0), MAX_POLYGON_VERTICES + 1, MAX_POLYGON_VERTICES);
    let full = file((0..MAX_REGIONS).map(|k| region(k, MAX_HULL_VERTICES, &format!("[{}]", vec![points(MAX_POLYGON_VERTICES); MAX_CONVEX_POLYGONS].join(",")))).collect());
    assert_eq!(from_json_str(&full, "full.json").unwrap().len as usize, MAX_REGIONS, "exactly full fits");
}

#[test]
fn bad_numbers_quaternions_and_ids_name_the_region_and_key() {
    let hull_point = |v: &'static str| move |t: &str| t.replace("\"hull_region_m\": [[", &format!("\"hull_region_m\": [[{v},0],[")).replacen(&format!("[[{v},0],["), "[[", 1);
    let e = edited(hull_point("2e4")).unwrap_err();
    assert!(matches!(&e, RegionsFileError::BadNumber { region: 1, field: "hull_region_m", value, .. } if *value == 2.0e4), "{e}");
    // Past an f32's range the parser refuses it, with the place.
    let e = edited(hull_point("1e39")).unwrap_err();
    assert!(matches!(&e, RegionsFileError::Json { line: 15, .. }) && e.to_string().contains("out of range"), "{e}");
    let text = to_json_string(&sample(3), "mem").unwrap();
    let origin_1 = text.lines().filter(|l| l.contains("origin_world_m")).nth(1).unwrap().to_string();
    let e = from_json_str(&text.replace(&origin_1, "      \"origin_world_m\": [20000.0, 0.0, 0.0],"), "far.json").unwrap_err();
    assert!(matches!(e, RegionsFileError::BadNumber { region: 1, field: "origin_world_m", value, .. } if value == 2.0e4), "{e}");
    let quat_2 = text.lines().filter(|l| l.contains("orientation_world_xyzw")).nth(2).unwrap().to_string();
    let e = from_json_str(&text.replace(&quat_2, "      \"orientation_world_xyzw\": [0.0, 0.0, 0.0, 2.0],"), "q.json").unwrap_err();
    assert!(matches!(e, RegionsFileError::BadQuaternion { region: 2, norm, .. } if (norm - 2.0).abs() < 1e-12), "{e}");
    let near = from_json_str(&text.replace(&quat_2, "      \"orientation_world_xyzw\": [0.0, 0.0, 0.0, 1.0005],"), "q.json").unwrap();
    assert_eq!(near.regions[2].world_pose_region.orientation_xyzw, [0.0, 0.0, 0.0, 1.0], "normalised");
    let id_1 = text.lines().filter(|l| l.contains("\"id\"")).nth(1).unwrap().to_string();
    let e = from_json_str(&text.replace(&id_1, "      \"id\": 1,"), "ids.json").unwrap_err();
    assert!(matches!(e, RegionsFileError::DuplicateId { region: 1, id: 1, .. }), "{e}");
}

#[test]
fn saving_an_invalid_sample_or_loading_a_missing_file_is_an_error() {
    let path = temp("nan.json");
    let _ = std::fs::remove_file(&path);
    let mut s = sample(2);
    s.regions[1].hull_region_m[0][1] = f32::NAN;
    let e = save_json(&s, &path).unwrap_err();
    assert!(matches!(e, RegionsFileError::InvalidSample { .. }) && e.to_string().contains("hull_region_m"), "{e}");
    assert!(!path.exists(), "nothing written");
    let mut s = sample(2);
    s.len = MAX_REGIONS as u32 + 1;
    assert!(matches!(save_json(&s, &path), Err(RegionsFileError::InvalidSample { .. })));
    let e = load_json(&temp("absent.json")).unwrap_err();
    assert!(matches!(e, RegionsFileError::Io { .. }) && e.to_string().contains("absent.json"), "{e}");
}
