//! The A* planner's tunables (`[astar]`), IHMC's open-source quadruped ("paw") footstep
//! planner's parameters as defaults, changed for LLAMA where it differs from IHMC's robot; each
//! changed default says why.

use serde::Deserialize;

/// The A* footstep planner's configuration (`[astar]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AstarConfig {
    /// Foothold lattice spacing, m. Default 0.06 (the paper, IHMC).
    pub lattice_m: f64,
    /// Body yaw lattice cells per turn. Default 36 (IHMC: 10 deg cells).
    pub yaw_cells: u32,
    /// Whether a node is the whole stance (the four feet's cells, the yaw cell and the
    /// quadrant: IHMC's paw node) rather than the paper's step (the stepping foot's cell, the
    /// yaw cell and the quadrant, the other feet from the route that reached it first).
    /// Default true: on IHMC's stairs the paper's node, keeping one stance per step, found no
    /// stance within the goal tolerance in 5 s, the whole-stance node found one in 2378
    /// expansions; the price is that an unreachable goal (within the reach flood fill) ends at
    /// the time limit with a partial plan instead of an exhausted graph.
    pub full_stance_nodes: bool,
    /// Candidate offsets along body x from the X-Gait vertex, m. Default -0.18 to 0.36 every
    /// 0.06 (IHMC expands its whole step-length range; LLAMA's search keeps the lattice
    /// spacing but only the forward-biased part a 1.04 m stance uses, which is 10 of 16
    /// cells and keeps the expansion under 150 candidates).
    pub candidate_x_offsets_m: Vec<f64>,
    /// Candidate offsets along body y from the X-Gait vertex, outward positive, m. Default
    /// -0.12 to 0.12 every 0.06 (inside IHMC's width range, -0.15 to 0.3).
    pub candidate_y_offsets_m: Vec<f64>,
    /// Candidate body yaw offsets, rad (rounded to yaw cells). Default one cell either way.
    pub candidate_yaw_offsets_rad: Vec<f64>,
    /// Longest step from the foot's last foothold, m. Default 0.5 (IHMC; kept: LLAMA's 1.04 m
    /// stance and 0.72 m legs are close to IHMC's robot's 1.1 m stance, and 0.5 m already
    /// spans the stepping-stone course's gaps of up to 0.23 m between 0.19 m blocks).
    pub max_step_reach_m: f64,
    /// Step length limits along the new body x, m. Default -0.45 and 0.45 (IHMC; kept for the
    /// same reason).
    pub min_step_length_m: f64,
    /// See [`Self::min_step_length_m`].
    pub max_step_length_m: f64,
    /// Largest sideways displacement of a step on level ground, m; it shrinks linearly to
    /// zero at [`Self::max_step_height_change_m`] (the paper: the step length check restricts
    /// lateral movement based on the step's height). Default 0.3 (IHMC's outward width).
    pub max_step_lateral_m: f64,
    /// Step width limits: the foothold's offset from its X-Gait vertex, outward positive, m.
    /// Default -0.15 inward, 0.3 outward (IHMC).
    pub min_step_width_m: f64,
    /// See [`Self::min_step_width_m`].
    pub max_step_width_m: f64,
    /// Body yaw change per step, toward the stepping leg's side positive, rad. Default -0.2
    /// and 0.5 (IHMC).
    pub min_step_yaw_rad: f64,
    /// See [`Self::min_step_yaw_rad`].
    pub max_step_yaw_rad: f64,
    /// Largest height change of one foot's step, m. Default 0.35 (IHMC); LLAMA's reach
    /// (0.72 m legs, 0.594 m nominal height) is checked by the leg rule's inverse kinematics.
    pub max_step_height_change_m: f64,
    /// Steepest surface a foot stands on, rad. Default 0.45 (about 26 deg; IHMC allows 45
    /// deg, LLAMA's feet have friction 0.6 to 0.8 in the simulator, a 31 deg cone at 0.6).
    pub max_surface_incline_rad: f64,
    /// Distance a projected foothold is moved inside its polygon's edge, m. Default 0.02
    /// (IHMC).
    pub projection_inside_m: f64,
    /// Smallest distance inside the edge a planned foothold may have, m. Default 0.01 (IHMC).
    pub min_inside_m: f64,
    /// Largest shift ("wiggle") that moves a foothold inside, m. Default 0.03 (IHMC).
    pub max_wiggle_m: f64,
    /// A start foot over no region but within this of one keeps its own position, m: it stands
    /// on ground the map has not seen. Default 0.15: perception clears 12 cm around each foot
    /// (its self filter) and a ground region stops a few centimetres short of a block's wall,
    /// so a foot standing next to a block was off every region and each replan from it failed
    /// ("start foot on no planar region") on 4 of 5 perceived rock-field walks (seeds 1-5).
    pub start_off_region_m: f64,
    /// Smallest x-y distance between two feet, m. Default 0.1 (IHMC: 0.05, for its smaller
    /// paws; LLAMA's feet are 0.025 m spheres, so two touch at 0.05, plus tracking error).
    pub min_foot_clearance_m: f64,
    /// Largest distance of any foot from its X-Gait vertex around the stance centre, m.
    /// Default 0.3 (LLAMA: a stone pitch of 0.4 m under a 1.04 m stance needs front-hind
    /// spacings of 0.8 or 1.2 m, 0.1 m per foot, plus the stride).
    pub max_xgait_deviation_m: f64,
    /// A drop higher than this is a cliff, m. Default 0.15 (IHMC).
    pub cliff_height_m: f64,
    /// How far a foot keeps from the bottom of a cliff, m. Default 0.1 (IHMC).
    pub cliff_distance_m: f64,
    /// Terrain higher than this above the sole next to a foothold is a riser the foot must
    /// keep [`Self::riser_distance_m`] from, m. Default 0.03 (not in IHMC's planner: the leg
    /// rule models the thigh and shin, not the foot, a 0.025 m sphere whose centre is 0.025 m
    /// above the sole).
    pub riser_height_m: f64,
    /// See [`Self::riser_height_m`], m. Default 0.04 (the foot's radius plus 0.015 m of
    /// tracking error).
    pub riser_distance_m: f64,
    /// Body box length and width, m. Default 1.2 x 0.3 (LLAMA's trunk: its inertia is that
    /// of a 43.6 kg box 1.2 x 0.3 x 0.22 m).
    pub body_length_m: f64,
    /// See [`Self::body_length_m`].
    pub body_width_m: f64,
    /// Smallest height of the body box's underside above the feet's mean height, over which
    /// no region may rise, m. Default 0.35 (IHMC; LLAMA's trunk underside is at 0.48).
    pub body_ground_clearance_m: f64,
    /// Smallest gap between a leg's thigh or shin capsule and the terrain, m. Default 0.005.
    pub min_leg_clearance_m: f64,
    /// Sampling of the leg-clearance rule, m. Default 0.01 (the controller's tests use 0.002;
    /// 0.01 is 25 times fewer samples for an error under 1 mm on 0.03 m capsules).
    pub leg_clearance_resolution_m: f64,
    /// Cost per metre of foot travel. Default 1.0 (IHMC).
    pub distance_weight: f64,
    /// Cost per radian of body yaw. Default 2.5 (IHMC).
    pub yaw_weight: f64,
    /// Cost per metre of foot height change. Default 1.0.
    pub height_weight: f64,
    /// Cost per metre of the foothold's distance from its X-Gait vertex. Default 7.5 (IHMC).
    pub xgait_weight: f64,
    /// Cost of each step. Default 0.25 (IHMC).
    pub step_cost: f64,
    /// Heuristic inflation. Default 1.75 (IHMC).
    pub heuristic_inflation: f64,
    /// Stance centre distance from the goal that counts as arrived, m. Default 0.15 (a lattice
    /// cell plus about half a step of the centre).
    pub goal_distance_tolerance_m: f64,
    /// Body yaw error that counts as arrived, rad; absent: one yaw cell.
    pub goal_yaw_tolerance_rad: Option<f64>,
    /// A foot this close to its vertex of the rectangle at the goal is left where it is by the
    /// final square-up, m. Default 0.05. Step adjustment leaves the ambles' feet 3-4 cm off
    /// their planned footholds; with half a lattice cell (3 cm) a replan after the plan had
    /// stopped re-stepped such a foot, restarting the gait 0.3 s before the next lift-off:
    /// the DCM reference moved 16 cm sideways in a tick and course-stepping-stones fell
    /// (seed 1, `cairn trial`). 0.05 and 0.08 both held seeds 1-10.
    pub square_up_tolerance_m: f64,
    /// Wall-clock limit of a search, s. Default 5.
    pub time_limit_s: f64,
}

fn steps(from: f64, to: f64, by: f64) -> Vec<f64> {
    let n = ((to - from) / by).round() as i64;
    (0..=n).map(|k| from + k as f64 * by).collect()
}

impl Default for AstarConfig {
    fn default() -> Self {
        Self {
            lattice_m: 0.06,
            yaw_cells: 36,
            full_stance_nodes: true,
            candidate_x_offsets_m: steps(-0.18, 0.36, 0.06),
            candidate_y_offsets_m: steps(-0.12, 0.12, 0.06),
            candidate_yaw_offsets_rad: vec![-std::f64::consts::TAU / 36.0, 0.0, std::f64::consts::TAU / 36.0],
            max_step_reach_m: 0.5,
            min_step_length_m: -0.45,
            max_step_length_m: 0.45,
            max_step_lateral_m: 0.3,
            min_step_width_m: -0.15,
            max_step_width_m: 0.3,
            min_step_yaw_rad: -0.2,
            max_step_yaw_rad: 0.5,
            max_step_height_change_m: 0.35,
            max_surface_incline_rad: 0.45,
            projection_inside_m: 0.02,
            min_inside_m: 0.01,
            max_wiggle_m: 0.03,
            start_off_region_m: 0.15,
            min_foot_clearance_m: 0.1,
            max_xgait_deviation_m: 0.3,
            cliff_height_m: 0.15,
            cliff_distance_m: 0.1,
            riser_height_m: 0.03,
            riser_distance_m: 0.04,
            body_length_m: 1.2,
            body_width_m: 0.3,
            body_ground_clearance_m: 0.35,
            min_leg_clearance_m: 0.005,
            leg_clearance_resolution_m: 0.01,
            distance_weight: 1.0,
            yaw_weight: 2.5,
            height_weight: 1.0,
            xgait_weight: 7.5,
            step_cost: 0.25,
            heuristic_inflation: 1.75,
            goal_distance_tolerance_m: 0.15,
            goal_yaw_tolerance_rad: None,
            square_up_tolerance_m: 0.05,
            time_limit_s: 5.0,
        }
    }
}

/// Why an [`AstarConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AstarConfigError {
    /// A length, weight or duration is not a positive number (or, for a weight, not zero or
    /// positive).
    #[error("astar.{0} must be a positive number")]
    NotPositive(&'static str),
    /// A lower limit is above its upper limit, or a limit has the wrong sign.
    #[error("astar.{0} is out of order with its pair or has the wrong sign")]
    Order(&'static str),
    /// A candidate list is empty or holds a number that is not finite.
    #[error("astar.{0} must be a non-empty list of finite numbers")]
    Candidates(&'static str),
    /// The yaw lattice has too few or too many cells.
    #[error("astar.yaw_cells must lie in 4..=360")]
    YawCells,
    /// The inside margins are inconsistent (min_inside_m above projection_inside_m).
    #[error("astar.min_inside_m must not exceed astar.projection_inside_m")]
    InsideMargins,
}

impl AstarConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), AstarConfigError> {
        let positive = [
            ("lattice_m", self.lattice_m),
            ("max_step_reach_m", self.max_step_reach_m),
            ("max_step_lateral_m", self.max_step_lateral_m),
            ("max_step_height_change_m", self.max_step_height_change_m),
            ("max_surface_incline_rad", self.max_surface_incline_rad),
            ("body_length_m", self.body_length_m),
            ("body_width_m", self.body_width_m),
            ("leg_clearance_resolution_m", self.leg_clearance_resolution_m),
            ("heuristic_inflation", self.heuristic_inflation),
            ("goal_distance_tolerance_m", self.goal_distance_tolerance_m),
            ("square_up_tolerance_m", self.square_up_tolerance_m),
            ("time_limit_s", self.time_limit_s),
        ];
        let non_negative = [
            ("projection_inside_m", self.projection_inside_m),
            ("min_inside_m", self.min_inside_m),
            ("max_wiggle_m", self.max_wiggle_m),
            ("start_off_region_m", self.start_off_region_m),
            ("min_foot_clearance_m", self.min_foot_clearance_m),
            ("max_xgait_deviation_m", self.max_xgait_deviation_m),
            ("cliff_height_m", self.cliff_height_m),
            ("cliff_distance_m", self.cliff_distance_m),
            ("riser_height_m", self.riser_height_m),
            ("riser_distance_m", self.riser_distance_m),
            ("body_ground_clearance_m", self.body_ground_clearance_m),
            ("distance_weight", self.distance_weight),
            ("yaw_weight", self.yaw_weight),
            ("height_weight", self.height_weight),
            ("xgait_weight", self.xgait_weight),
            ("step_cost", self.step_cost),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(AstarConfigError::NotPositive(key));
            }
        }
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(AstarConfigError::NotPositive(key));
            }
        }
        if !self.min_leg_clearance_m.is_finite() {
            return Err(AstarConfigError::NotPositive("min_leg_clearance_m"));
        }
        if self.goal_yaw_tolerance_rad.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
            return Err(AstarConfigError::NotPositive("goal_yaw_tolerance_rad"));
        }
        self.validate_pairs()
    }

    fn validate_pairs(&self) -> Result<(), AstarConfigError> {
        let ordered = [
            ("min_step_length_m", self.min_step_length_m, self.max_step_length_m),
            ("min_step_width_m", self.min_step_width_m, self.max_step_width_m),
            ("min_step_yaw_rad", self.min_step_yaw_rad, self.max_step_yaw_rad),
        ];
        for (key, lo, hi) in ordered {
            if !(lo.is_finite() && hi.is_finite() && lo <= 0.0 && hi >= 0.0) {
                return Err(AstarConfigError::Order(key));
            }
        }
        for (key, list) in [("candidate_x_offsets_m", &self.candidate_x_offsets_m), ("candidate_y_offsets_m", &self.candidate_y_offsets_m), ("candidate_yaw_offsets_rad", &self.candidate_yaw_offsets_rad)] {
            if list.is_empty() || list.iter().any(|v| !v.is_finite()) {
                return Err(AstarConfigError::Candidates(key));
            }
        }
        if !(4..=360).contains(&self.yaw_cells) {
            return Err(AstarConfigError::YawCells);
        }
        if self.min_inside_m > self.projection_inside_m {
            return Err(AstarConfigError::InsideMargins);
        }
        Ok(())
    }

    /// One yaw cell, rad.
    pub fn yaw_cell_rad(&self) -> f64 {
        std::f64::consts::TAU / f64::from(self.yaw_cells.max(1))
    }

    /// The goal's yaw tolerance, rad.
    pub fn goal_yaw_tolerance(&self) -> f64 {
        self.goal_yaw_tolerance_rad.unwrap_or_else(|| self.yaw_cell_rad())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_keys_are_named() {
        assert_eq!(AstarConfig::default().validate(), Ok(()));
        assert_eq!(AstarConfig::default().candidate_x_offsets_m.len(), 10);
        let c = AstarConfig { lattice_m: 0.0, ..Default::default() };
        assert_eq!(c.validate(), Err(AstarConfigError::NotPositive("lattice_m")));
        let c = AstarConfig { min_step_width_m: 0.1, ..Default::default() };
        assert_eq!(c.validate(), Err(AstarConfigError::Order("min_step_width_m")));
        let c = AstarConfig { candidate_y_offsets_m: vec![], ..Default::default() };
        assert_eq!(c.validate(), Err(AstarConfigError::Candidates("candidate_y_offsets_m")));
        let c = AstarConfig { min_inside_m: 0.05, ..Default::default() };
        assert_eq!(c.validate(), Err(AstarConfigError::InsideMargins));
        let c = AstarConfig { xgait_weight: f64::NAN, ..Default::default() };
        assert_eq!(c.validate(), Err(AstarConfigError::NotPositive("xgait_weight")));
    }

    #[test]
    fn toml_keys_are_checked() {
        let c: AstarConfig = toml::from_str("lattice_m = 0.05\ntime_limit_s = 1.0").expect("parses");
        assert_eq!((c.lattice_m, c.time_limit_s, c.yaw_cells), (0.05, 1.0, 36));
        assert!(toml::from_str::<AstarConfig>("latice_m = 0.05").is_err());
    }
}
