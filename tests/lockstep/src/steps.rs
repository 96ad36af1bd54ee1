//! The steps course of issue 13 (acceptance item 2) and what a walk over it measures beyond a
//! [`crate::walk::WalkReport`]: where the plan's footholds fall relative to the risers, each
//! leg's smallest thigh and shin gap to the terrain (`cairn_robots::leg_clearance` on the true
//! joint angles, the rule a planner queries, checked here against the simulator's contacts), and
//! how far each touchdown landed from its (adjusted) foothold.
//!
//! The course: level ground, an 8 cm step up, a 14 cm step up, then down 14 cm and 8 cm, every
//! level [`LEVEL_LENGTH_M`] long, the risers across the whole width, walked along +x. Where the
//! footholds fall relative to the risers is set by where the first riser is.

use cairn_robots::config::Robot;
use cairn_robots::leg_clearance::{terrain_gap_m, LegClearance, LegShapes};
use cairn_sim::course::{Course, CourseLoadError};
use cairn_sim::sim::TouchingParts;
use nalgebra::Vector3;

use crate::closed_loop::{llama, ClosedLoop};

/// Level heights along the course: ground, first step, second step, first step, ground, m.
pub const LEVELS_M: [f64; 5] = [0.0, 0.08, 0.22, 0.08, 0.0];

/// Length of each raised level, m: longer than the hip spacing (1.04 m) plus a stride, so at
/// most one riser lies between a front and a hind foot.
pub const LEVEL_LENGTH_M: f64 = 1.3;

/// A foothold nearer a riser than this (sole to riser plane, either side) is "near" it, m.
pub const NEAR_RISER_M: f64 = 0.02;

/// Samples of the leg gaps are this far apart, s (the rule samples the terrain thousands of
/// times a call).
const GAP_PERIOD_NS: u64 = 10_000_000;

/// Grid of the gap's terrain samples, m.
const GAP_RESOLUTION_M: f64 = 0.004;

/// Gaps are measured exactly up to this, m (the report's smallest gaps; larger ones read as at
/// least this).
const GAP_WITHIN_M: f64 = 0.1;

/// A rule gap below this with no simulator touch is a contact the simulator missed, m (the
/// rule's grid is 4 mm).
const HIDDEN_BELOW_M: f64 = -0.003;

/// A simulator touch with a rule gap above this is a contact the rule missed, m.
const PHANTOM_ABOVE_M: f64 = 0.005;

/// rapier's prediction distance in the simulator's physics config, m.
const SPECULATIVE_M: f64 = 0.02;

/// The steps course with its first riser at `first_riser_x_m` (course frame, x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepsCourse {
    /// Where the 8 cm step up begins, m.
    pub first_riser_x_m: f64,
}

impl StepsCourse {
    /// The risers' x: up 8 cm, up 14 cm, down 14 cm, down 8 cm, m.
    pub fn risers_x_m(&self) -> [f64; 4] {
        std::array::from_fn(|k| self.first_riser_x_m + k as f64 * LEVEL_LENGTH_M)
    }

    /// The terrain's height at `x`, m.
    pub fn height_m(&self, x: f64) -> f64 {
        LEVELS_M[self.risers_x_m().iter().filter(|&&r| x >= r).count()]
    }

    /// Signed distance of `x` from the nearest riser (positive past it), m.
    pub fn to_nearest_riser_m(&self, x: f64) -> f64 {
        self.risers_x_m().iter().map(|&r| x - r).min_by(|a, b| a.abs().total_cmp(&b.abs())).unwrap_or(f64::INFINITY)
    }

    /// The course: flat ground, a box 8 cm high from the first riser to the last and one 22 cm
    /// high between the middle two, 3 m wide, none randomised; the robot starts at the origin
    /// facing +x.
    pub fn course(&self, name: &str) -> Result<Course, CourseLoadError> {
        let r = self.risers_x_m();
        let block = |x0: f64, x1: f64, h: f64| format!("[[boxes]]\ncenter_m = [{}, 0.0, {}]\nsize_m = [{}, 3.0, {h}]\nrandomized = false\n", 0.5 * (x0 + x1), 0.5 * h, x1 - x0);
        let text = format!(
            "name = \"{name}\"\nground = {{ height_m = 0.0, friction = 0.8 }}\nstart = {{ xy_m = [0.0, 0.0], yaw_rad = 0.0 }}\ngoal = {{ xy_m = [{}, 0.0] }}\n{}{}",
            r[3] + 1.0,
            block(r[0], r[3], LEVELS_M[1]),
            block(r[1], r[2], LEVELS_M[2])
        );
        Course::from_toml_str(&text, name)
    }

    /// How far the base must travel for the hind feet (0.52 m behind it) to end `past_m`
    /// beyond the last riser, from a start at the origin, m.
    pub fn distance_m(&self, past_m: f64) -> f64 {
        self.risers_x_m()[3] + 0.52 + past_m
    }
}

/// What a walk over the steps measured beyond the walk report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepsReport {
    /// Planned footholds nearer a riser than [`NEAR_RISER_M`].
    pub footholds_near_riser: usize,
    /// The nearest planned foothold to a riser, signed (positive past it), m.
    pub nearest_foothold_m: f64,
    /// Each leg's smallest shin gap to the terrain over the walk (rule, true joints), m.
    pub shin_gap_min_m: [f64; 4],
    /// Each leg's smallest thigh gap, m.
    pub thigh_gap_min_m: [f64; 4],
    /// Gap samples taken (every 10 ms and on every tick a shin, thigh or the body touches).
    pub gap_samples: usize,
    /// Samples with a rule gap below [`HIDDEN_BELOW_M`] on a shin or thigh the simulator did not
    /// report touching.
    pub hidden_contacts: usize,
    /// Samples with the simulator reporting a shin or thigh touch whose rule gap is above
    /// [`PHANTOM_ABOVE_M`].
    pub phantom_contacts: usize,
    /// Samples with a shin or thigh that has a contact point within rapier's prediction
    /// distance ([`SPECULATIVE_M`]) but none within the touch distance: what counted as a
    /// touch before only real contacts did.
    pub speculative_only: usize,
    /// The smallest rule gap over those samples, m (positive: they were not contacts).
    pub speculative_gap_min_m: f64,
    /// When the robot first went down, s after the walk started (the probe stops there).
    pub down_at_s: Option<f64>,
    /// Where the base was then, course x, m.
    pub down_at_x_m: f64,
    /// Touchdowns measured (contact detected during the walk).
    pub touchdowns: usize,
    /// Mean horizontal distance of the true foot at touchdown from its adjusted foothold, m.
    pub touchdown_position_error_mean_m: f64,
    /// The largest of them, m.
    pub touchdown_position_error_max_m: f64,
}

impl std::fmt::Display for StepsReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mm = |v: [f64; 4]| v.map(|g| (g * 1e3).round() as i64);
        write!(
            f,
            "footholds within {:.0} cm of a riser {} (nearest {:+.1} mm), touchdown position error mean {:.1} mm max {:.1} mm ({} touchdowns), smallest gap by leg (rule) shin {:?} mm thigh {:?} mm, rule vs simulator contacts: {} hidden {} phantom of {} samples, {} samples with only speculative contact points (smallest rule gap {:.1} mm), down at {}",
            NEAR_RISER_M * 1e2,
            self.footholds_near_riser,
            self.nearest_foothold_m * 1e3,
            self.touchdown_position_error_mean_m * 1e3,
            self.touchdown_position_error_max_m * 1e3,
            self.touchdowns,
            mm(self.shin_gap_min_m),
            mm(self.thigh_gap_min_m),
            self.hidden_contacts,
            self.phantom_contacts,
            self.gap_samples,
            self.speculative_only,
            self.speculative_gap_min_m * 1e3,
            self.down_at_s.map_or("never".to_string(), |t| format!("{t:.2} s, base at x {:.2} m", self.down_at_x_m))
        )
    }
}

/// Watches a walk over a steps course, period by period ([`StepsProbe::observe`]).
pub struct StepsProbe {
    steps: StepsCourse,
    robot: Robot,
    rule: LegClearance,
    report: StepsReport,
    was_in_contact: [u8; 4],
    touchdown_error_sum_m: f64,
    q: Vec<f64>,
}

impl StepsProbe {
    /// A probe for `steps`, with LLAMA's leg shapes as the simulator has them.
    pub fn new(steps: StepsCourse) -> Self {
        let robot = llama();
        let rule = LegClearance::new(&robot, LegShapes::default()).expect("LLAMA's legs have a clearance rule");
        let report = StepsReport {
            footholds_near_riser: 0,
            nearest_foothold_m: f64::INFINITY,
            shin_gap_min_m: [f64::INFINITY; 4],
            thigh_gap_min_m: [f64::INFINITY; 4],
            gap_samples: 0,
            hidden_contacts: 0,
            phantom_contacts: 0,
            speculative_only: 0,
            speculative_gap_min_m: f64::INFINITY,
            down_at_s: None,
            down_at_x_m: f64::NAN,
            touchdowns: 0,
            touchdown_position_error_mean_m: 0.0,
            touchdown_position_error_max_m: 0.0,
        };
        let q = robot.model.neutral();
        Self { steps, robot, rule, report, was_in_contact: [1; 4], touchdown_error_sum_m: 0.0, q }
    }

    /// One period of the walk, `t_s` after its start: touchdown positions on each new contact,
    /// and every [`GAP_PERIOD_NS`] the legs' gaps against the simulator's contacts; nothing
    /// once the robot is down.
    pub fn observe(&mut self, l: &ClosedLoop, t_s: f64) {
        if self.report.down_at_s.is_some() || t_s < 0.0 {
            return;
        }
        let touching = l.sim.touching_parts();
        // Every touch is sampled (it may last only a few ticks), the one that puts the robot
        // down included.
        if l.now_ns().is_multiple_of(GAP_PERIOD_NS) || touching != TouchingParts::default() {
            self.sample_gaps(l, touching);
        }
        if l.down_now() {
            self.report.down_at_s = Some(t_s);
            self.report.down_at_x_m = l.truth().world_pose_base.position_m[0];
            return;
        }
        let s = &l.out.status;
        let gt = l.truth();
        for leg in 0..4 {
            if s.contact[leg] != 0 && self.was_in_contact[leg] == 0 {
                let foot = Vector3::from(gt.foot_pos_world_m[leg]);
                let target = Vector3::from(s.adjusted_foothold_world_m[leg]);
                let e = (foot.xy() - target.xy()).norm();
                self.report.touchdowns += 1;
                self.touchdown_error_sum_m += e;
                self.report.touchdown_position_error_max_m = self.report.touchdown_position_error_max_m.max(e);
            }
        }
        self.was_in_contact = s.contact;
    }

    /// The legs' gaps now against what the simulator reports `touching`.
    fn sample_gaps(&mut self, l: &ClosedLoop, touching: TouchingParts) {
        let gt = l.truth();
        self.q[..3].copy_from_slice(&gt.world_pose_base.position_m);
        self.q[3..7].copy_from_slice(&gt.world_pose_base.orientation_xyzw);
        for (b, name) in self.robot.config.bus_joint_order.iter().enumerate() {
            if let Some(body) = self.robot.model.body_of_joint(name) {
                self.q[self.robot.model.bodies[body].idx_q] = gt.q_rad[b];
            }
        }
        let near = l.sim.parts_within(SPECULATIVE_M);
        let steps = self.steps;
        let terrain = move |x: f64, _y: f64| steps.height_m(x);
        self.report.gap_samples += 1;
        for leg in 0..4 {
            let Ok(c) = self.rule.capsules_at(&self.q, leg) else { continue };
            let gaps = [terrain_gap_m(&c.shin, &terrain, GAP_RESOLUTION_M, GAP_WITHIN_M), terrain_gap_m(&c.thigh, &terrain, GAP_RESOLUTION_M, GAP_WITHIN_M)];
            let touched = [touching.shins & (1 << leg) != 0, touching.thighs & (1 << leg) != 0];
            let near = [near.shins & (1 << leg) != 0, near.thighs & (1 << leg) != 0];
            self.report.shin_gap_min_m[leg] = self.report.shin_gap_min_m[leg].min(gaps[0]);
            self.report.thigh_gap_min_m[leg] = self.report.thigh_gap_min_m[leg].min(gaps[1]);
            for ((gap, touch), near) in gaps.into_iter().zip(touched).zip(near) {
                self.report.hidden_contacts += usize::from(gap < HIDDEN_BELOW_M && !touch);
                self.report.phantom_contacts += usize::from(touch && gap > PHANTOM_ABOVE_M);
                if near && !touch {
                    self.report.speculative_only += 1;
                    self.report.speculative_gap_min_m = self.report.speculative_gap_min_m.min(gap);
                }
            }
        }
    }

    /// The report, with the footholds of `footholds_x_m` (the plan's, course frame) placed
    /// against the risers.
    pub fn finish(mut self, footholds_x_m: impl Iterator<Item = f64>) -> StepsReport {
        for x in footholds_x_m {
            let d = self.steps.to_nearest_riser_m(x);
            if d.abs() < self.report.nearest_foothold_m.abs() {
                self.report.nearest_foothold_m = d;
            }
            self.report.footholds_near_riser += usize::from(d.abs() < NEAR_RISER_M);
        }
        self.report.touchdown_position_error_mean_m = self.touchdown_error_sum_m / self.report.touchdowns.max(1) as f64;
        self.report
    }
}
