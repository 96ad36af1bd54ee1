//! Scan-to-map registration: each sweep, before it is integrated, is aligned with the map the
//! earlier sweeps built, so that the map stays in one frame while the estimator's drifts.
//!
//! Owns the map's offset from the estimator's frame: a point the estimator places at `p` lies
//! at `p + offset` in the map. The offset is a translation only: orientation is the IMU's,
//! whose roll and pitch are referenced to gravity and whose yaw moved under 0.2 deg over the
//! simulated rock-field walks, while leg odometry moved the base by centimetres (a slipping
//! foot, an anchor taken while it still compressed). Without it a sweep placed 2 cm off the
//! earlier ones averaged into their cells, blurred every edge, and a foot planned on a box
//! top's edge as mapped landed past it.
//!
//! Point-to-plane ICP (Chen and Medioni): each point of a subsample of the sweep is matched
//! to the nearest map cell within `match_radius_m` that has a normal, and the offset moves to
//! minimise the squared distances of the points to their cells' planes (Huber-weighted). A
//! floor alone says nothing of where the robot is along it: the offset moves only along the
//! directions at least `min_information_points` of matches constrain, damped by a prior on the
//! last offset (`prior_points`). A registration with too few matches, or one that would move
//! the offset more than `max_step_m` in one sweep (a wrong match, not drift), is refused and
//! the offset kept.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

use crate::cell_map::CellMap;
use crate::config_check::{check_range, PerceptionConfigError};

/// The registration's settings (`[localise]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocaliseConfig {
    /// Register sweeps at all. Default true; false places each sweep with its pose alone.
    pub enabled: bool,
    /// Points of a sweep matched, at most (a low-discrepancy subsample). Default 3000.
    pub max_points: usize,
    /// A point matches the nearest cell with a normal within this, m. Default 0.05: more
    /// than the leg odometry drifts between sweeps a second apart.
    pub match_radius_m: f64,
    /// Matches farther than this from their cell's plane are left out, m. Default 0.03.
    pub max_residual_m: f64,
    /// Residuals beyond this weigh less (Huber), m. Default 0.01 (a few noise sigmas).
    pub huber_m: f64,
    /// Gauss-Newton iterations, at most. Default 8.
    pub max_iterations: u32,
    /// Fewer matches than this refuse the registration. Default 300.
    pub min_matches: usize,
    /// Weight of the prior on the last offset, in matched points. Default 30.
    pub prior_points: f64,
    /// The offset moves only along directions at least this many points' worth of matches
    /// constrain (the eigenvalues of the sum of the matched planes' normal products). Default
    /// 50: over the gym platform's sweeps the matches fixed height with about 1800 points'
    /// worth, the walking direction with 40-150, and across it with 6-12 (the blocks' sides
    /// seen edge-on): held only by the prior, the offset wandered 3 cm sideways while the
    /// estimate drifted under 1 cm, and the walks fell off the blocks' edges.
    pub min_information_points: f64,
    /// The offset moves at most this far in one sweep, m; more refuses the registration.
    /// Default 0.1.
    pub max_step_m: f64,
    /// The offset moves only when a sweep puts it farther than this from where it is, m.
    /// Default 0.005: sweeps from exactly known poses registered up to 4 mm off (matches at
    /// edges pull towards the face seen), and with 2 mm those steps added up to 8 mm over the
    /// static rock-field sweeps, blurring the box tops under 90 % coverage; a still robot's
    /// repeated sweeps moved it by 0.5 mm, refitting every cell along an edge for nothing.
    /// Drift that adds up a millimetre a sweep is taken up when it reaches this.
    pub min_step_m: f64,
}

impl Default for LocaliseConfig {
    fn default() -> Self {
        Self { enabled: true, max_points: 3000, match_radius_m: 0.05, max_residual_m: 0.03, huber_m: 0.01, max_iterations: 8, min_matches: 300, prior_points: 30.0, min_information_points: 50.0, max_step_m: 0.1, min_step_m: 0.005 }
    }
}

impl LocaliseConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("localise.max_points", self.max_points as f64, 10.0, 1.0e6)?;
        check_range("localise.match_radius_m", self.match_radius_m, 0.005, 0.5)?;
        check_range("localise.max_residual_m", self.max_residual_m, 0.001, 0.5)?;
        check_range("localise.huber_m", self.huber_m, 1.0e-4, 0.5)?;
        check_range("localise.max_iterations", f64::from(self.max_iterations), 1.0, 100.0)?;
        check_range("localise.min_matches", self.min_matches as f64, 3.0, 1.0e6)?;
        check_range("localise.prior_points", self.prior_points, 0.0, 1.0e6)?;
        check_range("localise.min_information_points", self.min_information_points, 0.0, 1.0e6)?;
        check_range("localise.max_step_m", self.max_step_m, 0.001, 10.0)?;
        check_range("localise.min_step_m", self.min_step_m, 0.0, self.max_step_m)
    }
}

/// What registering one sweep did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Registration {
    /// Points matched in the last iteration.
    pub matched: usize,
    /// Iterations run.
    pub iterations: u32,
    /// RMS distance of the matched points to their planes after the last iteration, m.
    pub rms_m: f64,
    /// How far the sweep put the offset from where it was, m (moved when at least
    /// `min_step_m` and not refused).
    pub step_m: f64,
    /// Why the offset was kept, if it was.
    pub refused: Option<RegistrationRefused>,
}

/// Why a registration left the offset as it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RegistrationRefused {
    /// Registration is off (in the config or for this sweep), or the map is empty (the first
    /// sweep defines the map's frame).
    NotRun,
    /// Fewer matches than `min_matches`.
    TooFewMatches,
    /// The offset would move more than `max_step_m`.
    StepTooLarge,
}

/// The registration's state: the offset, and buffers reused from sweep to sweep.
#[derive(Debug, Clone)]
pub struct Localiser {
    config: LocaliseConfig,
    offset_m: Vector3<f64>,
    around: Vec<u32>,
}

impl Localiser {
    /// A localiser with `config` and no offset.
    pub fn new(config: &LocaliseConfig) -> Self {
        Self { config: *config, offset_m: Vector3::zeros(), around: Vec::new() }
    }

    /// The map's offset from the estimator's frame (map = estimator + offset), m.
    pub fn offset_m(&self) -> Vector3<f64> {
        self.offset_m
    }

    /// Aligns `points_m` (the estimator's frame, filtered) with `map`, updating the offset.
    pub fn register(&mut self, map: &CellMap, points_m: &[Vector3<f32>]) -> Registration {
        let c = self.config;
        let mut out = Registration::default();
        if !c.enabled || map.is_empty() || points_m.is_empty() {
            out.refused = Some(RegistrationRefused::NotRun);
            return out;
        }
        // A low-discrepancy pick (point k when frac(k / golden ratio) is under the share):
        // an even stride over a scanner's interleaved rings would keep some rings only.
        let share = (c.max_points as f64 / points_m.len() as f64).min(1.0);
        let picked = |k: usize| (k as f64 * 0.618_033_988_749_895).fract() < share;
        let mut offset = self.offset_m;
        for _ in 0..c.max_iterations {
            out.iterations += 1;
            let (mut h, mut g) = (Matrix3::identity() * c.prior_points, (offset - self.offset_m) * c.prior_points);
            let (mut matched, mut sq) = (0usize, 0.0);
            for p in points_m.iter().enumerate().filter(|(k, _)| picked(*k)).map(|(_, p)| p) {
                let q = p.cast::<f64>() + offset;
                let Some((n, r)) = nearest_plane(map, &q, &c, &mut self.around) else { continue };
                let w = if r.abs() <= c.huber_m { 1.0 } else { c.huber_m / r.abs() };
                h += n * n.transpose() * w;
                g += n * (w * r);
                matched += 1;
                sq += r * r;
            }
            out.matched = matched;
            out.rms_m = (sq / matched.max(1) as f64).sqrt();
            if matched < c.min_matches {
                out.refused = Some(RegistrationRefused::TooFewMatches);
                return out;
            }
            let Some(delta) = h.cholesky().map(|ch| -ch.solve(&g)) else { break };
            let delta = observed_part(&(h - Matrix3::identity() * c.prior_points), &delta, c.min_information_points);
            offset += delta;
            if delta.norm() < 1.0e-4 {
                break;
            }
        }
        let step = (offset - self.offset_m).norm();
        if step > c.max_step_m {
            out.refused = Some(RegistrationRefused::StepTooLarge);
            return out;
        }
        out.step_m = step;
        if step >= c.min_step_m {
            self.offset_m = offset;
        }
        out
    }
}

/// The part of `delta` along the directions the matches constrain: the eigenvectors of
/// `information` (the matches' normal products, in points' worth) whose eigenvalue is at least
/// `min_points`.
fn observed_part(information: &Matrix3<f64>, delta: &Vector3<f64>, min_points: f64) -> Vector3<f64> {
    let e = information.symmetric_eigen();
    (0..3).filter(|&i| e.eigenvalues[i] >= min_points).map(|i| e.eigenvectors.column(i).into_owned()).map(|v| v * v.dot(delta)).sum()
}

/// The unit normal of the nearest cell with a normal around `q` (map frame) and `q`'s signed
/// distance from that cell's plane, when within the match radius and residual (`around` is
/// scratch).
fn nearest_plane(map: &CellMap, q: &Vector3<f64>, config: &LocaliseConfig, around: &mut Vec<u32>) -> Option<(Vector3<f64>, f64)> {
    let qf = q.cast::<f32>();
    map.neighbours(&qf, config.match_radius_m as f32, around);
    let d2 = |c: &crate::cell_map::Cell| (c.mean_world_m - qf).norm_squared();
    let best = around.iter().map(|&i| map.cell(i)).filter(|cell| cell.normal_ok).min_by(|a, b| d2(a).total_cmp(&d2(b)))?;
    let n = best.normal_world.cast::<f64>();
    let r = n.dot(&(q - best.mean_world_m.cast::<f64>()));
    let near = d2(best) <= (config.match_radius_m * config.match_radius_m) as f32;
    (near && r.abs() <= config.max_residual_m).then_some((n, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell_map::MapConfig;
    use crate::normals::{update_normals, NormalConfig};

    /// A floor with two walls at right angles (x = 1, y = 1) and a box step, 1 cm apart.
    fn corner_scene() -> Vec<Vector3<f32>> {
        let mut pts = Vec::new();
        for i in 0..100 {
            for j in 0..100 {
                let (a, b) = (i as f32 * 0.01, j as f32 * 0.01);
                pts.push(Vector3::new(a, b, 0.0));
                if j < 40 {
                    pts.push(Vector3::new(1.0, a, b));
                    pts.push(Vector3::new(a, 1.0, b));
                }
            }
        }
        pts
    }

    fn mapped(points: &[Vector3<f32>]) -> CellMap {
        let mut map = CellMap::new(&MapConfig::default());
        let sensor = Vector3::new(0.3, 0.3, 1.0);
        map.integrate(points, &sensor);
        let changed = map.take_changed();
        let mut refitted = Vec::new();
        update_normals(&mut map, &changed, &sensor, &NormalConfig::default(), &mut refitted);
        map
    }

    #[test]
    fn a_shifted_sweep_of_a_corner_is_brought_back_onto_the_map() {
        let scene = corner_scene();
        let map = mapped(&scene);
        let drift = Vector3::new(0.021, -0.017, 0.012);
        let drifted: Vec<_> = scene.iter().map(|p| p - drift.cast::<f32>()).collect();
        let mut l = Localiser::new(&LocaliseConfig::default());
        let r = l.register(&map, &drifted);
        assert_eq!(r.refused, None, "{r:?}");
        assert!((l.offset_m() - drift).norm() < 0.003, "offset {:?} against the drift {drift:?} ({r:?})", l.offset_m());
    }

    #[test]
    fn along_a_bare_floor_the_offset_moves_only_vertically() {
        let floor: Vec<_> = corner_scene().into_iter().filter(|p| p.z == 0.0).collect();
        let map = mapped(&floor);
        let drifted: Vec<_> = floor.iter().map(|p| p + Vector3::new(0.02, 0.02, -0.01)).collect();
        let mut l = Localiser::new(&LocaliseConfig::default());
        let r = l.register(&map, &drifted);
        assert_eq!(r.refused, None, "{r:?}");
        let o = l.offset_m();
        assert!((o.z - 0.01).abs() < 0.002, "the floor's height is observed: {o:?}");
        assert!(o.xy().norm() < 1e-3, "nothing says where along the floor: {o:?}");
    }

    #[test]
    fn a_direction_few_matches_constrain_is_held() {
        // The floor and the x = 1 wall, and a 10 x 10 cm patch of a y = 1 wall: a few points
        // worth across, under the gate.
        let scene: Vec<_> = corner_scene().into_iter().filter(|p| p.z == 0.0 || p.x == 1.0 || (p.x < 0.1 && p.z < 0.1)).collect();
        let map = mapped(&scene);
        let drift = Vector3::new(0.02, 0.02, 0.01);
        let mut l = Localiser::new(&LocaliseConfig::default());
        let r = l.register(&map, &scene.iter().map(|p| p - drift.cast::<f32>()).collect::<Vec<_>>());
        assert_eq!(r.refused, None, "{r:?}");
        let o = l.offset_m();
        assert!((o.x - drift.x).abs() < 0.003 && (o.z - drift.z).abs() < 0.003, "along the wall's and the floor's normals: {o:?}");
        assert!(o.y.abs() < 1e-4, "across, held: {o:?}");
    }

    #[test]
    fn a_sweep_that_agrees_with_the_map_within_the_dead_band_moves_nothing() {
        let scene = corner_scene();
        let map = mapped(&scene);
        let mut l = Localiser::new(&LocaliseConfig::default());
        let r = l.register(&map, &scene.iter().map(|p| p + Vector3::new(0.0, 0.0, 0.001)).collect::<Vec<_>>());
        assert!(r.refused.is_none() && r.step_m > 5e-4 && r.step_m < 0.002, "{r:?}");
        assert_eq!(l.offset_m(), Vector3::zeros());
    }

    #[test]
    fn no_map_too_few_matches_or_a_jump_keep_the_offset() {
        let scene = corner_scene();
        let mut l = Localiser::new(&LocaliseConfig::default());
        assert_eq!(l.register(&CellMap::new(&MapConfig::default()), &scene).refused, Some(RegistrationRefused::NotRun));
        let map = mapped(&scene);
        let far: Vec<_> = scene.iter().map(|p| p + Vector3::new(5.0, 5.0, 0.0)).collect();
        assert_eq!(l.register(&map, &far).refused, Some(RegistrationRefused::TooFewMatches));
        let config = LocaliseConfig { max_step_m: 0.005, min_step_m: 0.001, ..LocaliseConfig::default() };
        let mut l = Localiser::new(&config);
        let shifted: Vec<_> = scene.iter().map(|p| p + Vector3::new(0.0, 0.0, 0.02)).collect();
        assert_eq!(l.register(&map, &shifted).refused, Some(RegistrationRefused::StepTooLarge));
        assert_eq!(l.offset_m(), Vector3::zeros());
    }
}
