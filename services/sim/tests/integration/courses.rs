//! Acceptance 5: the six courses load, render from above, and their variants come from the seed.

use cairn_sim::course::{Course, NAMED_COURSES};
use cairn_sim::render;

#[test]
fn each_named_course_loads_and_renders_to_a_png() {
    let dir = std::env::temp_dir().join(format!("cairn-sim-courses-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in NAMED_COURSES {
        let course = Course::find(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(course.name, name);
        let path = dir.join(format!("{name}.png"));
        let view = render::top_view_png(&course, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}: not a PNG");
        // The start is on the terrain the file describes: the render finds it there.
        assert!(view.height_at(course.start.xy_m[0], course.start.xy_m[1]).is_some(), "{name}: nothing under the start");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_render_shows_the_paper_heights_of_the_gym_platform() {
    let course = Course::find("gym-platform").unwrap();
    let view = render::top_view(&course, 50.0).unwrap();
    let at = |x, y| view.height_at(x, y).unwrap();
    assert!((at(0.85, -0.05) - 0.08).abs() < 1e-6, "8 cm blocks");
    assert!((at(2.2, 0.0) - 0.14).abs() < 1e-6, "14 cm pallet");
    assert!((at(2.91, 0.0) - 0.28).abs() < 1e-6, "the goal on two pallets");
}

#[test]
fn a_variant_is_reproducible_from_its_seed_and_differs_between_seeds() {
    for name in NAMED_COURSES {
        let course = Course::find(name).unwrap();
        let a = course.randomized(11);
        assert_eq!(a, course.randomized(11), "{name}: same seed, other variant");
        let mut b = course.randomized(12);
        b.name = a.name.clone();
        assert_ne!(a, b, "{name}: the seed changes nothing");
    }
}

#[test]
fn variants_stay_within_the_stated_ranges() {
    let course = Course::find("stepping-stones").unwrap();
    let r = course.random.clone();
    for seed in 0..50 {
        let v = course.randomized(seed);
        for (b, o) in v.boxes.iter().zip(&course.boxes) {
            if !o.randomized {
                assert_eq!(b, o);
                continue;
            }
            assert!((b.size_m[2] - o.size_m[2]).abs() <= r.height_jitter_m + 1e-12);
            assert!((b.center_m[0] - o.center_m[0]).abs() <= r.position_jitter_m + 1e-12);
            assert!((b.rpy_rad[2] - o.rpy_rad[2]).abs() <= r.yaw_jitter_deg.to_radians() + 1e-12);
            let [lo, hi] = r.friction_range.unwrap();
            assert!(b.friction >= lo && b.friction <= hi);
            // The bottom stays where it was.
            assert!(((b.center_m[2] - b.size_m[2] / 2.0) - (o.center_m[2] - o.size_m[2] / 2.0)).abs() < 1e-12);
        }
    }
}

#[test]
fn a_tilted_ramp_still_meets_the_ground_and_the_plateau() {
    let course = Course::find("slope-trot").unwrap();
    let nominal = &course.ramps[0];
    let top_x = nominal.bottom_center_m[0] + nominal.length_m;
    let plateau_z = nominal.length_m * nominal.angle_deg.to_radians().tan();
    for seed in 1..=10 {
        let v = course.randomized(seed);
        let ramp = &v.ramps[0];
        assert!((ramp.angle_deg - nominal.angle_deg).abs() <= course.random.tilt_jitter_deg + 1e-12, "@{seed}");
        assert_ne!(ramp.angle_deg, nominal.angle_deg, "@{seed}: the angle is jittered");
        let view = render::top_view(&v, 100.0).unwrap();
        let at = |x: f64| view.height_at(x, 0.0).unwrap();
        // 2 cm either side of the top edge the surface is at the plateau's height (within the
        // ramp's rise over 2 cm), and the ramp starts from the ground.
        let rise_2cm = 0.02 * ramp.angle_deg.to_radians().tan();
        assert!((at(top_x + 0.02) - plateau_z).abs() < 1e-3, "@{seed}: plateau {}", at(top_x + 0.02));
        assert!((at(top_x - 0.02) - (plateau_z - rise_2cm)).abs() < 3e-3, "@{seed}: ramp top {} m, plateau {plateau_z} m", at(top_x - 0.02));
        let bottom_x = ramp.bottom_center_m[0];
        assert!(at(bottom_x - 0.02).abs() < 1e-3 && at(bottom_x + 0.02) < rise_2cm + 3e-3, "@{seed}: ramp bottom at {bottom_x}");
    }
}

#[test]
fn a_ramp_keeps_the_edge_it_joins_a_box_at() {
    let base = "name = 'x'\nstart = { xy_m = [0.0, 0.0] }\ngoal = { xy_m = [3.0, 0.0] }\n[random]\ntilt_jitter_deg = 2.0\n";
    // Down from a 0.5 m platform onto a 0.15 m box: the far edge is joined, the start too.
    let platform = "[[boxes]]\ncenter_m = [0.5, 0.0, 0.25]\nsize_m = [1.0, 1.0, 0.5]\n";
    let landing = "[[boxes]]\ncenter_m = [4.0, 0.0, 0.075]\nsize_m = [1.0, 1.0, 0.15]\nrandomized = false\n";
    let ramp = |z: f64, angle: f64| format!("[[ramps]]\nbottom_center_m = [1.0, 0.0, {z}]\nlength_m = 2.5\nwidth_m = 1.0\nangle_deg = {angle}\n");
    let drop_deg = (-0.35f64 / 2.5).atan().to_degrees();
    let both = Course::from_toml_str(&format!("{base}{platform}{landing}{}", ramp(0.5, drop_deg)), "t.toml").unwrap();
    assert!(both.ramps[0].joins_a_box(&both.boxes, false) && both.ramps[0].joins_a_box(&both.boxes, true));
    let v = both.randomized(3);
    assert_eq!((v.ramps[0].bottom_center_m, v.ramps[0].length_m), (both.ramps[0].bottom_center_m, 2.5), "joined at its start: it turns about it");
    // From the ground down onto the landing box: the start moves, the far edge and the drop stay.
    let sunk = Course::from_toml_str(&format!("{base}{}{}", landing.replace("0.075", "-0.425"), ramp(0.0, (-0.35f64 / 2.5).atan().to_degrees())), "t.toml").unwrap();
    let n = &sunk.ramps[0];
    assert!(!n.joins_a_box(&sunk.boxes, false) && n.joins_a_box(&sunk.boxes, true));
    let far = |r: &cairn_sim::course::Ramp| (r.bottom_center_m[0] + r.length_m, r.length_m * r.angle_deg.to_radians().tan());
    for seed in 1..=5 {
        let v = sunk.randomized(seed);
        assert_ne!(v.ramps[0].angle_deg, n.angle_deg, "@{seed}");
        let ((x, z), (x0, z0)) = (far(&v.ramps[0]), far(n));
        assert!((x - x0).abs() < 1e-12 && (z - z0).abs() < 1e-12, "@{seed}: far edge at ({x}, {z}), was ({x0}, {z0})");
    }
    // A level ramp has no rise to keep: it turns about its start.
    let mut level = n.clone();
    level.angle_deg = 0.0;
    level.tilt_keeping_far_edge(1.0);
    assert_eq!((level.angle_deg, level.bottom_center_m, level.length_m), (1.0, n.bottom_center_m, n.length_m));
}
