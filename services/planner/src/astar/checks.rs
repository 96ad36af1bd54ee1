//! `safeStep` (paper section 4.2): the checks a candidate step passes before it enters the
//! graph, and [`check_plan`], the same checks run over a finished plan.
//!
//! A step moves quadrant `q` from its foothold in the parent stance to a projected foothold
//! and turns the body to a new yaw. Checks, cheapest first (the first failing one is the
//! reason): the foothold's distance inside its polygon, the surface incline, the height
//! change, the step's length, reach and sideways displacement (the lateral limit shrinks
//! linearly with the height change), the yaw change, the width (offset from the X-Gait vertex
//! around the parent stance's centre), the clearance from the other feet, the new stance's
//! deviation from the X-Gait rectangle, the cliff rule (no terrain higher than the cliff
//! height within the cliff distance of the foothold), the riser rule (the same for the foot
//! itself: no terrain a few centimetres above the sole within the foot's radius and a
//! margin; the leg rule has no foot), the body box against the terrain, and
//! last the thigh and shin capsules of every leg of the new stance against the terrain height
//! field (the controller's rule, [`LegClearance`]); a leg whose terrain neighbourhood is no
//! higher than its foot skips the sampled test (its capsules are above the sole).

use nalgebra::{Rotation2, Vector2};

use cairn_robots::leg_clearance::{terrain_gap_m, Capsule, LegCapsulesError};

use super::config::AstarConfig;
use super::stance::{centre_xy, mean_z, wrap_angle, Feet, StepModel};
use super::PlannedStep;
use crate::regions::Projection;
use crate::terrain_model::TerrainModel;
use crate::xgait::{is_left, LEGS};

/// A `safeStep` check, by the reason it gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepCheck {
    /// No region under the foothold, or none the foothold could be moved inside.
    Projection,
    /// The foothold is nearer its polygon's edge than the minimum.
    EdgeMargin,
    /// The surface is too steep.
    Incline,
    /// The foot's height change is too large.
    HeightChange,
    /// The step is too long or too short along the body.
    StepLength,
    /// The step is further than the reach.
    StepReach,
    /// The step's sideways displacement is over its (height-dependent) limit.
    StepLateral,
    /// The body yaw change is out of range.
    StepYaw,
    /// The foothold is too far in or out from its X-Gait vertex.
    StepWidth,
    /// The foothold is too near another foot.
    FootClearance,
    /// A foot of the new stance is too far from its X-Gait vertex.
    XGaitDeviation,
    /// The foothold is at the bottom of a cliff.
    Cliff,
    /// The foot itself would touch a riser next to the foothold.
    Riser,
    /// The body box would touch the terrain.
    BodyCollision,
    /// A thigh or shin would touch the terrain.
    LegCollision,
    /// A leg cannot reach its foothold from the body pose.
    LegReach,
}

impl StepCheck {
    /// Every check, in [`Self::index`] order.
    pub const ALL: [StepCheck; 16] = [
        StepCheck::Projection,
        StepCheck::EdgeMargin,
        StepCheck::Incline,
        StepCheck::HeightChange,
        StepCheck::StepLength,
        StepCheck::StepReach,
        StepCheck::StepLateral,
        StepCheck::StepYaw,
        StepCheck::StepWidth,
        StepCheck::FootClearance,
        StepCheck::XGaitDeviation,
        StepCheck::Cliff,
        StepCheck::Riser,
        StepCheck::BodyCollision,
        StepCheck::LegCollision,
        StepCheck::LegReach,
    ];

    /// The check's index in [`Self::ALL`].
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|&c| c == self).unwrap_or(0)
    }
}

/// What a passed step measured, for its edge cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepMeasure {
    /// Foot travel in x-y, m.
    pub distance_m: f64,
    /// Body yaw change, rad.
    pub yaw_change_rad: f64,
    /// Foot height change, m.
    pub height_change_m: f64,
    /// The moved foot's distance from its X-Gait vertex in the new stance, m.
    pub xgait_deviation_m: f64,
}

/// Checks the step of quadrant `q` from stance `parent` (body yaw `parent_yaw_rad`) to
/// `foothold` with body yaw `yaw_rad` (module docs); the measure or the first failing check.
#[allow(clippy::too_many_arguments)]
pub fn safe_step(config: &AstarConfig, map: &dyn TerrainModel, model: &mut StepModel, parent: &Feet, parent_yaw_rad: f64, q: usize, foothold: &Projection, yaw_rad: f64) -> Result<StepMeasure, StepCheck> {
    let f = foothold.point_world_m;
    if foothold.distance_inside_m < config.min_inside_m - 1e-9 {
        return Err(StepCheck::EdgeMargin);
    }
    if foothold.normal_world.z < config.max_surface_incline_rad.cos() {
        return Err(StepCheck::Incline);
    }
    let dz = f.z - parent[q].z;
    if dz.abs() > config.max_step_height_change_m {
        return Err(StepCheck::HeightChange);
    }
    let to_body = Rotation2::new(-yaw_rad);
    let d = to_body * (f.xy() - parent[q].xy());
    if d.x < config.min_step_length_m || d.x > config.max_step_length_m {
        return Err(StepCheck::StepLength);
    }
    if d.norm() > config.max_step_reach_m {
        return Err(StepCheck::StepReach);
    }
    let lateral_limit = config.max_step_lateral_m * (1.0 - dz.abs() / config.max_step_height_change_m).max(0.0);
    if d.y.abs() > lateral_limit + 1e-9 {
        return Err(StepCheck::StepLateral);
    }
    let side = if is_left(q) { 1.0 } else { -1.0 };
    let yaw_change = wrap_angle(yaw_rad - parent_yaw_rad);
    if yaw_change * side < config.min_step_yaw_rad - 1e-9 || yaw_change * side > config.max_step_yaw_rad + 1e-9 {
        return Err(StepCheck::StepYaw);
    }
    let nominal = model.vertex_world(centre_xy(parent), yaw_rad, q);
    let width = (to_body * (f.xy() - nominal)).y * side;
    if width < config.min_step_width_m - 1e-9 || width > config.max_step_width_m + 1e-9 {
        return Err(StepCheck::StepWidth);
    }
    let mut feet = *parent;
    feet[q] = f;
    if (0..LEGS).any(|k| k != q && (feet[k].xy() - f.xy()).norm() < config.min_foot_clearance_m) {
        return Err(StepCheck::FootClearance);
    }
    let deviation = model.xgait_deviation(&feet, yaw_rad);
    if deviation.iter().any(|&e| e > config.max_xgait_deviation_m) {
        return Err(StepCheck::XGaitDeviation);
    }
    let r = Vector2::repeat(config.cliff_distance_m);
    if map.max_height_in_box(f.xy() - r, f.xy() + r).is_some_and(|h| h > f.z + config.cliff_height_m) {
        return Err(StepCheck::Cliff);
    }
    let r = Vector2::repeat(config.riser_distance_m);
    if map.max_height_in_box(f.xy() - r, f.xy() + r).is_some_and(|h| h > f.z + config.riser_height_m) {
        return Err(StepCheck::Riser);
    }
    body_clear(config, map, model, &feet, yaw_rad)?;
    legs_clear(config, map, model, &feet, yaw_rad)?;
    Ok(StepMeasure { distance_m: (f.xy() - parent[q].xy()).norm(), yaw_change_rad: yaw_change, height_change_m: dz, xgait_deviation_m: deviation[q] })
}

/// The body box's footprint (its x-y bounding box, conservative) against the terrain.
fn body_clear(config: &AstarConfig, map: &dyn TerrainModel, model: &StepModel, feet: &Feet, yaw_rad: f64) -> Result<(), StepCheck> {
    let (base, _) = model.body_pose(feet, yaw_rad);
    let rot = Rotation2::new(yaw_rad);
    let (hx, hy) = (0.5 * config.body_length_m, 0.5 * config.body_width_m);
    let corners = [(hx, hy), (hx, -hy), (-hx, hy), (-hx, -hy)].map(|(x, y)| base.xy() + rot * Vector2::new(x, y));
    let (mut lo, mut hi) = (corners[0], corners[0]);
    for c in &corners {
        lo = lo.inf(c);
        hi = hi.sup(c);
    }
    let limit = mean_z(feet) + config.body_ground_clearance_m;
    match map.max_height_in_box(lo, hi) {
        Some(h) if h > limit => Err(StepCheck::BodyCollision),
        _ => Ok(()),
    }
}

/// The x-y half-size of the box around a foot that holds its leg's capsules, m (LLAMA: hip
/// and knee within about 0.3 m of the foot in x-y).
const LEG_NEIGHBOURHOOD_M: f64 = 0.5;

/// Length of the capsule pieces the terrain is tested against separately, m.
const CAPSULE_PIECE_M: f64 = 0.06;

/// Every leg's thigh and shin against the terrain (module docs).
fn legs_clear(config: &AstarConfig, map: &dyn TerrainModel, model: &mut StepModel, feet: &Feet, yaw_rad: f64) -> Result<(), StepCheck> {
    let (base, orientation) = model.body_pose(feet, yaw_rad);
    let terrain = |x: f64, y: f64| map.height_at(Vector2::new(x, y)).unwrap_or(f64::NEG_INFINITY);
    for (k, foot) in feet.iter().enumerate() {
        // Nothing within half a metre rises above the sole: the capsules, above the sole,
        // are clear without inverse kinematics.
        let near = Vector2::repeat(LEG_NEIGHBOURHOOD_M);
        if map.max_height_in_box(foot.xy() - near, foot.xy() + near).is_none_or(|h| h <= foot.z + 1e-6) {
            continue;
        }
        let capsules = match model.legs.capsules_for_foothold(k, foot, &base, &orientation) {
            Ok(c) => c,
            Err(LegCapsulesError::Unreachable(_) | LegCapsulesError::UnknownLeg(_) | LegCapsulesError::Configuration(_)) => return Err(StepCheck::LegReach),
        };
        // A capsule is the union of the capsules along pieces of its axis: only the pieces
        // the terrain may reach are sampled.
        for c in [capsules.thigh, capsules.shin] {
            let pieces = ((c.b_world_m - c.a_world_m).norm() / CAPSULE_PIECE_M).ceil().max(1.0) as usize;
            for k in 0..pieces {
                let at = |t: f64| c.a_world_m + (c.b_world_m - c.a_world_m) * t;
                let piece = Capsule { a_world_m: at(k as f64 / pieces as f64), b_world_m: at((k + 1) as f64 / pieces as f64), radius_m: c.radius_m };
                if capsule_may_touch(map, &piece, config.min_leg_clearance_m) && terrain_gap_m(&piece, &terrain, config.leg_clearance_resolution_m, config.min_leg_clearance_m) < config.min_leg_clearance_m {
                    return Err(StepCheck::LegCollision);
                }
            }
        }
    }
    Ok(())
}

/// Whether the terrain within `margin_m` of `c`'s x-y bounding box may come within `margin_m`
/// of its underside (false: certainly clear, the sampled test is skipped).
fn capsule_may_touch(map: &dyn TerrainModel, c: &Capsule, margin_m: f64) -> bool {
    let lo = c.a_world_m.inf(&c.b_world_m).xy() - Vector2::repeat(c.radius_m + margin_m);
    let hi = c.a_world_m.sup(&c.b_world_m).xy() + Vector2::repeat(c.radius_m + margin_m);
    let lowest = c.a_world_m.z.min(c.b_world_m.z) - c.radius_m;
    map.max_height_in_box(lo, hi).is_some_and(|h| h > lowest - margin_m)
}

/// A plan's step that fails a check.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepViolation {
    /// Step `index` fails `check`.
    #[error("step {index} fails {check:?}")]
    Check {
        /// The step's index in the plan.
        index: usize,
        /// The failed check.
        check: StepCheck,
    },
    /// Step `index`'s touchdown is not where the regions put it (not on the highest region,
    /// or its height or normal differ by more than 1 mm or 1e-6).
    #[error("step {index} is not on the highest region under it")]
    NotOnRegion {
        /// The step's index in the plan.
        index: usize,
    },
}

/// Runs [`safe_step`] over `steps` from the stance `start_feet` with body yaw
/// `start_yaw_rad`, re-projecting every touchdown onto `map`.
pub fn check_plan(config: &AstarConfig, map: &dyn TerrainModel, model: &mut StepModel, start_feet: &Feet, start_yaw_rad: f64, steps: &[PlannedStep]) -> Result<(), StepViolation> {
    let mut feet = *start_feet;
    let mut yaw = start_yaw_rad;
    for (index, s) in steps.iter().enumerate() {
        let p = map.project(s.touchdown_world_m.xy()).ok_or(StepViolation::NotOnRegion { index })?;
        let same = (p.point_world_m.z - s.touchdown_world_m.z).abs() < 1e-3 && (p.normal_world - s.surface_normal_world).norm() < 1e-6 && p.region_id == s.region_id;
        if !same || s.quadrant >= LEGS {
            return Err(StepViolation::NotOnRegion { index });
        }
        safe_step(config, map, model, &feet, yaw, s.quadrant, &p, s.body_yaw_rad).map_err(|check| StepViolation::Check { index, check })?;
        feet[s.quadrant] = p.point_world_m;
        yaw = s.body_yaw_rad;
    }
    Ok(())
}
