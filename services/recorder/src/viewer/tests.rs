//! The converter end to end: sample bytes in, decodable Foxglove messages out, with the
//! decimation and the skip counts; and the per-sample cost of each source, printed.

use super::*;
use foxglove::messages::{PointCloud, SceneUpdate};
use foxglove::Decode;
use shared_types::{ControllerStatus, EstimatorState, Header, PlanarRegions, Pose};

use super::tf::tests::{joint_state, llama};

const SETTINGS: ViewerSettings = ViewerSettings { rate_hz: 50.0, height_map_stride: 2 };

/// Messages as (topic, data).
type Messages = Vec<(&'static str, Vec<u8>)>;

/// Every message of converting `bytes`.
fn run(v: &mut Viewer, source: Source, bytes: &[u8]) -> (Result<(), ViewerSkip>, Messages) {
    let mut got = Vec::new();
    let r = v.convert(source, bytes, 42, &mut |m| got.push((m.topic.topic, m.data.to_vec())));
    (r, got)
}

fn estimator(stamp_ns: u64) -> EstimatorState {
    let mut s: EstimatorState = bytemuck::Zeroable::zeroed();
    s.header = Header { stamp_ns, seq: 1, writer_id: 1 };
    s.world_pose_base = Pose { position_m: [1.0, 0.5, 0.59], ..Pose::IDENTITY };
    s
}

#[test]
fn a_1_khz_source_is_decimated_to_the_rate_by_its_stamps_and_a_restart_starts_over() {
    let mut v = Viewer::new(SETTINGS, None).unwrap();
    let mut written = Vec::new();
    for k in 0..1000u64 {
        let s = estimator(1_000_000_000 + k * 1_000_000);
        let (r, got) = run(&mut v, Source::EstimatorState, bytemuck::bytes_of(&s));
        assert!(r.is_ok());
        if !got.is_empty() {
            assert_eq!(got.iter().map(|(t, _)| *t).collect::<Vec<_>>(), ["/tf/base", "/plot/estimator"]);
            written.push(k);
        }
    }
    assert_eq!(written.len(), 50);
    assert!(written.windows(2).all(|w| w[1] - w[0] == 20), "every 20 ms: {written:?}");
    let c = *v.counts().of(Source::EstimatorState);
    assert_eq!((c.received, c.converted, c.decimated, c.skipped, c.messages), (1000, 50, 950, 0, 100));
    // A writer restarted with an earlier clock is converted at once.
    assert_eq!(run(&mut v, Source::EstimatorState, bytemuck::bytes_of(&estimator(5_000_000))).1.len(), 2);
    // No usable rate: nothing overflows.
    for rate_hz in [0.0, f64::NAN] {
        let mut v = Viewer::new(ViewerSettings { rate_hz, height_map_stride: 1 }, None).unwrap();
        let n: usize = (0..3).map(|k| run(&mut v, Source::EstimatorState, bytemuck::bytes_of(&estimator(u64::MAX - 2 + k))).1.len()).sum();
        assert!(n >= 2, "rate {rate_hz}: {n}");
    }
}

#[test]
fn the_base_transform_decodes_with_the_estimators_pose_under_the_robots_base_link() {
    let robot = llama();
    let mut v = Viewer::new(SETTINGS, Some(&robot)).unwrap();
    let (_, got) = run(&mut v, Source::EstimatorState, bytemuck::bytes_of(&estimator(7)));
    let tf = FrameTransforms::decode(got[0].1.as_slice()).unwrap();
    let t = &tf.transforms[0];
    assert_eq!((t.parent_frame_id.as_str(), t.child_frame_id.as_str()), (WORLD_FRAME, robot.model.bodies[0].name.as_str()));
    assert_eq!(t.translation.unwrap().z, 0.59);
    let plot: serde_json::Value = serde_json::from_slice(&got[1].1).unwrap();
    assert_eq!(plot["base_height_m"].as_f64(), Some(0.59));
}

#[test]
fn a_joint_state_gives_the_link_frames_the_skeleton_once_a_second_and_the_joint_plot() {
    let robot = llama();
    let mut v = Viewer::new(SETTINGS, Some(&robot)).unwrap();
    let links = v.robot().unwrap().link_names().count();
    let mut skeletons = 0;
    for k in 0..3000u64 {
        let js = joint_state(&[0.1; 12], 1_000_000 + k * 1_000_000);
        let (r, got) = run(&mut v, Source::JointState, bytemuck::bytes_of(&*js));
        assert!(r.is_ok());
        for (topic, data) in &got {
            match *topic {
                "/tf" => assert_eq!(FrameTransforms::decode(data.as_slice()).unwrap().transforms.len(), links),
                "/scene/robot" => {
                    skeletons += 1;
                    assert!(!SceneUpdate::decode(data.as_slice()).unwrap().entities.is_empty());
                }
                "/plot/joints" => {
                    let p: serde_json::Value = serde_json::from_slice(data).unwrap();
                    assert_eq!(p["q_rad"]["fl_knee"].as_f64(), Some(0.1));
                }
                other => panic!("unexpected topic {other}"),
            }
        }
    }
    assert_eq!(skeletons, 3, "3 s of joint states");
    assert_eq!(v.counts().of(Source::JointState).converted, 150);
    assert_eq!(v.metadata(&topics::TF_LINKS)[topics::META_LINKS].split(',').count(), links);
}

#[test]
fn bad_samples_are_skipped_and_counted_and_write_nothing() {
    let mut v = Viewer::new(SETTINGS, Some(&llama())).unwrap();
    let mut s = estimator(1);
    s.world_pose_base.position_m[0] = f64::NAN;
    let (r, got) = run(&mut v, Source::EstimatorState, bytemuck::bytes_of(&s));
    assert!(matches!(r, Err(ViewerSkip::Invalid(_))) && got.is_empty(), "{r:?}");
    let mut regions: Box<PlanarRegions> = bytemuck::zeroed_box();
    regions.len = 100_000;
    let (r, got) = run(&mut v, Source::PlanarRegions, bytemuck::bytes_of(&*regions));
    assert!(matches!(r, Err(ViewerSkip::Invalid(_))) && got.is_empty(), "{r:?}");
    let (r, _) = run(&mut v, Source::ControllerStatus, &[0u8; 10]);
    assert!(matches!(r, Err(ViewerSkip::WrongSize { got: 10, .. })), "{r:?}");
    let (r, got) = run(&mut v, Source::JointState, bytemuck::bytes_of(&*joint_state(&[0.0; 4], 1)));
    assert!(matches!(r, Err(ViewerSkip::JointCount { expected: 12, got: 4 })) && got.is_empty(), "{r:?}");
    assert_eq!(v.counts().skipped(), 4);
    assert_eq!(v.counts().messages(), 0);
}

#[test]
fn slow_sources_are_converted_sample_for_sample() {
    let mut v = Viewer::new(SETTINGS, None).unwrap();
    let mut c: Box<shared_types::PointCloud> = bytemuck::zeroed_box();
    c.world_pose_sensor = Pose::IDENTITY;
    c.len = 1000;
    for k in 0..3u64 {
        c.header.stamp_ns = 1_000 + k;
        let (_, got) = run(&mut v, Source::PointCloud, bytemuck::bytes_of(&*c));
        let pc = PointCloud::decode(got[0].1.as_slice()).unwrap();
        assert_eq!(pc.data.len() / pc.point_stride as usize, 1000);
    }
    assert_eq!(v.counts().of(Source::PointCloud).converted, 3);
}

/// Mean wall time of `f` over `n` runs, us.
fn mean_us(n: u32, mut f: impl FnMut()) -> f64 {
    let t = std::time::Instant::now();
    for _ in 0..n {
        f();
    }
    t.elapsed().as_secs_f64() * 1e6 / f64::from(n)
}

/// The figures behind "the viewer never makes the recorder drop raw samples": the cost of one
/// converted sample per source, at full size for the bulky ones. Printed, never asserted (run
/// with `--nocapture`; debug builds are slower than the release recorder).
#[test]
fn per_sample_conversion_cost_is_printed() {
    let robot = llama();
    let mut v = Viewer::new(ViewerSettings { rate_hz: 1000.0, height_map_stride: 2 }, Some(&robot)).unwrap();
    let mut sink = |m: &ViewerMessage<'_>| {
        std::hint::black_box(m.data.len());
    };
    let mut stamp = 0u64;
    let mut next = || {
        stamp += 1_000_000;
        stamp
    };
    let mut js = joint_state(&[0.2; 12], 0);
    let joint = mean_us(2000, || {
        js.header.stamp_ns = next();
        let _ = v.convert(Source::JointState, bytemuck::bytes_of(&*js), 0, &mut sink);
    });
    let mut es = estimator(0);
    let est = mean_us(2000, || {
        es.header.stamp_ns = next();
        let _ = v.convert(Source::EstimatorState, bytemuck::bytes_of(&es), 0, &mut sink);
    });
    let mut cs: ControllerStatus = bytemuck::Zeroable::zeroed();
    let status = mean_us(2000, || {
        cs.header.stamp_ns = next();
        let _ = v.convert(Source::ControllerStatus, bytemuck::bytes_of(&cs), 0, &mut sink);
    });
    let mut cloud: Box<shared_types::PointCloud> = bytemuck::zeroed_box();
    cloud.world_pose_sensor = Pose::IDENTITY;
    cloud.len = shared_types::MAX_POINTS as u32;
    let lidar = mean_us(20, || {
        let _ = v.convert(Source::PointCloud, bytemuck::bytes_of(&*cloud), 0, &mut sink);
    });
    let mut regions: Box<PlanarRegions> = bytemuck::zeroed_box();
    regions.len = 64;
    for r in &mut regions.regions[..64] {
        *r = crate::viewer::scene::tests::square_region(3, 0.0);
    }
    let reg = mean_us(20, || {
        let _ = v.convert(Source::PlanarRegions, bytemuck::bytes_of(&*regions), 0, &mut sink);
    });
    let mut map: Box<shared_types::HeightMap> = bytemuck::zeroed_box();
    map.resolution_m = 0.04;
    map.known.fill(1);
    let terrain = mean_us(20, || {
        let _ = v.convert(Source::HeightMap, bytemuck::bytes_of(&*map), 0, &mut sink);
    });
    println!(
        "viewer cost per converted sample (us): joint_state {joint:.1} (/tf 16 links, /plot/joints), estimator_state {est:.1}, controller/status {status:.1}, \
         point cloud 65536 points {lidar:.0}, 64 planar regions {reg:.0}, full 128x128 height map at stride 2 {terrain:.0}"
    );
    println!(
        "at 50 Hz each of the 1 kHz sources: {:.2} % of a core",
        (joint + est + status) * 50.0 / 1e4
    );
}
