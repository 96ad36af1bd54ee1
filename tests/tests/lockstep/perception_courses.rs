//! Issue 15's first acceptance item on static sweeps: the perception pipeline on the simulated
//! LIDAR's sweeps of the course scenes, with the simulator's noise and mixed returns, from
//! mounts 0.8 m over the terrain every 0.5 m along each course (a robot walking at 0.5 m/s
//! with its 1 Hz sweeps; three sweeps from the start, where it stands up first), placed with
//! the mounts' poses. Every top face over 10 x 10 cm that the sweeps hit is found with normal
//! error under 2 deg, height error under 1 cm and 90 % of its observed area covered; no region
//! spans a gap between blocks; no region is made of flying points (every region's polygons lie
//! on the terrain, box sides and the ground beyond the course included).
//!
//! The stepping stones and the rock field meet it; the gym platform and the slope course do not
//! yet (`cargo run -p cairn-lockstep --example perception_courses` prints all four).

use cairn_lockstep::perceive::measure_course;
use cairn_lockstep::perception_eval::Criteria;
use cairn_perception::config::PerceptionConfig;
use cairn_sim::Course;

fn check(name: &str) {
    let course = Course::find(name).unwrap();
    let m = measure_course(&course, &PerceptionConfig::default(), 0.8, 0.5, 1).unwrap();
    // A region off the truth faces is judged against the terrain instead (`off_terrain`):
    // the faces leave out the box sides and the ground beyond the course, which are real.
    let failures: Vec<String> = m.eval.failures(&Criteria::default()).unwrap().into_iter().filter(|f| !f.contains("spurious")).collect();
    assert!(failures.is_empty(), "{name}:\n{}\n{failures:#?}", m.eval);
    assert!(m.off_terrain.is_empty(), "{name}: {:#?}", m.off_terrain);
    assert!(m.reports.iter().all(|r| r.dropped.mixed > 0), "{name}: mixed returns are dropped every sweep");
}

#[test]
fn stepping_stones() {
    check("stepping-stones");
}

#[test]
fn rock_field() {
    check("rock-field");
}
