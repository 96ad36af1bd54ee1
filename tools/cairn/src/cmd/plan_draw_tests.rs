use super::*;
use cairn_sim::{course_planar_regions, Course};

fn stones() -> (Course, Box<PlanarRegions>) {
    let c = Course::find("stepping-stones").unwrap();
    let r = course_planar_regions(&c).unwrap();
    (c, r)
}

fn pose(p: &cairn_sim::course::PlanarPose) -> [f64; 3] {
    [p.xy_m[0], p.xy_m[1], p.yaw_rad]
}

/// Region 0 (the ground) left out: gaps are then background.
fn without_ground(r: &PlanarRegions) -> Box<PlanarRegions> {
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    let n = r.len as usize - 1;
    out.regions[..n].copy_from_slice(&r.regions[1..=n]);
    out.len = n as u32;
    out
}

#[test]
fn the_stepping_stones_picture_covers_the_ground_and_tells_stones_from_gaps() {
    let (c, regions) = stones();
    let config = PlanDrawConfig::default();
    let image = render_plan(&regions, &[], pose(&c.start), pose(&c.goal), &config).unwrap();
    // No steps: the view spans start to goal (4.93 m along x) with the context around.
    let m = config.context_m;
    let expect = |span: f64| (span * config.pixels_per_m).ceil() as usize;
    let (dx, dy) = (c.goal.xy_m[0] - c.start.xy_m[0], c.goal.xy_m[1] - c.start.xy_m[1]);
    assert!(image.width.abs_diff(expect(dx.abs() + 2.0 * m)) <= 1 && image.height.abs_diff(expect(dy.abs() + 2.0 * m)) <= 1, "{} x {}", image.width, image.height);
    assert_eq!(image.rgb.len(), 3 * image.width * image.height);
    // The first and second stones on the right (boxes 1 and 3) and the gap between them.
    let (a, b) = (&c.boxes[1], &c.boxes[3]);
    let gap_x = 0.5 * ((a.center_m[0] + 0.5 * a.size_m[0]) + (b.center_m[0] - 0.5 * b.size_m[0]));
    let at = |image: &PlanImage, x: f64, y: f64| {
        let (px, py) = image.pixel_of(x, y).expect("inside the picture");
        image.rgb_at(px, py)
    };
    let stone = at(&image, a.center_m[0], a.center_m[1]);
    let gap = at(&image, gap_x, a.center_m[1]);
    assert_ne!(stone, gap);
    assert!(stone[0] > gap[0] + 50, "the stone (19 cm up) is lighter than the ground: {stone:?} {gap:?}");
    assert_ne!(gap, BACKGROUND, "the ground is a region");
    let bare = render_plan(&without_ground(&regions), &[], pose(&c.start), pose(&c.goal), &config).unwrap();
    assert_eq!(at(&bare, gap_x, a.center_m[1]), BACKGROUND, "no region in the gap");
    assert_ne!(at(&bare, a.center_m[0], a.center_m[1]), BACKGROUND, "the stone still drawn");
}

#[test]
fn touchdowns_are_dots_in_their_quadrants_colours_and_the_file_is_a_png_of_that_size() {
    let (c, regions) = stones();
    let steps: Vec<(u8, [f64; 3])> = c.boxes[1..5].iter().enumerate().map(|(k, b)| (k as u8, [b.center_m[0], b.center_m[1], b.center_m[2] + 0.5 * b.size_m[2]])).collect();
    let image = render_plan(&regions, &steps, pose(&c.start), pose(&c.goal), &PlanDrawConfig::default()).unwrap();
    for (q, p) in &steps {
        let (px, py) = image.pixel_of(p[0], p[1]).unwrap();
        assert_eq!(image.rgb_at(px, py), QUADRANT_COLOURS[usize::from(*q)], "step of quadrant {q}");
    }
    let path = std::env::temp_dir().join(format!("cairn-plan-draw-{}.png", std::process::id()));
    draw_plan_png(&regions, &steps, pose(&c.start), pose(&c.goal), &path).unwrap();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let reader = decoder.read_info().unwrap();
    assert_eq!((reader.info().width as usize, reader.info().height as usize), (image.width, image.height));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn the_higher_of_overlapping_regions_is_drawn_and_a_huge_view_is_scaled_down() {
    let (c, regions) = stones();
    // The start platform over the ground: drawn as the platform, not the ground under it.
    let image = render_plan(&regions, &[], pose(&c.start), pose(&c.goal), &PlanDrawConfig::default()).unwrap();
    let (px, py) = image.pixel_of(0.3, 0.2).unwrap();
    assert!((image.height_world_m[py * image.width + px] - 0.19).abs() < 1e-4);
    let small = PlanDrawConfig { max_side_px: 500, ..Default::default() };
    let image = render_plan(&regions, &[], pose(&c.start), pose(&c.goal), &small).unwrap();
    assert!(image.width <= 500 && image.height <= 500 && image.width > 400, "{} x {}", image.width, image.height);
    // A step far out widens the view to hold it.
    let far = render_plan(&regions, &[(0, [0.0, 2.5, 0.0])], pose(&c.start), pose(&c.goal), &PlanDrawConfig::default()).unwrap();
    assert!(far.pixel_of(0.0, 2.5).is_some() && far.pixel_of(0.0, 2.5 + 0.9).is_none(), "{} x {}", far.width, far.height);
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let (c, regions) = stones();
    let e = render_plan(&regions, &[(0, [f64::NAN, 0.0, 0.0])], pose(&c.start), pose(&c.goal), &PlanDrawConfig::default()).unwrap_err();
    assert!(e.to_string().contains("step 0"), "{e}");
    let e = render_plan(&regions, &[], [0.0, f64::INFINITY, 0.0], pose(&c.goal), &PlanDrawConfig::default()).unwrap_err();
    assert!(e.to_string().contains("start"), "{e}");
    let e = render_plan(&regions, &[], pose(&c.start), pose(&c.goal), &PlanDrawConfig { pixels_per_m: 0.0, ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("pixels_per_m"), "{e}");
    let empty: Box<PlanarRegions> = bytemuck::zeroed_box();
    let image = render_plan(&empty, &[], [0.0; 3], [0.0; 3], &PlanDrawConfig::default()).unwrap();
    assert!(image.width >= 1 && image.height >= 1, "nothing but a start: still a picture");
}

#[test]
fn regions_alone_are_drawn_whole_with_the_margin_around_them() {
    let (c, regions) = stones();
    let config = PlanDrawConfig { context_m: 0.1, max_side_px: 3000, ..Default::default() };
    let image = render_regions(&without_ground(&regions), &config).unwrap();
    // The platforms' and stones' hulls (ground left out) bound the view, 0.1 m either side.
    let stones = &c.boxes;
    let lo_x = stones.iter().map(|b| b.center_m[0] - 0.5 * b.size_m[0]).fold(f64::INFINITY, f64::min);
    let hi_x = stones.iter().map(|b| b.center_m[0] + 0.5 * b.size_m[0]).fold(f64::NEG_INFINITY, f64::max);
    let width_m = image.width as f64 / image.pixels_per_m;
    assert!((width_m - (hi_x - lo_x + 0.2)).abs() < 0.05, "{width_m:.3} m wide for boxes over {:.3} m", hi_x - lo_x);
    let (a, b) = (&c.boxes[1], &c.boxes[3]);
    let gap_x = 0.5 * ((a.center_m[0] + 0.5 * a.size_m[0]) + (b.center_m[0] - 0.5 * b.size_m[0]));
    let (px, py) = image.pixel_of(a.center_m[0], a.center_m[1]).unwrap();
    assert_ne!(image.rgb_at(px, py), BACKGROUND, "a stone");
    let (px, py) = image.pixel_of(gap_x, a.center_m[1]).unwrap();
    assert_eq!(image.rgb_at(px, py), BACKGROUND, "the gap");
    let empty: Box<PlanarRegions> = bytemuck::zeroed_box();
    let image = render_regions(&empty, &config).unwrap();
    assert!(image.width >= 1 && image.rgb.iter().all(|&v| BACKGROUND.contains(&v)), "no region: a blank picture");
    assert!(render_regions(&regions, &PlanDrawConfig { context_m: f64::NAN, ..Default::default() }).unwrap_err().to_string().contains("context_m"));
}
