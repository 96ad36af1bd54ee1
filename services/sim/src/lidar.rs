//! The spinning LIDAR: a Hokuyo UTM-30LX-EW class line scanner (270 deg, 0.25 deg steps,
//! 40 lines/s, 0.1-30 m, range noise) on a mount turning about an axis that lies in the scan
//! plane. Beams fan out from the spin axis (angle 0) to +-fov/2, so the scanner's 90 deg blind
//! wedge points back along the axis and half a turn covers all but a 45 deg cone about it; the
//! default mount points the axis forward, so that cone is behind the sensor, inside the robot. Beams are ray-cast with parry (through rapier's
//! query pipeline) against everything in the world: terrain, objects and the robot itself.
//!
//! Mixed ("flying") points: a real beam has a footprint, and where it straddles a depth edge the
//! receiver sees both surfaces and reports a range between them. Each beam is cast at its centre
//! and at the two edges of its footprint (`+-beam_divergence_deg / 2`); when the edges differ
//! by more than `mixed_pixel_gap_m` and the centre is not midway between them (as it would be
//! on one surface seen at a grazing angle), the beam straddles a depth edge and the return is a
//! uniformly drawn mix of the two edge ranges.
//!
//! One sweep (half a mount turn) is published as one cloud. Its frame is the mount frame (not
//! spinning) at the sweep's last line, and each line's points are moved into it with the
//! robot's true motion between lines: the cloud is what a motion-compensated driver would give.
//! Owns the sweep buffer and the scan schedule; never reads the clock (steps come in).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;
use shared_types::{PointCloud, MAX_POINTS};

use crate::config::LidarConfig;
use crate::imu::gaussian;
use crate::world::{rpy, RobotPhysics};

/// The scanner's state.
#[derive(Clone, Debug)]
pub struct Lidar {
    config: LidarConfig,
    base_pose_mount: Pose,
    period_ns: u64,
    steps_per_line: u64,
    lines_per_sweep: u64,
    beam_angles: Vec<f64>,
    sweep_world: Vec<[f32; 4]>,
    lines: u64,
}

impl Lidar {
    /// A scanner stepped every `period_ns` of simulated time.
    pub fn new(config: &LidarConfig, period_ns: u64) -> Self {
        let line_period_ns = 1e9 / config.scans_per_s;
        let steps_per_line = ((line_period_ns / period_ns as f64).round() as u64).max(1);
        let sweep_s = 0.5 / config.mount_rev_per_s;
        let lines_per_sweep = ((sweep_s * config.scans_per_s).round() as u64).max(1);
        let n = (config.fov_deg / config.step_deg).round() as usize + 1;
        let half = config.fov_deg.to_radians() / 2.0;
        let beam_angles = (0..n).map(|i| -half + i as f64 * config.step_deg.to_radians()).collect();
        let base_pose_mount = Pose::from_parts(Vector::from(config.mount_xyz_m), rpy(config.mount_rpy_rad));
        Self { config: config.clone(), base_pose_mount, period_ns, steps_per_line, lines_per_sweep, beam_angles, sweep_world: Vec::with_capacity(MAX_POINTS), lines: 0 }
    }

    /// Beams per line.
    pub fn beams_per_line(&self) -> usize {
        self.beam_angles.len()
    }

    /// Lines per published sweep.
    pub fn lines_per_sweep(&self) -> u64 {
        self.lines_per_sweep
    }

    /// Simulated time of scan line `line` (1-based), s: lines are scanned every
    /// `steps_per_line` control steps, the first at the first such step. [`Lidar::step`] and
    /// the static sweeps of [`crate::scan`] both time their lines by this.
    pub fn line_time_s(&self, line: u64) -> f64 {
        (line * self.steps_per_line * self.period_ns) as f64 * 1e-9
    }

    /// World pose of the (non-spinning) mount frame for a base at `world_pose_base`.
    pub fn mount_pose(&self, world_pose_base: &Pose) -> Pose {
        *world_pose_base * self.base_pose_mount
    }

    /// The spinning sensor's pose at simulated time `t_s` for a mount at `mount`.
    pub fn sensor_pose(&self, mount: &Pose, t_s: f64) -> Pose {
        *mount * Pose::from_rotation(Rotation::from_rotation_z(std::f64::consts::TAU * self.config.mount_rev_per_s * t_s))
    }

    /// Called after every control step `step` (1-based); scans a line when one is due and returns
    /// true when that line completed a sweep, written to `cloud`.
    pub fn step(&mut self, world: &PhysicsWorld, robot: &RobotPhysics, rng: &mut ChaCha8Rng, step: u64, cloud: &mut PointCloud) -> bool {
        if !step.is_multiple_of(self.steps_per_line) {
            return false;
        }
        let t_s = self.line_time_s(step / self.steps_per_line);
        let mount = self.mount_pose(&robot.body_pose(world, 0));
        let sensor = self.sensor_pose(&mount, t_s);
        let mut line = std::mem::take(&mut self.sweep_world);
        self.scan_line(world, &sensor, rng, |p| line.push([p.x as f32, p.y as f32, p.z as f32, 1.0]));
        self.sweep_world = line;
        self.lines += 1;
        if !self.lines.is_multiple_of(self.lines_per_sweep) {
            return false;
        }
        let inv = mount.inverse();
        let n = self.sweep_world.len().min(MAX_POINTS);
        for (dst, src) in cloud.points_sensor.iter_mut().zip(&self.sweep_world[..n]) {
            let p = inv * Vector::new(f64::from(src[0]), f64::from(src[1]), f64::from(src[2]));
            *dst = [p.x as f32, p.y as f32, p.z as f32, src[3]];
        }
        cloud.len = n as u32;
        let q = mount.rotation;
        cloud.world_pose_sensor = shared_types::Pose { position_m: mount.translation.to_array(), orientation_xyzw: [q.x, q.y, q.z, q.w] };
        self.sweep_world.clear();
        true
    }

    /// Casts one line from `sensor` (beams in its x-z plane at angle `a` from its z axis, the
    /// spin axis: direction `(sin a, 0, cos a)`, `a` from -fov/2 to +fov/2) and hands each
    /// return's world point to `emit`.
    pub fn scan_line(&self, world: &PhysicsWorld, sensor: &Pose, rng: &mut ChaCha8Rng, mut emit: impl FnMut(Vector)) {
        let c = &self.config;
        let query = world.query_pipeline_with_filter(QueryFilter::default());
        let half_div = c.beam_divergence_deg.to_radians() / 2.0;
        let cast = |a: f64| {
            let dir = sensor.rotation * Vector::new(a.sin(), 0.0, a.cos());
            query.cast_ray(&Ray::new(sensor.translation, dir), c.range_max_m, true).map(|(_, t)| t)
        };
        for &a in &self.beam_angles {
            let (r1, rc, r2) = (cast(a - half_div), cast(a), cast(a + half_div));
            let range = match (r1, rc, r2) {
                // The halves of the footprint disagree and the centre is not between them as on
                // one tilted surface: a depth edge, and a mixed return somewhere between.
                (Some(x), Some(m), Some(y)) if (x - y).abs() > c.mixed_pixel_gap_m && (m - 0.5 * (x + y)).abs() > 0.25 * (x - y).abs() => {
                    let w: f64 = rng.random();
                    w * x + (1.0 - w) * y
                }
                (_, Some(m), _) => m,
                (Some(x), None, _) | (None, None, Some(x)) => x,
                (None, None, None) => continue,
            };
            let range = range + c.range_noise_std_m * gaussian(rng);
            if range < c.range_min_m || range > c.range_max_m {
                continue;
            }
            emit(sensor.translation + sensor.rotation * Vector::new(a.sin(), 0.0, a.cos()) * range);
        }
    }
}
