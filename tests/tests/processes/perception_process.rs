//! The perception process over real shared memory: `cairn-perception` places a sweep with the
//! estimator's pose at its stamp, publishes planar regions, the height map and its status; a
//! sweep it cannot use (NaN points, a length over capacity, a non-unit quaternion, no points, no
//! pose near its stamp) is reported in the status with the reason, nothing is published from it, and the
//! next good sweep is used.

use std::time::Duration;

use cairn_runtime::Runtime;
use cairn_tests::{poll, Scope};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use shared_types::channels::{ESTIMATOR_STATE, HEIGHT_MAP, PERCEPTION_STATUS, PLANAR_REGIONS, POINT_CLOUD};
use shared_types::{EstimatorState, PointCloud, MAX_POINTS};

/// LLAMA standing at the origin, base 0.594 m up.
fn standing(stamp_ns: u64) -> EstimatorState {
    let mut e: EstimatorState = bytemuck::Zeroable::zeroed();
    e.header.stamp_ns = stamp_ns;
    e.world_pose_base.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
    e.world_pose_base.position_m = [0.0, 0.0, 0.594];
    e.foot_pos_world_m = [[0.52, 0.275, 0.0], [0.52, -0.275, 0.0], [-0.52, 0.275, 0.0], [-0.52, -0.275, 0.0]];
    e.contact = [1; 4];
    e
}

/// A floor at z 0 and a 0.5 m box 0.2 m high ahead, sampled every centimetre from 1 m to 2.5 m
/// ahead, in the sensor frame of the default mount (0.7 m ahead of the base, 0.2 m up, its z
/// axis pitched forward) of a base standing as `standing`.
fn floor_and_box(cloud: &mut PointCloud) {
    let base = Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.594), UnitQuaternion::identity());
    let mount = Isometry3::from_parts(Translation3::new(0.7, 0.0, 0.2), UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0));
    let sensor_from_world = (base * mount).inverse();
    let mut n = 0;
    for i in 0..150 {
        for j in 0..100 {
            let (x, y) = (1.0 + i as f64 * 0.01, -0.5 + j as f64 * 0.01);
            let z = if (1.5..2.0).contains(&x) && (-0.25..0.25).contains(&y) { 0.2 } else { 0.0 };
            let p = sensor_from_world * Point3::new(x, y, z);
            cloud.points_sensor[n] = [p.x as f32, p.y as f32, p.z as f32, 1.0];
            n += 1;
        }
    }
    cloud.len = n as u32;
    cloud.world_pose_sensor.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
}

/// Writes a cloud.
type Fill = dyn Fn(&mut PointCloud);

fn start(tag: &str) -> (Scope, Runtime) {
    let mut scope = Scope::new(tag);
    let config = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../services/perception/perception.toml");
    let mut cmd = scope.command("cairn-perception");
    cmd.arg("--config").arg(&config);
    scope.spawn(cmd);
    let rt = Runtime::new(scope.deployment.clone(), "test").unwrap();
    (scope, rt)
}

#[test]
fn the_perception_process_finds_the_floor_and_a_box_and_refuses_bad_sweeps() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (_scope, rt) = start("perception");
    let mut estimates = rt.publisher(&ESTIMATOR_STATE).unwrap();
    let mut clouds = rt.publisher(&POINT_CLOUD).unwrap();
    let regions = rt.subscriber(&PLANAR_REGIONS).unwrap();
    let heights = rt.subscriber(&HEIGHT_MAP).unwrap();
    let status = rt.subscriber(&PERCEPTION_STATUS).unwrap();
    let now = cairn_runtime::clock::monotonic_ns;
    // The estimator runs before the first sweep, so its stamp has a pose.
    poll(Duration::from_secs(20), || {
        estimates.publish_stamped(now(), |e| *e = standing(now())).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        status.latest()
    })
    .expect("the process's first status");
    // The estimator runs on; a sweep published with the current stamp is placed with its pose.
    // Bad samples go out unvalidated, as a broken driver would send them. A sweep's status is
    // the first whose count of sweeps (integrated and rejected) passes the last one's.
    let mut counted = 0;
    let mut send = |fill: &Fill| {
        clouds.publish_unvalidated(|c| fill(c)).unwrap();
        let s = poll(Duration::from_secs(20), || {
            estimates.publish_stamped(now(), |e| *e = standing(now())).unwrap();
            std::thread::sleep(Duration::from_millis(5));
            status.latest().filter(|s| s.sweeps_integrated + s.sweeps_rejected > counted).map(|s| *s)
        })
        .expect("a status for the sweep within 20 s");
        counted = s.sweeps_integrated + s.sweeps_rejected;
        s
    };
    let s = send(&floor_and_box);
    assert_eq!((s.rejected, s.sweeps_integrated), (0, 1), "{:?}", shared_types::text::as_str(&s.error));
    assert!(s.stage_latency_us.iter().all(|&t| t > 0.0) && s.regions >= 2, "{s:?}");
    // Read in place: a `PlanarRegions` is about 1.6 MB, and copies of it overflow a test
    // thread's 2 MiB stack in some builds.
    let tops: Vec<f64> = poll(Duration::from_secs(5), || regions.latest().map(|r| r.regions[..r.len as usize].iter().map(|g| g.world_pose_region.position_m[2]).collect())).expect("regions published");
    assert!(tops.iter().any(|z| z.abs() < 0.01) && tops.iter().any(|z| (z - 0.2).abs() < 0.01), "the floor and the box top: {tops:?}");
    let hm = poll(Duration::from_secs(5), || heights.latest().map(|h| h.known.iter().filter(|&&k| k != 0).count())).expect("a height map");
    assert!(hm > 500, "{hm} cells known");

    // Bad sweeps: each is reported with what was wrong, and publishes nothing.
    let cases: [(&str, &Fill); 3] = [
        ("finite", &|c| {
            floor_and_box(c);
            c.points_sensor[7][1] = f32::NAN;
        }),
        ("len", &|c| {
            floor_and_box(c);
            c.len = MAX_POINTS as u32 + 1;
        }),
        ("quaternion", &|c| {
            floor_and_box(c);
            c.world_pose_sensor.orientation_xyzw = [0.0, 0.0, 0.0, 2.0];
        }),
    ];
    for (what, fill) in cases {
        let s = send(fill);
        let why = shared_types::text::as_str(&s.error).unwrap_or("").to_string();
        assert_eq!(s.rejected, 1, "{what}: {s:?}");
        assert!(why.contains("sensors/point_cloud") && why.to_lowercase().contains(what), "{what}: {why}");
        assert_eq!(s.sweeps_integrated, 1);
        assert!(regions.latest().is_none(), "{what}: nothing published");
    }
    // A valid but empty sweep: the pipeline refuses it.
    let s = send(&|c: &mut PointCloud| {
        floor_and_box(c);
        c.len = 0;
    });
    let why = shared_types::text::as_str(&s.error).unwrap_or("").to_string();
    assert!(s.rejected == 1 && why.contains("no points"), "{why}");
    assert!(regions.latest().is_none(), "nothing published");
    // The process goes on: a good sweep is integrated.
    let s = send(&floor_and_box);
    assert_eq!((s.rejected, s.sweeps_integrated, s.sweeps_rejected), (0, 2, 4), "{s:?}");
}

#[test]
fn a_sweep_without_an_estimator_pose_is_refused() {
    let _serial = crate::SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (_scope, rt) = start("perception-nopose");
    let mut clouds = rt.publisher(&POINT_CLOUD).unwrap();
    let status = rt.subscriber(&PERCEPTION_STATUS).unwrap();
    let regions = rt.subscriber(&PLANAR_REGIONS).unwrap();
    let s = poll(Duration::from_secs(20), || {
        clouds.publish(floor_and_box).unwrap();
        std::thread::sleep(Duration::from_millis(100));
        status.latest().filter(|s| s.rejected == 1).map(|s| *s)
    })
    .expect("a refusal within 20 s");
    let why = shared_types::text::as_str(&s.error).unwrap_or("");
    assert!(why.contains("no estimator state"), "{why}");
    assert!(regions.latest().is_none());
    // An estimate that has not stood (the controller's before it estimates: base at 0, no
    // contacts) places no sweep either.
    let mut estimates = rt.publisher(&ESTIMATOR_STATE).unwrap();
    let now = cairn_runtime::clock::monotonic_ns;
    let s = poll(Duration::from_secs(20), || {
        let mut lying = standing(now());
        lying.world_pose_base.position_m = [0.0; 3];
        lying.contact = [0; 4];
        estimates.publish_stamped(now(), |e| *e = lying).unwrap();
        clouds.publish_stamped(now(), floor_and_box).unwrap();
        estimates.publish_stamped(now(), |e| *e = lying).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        status.latest().filter(|s| shared_types::text::as_str(&s.error).is_some_and(|w| w.contains("not stood"))).map(|s| *s)
    })
    .expect("a refusal of a sweep placed with an estimate that has not stood");
    assert_eq!(s.sweeps_integrated, 0);
    assert!(regions.latest().is_none());
}
