//! The viewer channels from a real recorder process: a short synthetic run of every source
//! channel in a test deployment, recorded with the robot, then read by `foxglove_check.py` with
//! the official `mcap`, `mcap-protobuf-support` and `foxglove-schemas-protobuf` packages, which
//! decodes every Foxglove message against the published schemas and compares content with the
//! raw channels beside it.

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use cairn_recorder::read_recording;
use cairn_runtime::Runtime;
use shared_types::channels::{CONTROLLER_STATUS, ESTIMATOR_STATE, FOOTSTEP_PLAN, GROUND_TRUTH, HEIGHT_MAP, JOINT_STATE, PLANAR_REGIONS, POINT_CLOUD, RECORDER_STATS};
use shared_types::{ConvexPolygon, Pose};

use crate::recording::{python_with, wait_stats, Fixture};

const ROBOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/llama/llama.toml");
/// Ticks of the 1 kHz channels, 1 ms apart.
const TICKS: u64 = 400;
/// Points of the synthetic sweep.
const POINTS: usize = 5000;

/// Runs `foxglove_check.py` on `path`, or says why it cannot run here.
fn foxglove_check(path: &Path, args: &[String]) -> Result<(bool, serde_json::Value, String), String> {
    static READY: OnceLock<Result<(), String>> = OnceLock::new();
    READY
        .get_or_init(|| python_with("mcap, mcap_protobuf, foxglove_schemas_protobuf", &["mcap", "mcap-protobuf-support", "foxglove-schemas-protobuf"]))
        .clone()?;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/foxglove_check.py");
    let out = Command::new("python3").arg(script).arg(path).args(args).output().map_err(|e| format!("cannot run python3: {e}"))?;
    let json = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    Ok((out.status.success(), json, String::from_utf8_lossy(&out.stderr).into_owned()))
}

/// An L-shaped region: a six-vertex hull in two convex rectangles.
fn region(id: u32, z: f64) -> shared_types::PlanarRegion {
    let mut r: shared_types::PlanarRegion = bytemuck::Zeroable::zeroed();
    r.id = id;
    r.world_pose_region = Pose { position_m: [id as f64, 0.0, z], ..Pose::IDENTITY };
    let hull = [[0.0, 0.0], [0.8, 0.0], [0.8, 0.3], [0.3, 0.3], [0.3, 0.6], [0.0, 0.6]];
    r.hull_len = hull.len() as u32;
    r.hull_region_m[..hull.len()].copy_from_slice(&hull);
    let rects: [[[f32; 2]; 4]; 2] = [[[0.0, 0.0], [0.8, 0.0], [0.8, 0.3], [0.0, 0.3]], [[0.0, 0.3], [0.3, 0.3], [0.3, 0.6], [0.0, 0.6]]];
    r.polygon_count = rects.len() as u32;
    for (slot, rect) in r.polygons.iter_mut().zip(rects) {
        let mut p: ConvexPolygon = bytemuck::Zeroable::zeroed();
        p.len = 4;
        p.vertices_region_m[..4].copy_from_slice(&rect);
        *slot = p;
    }
    r
}

#[test]
fn a_synthetic_run_recorded_with_the_robot_gives_foxglove_channels_that_the_official_packages_decode() {
    let robot = cairn_robots::config::load_robot(Path::new(ROBOT), None).expect("the llama robot loads");
    let links = robot.model.frames.iter().filter(|f| f.kind == cairn_robots::model::FrameKind::Link).count() - 1;
    let joints = robot.config.bus_joint_order.len();

    let mut fx = Fixture::new("viewer");
    let rt = Runtime::new(fx.deployment.clone(), "viewer-test").unwrap();
    let stats = rt.subscriber(&RECORDER_STATS).unwrap();
    let mut js = rt.publisher(&JOINT_STATE).unwrap();
    let mut est = rt.publisher(&ESTIMATOR_STATE).unwrap();
    let mut truth = rt.publisher(&GROUND_TRUTH).unwrap();
    let mut status = rt.publisher(&CONTROLLER_STATUS).unwrap();
    let mut regions = rt.publisher(&PLANAR_REGIONS).unwrap();
    let mut map = rt.publisher(&HEIGHT_MAP).unwrap();
    let mut plan = rt.publisher(&FOOTSTEP_PLAN).unwrap();
    let mut cloud = rt.publisher(&POINT_CLOUD).unwrap();
    let sources = [&JOINT_STATE.spec, &ESTIMATOR_STATE.spec, &GROUND_TRUTH.spec, &CONTROLLER_STATUS.spec, &PLANAR_REGIONS.spec, &HEIGHT_MAP.spec, &FOOTSTEP_PLAN.spec, &POINT_CLOUD.spec];

    fx.start_recorder_with(&[std::ffi::OsStr::new("--robot"), std::ffi::OsStr::new(ROBOT)]);
    let up = wait_stats(&stats, Duration::from_secs(10), |s| sources.iter().all(|c| s.channel(c.name).is_some()));
    assert!(up.is_some(), "the recorder never subscribed to every source; log:\n{}", fx.recorder_log());

    cloud
        .publish(|c| {
            c.world_pose_sensor = Pose { position_m: [0.1, 0.0, 0.7], ..Pose::IDENTITY };
            c.len = POINTS as u32;
            for (i, p) in c.points_sensor[..POINTS].iter_mut().enumerate() {
                *p = [1.0 + i as f32 * 1e-3, (i % 7) as f32 * 0.1, -0.5, 0.5];
            }
        })
        .unwrap();
    regions
        .publish(|r| {
            r.len = 3;
            for i in 0..3 {
                r.regions[i] = region(i as u32, 0.1 * i as f64);
            }
        })
        .unwrap();
    map.publish(|m| {
        m.resolution_m = 0.04;
        for k in 0..2000 {
            m.known[k] = 1;
            m.height_world_m[k] = 0.02;
            m.foothold_score[k] = 0.8;
        }
    })
    .unwrap();
    plan.publish(|p| {
        p.len = 8;
        for (i, s) in p.steps[..8].iter_mut().enumerate() {
            s.quadrant = (i % 4) as u8;
            s.start_time_s = 0.3 * i as f64;
            s.end_time_s = s.start_time_s + 0.3;
            s.touchdown_world_m = [0.2 * i as f64, if i % 2 == 0 { 0.2 } else { -0.2 }, 0.0];
            s.surface_normal_world = [0.0, 0.0, 1.0];
        }
    })
    .unwrap();
    // A joint state of another robot: valid, but it does not fit the robot, so no frames.
    js.publish(|j| j.len = 4).unwrap();
    for k in 0..TICKS {
        let angle = 0.3 * (k as f64 * 0.01).sin();
        js.publish(|j| {
            j.len = joints as u32;
            j.q_rad[..joints].fill(angle);
        })
        .unwrap();
        est.publish(|e| e.world_pose_base = Pose { position_m: [k as f64 * 1e-3, 0.0, 0.59], ..Pose::IDENTITY }).unwrap();
        truth
            .publish(|t| {
                t.joint_len = joints as u32;
                t.world_pose_base = Pose { position_m: [k as f64 * 1e-3, 0.01, 0.6], ..Pose::IDENTITY };
            })
            .unwrap();
        status
            .publish(|s| {
                s.com_world_m = [k as f64 * 1e-3, 0.0, 0.55];
                s.tick_compute_ns = 150_000 + k;
                s.contact = [1, 0, 0, 1];
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(1));
    }
    let all = wait_stats(&stats, Duration::from_secs(10), |s| s.channel(JOINT_STATE.spec.name).is_some_and(|c| c.received == TICKS + 1) && s.channel(POINT_CLOUD.spec.name).is_some_and(|c| c.received == 1));
    assert!(all.is_some(), "not every sample was received; log:\n{}", fx.recorder_log());
    fx.terminate_recorder();
    let log = fx.recorder_log();
    assert_eq!(log.matches("gave no viewer message").count(), 1, "the misfit joint state is said once:\n{log}");

    let rec = read_recording(&fx.output).unwrap();
    assert_eq!(rec.channels[JOINT_STATE.spec.name].messages.len() as u64, TICKS + 1, "every raw sample is in the file");
    let count = |topic: &str| rec.channels.get(topic).map_or(0, |c| c.messages.len());
    // Decimated to 50 Hz over about TICKS ms (the sleeps make it somewhat longer).
    let tf = count("/tf");
    assert!(tf >= (TICKS / 20) as usize / 2 && tf <= (TICKS / 20) as usize * 3, "{tf} /tf messages");
    assert_eq!(count("/plot/joints"), tf, "the misfit joint state gives no plot either");
    assert_eq!((count("/lidar"), count("/scene/regions"), count("/scene/terrain"), count("/scene/footsteps")), (1, 1, 1, 1));
    println!(
        "file: {} raw joint states, /tf {tf}, /tf/base {}, /tf/truth {}, /scene/controller {}, /scene/robot {}",
        TICKS + 1,
        count("/tf/base"),
        count("/tf/truth"),
        count("/scene/controller"),
        count("/scene/robot")
    );

    let mut args = vec!["--links".to_string(), links.to_string(), "--rate-hz".to_string(), "50".to_string()];
    for t in ["/tf", "/tf/base", "/tf/truth", "/scene/robot", "/scene/regions", "/scene/terrain", "/scene/footsteps", "/scene/controller", "/lidar", "/plot/controller", "/plot/estimator", "/plot/joints"] {
        args.extend(["--require".to_string(), t.to_string()]);
    }
    match foxglove_check(&fx.output, &args) {
        Ok((ok, json, stderr)) => {
            assert!(ok, "foxglove_check.py failed: {json}\n{stderr}");
            assert_eq!(json["topics"]["/tf"].as_u64(), Some(tf as u64), "{json}");
            println!("foxglove_check.py: {}", json["topics"]);
            // The script can fail: a robot with one link more than this one's.
            let wrong = ["--links".to_string(), (links + 1).to_string()];
            let (ok, json, _) = foxglove_check(&fx.output, &wrong).expect("ran once already");
            assert!(!ok && json["failures"].to_string().contains("transforms, the robot has"), "{json}");
        }
        Err(why) => println!("SKIPPED the Python half: {why}"),
    }
}
