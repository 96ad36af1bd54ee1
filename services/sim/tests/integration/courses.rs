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
