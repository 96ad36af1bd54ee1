//! Acceptance 4 and the IMU: sensors against scenes with known answers.

use cairn_sim::config::LidarConfig;
use cairn_sim::lidar::Lidar;
use cairn_sim::world::{self};
use cairn_sim::{Course, Sim, SimOutput};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;

use crate::common;

/// A world with only the given boxes (center, half extents) as terrain.
fn scene(boxes: &[([f64; 3], [f64; 3])]) -> PhysicsWorld {
    let mut course = Course::flat(0.8);
    course.ground = None;
    for &(c, h) in boxes {
        course.boxes.push(cairn_sim::course::BoxElement { center_m: c, size_m: h.map(|v| 2.0 * v), rpy_rad: [0.0; 3], friction: 0.8, randomized: false });
    }
    let mut w = PhysicsWorld::new();
    world::add_terrain(&mut w, &course).unwrap();
    w.integration_parameters.dt = 0.0;
    w.step();
    w
}

/// Returns of one line from a sensor at the origin with its spin axis along world x (beams in
/// the world x-z plane): (elevation of the beam, range).
fn line(w: &PhysicsWorld, config: &LidarConfig, seed: u64) -> Vec<(f64, f64)> {
    let lidar = Lidar::new(config, 1_000_000);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let sensor = Pose::from_rotation(Rotation::from_rotation_y(std::f64::consts::FRAC_PI_2));
    lidar.scan_line(w, &sensor, &mut rng, |p| out.push((p.z.atan2(p.x), p.length())));
    out
}

#[test]
fn ranges_to_a_known_wall_are_within_the_noise_model() {
    // A wall 2 m ahead, 4 m high and wide: every beam within +-60 deg of x hits it.
    let w = scene(&[([2.5, 0.0, 0.0], [0.5, 4.0, 4.0])]);
    let config = LidarConfig::default();
    let hits = line(&w, &config, 3);
    let on_wall: Vec<_> = hits.iter().filter(|(a, _)| a.abs() < 59.9f64.to_radians()).collect();
    assert_eq!(on_wall.len(), 479, "one return per 0.25 deg beam in +-59.75 deg");
    let sigma = config.range_noise_std_m;
    let mut sq = 0.0;
    for &&(a, r) in &on_wall {
        let expected = 2.0 / a.cos();
        assert!((r - expected).abs() < 5.0 * sigma, "beam {a}: {r} vs {expected}");
        sq += (r - expected).powi(2);
    }
    let rms = (sq / on_wall.len() as f64).sqrt();
    assert!((rms - sigma).abs() < 0.15 * sigma, "range noise rms {rms} vs {sigma}");
}

#[test]
fn flying_points_appear_at_depth_edges_and_nowhere_else() {
    // A post 2 m ahead (its top edge at 0.5 m) in front of a wall 5 m ahead.
    let w = scene(&[([2.25, 0.0, -2.5], [0.25, 2.0, 3.0]), ([5.5, 0.0, 0.0], [0.5, 20.0, 20.0])]);
    let config = LidarConfig { range_noise_std_m: 0.0, ..LidarConfig::default() };
    let edge = (0.5f64).atan2(2.0);
    let mut flying = 0;
    for seed in 0..20 {
        for (a, r) in line(&w, &config, seed) {
            // Within 1 mm: a beam whose two halves agree returns their mean range, a little off
            // the plane where the range changes fast with the angle.
            let on_post = (r * a.cos() - 2.0).abs() < 1e-3 || (r * a.sin() - 0.5).abs() < 1e-3;
            let on_wall = (r * a.cos() - 5.0).abs() < 1e-3;
            if !on_post && !on_wall && a.abs() < 1.0 {
                flying += 1;
                assert!((a - edge).abs() < 0.5f64.to_radians(), "a mixed return at {a} rad, far from the edge at {edge}");
                assert!(r > 2.0 && r < 5.0 / a.cos(), "a mixed return outside the two surfaces: {r}");
            }
        }
    }
    assert!(flying > 0, "no flying points at the edge in 20 lines");
}

#[test]
fn one_sweep_is_published_as_one_cloud_with_the_mount_pose() {
    let mut config = common::config();
    config.lidar.enabled = true;
    let (mut sim, _robot, frames) = common::standing(&config);
    let mut out = SimOutput::default();
    let mut clouds = Vec::new();
    for step in 2..=2000u64 {
        sim.step(&frames, &mut out);
        if out.cloud_ready {
            clouds.push((step, out.cloud.len, out.cloud.world_pose_sensor, out.cloud.points_sensor[..out.cloud.len as usize].to_vec()));
        }
    }
    // 40 lines a second, half a mount turn (one sweep) a second: a cloud every 1000 steps.
    assert_eq!(clouds.iter().map(|c| c.0).collect::<Vec<_>>(), vec![1000, 2000]);
    let (_, len, pose, points) = &clouds[1];
    println!("sweep: {len} points");
    assert!(*len > 15_000, "a sweep of 40 lines of 1081 beams gave only {len} points");
    let q = pose.orientation_xyzw;
    let sensor = Pose::from_parts(Vector::from(pose.position_m), Rotation::from_xyzw(q[0], q[1], q[2], q[3]));
    let base = *sim.world.bodies[sim.robot.bodies[0]].position();
    let mount = base * Pose::from_parts(Vector::from(config.lidar.mount_xyz_m), world::rpy(config.lidar.mount_rpy_rad));
    assert!((sensor.translation - mount.translation).length() < 1e-6, "cloud pose is not the mount's");
    // In the world, points are on the floor (within 5 sigma) or on the robot itself, but for
    // the flying points at the robot's own edges against the floor behind.
    let (mut floor, mut flying, mut sectors) = (0, 0, [0usize; 6]);
    for p in points {
        let wp = sensor * Vector::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        let local = base.inverse() * wp;
        let on_robot = local.x.abs() < 1.0 && local.y.abs() < 0.5 && local.z > -0.7 && local.z < 0.3;
        if !(wp.z.abs() < 0.06 || on_robot) {
            flying += 1;
        }
        if wp.z.abs() < 0.06 && !on_robot {
            floor += 1;
            // Azimuth about the robot's heading, in 30 deg sectors across the front half.
            let d = base.rotation.inverse() * (wp - sensor.translation);
            let az = d.y.atan2(d.x).to_degrees();
            if az.abs() < 90.0 {
                sectors[((az + 90.0) / 30.0) as usize] += 1;
            }
        }
    }
    println!("floor points {floor}, by front sector {sectors:?}, flying {flying}");
    assert!(flying * 100 < points.len(), "{flying} of {} points are on nothing", points.len());
    assert!(floor > 10_000, "only {floor} floor points");
    assert!(sectors.iter().all(|&n| n > 500), "the sweep does not cover the front: {sectors:?}");
}

#[test]
fn the_imu_at_rest_reads_gravity_and_no_rotation() {
    let mut config = common::config();
    config.imu = cairn_sim::config::ImuConfig {
        gyro_noise_rad_s: 0.0,
        gyro_bias_walk_rad_s_sqrt_s: 0.0,
        accel_noise_m_s2: 0.0,
        accel_bias_walk_m_s2_sqrt_s: 0.0,
        orientation_noise_rad: 0.0,
        ..Default::default()
    };
    let (mut sim, _robot, frames) = common::standing(&config);
    let mut out = SimOutput::default();
    for _ in 0..5000 {
        sim.step(&frames, &mut out);
    }
    let imu = out.imu;
    let gt = out.ground_truth;
    for (a, b) in imu.orientation_world_xyzw.iter().zip(&gt.world_pose_base.orientation_xyzw) {
        assert!((a - b).abs() < 1e-12, "orientation {:?} vs {:?}", imu.orientation_world_xyzw, gt.world_pose_base.orientation_xyzw);
    }
    let q = gt.world_pose_base.orientation_xyzw;
    let up_in_imu = Rotation::from_xyzw(q[0], q[1], q[2], q[3]).inverse() * Vector::new(0.0, 0.0, 9.81);
    let f = Vector::from(imu.linear_acceleration_imu_m_s2);
    assert!((f - up_in_imu).length() < 0.01, "specific force {f:?}, expected {up_in_imu:?}");
    assert!(Vector::from(imu.angular_velocity_imu_rad_s).length() < 1e-3);
}

#[test]
fn imu_noise_and_bias_walk_have_the_configured_size() {
    // Free fall in the void with no gravity: the truth is zero, the readings are the noise.
    let mut config = common::config();
    config.physics.gravity_m_s2 = 0.0;
    config.imu.gyro_noise_rad_s = 0.0;
    config.imu.gyro_bias_walk_rad_s_sqrt_s = 1e-3;
    config.imu.accel_noise_m_s2 = 0.05;
    config.imu.accel_bias_walk_m_s2_sqrt_s = 0.0;
    let robot = common::llama();
    let mut course = Course::flat(0.8);
    course.ground = None;
    let mut sim = Sim::new(&config, &robot, &course).unwrap();
    let mut out = SimOutput::default();
    let (mut gyro, mut accel_sq, mut n) = (Vec::new(), 0.0, 0.0);
    for k in 0..20_000 {
        sim.step(&[], &mut out);
        if k % 1000 == 999 {
            gyro.push(Vector::from(out.imu.angular_velocity_imu_rad_s));
        }
        if k > 0 {
            accel_sq += Vector::from(out.imu.linear_acceleration_imu_m_s2).length_squared();
            n += 3.0;
        }
    }
    let accel_rms = (accel_sq / n).sqrt();
    assert!((accel_rms - 0.05).abs() < 0.002, "accelerometer noise rms {accel_rms}");
    // Bias increments over 1 s: rms of 1e-3 rad/s (60 samples: within 30 %).
    let mut sq = 0.0;
    for w in gyro.windows(2) {
        sq += (w[1] - w[0]).length_squared();
    }
    let walk = (sq / (3.0 * (gyro.len() - 1) as f64)).sqrt();
    assert!((walk - 1e-3).abs() < 0.3e-3, "gyro bias walk {walk} rad/s per sqrt(s)");
}
