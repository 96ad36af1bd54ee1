//! Static LIDAR sweeps of a course's terrain, without a robot: the synthetic clouds that
//! perception is measured on (issue 15), and the visibility queries the measurement needs.
//!
//! Owns a terrain-only rapier world ([`TerrainScene`], built by [`crate::world::add_terrain`]
//! as the simulator builds its own) and the static sweep schedule. The beams are the
//! simulator's own: [`Lidar::scan_line`] with its range noise and mixed ("flying") returns at
//! depth edges, each line's spin angle from [`Lidar::sensor_pose`] at [`Lidar::line_time_s`],
//! so a sweep here is the sweep [`Lidar::step`] publishes with the mount held still: half a
//! mount turn of lines, the points in the mount frame (not spinning), the mount's world pose as
//! the cloud's pose. The spindle turns on from one mount's sweep to the next (sweep `i` scans
//! lines `i n + 1` to `(i + 1) n`), as it does while the robot walks, so successive sweeps'
//! lines interleave; one ChaCha8 stream seeded once draws the noise of all sweeps in order, so
//! the result is a function of the seed.
//!
//! Also: where the terrain is ([`TerrainScene::distance_to_terrain_m`]), whether a straight
//! ray from a sensor reaches a point ([`TerrainScene::reaches`]), and mount poses spaced along
//! a line over a course ([`mounts_along`]).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::*;
use shared_types::MAX_POINTS;

use cairn_runtime::config::ConfigValueError;

use crate::config::{LidarConfig, SimConfig};
use crate::course::Course;
use crate::lidar::Lidar;
use crate::world::{self, WorldBuildError};

/// Most beams one static sweep may cast (lines x beams per line): 16 full clouds. The default
/// scanner casts 40 x 1081 = 43 240; the bound keeps a mistyped spin rate from casting for hours.
pub const MAX_SWEEP_BEAMS: u64 = 16 * MAX_POINTS as u64;

/// One static sweep: what [`Lidar::step`] would publish with the mount held still.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// World pose of the (non-spinning) mount frame, the frame of the points.
    pub world_pose_sensor: shared_types::Pose,
    /// Returns `[x, y, z, intensity]` in the mount frame, m (intensity 1, as the simulator's);
    /// at most [`MAX_POINTS`], as a published cloud.
    pub points_sensor: Vec<[f32; 4]>,
}

/// Why a static scan (or a scene for one) could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    /// The LIDAR configuration is invalid (the key named, `lidar.<key>`).
    #[error("{}: {}", .0.key, .0.message)]
    Config(ConfigValueError),
    /// One sweep would cast more beams than [`MAX_SWEEP_BEAMS`].
    #[error("one sweep casts {beams} beams (lines_per_sweep x beams per line), at most {max}: check lidar.mount_rev_per_s and lidar.scans_per_s")]
    SweepTooLarge {
        /// Beams the sweep would cast.
        beams: u64,
        /// [`MAX_SWEEP_BEAMS`].
        max: u64,
    },
    /// The course's terrain could not be built.
    #[error(transparent)]
    World(#[from] WorldBuildError),
    /// A mount pose with a non-finite position or a quaternion that is not unit length.
    #[error("mount {index}: position must be finite and orientation a unit quaternion")]
    BadMount {
        /// Index in the mounts given.
        index: usize,
    },
    /// A non-finite argument, or a length that is not positive.
    #[error("{what}: {value} (must be finite, and a length positive)")]
    BadArgument {
        /// Which argument.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// A course's terrain alone, as rapier colliders that can be ray cast and queried.
pub struct TerrainScene {
    world: PhysicsWorld,
}

impl TerrainScene {
    /// The terrain of `course`, built as the simulator builds it.
    pub fn new(course: &Course) -> Result<Self, ScanError> {
        let mut world = PhysicsWorld::new();
        world::add_terrain(&mut world, course)?;
        // Collision detection with no time passing: the colliders become queryable (as Sim::new).
        world.integration_parameters.dt = 0.0;
        world.step();
        Ok(Self { world })
    }

    /// The rapier world (terrain colliders only).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// One static sweep per mount (module docs); `mounts_world` are world poses of the
    /// non-spinning mount frame, the spin axis its z.
    pub fn scan(&self, lidar: &LidarConfig, mounts_world: &[Pose], seed: u64) -> Result<Vec<Sweep>, ScanError> {
        lidar.validate().map_err(ScanError::Config)?;
        for (index, m) in mounts_world.iter().enumerate() {
            let finite = m.translation.is_finite() && m.rotation.is_finite();
            if !finite || (m.rotation.length() - 1.0).abs() > 1e-6 {
                return Err(ScanError::BadMount { index });
            }
        }
        let scanner = Lidar::new(lidar, SimConfig::default().control_period_ns);
        let beams = scanner.lines_per_sweep().saturating_mul(scanner.beams_per_line() as u64);
        if beams > MAX_SWEEP_BEAMS {
            return Err(ScanError::SweepTooLarge { beams, max: MAX_SWEEP_BEAMS });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = scanner.lines_per_sweep();
        let sweeps = mounts_world
            .iter()
            .enumerate()
            .map(|(i, mount)| {
                let inv = mount.inverse();
                let mut points_sensor = Vec::with_capacity(MAX_POINTS.min(beams as usize));
                // The spindle turns on from sweep to sweep, as it does while the robot walks.
                for line in i as u64 * n + 1..=(i as u64 + 1) * n {
                    let sensor = scanner.sensor_pose(mount, scanner.line_time_s(line));
                    scanner.scan_line(&self.world, &sensor, &mut rng, |p| {
                        let q = inv * p;
                        points_sensor.push([q.x as f32, q.y as f32, q.z as f32, 1.0]);
                    });
                }
                // A published cloud holds at most MAX_POINTS (Lidar::step truncates alike).
                points_sensor.truncate(MAX_POINTS);
                let r = mount.rotation;
                Sweep { world_pose_sensor: shared_types::Pose { position_m: mount.translation.to_array(), orientation_xyzw: [r.x, r.y, r.z, r.w] }, points_sensor }
            })
            .collect();
        Ok(sweeps)
    }

    /// Distance from `p_world` to the nearest terrain surface, m, when one is within
    /// `max_dist_m` (inside a solid counts by its distance to the surface too).
    pub fn distance_to_terrain_m(&self, p_world: [f64; 3], max_dist_m: f64) -> Option<f64> {
        let p = Vector::from(p_world);
        if !p.is_finite() {
            return None;
        }
        let query = self.world.query_pipeline_with_filter(world::terrain_only());
        query.project_point(p, max_dist_m, false).map(|(_, proj)| (proj.point - p).length())
    }

    /// True when a straight ray from `sensor_world` towards `p_world` meets no terrain before
    /// it is within `tolerance_m` of the point: the point is in the sensor's line of sight.
    /// False for non-finite input.
    pub fn reaches(&self, sensor_world: [f64; 3], p_world: [f64; 3], tolerance_m: f64) -> bool {
        let (s, p) = (Vector::from(sensor_world), Vector::from(p_world));
        let d = p - s;
        let dist = d.length();
        if !(s.is_finite() && p.is_finite() && tolerance_m.is_finite()) {
            return false;
        }
        if dist <= tolerance_m {
            return true;
        }
        let query = self.world.query_pipeline_with_filter(world::terrain_only());
        match query.cast_ray(&Ray::new(s, d / dist), dist, true) {
            Some((_, t)) => t >= dist - tolerance_m,
            None => true,
        }
    }

    /// The top of the terrain under (x, y), m; `None` over the void.
    pub fn height_m(&self, x: f64, y: f64) -> Option<f64> {
        world::terrain_height(&self.world, x, y, 100.0)
    }
}

/// One static sweep per mount of `course`'s terrain with the simulator's LIDAR model (module
/// docs), deterministic for `seed`. Builds the terrain each call; to scan a course again, keep
/// a [`TerrainScene`].
pub fn scan_course(course: &Course, lidar: &LidarConfig, mounts_world: &[Pose], seed: u64) -> Result<Vec<Sweep>, ScanError> {
    TerrainScene::new(course)?.scan(lidar, mounts_world, seed)
}

/// Mount poses on the straight line from `from_xy` to `to_xy` (a course's start and goal,
/// say), the first at `from_xy`, then every `spacing_m` short of `to_xy`, each `height_m`
/// above the terrain under it, its spin axis level and pointing along the line (the robot's
/// mount pitched as [`LidarConfig::mount_rpy_rad`]'s default). The robot carries its LIDAR
/// about 0.8 m above the ground (base 0.6 m, mount 0.2 m above it).
pub fn mounts_along(scene: &TerrainScene, from_xy: [f64; 2], to_xy: [f64; 2], height_m: f64, spacing_m: f64) -> Result<Vec<Pose>, ScanError> {
    for (what, value) in [("height_m", height_m), ("spacing_m", spacing_m)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ScanError::BadArgument { what, value });
        }
    }
    for (what, xy) in [("from_xy", from_xy), ("to_xy", to_xy)] {
        if let Some(&value) = xy.iter().find(|v| !v.is_finite()) {
            return Err(ScanError::BadArgument { what, value });
        }
    }
    let (dx, dy) = (to_xy[0] - from_xy[0], to_xy[1] - from_xy[1]);
    let length = dx.hypot(dy);
    let yaw = if length > 0.0 { dy.atan2(dx) } else { 0.0 };
    let rotation = Rotation::from_rotation_z(yaw) * Rotation::from_rotation_y(std::f64::consts::FRAC_PI_2);
    let count = (length / spacing_m).ceil().max(1.0) as usize;
    let mounts = (0..count)
        .map(|i| {
            let f = if length > 0.0 { i as f64 * spacing_m / length } else { 0.0 };
            let (x, y) = (from_xy[0] + f * dx, from_xy[1] + f * dy);
            let ground = scene.height_m(x, y).unwrap_or(0.0);
            Pose::from_parts(Vector::new(x, y, ground + height_m), rotation)
        })
        .collect();
    Ok(mounts)
}

#[cfg(test)]
#[path = "scan_tests.rs"]
mod tests;
