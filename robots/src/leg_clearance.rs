//! Leg clearance from the terrain: where a leg's thigh and shin are for a foothold and a body
//! pose, and how far they stay above the terrain. A pure rule a footstep planner can query
//! ("may this foot stand here with the body there?") and a test can use on measured joint
//! angles ("which leg touched?"), with no controller state.
//!
//! Owns [`LegClearance`]: per foot, the leg's inverse kinematics ([`crate::ik::LegIk`], its
//! branch chosen nearest the nominal stance, so the knee bends the way the robot's does) and
//! its two capsules, taken from the model: the thigh from the hip pitch joint (the thigh body's
//! origin) to the knee (the shin body's origin), the shin from the knee down its axis to
//! [`LegShapes::shin_bottom_above_sole_m`] above the sole. Only the radii and the shin's lower
//! end are not in a URDF without collision shapes; [`LegShapes`] gives them (defaults: the
//! simulator's shapes for a robot that describes none).
//!
//! [`terrain_gap_m`] measures a capsule against a height field: the smallest distance from the
//! capsule's surface to the solid under the terrain surface, negative where the capsule is in
//! it. Not only what lies under the capsule: a shin beside a riser's wall is as near the wall
//! as a shin over its edge is to the edge. (Measured vertically, a shin 1 mm from the edge of a
//! 14 cm riser beside it read 23 mm, the capsule's height over the wall's top.)
//!
//! Not for the control loop: a query allocates a little and samples the terrain a few
//! thousand times.

use nalgebra::{UnitQuaternion, Vector3};

use crate::config::Robot;
use crate::data::Data;
use crate::forward_kinematics::{forward_kinematics, update_frame_placements};
use crate::ik::{LegIk, LegIkBuildError, LegIkSolveError};
use crate::input::DynamicsInputError;
use crate::model::Model;

/// The leg shapes a URDF without collision geometry does not give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegShapes {
    /// Shin capsule radius, m. Default 0.03 (the simulator's `shapes.shin_radius_m`).
    pub shin_radius_m: f64,
    /// Where the shin capsule's axis ends, along the shin above the sole, m. Default 0.08
    /// (the simulator's: two foot radii of 0.025 plus the shin radius, so that only the foot
    /// touches level ground).
    pub shin_bottom_above_sole_m: f64,
    /// Thigh capsule radius, m. Default 0.045 (the simulator's `shapes.thigh_radius_m`).
    pub thigh_radius_m: f64,
}

impl Default for LegShapes {
    fn default() -> Self {
        Self { shin_radius_m: 0.03, shin_bottom_above_sole_m: 0.08, thigh_radius_m: 0.045 }
    }
}

/// A capsule: the points within `radius_m` of the segment from `a_world_m` to `b_world_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis, world, m.
    pub a_world_m: Vector3<f64>,
    /// The other end, world, m.
    pub b_world_m: Vector3<f64>,
    /// Radius, m.
    pub radius_m: f64,
}

/// A leg's capsules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegCapsules {
    /// Hip pitch joint to knee.
    pub thigh: Capsule,
    /// Knee to the shin's lower end.
    pub shin: Capsule,
}

/// Why a [`LegClearance`] could not be built for a robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LegClearanceBuildError {
    /// A foot's leg has no inverse kinematics.
    #[error(transparent)]
    Ik(#[from] LegIkBuildError),
    /// A foot is not on the third body of a leg (body, hip, thigh, shin).
    #[error("foot frame `{0}` is not below a thigh and a shin")]
    NotALeg(String),
}

/// Why a foothold's leg capsules could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LegCapsulesError {
    /// The leg index is not one of the robot's feet.
    #[error("leg {0} is not one of the robot's feet")]
    UnknownLeg(usize),
    /// The foot cannot reach the foothold from that body pose.
    #[error(transparent)]
    Unreachable(#[from] LegIkSolveError),
    /// The configuration could not be evaluated (wrong length, not finite).
    #[error(transparent)]
    Configuration(#[from] DynamicsInputError),
}

#[derive(Debug, Clone)]
struct LegChain {
    ik: LegIk,
    foot_frame: usize,
    thigh_body: usize,
    shin_body: usize,
    /// The leg's joints at the nominal stance (the IK's branch).
    stance_rad: Vec<f64>,
}

/// The clearance rule for one robot: its model, its legs and their shapes.
#[derive(Debug, Clone)]
pub struct LegClearance {
    model: Model,
    data: Data,
    legs: Vec<LegChain>,
    shapes: LegShapes,
    /// The nominal stance as a configuration (base at the origin), the joints the IK does not
    /// set.
    q_stance: Vec<f64>,
}

impl LegClearance {
    /// The rule for `robot`'s feet (in its config's order) with `shapes`.
    pub fn new(robot: &Robot, shapes: LegShapes) -> Result<Self, LegClearanceBuildError> {
        let model = robot.model.clone();
        let mut q_stance = model.neutral();
        for (joint, &q) in &robot.config.nominal_stance.joint_positions_rad {
            if let Some(b) = model.body_of_joint(joint) {
                q_stance[model.bodies[b].idx_q] = q;
            }
        }
        let mut legs = Vec::with_capacity(robot.foot_frames.len());
        for &foot_frame in &robot.foot_frames {
            let ik = LegIk::for_foot(&model, foot_frame)?;
            let shin_body = model.frames[foot_frame].body;
            let thigh_body = model.bodies[shin_body].parent.filter(|&t| t != 0).ok_or_else(|| LegClearanceBuildError::NotALeg(model.frames[foot_frame].name.clone()))?;
            let stance_rad = ik.bodies().iter().map(|&b| q_stance[model.bodies[b].idx_q]).collect();
            legs.push(LegChain { ik, foot_frame, thigh_body, shin_body, stance_rad });
        }
        let data = Data::new(&model);
        Ok(Self { model, data, legs, shapes, q_stance })
    }

    /// Leg `leg`'s capsules at the configuration `q` (Pinocchio layout: base position,
    /// quaternion x y z w, joints in model order).
    pub fn capsules_at(&mut self, q: &[f64], leg: usize) -> Result<LegCapsules, LegCapsulesError> {
        let chain = self.legs.get(leg).ok_or(LegCapsulesError::UnknownLeg(leg))?;
        forward_kinematics(&self.model, &mut self.data, q)?;
        update_frame_placements(&self.model, &mut self.data);
        let hip = self.data.world_X_body[chain.thigh_body].translation;
        let knee = self.data.world_X_body[chain.shin_body].translation;
        let sole = self.data.world_X_frame[chain.foot_frame].translation;
        let along = knee - sole;
        let up = if along.norm() > 0.0 { along.normalize() } else { Vector3::z() };
        let s = &self.shapes;
        Ok(LegCapsules {
            thigh: Capsule { a_world_m: hip, b_world_m: knee, radius_m: s.thigh_radius_m },
            shin: Capsule { a_world_m: knee, b_world_m: sole + up * s.shin_bottom_above_sole_m, radius_m: s.shin_radius_m },
        })
    }

    /// Leg `leg`'s capsules with its foot at `foot_world_m` and the base at
    /// `base_position_world_m` turned by `base_orientation_world` (the other legs at the
    /// nominal stance).
    pub fn capsules_for_foothold(&mut self, leg: usize, foot_world_m: &Vector3<f64>, base_position_world_m: &Vector3<f64>, base_orientation_world: &UnitQuaternion<f64>) -> Result<LegCapsules, LegCapsulesError> {
        let chain = self.legs.get(leg).ok_or(LegCapsulesError::UnknownLeg(leg))?;
        let base_p_foot = base_orientation_world.inverse_transform_vector(&(foot_world_m - base_position_world_m));
        let angles = chain.ik.solve(&self.model, &mut self.data, &base_p_foot, &chain.stance_rad)?;
        let mut q = self.q_stance.clone();
        q[..3].copy_from_slice(base_position_world_m.as_slice());
        q[3..7].copy_from_slice(base_orientation_world.quaternion().coords.as_slice());
        for (&b, a) in chain.ik.bodies().iter().zip(angles) {
            q[self.model.bodies[b].idx_q] = a;
        }
        self.capsules_at(&q, leg)
    }

    /// The smaller of the thigh's and the shin's [`terrain_gap_m`] for leg `leg` standing on
    /// `foot_world_m` with the base as given, sampled every `resolution_m`, exact up to
    /// `within_m`.
    #[allow(clippy::too_many_arguments)]
    pub fn foothold_gap_m(
        &mut self,
        leg: usize,
        foot_world_m: &Vector3<f64>,
        base_position_world_m: &Vector3<f64>,
        base_orientation_world: &UnitQuaternion<f64>,
        terrain_height_m: &impl Fn(f64, f64) -> f64,
        resolution_m: f64,
        within_m: f64,
    ) -> Result<f64, LegCapsulesError> {
        let c = self.capsules_for_foothold(leg, foot_world_m, base_position_world_m, base_orientation_world)?;
        Ok(terrain_gap_m(&c.thigh, terrain_height_m, resolution_m, within_m).min(terrain_gap_m(&c.shin, terrain_height_m, resolution_m, within_m)))
    }
}

/// The smallest distance from the surface of `capsule` to the terrain solid (everything under
/// `terrain_height_m(x, y)`, world), m; negative where the capsule is in it, down to minus its
/// radius (the axis inside). The terrain is its heights at the grid points of `resolution_m`
/// (world-aligned), each the top of a vertical column: the distance from the capsule's axis to
/// each column near it is found exactly (the squared distance is convex along the axis), so the
/// result is off by at most the grid's half-diagonal. Exact up to `within_m`: columns farther
/// from the axis than the radius and `within_m` are not visited, and a larger gap comes back as
/// at least `within_m`.
pub fn terrain_gap_m(capsule: &Capsule, terrain_height_m: &impl Fn(f64, f64) -> f64, resolution_m: f64, within_m: f64) -> f64 {
    let r = capsule.radius_m;
    let h = resolution_m.max(1e-4);
    let reach = r + within_m.max(0.0);
    let (a, b) = (capsule.a_world_m, capsule.b_world_m);
    let (lo, hi) = (a.xy().inf(&b.xy()).add_scalar(-reach), a.xy().sup(&b.xy()).add_scalar(reach));
    let (i0, i1) = ((lo.x / h).floor() as i64, (hi.x / h).ceil() as i64);
    let (j0, j1) = ((lo.y / h).floor() as i64, (hi.y / h).ceil() as i64);
    let mut gap = f64::INFINITY;
    for i in i0..=i1 {
        for j in j0..=j1 {
            let (x, y) = (i as f64 * h, j as f64 * h);
            gap = gap.min(axis_to_column_m(&a, &b, x, y, terrain_height_m(x, y)) - r);
        }
    }
    gap
}

/// The distance from the segment `a`-`b` to the vertical column at (`x`, `y`) topped at `top`
/// (the half-line below it), m. Along the segment, `t` in [0, 1], the squared distance is the
/// horizontal part plus the height over the top where positive: convex, so its least value is
/// at a stationary point of either part, where the segment crosses the top's height, or an end.
fn axis_to_column_m(a: &Vector3<f64>, b: &Vector3<f64>, x: f64, y: f64, top: f64) -> f64 {
    if !top.is_finite() {
        return if top > 0.0 { f64::NEG_INFINITY } else { f64::INFINITY };
    }
    let (d0, u) = (nalgebra::Vector2::new(a.x - x, a.y - y), (b - a).xy());
    let (c, w) = (a.z - top, b.z - a.z);
    let f = |t: f64| {
        let above = (c + w * t).max(0.0);
        (d0 + u * t).norm_squared() + above * above
    };
    let uu = u.norm_squared();
    let candidates = [
        0.0,
        1.0,
        if uu > 0.0 { -d0.dot(&u) / uu } else { 0.0 },
        if uu + w * w > 0.0 { -(d0.dot(&u) + c * w) / (uu + w * w) } else { 0.0 },
        if w != 0.0 { -c / w } else { 0.0 },
    ];
    candidates.iter().map(|&t| f(t.clamp(0.0, 1.0))).fold(f64::INFINITY, f64::min).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load_robot;

    fn llama() -> LegClearance {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("llama/llama.toml");
        LegClearance::new(&load_robot(&path, None).expect("LLAMA loads"), LegShapes::default()).expect("rule builds")
    }

    /// LLAMA's hind left leg (quadrant 2) standing at `foot_x` with the body level at the
    /// nominal height above the lower ground, on a terrain that is 0 for x > `riser_x` and
    /// `height_m` behind it (a step down the foot has just taken, walking +x).
    fn gap_after_drop(foot_x: f64, riser_x: f64, height_m: f64, base_height_m: f64) -> f64 {
        let mut rule = llama();
        let foot = Vector3::new(foot_x, 0.275, 0.0);
        let base = Vector3::new(foot_x + 0.52 - 0.045, 0.0, base_height_m);
        rule.foothold_gap_m(2, &foot, &base, &UnitQuaternion::identity(), &|x, _| if x < riser_x { height_m } else { 0.0 }, 0.002, 0.1).expect("reachable")
    }

    #[test]
    fn on_flat_ground_at_the_nominal_stance_only_the_foot_touches() {
        let gap = gap_after_drop(0.0, -10.0, 0.0, 0.5942);
        // The shin's lower end is 0.08 m up a shin leaning 0.6 rad: 0.08 cos 0.6 - 0.03.
        assert!((gap - (0.08 * 0.6f64.cos() - 0.03)).abs() < 2e-3, "gap {gap}");
    }

    #[test]
    fn a_foot_a_few_centimetres_past_an_8_cm_drop_has_its_shin_in_the_edge() {
        // The knee is behind the foot, so the shin leans back over the edge it stepped off.
        assert!(gap_after_drop(0.04, 0.0, 0.08, 0.5942) < 0.0);
    }

    #[test]
    fn landing_ahead_of_its_hip_a_foot_needs_a_tenth_of_a_metre_past_a_14_cm_drop() {
        // The trot's touchdown pose (foot 4.5 cm ahead of the hip, body at the nominal
        // height): 10 cm past a 14 cm drop the shin is still in the edge, 8 cm past an 8 cm one
        // too. What a planner must keep step-down footholds out of.
        assert!(gap_after_drop(0.10, 0.0, 0.14, 0.5942) < -0.02);
        assert!(gap_after_drop(0.08, 0.0, 0.08, 0.5942) < 0.0);
    }

    #[test]
    fn the_same_foot_far_enough_past_the_drop_clears_it() {
        assert!(gap_after_drop(0.15, 0.0, 0.08, 0.5942) > 0.0);
        assert!(gap_after_drop(0.10, 0.0, 0.08, 0.5942) > gap_after_drop(0.07, 0.0, 0.08, 0.5942));
    }

    #[test]
    fn a_foot_just_past_a_riser_it_climbed_clears_it() {
        // Walking +x up a step at x = 0: the edge is behind and below the sole.
        let mut rule = llama();
        let foot = Vector3::new(0.01, 0.275, 0.08);
        let base = Vector3::new(0.01 + 0.475, 0.0, 0.08 + 0.5942);
        let gap = rule.foothold_gap_m(2, &foot, &base, &UnitQuaternion::identity(), &|x, _| if x < 0.0 { 0.0 } else { 0.08 }, 0.002, 0.1).expect("reachable");
        assert!(gap > 0.02, "gap {gap}");
    }

    #[test]
    fn a_higher_body_straightens_the_leg_and_lifts_the_shin_off_the_edge() {
        assert!(gap_after_drop(0.07, 0.0, 0.08, 0.64) > gap_after_drop(0.07, 0.0, 0.08, 0.5942));
    }

    #[test]
    fn an_unreachable_foothold_is_an_error_not_a_gap() {
        let mut rule = llama();
        let far = rule.capsules_for_foothold(2, &Vector3::new(0.0, 0.0, -2.0), &Vector3::zeros(), &UnitQuaternion::identity());
        assert!(matches!(far, Err(LegCapsulesError::Unreachable(_))), "{far:?}");
        assert!(matches!(rule.capsules_for_foothold(7, &Vector3::zeros(), &Vector3::zeros(), &UnitQuaternion::identity()), Err(LegCapsulesError::UnknownLeg(7))));
    }

    #[test]
    fn a_capsule_lying_on_a_step_edge_has_a_negative_gap() {
        let c = Capsule { a_world_m: Vector3::new(-0.1, 0.0, 0.1), b_world_m: Vector3::new(0.1, 0.0, 0.1), radius_m: 0.03 };
        let step = |x: f64, _| if x < 0.0 { 0.08 } else { 0.0 };
        assert!((terrain_gap_m(&c, &step, 0.001, 0.1) - (-0.01)).abs() < 1e-6);
        assert!((terrain_gap_m(&c, &|_, _| 0.0, 0.001, 0.1) - 0.07).abs() < 1e-6);
    }

    #[test]
    fn a_capsule_beside_a_wall_is_as_near_it_as_its_side_is() {
        // An upright shin 1 cm from a 14 cm riser's wall (x = 0), its lower end 8 cm up: the
        // gap is to the wall beside it, not to the wall's top 5 cm below the capsule's top.
        let c = Capsule { a_world_m: Vector3::new(-0.04, 0.0, 0.4), b_world_m: Vector3::new(-0.04, 0.0, 0.08), radius_m: 0.03 };
        let riser = |x: f64, _| if x < 0.0 { 0.0 } else { 0.14 };
        let gap = terrain_gap_m(&c, &riser, 0.001, 0.05);
        assert!((gap - 0.01).abs() < 1.5e-3, "gap {gap}");
        // Out of `within_m`, at least `within_m`; the ground under it is 5 cm below the sole.
        assert!(terrain_gap_m(&c, &riser, 0.001, 0.005) >= 0.005);
        let far = Capsule { a_world_m: Vector3::new(-0.5, 0.0, 0.4), b_world_m: Vector3::new(-0.5, 0.0, 0.08), radius_m: 0.03 };
        assert!((terrain_gap_m(&far, &riser, 0.001, 0.1) - 0.05).abs() < 1e-9);
    }
}
