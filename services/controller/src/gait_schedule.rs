//! The gait schedule: the active footstep plan in absolute time and each leg's place in it (its
//! next step, its swing in flight, the foothold it stands on), with the rules that move a leg
//! along the plan:
//! - a step whose touchdown time passed before its leg could lift is skipped;
//! - while a swinging foot is past its touchdown time, every lift-off that is due is held (the
//!   held steps move later whole), so the robot is never left on one or no foot
//!   (`balance.hold_lift_off_for_late_feet`);
//! - while a stance foot that stays bears no load (it lost its foothold), the lift-offs that
//!   are due are held too, for at most `balance.hold_lift_off_for_unloaded_feet_s`;
//! - a leg lifts off when its next step is due (within half a tick) and contact detection has
//!   let the foot go;
//! - a leg lands when contact detection reports its touchdown, or when it is later than
//!   `balance.max_late_touchdown_s` ([`GaitSchedule::overdue_touchdown`]: the plan must go on).
//!
//! The schedule holds no buffers beyond the plan's (`MAX_STEPS` steps, reserved at
//! construction) and allocates nothing after it.

use nalgebra::Vector3;
use shared_types::{FootstepPlan, PlanarRegions, MAX_STEPS, NO_REGION};

use crate::contact::{Step, LEGS};
use crate::contact_detection::Touchdown;
use crate::foothold_region::{region_polygon_world, walls_near, RegionBounds, RegionQuery, Walls, NO_WALLS};
use crate::polygon::ConvexPolygon;
use crate::step_adjustment::StepAdjuster;
use crate::swing::FootState;

/// A step of the active plan, absolute time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStep {
    /// The step, lift-off and touchdown on the plans' clock, s.
    pub step: Step,
    /// The unit normal of the surface it lands on, world.
    pub normal: Vector3<f64>,
    /// The world-x-y polygon of the planar region the step was planned on, when the plan names
    /// one and it was among the regions given with the plan.
    pub region: Option<ConvexPolygon>,
    /// The planar region the plan names for it, or `NO_REGION`.
    pub region_id: u32,
    /// The walls near it an adjusted touchdown keeps off (risers of higher regions), when
    /// regions were given with the plan.
    pub walls: Walls,
}

/// The steps of `plan` (validated) in absolute time, and how many there are: a surface normal
/// too short to be one is taken as flat ground; a step's region is looked up in `regions` when
/// the plan names one and lies near it, and its walls in them (both by `query`).
pub fn plan_steps(plan: &FootstepPlan, regions: Option<&PlanarRegions>, query: &RegionQuery) -> ([PlanStep; MAX_STEPS], usize) {
    let start_s = plan.start_ns as f64 * 1e-9;
    let n = (plan.len as usize).min(MAX_STEPS);
    let mut steps = [PlanStep { step: Step { leg: 0, start_s: 0.0, end_s: 0.0, touchdown_world: Vector3::zeros() }, normal: Vector3::z(), region: None, region_id: NO_REGION, walls: NO_WALLS }; MAX_STEPS];
    let bounds = regions.map(RegionBounds::of);
    for (k, s) in plan.steps[..n].iter().enumerate() {
        let normal = Vector3::from(s.surface_normal_world);
        let touchdown_world = Vector3::from(s.touchdown_world_m);
        steps[k] = PlanStep {
            step: Step { leg: usize::from(s.quadrant), start_s: start_s + s.start_time_s, end_s: start_s + s.end_time_s, touchdown_world },
            normal: if normal.norm() > 0.5 { normal.normalize() } else { Vector3::z() },
            region: regions.and_then(|r| step_region(r, s.region_id, &touchdown_world, query)),
            region_id: s.region_id,
            walls: regions.zip(bounds.as_ref()).map_or(NO_WALLS, |(r, b)| walls_near(r, b, s.region_id, &touchdown_world, query)),
        };
    }
    // Steps that lift off together are taken in leg order, whatever order the plan lists them
    // in: the contact sequence and the DCM plan then do not depend on it (measured in the
    // lockstep trot in place: the same steps listed hind leg first, as X-Gait orders them,
    // doubled the DCM error's RMS, 14 to 31 mm). Unstable: the stable sort allocates, and no
    // two steps share a leg and a lift-off time.
    steps[..n].sort_unstable_by(|a, b| a.step.start_s.total_cmp(&b.step.start_s).then(a.step.leg.cmp(&b.step.leg)));
    (steps, n)
}

/// The polygon of region `region_id` under `touchdown_world`, `None` for [`NO_REGION`] or a
/// region `regions` does not have near it.
fn step_region(regions: &PlanarRegions, region_id: u32, touchdown_world: &Vector3<f64>, query: &RegionQuery) -> Option<ConvexPolygon> {
    (region_id != NO_REGION).then(|| region_polygon_world(regions, region_id, touchdown_world, query.max_region_offset_m)).flatten()
}

/// A leg's swing in progress.
#[derive(Debug, Clone, Copy)]
pub struct Swing {
    /// The step being flown.
    pub planned: PlanStep,
    /// Touchdown time after speed-up, s.
    pub touchdown_s: f64,
    /// Where the foot lifted off, world, m.
    pub lift_off_world: Vector3<f64>,
    /// The height of the surface it lifted off, world, m: the plan's height of the foothold it
    /// stood on, or (standing where no plan put it) the foot's estimated height. In the plan's
    /// terms, like the target, so the swing compares the two surfaces without the estimator's
    /// drift between them.
    pub lift_off_surface_z_m: f64,
    /// Where the foot is flying to (the planned touchdown after step adjustment), world, m.
    pub target_world: Vector3<f64>,
    /// The swing reference of this tick.
    pub desired: FootState,
    /// The step adjustment's state for this swing.
    pub adjuster: StepAdjuster,
}

/// One leg's place in the schedule.
#[derive(Debug, Clone, Copy)]
pub struct Leg {
    /// Index in the plan of this leg's next step not yet lifted, if any.
    pub next: Option<usize>,
    /// The swing in flight, if any.
    pub swing: Option<Swing>,
    /// The unit normal of the surface the foot stands on, world.
    pub normal: Vector3<f64>,
    /// The planned touchdown of the last swing, world, m.
    pub planned_foothold: Vector3<f64>,
    /// The adjusted touchdown of the last swing, world, m.
    pub adjusted_foothold: Vector3<f64>,
    /// Actual minus planned touchdown time of the last landing, s.
    pub touchdown_error_s: f64,
    /// The planned height of the foothold this foot stands on, when it landed from a planned
    /// step (for the estimator's anchor).
    pub stance_planned_height_m: Option<f64>,
    /// How long the lift-off of the next step has been held for unloaded stance feet, s.
    pub unloaded_hold_s: f64,
    /// When the foot last landed, s (minus infinity before its first landing).
    pub landed_s: f64,
}

impl Default for Leg {
    fn default() -> Self {
        Self {
            next: None,
            swing: None,
            normal: Vector3::z(),
            planned_foothold: Vector3::zeros(),
            adjusted_foothold: Vector3::zeros(),
            touchdown_error_s: 0.0,
            stance_planned_height_m: None,
            unloaded_hold_s: 0.0,
            landed_s: f64::NEG_INFINITY,
        }
    }
}

/// The rules that hold lift-offs that are due (`[balance]`'s hold keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftOffHold {
    /// Hold while a swinging foot is past its touchdown time.
    pub for_late_feet: bool,
    /// Longest hold while a stance foot that stays bears no load, s (0: never).
    pub for_unloaded_feet_s: f64,
    /// A foot that landed less than this long ago is not taken as unloaded whatever its force,
    /// s: its load is still rising (a fast trot lifts one pair as the other lands).
    pub loading_after_landing_s: f64,
}

/// The active plan and every leg's place in it.
#[derive(Debug, Clone)]
pub struct GaitSchedule {
    plan: Vec<PlanStep>,
    allows_adjustment: bool,
    legs: [Leg; LEGS],
}

impl Default for GaitSchedule {
    fn default() -> Self {
        Self { plan: Vec::with_capacity(MAX_STEPS), allows_adjustment: false, legs: [Leg::default(); LEGS] }
    }
}

/// The first step of `leg` after index `after` in `plan`.
fn next_step_of(plan: &[PlanStep], leg: usize, after: usize) -> Option<usize> {
    (after + 1..plan.len()).find(|&k| plan[k].step.leg == leg)
}

impl GaitSchedule {
    /// Every leg as it stands (no plan, no swing, standing on flat ground); the plan is dropped.
    pub fn reset(&mut self) {
        self.legs = [Leg::default(); LEGS];
        self.plan.clear();
    }

    /// The legs, by quadrant.
    pub fn legs(&self) -> &[Leg; LEGS] {
        &self.legs
    }

    /// The legs, by quadrant, for the step adjustment and the swing references.
    pub fn legs_mut(&mut self) -> &mut [Leg; LEGS] {
        &mut self.legs
    }

    /// Whether the active plan allows step adjustment.
    pub fn allows_adjustment(&self) -> bool {
        self.allows_adjustment
    }

    /// Which legs are in swing.
    pub fn swinging(&self) -> [bool; LEGS] {
        self.legs.map(|l| l.swing.is_some())
    }

    /// Stops walking: swings in flight finish, no new step starts.
    pub fn stop(&mut self) {
        self.plan.clear();
        for leg in &mut self.legs {
            leg.next = None;
        }
    }

    /// Each leg's next step: the first of its steps lifting off from `now_s` on (after the one
    /// in flight, for a swinging leg).
    pub fn start(&mut self, now_s: f64) {
        for (leg_index, leg) in self.legs.iter_mut().enumerate() {
            let in_flight = leg.swing.map(|s| s.planned.step);
            let after = in_flight.map_or(now_s, |s| s.end_s.max(now_s));
            leg.next = self.plan.iter().position(|p| p.step.leg == leg_index && p.step.start_s >= after - 1e-9 && Some(p.step) != in_flight);
        }
    }

    /// Makes `steps` the active plan at once: a swinging leg keeps its swing unless the new plan
    /// has a step of its in progress at `now_s`, which then takes over; when `walking`, each
    /// leg's next step is picked from the new plan ([`GaitSchedule::start`]).
    pub fn replace_plan(&mut self, steps: &[PlanStep], allows_adjustment: bool, now_s: f64, walking: bool) {
        self.plan.clear();
        self.plan.extend_from_slice(steps);
        self.allows_adjustment = allows_adjustment;
        for (leg_index, leg) in self.legs.iter_mut().enumerate() {
            if let Some(sw) = &mut leg.swing {
                if let Some(p) = self.plan.iter().find(|p| p.step.leg == leg_index && p.step.start_s <= now_s && p.step.end_s > now_s) {
                    // The same step sent again (a planner re-sends the steps in progress with
                    // every window) keeps its swing's sped-up touchdown; a changed one takes over.
                    if p.step != sw.planned.step {
                        sw.touchdown_s = p.step.end_s;
                    }
                    sw.planned = *p;
                }
            }
        }
        if walking {
            self.start(now_s);
        }
    }

    /// Resolves every planned step's region again in `regions` (a new map while a plan runs:
    /// adjusted steps then stay on the regions as now perceived; a region the new map lacks
    /// leaves the step free).
    pub fn resolve_regions(&mut self, regions: &PlanarRegions, query: &RegionQuery) {
        let bounds = RegionBounds::of(regions);
        let planned = self.plan.iter_mut().chain(self.legs.iter_mut().filter_map(|l| l.swing.as_mut()).map(|sw| &mut sw.planned));
        for p in planned {
            p.region = step_region(regions, p.region_id, &p.step.touchdown_world, query);
            p.walls = walls_near(regions, &bounds, p.region_id, &p.step.touchdown_world, query);
        }
    }

    /// The schedule's clock rules for a tick at `now_s` while walking: steps whose touchdown
    /// time passed before they could lift are skipped; the lift-offs due by the next tick
    /// (`now_s + dt_s`) are held by the rules of `hold`, given which stance feet are `loaded`.
    pub fn advance(&mut self, now_s: f64, dt_s: f64, hold: LiftOffHold, loaded: &[bool; LEGS]) {
        for (leg_index, leg) in self.legs.iter_mut().enumerate() {
            while let Some(k) = leg.next {
                if leg.swing.is_none() && self.plan[k].step.end_s <= now_s {
                    leg.next = next_step_of(&self.plan, leg_index, k);
                    leg.unloaded_hold_s = 0.0;
                } else {
                    break;
                }
            }
        }
        let due = self.legs.map(|l| match (l.swing, l.next) {
            (None, Some(k)) if self.plan[k].step.start_s <= now_s + dt_s => Some(k),
            _ => None,
        });
        if due.iter().all(Option::is_none) {
            return;
        }
        // Lifting on the clock while a foot is late would leave the robot on one or no foot.
        let late = hold.for_late_feet && self.legs.iter().any(|l| l.swing.is_some_and(|sw| now_s > sw.touchdown_s));
        // A stance foot that stays, has had time to take its load and bears none has lost its
        // foothold (knocked off by a hard landing, sliding): lifting another beside it leaves
        // the robot on one foot.
        let lost = |i: usize| !loaded[i] && now_s - self.legs[i].landed_s >= hold.loading_after_landing_s;
        let unloaded = (0..LEGS).any(|i| self.legs[i].swing.is_none() && due[i].is_none() && lost(i));
        for (leg, k) in self.legs.iter_mut().zip(due) {
            let Some(k) = k else { continue };
            let for_unloaded = unloaded && leg.unloaded_hold_s < hold.for_unloaded_feet_s;
            if late || for_unloaded {
                let step = &mut self.plan[k].step;
                let delay = now_s + dt_s - step.start_s;
                step.start_s += delay;
                step.end_s += delay;
                if for_unloaded {
                    leg.unloaded_hold_s += delay;
                }
            }
        }
    }

    /// The swing contact detection should expect of `leg`: the one in flight, or (when
    /// `walking`) its next step's, as `(lift_off_s, touchdown_s)`.
    pub fn planned_swing_s(&self, leg: usize, walking: bool) -> Option<(f64, f64)> {
        let l = &self.legs[leg];
        match (l.swing, l.next) {
            (Some(sw), _) => Some((sw.planned.step.start_s, sw.touchdown_s)),
            (None, Some(k)) if walking => Some((self.plan[k].step.start_s, self.plan[k].step.end_s)),
            _ => None,
        }
    }

    /// The touchdown to declare for `leg` at `now_s` when its swing is more than `max_late_s`
    /// past its touchdown time (the caller checks the foot is still in the air).
    pub fn overdue_touchdown(&self, leg: usize, now_s: f64, max_late_s: f64) -> Option<Touchdown> {
        let sw = self.legs[leg].swing?;
        (now_s > sw.touchdown_s + max_late_s).then_some(Touchdown { leg, time_s: now_s, error_s: now_s - sw.touchdown_s, assumed: true })
    }

    /// Landings and lift-offs at `now_s`: a swinging leg with a touchdown lands (its touchdown
    /// error, foothold height and surface normal recorded); a leg out of contact and not
    /// swinging lifts off from `feet_world` when `walking` and its next step is due within half
    /// a tick. Returns the number of landings.
    pub fn land_and_lift(&mut self, now_s: f64, dt_s: f64, walking: bool, touchdowns: &[Option<Touchdown>; LEGS], contacts: &[bool; LEGS], feet_world: &[Vector3<f64>; LEGS]) -> u64 {
        let mut landings = 0;
        for leg in 0..LEGS {
            let l = &mut self.legs[leg];
            if touchdowns[leg].is_some() {
                if let Some(sw) = l.swing.take() {
                    l.touchdown_error_s = now_s - sw.planned.step.end_s;
                    l.stance_planned_height_m = Some(sw.planned.step.touchdown_world.z);
                    l.normal = sw.planned.normal;
                    l.landed_s = now_s;
                    landings += 1;
                }
            }
            if contacts[leg] || l.swing.is_some() {
                continue;
            }
            let Some(k) = l.next.filter(|&k| walking && self.plan[k].step.start_s <= now_s + 0.5 * dt_s) else { continue };
            let planned = self.plan[k];
            let foot = feet_world[leg];
            l.swing = Some(Swing {
                planned,
                touchdown_s: planned.step.end_s,
                lift_off_world: foot,
                lift_off_surface_z_m: l.stance_planned_height_m.unwrap_or(foot.z),
                target_world: planned.step.touchdown_world,
                desired: FootState { position_world_m: foot, velocity_world_m_s: Vector3::zeros(), acceleration_world_m_s2: Vector3::zeros() },
                adjuster: StepAdjuster::default(),
            });
            l.planned_foothold = planned.step.touchdown_world;
            l.stance_planned_height_m = None;
            l.unloaded_hold_s = 0.0;
            l.next = next_step_of(&self.plan, leg, k);
        }
        landings
    }

    /// The steps ahead at `now_s`, into `out` (cleared first) sorted by lift-off: the swings in
    /// flight (landing at their sped-up time, at least a tick `dt_s` from now), then each leg's
    /// steps from its next one on.
    pub fn upcoming_steps(&self, now_s: f64, dt_s: f64, out: &mut Vec<Step>) {
        out.clear();
        for leg in &self.legs {
            if let Some(sw) = leg.swing {
                let mut s = sw.planned.step;
                s.end_s = sw.touchdown_s.max(now_s + dt_s);
                out.push(s);
            }
        }
        let firsts = self.legs.map(|l| l.next);
        let from = firsts.iter().flatten().copied().min();
        if let Some(from) = from {
            for k in from..self.plan.len() {
                let p = self.plan[k].step;
                if firsts[p.leg].is_some_and(|f| k >= f) {
                    out.push(p);
                }
            }
        }
        // Unstable: the standard stable sort allocates, and steps lifting at one instant are
        // different legs.
        out.sort_unstable_by(|a, b| a.start_s.total_cmp(&b.start_s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    fn step(leg: usize, start_s: f64, end_s: f64) -> PlanStep {
        PlanStep { step: Step { leg, start_s, end_s, touchdown_world: Vector3::new(0.1 * leg as f64, 0.0, 0.02) }, normal: Vector3::z(), region: None, region_id: NO_REGION, walls: NO_WALLS }
    }

    /// A trot: legs 0 and 3 at 0.2-0.5 s, legs 1 and 2 at 0.6-0.9 s, legs 0 and 3 again at
    /// 1.0-1.3 s.
    fn trot() -> Vec<PlanStep> {
        vec![step(0, 0.2, 0.5), step(3, 0.2, 0.5), step(1, 0.6, 0.9), step(2, 0.6, 0.9), step(0, 1.0, 1.3), step(3, 1.0, 1.3)]
    }

    fn walking(plan: &[PlanStep], now_s: f64) -> GaitSchedule {
        let mut s = GaitSchedule::default();
        s.replace_plan(plan, true, now_s, true);
        s
    }

    const FEET: [Vector3<f64>; LEGS] = [Vector3::new(0.3, 0.2, 0.0), Vector3::new(0.3, -0.2, 0.0), Vector3::new(-0.3, 0.2, 0.0), Vector3::new(-0.3, -0.2, 0.0)];
    const ALL_DOWN: [bool; LEGS] = [true; LEGS];
    const NO_TOUCHDOWN: [Option<Touchdown>; LEGS] = [None; LEGS];
    const LATE: LiftOffHold = LiftOffHold { for_late_feet: true, for_unloaded_feet_s: 0.0, loading_after_landing_s: 0.0 };

    fn touchdown(leg: usize, time_s: f64) -> Option<Touchdown> {
        Some(Touchdown { leg, time_s, error_s: 0.0, assumed: false })
    }

    /// Walls within the default adjustment's reach.
    const QUERY: RegionQuery = RegionQuery { reach_m: 0.27, rise_m: 0.03, max_region_offset_m: 0.05 };

    /// One square region `id` of half-width `half_m` centred on (x, y) at height 0.
    fn square(id: u32, x: f64, y: f64, half_m: f32) -> Box<PlanarRegions> {
        let mut r: Box<PlanarRegions> = bytemuck::zeroed_box();
        r.regions[0].id = id;
        r.regions[0].world_pose_region = shared_types::Pose { position_m: [x, y, 0.0], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        r.regions[0].polygon_count = 1;
        r.regions[0].polygons[0].len = 4;
        r.regions[0].polygons[0].vertices_region_m[..4].copy_from_slice(&[[-half_m, -half_m], [half_m, -half_m], [half_m, half_m], [-half_m, half_m]]);
        r.len = 1;
        r
    }

    #[test]
    fn steps_lifting_off_together_are_read_in_leg_order_whatever_the_plan_lists() {
        let mut plan: FootstepPlan = bytemuck::Zeroable::zeroed();
        for (k, (leg, start)) in [(2u8, 0.2), (1, 0.2), (3, 0.6), (0, 0.6)].into_iter().enumerate() {
            plan.steps[k] = shared_types::Footstep { quadrant: leg, _pad: [0; 3], region_id: NO_REGION, start_time_s: start, end_time_s: start + 0.3, touchdown_world_m: [0.0; 3], surface_normal_world: [0.0, 0.0, 1.0] };
        }
        plan.len = 4;
        let (steps, n) = plan_steps(&plan, None, &QUERY);
        assert_eq!(steps[..n].iter().map(|p| p.step.leg).collect::<Vec<_>>(), [1, 2, 0, 3]);
    }

    #[test]
    fn a_new_map_resolves_the_regions_of_the_running_plan() {
        let mut planned = trot();
        planned[4].region_id = 7;
        planned[4].step.touchdown_world = Vector3::new(1.0, 0.0, 0.0);
        let mut s = walking(&planned, 0.0);
        assert!(s.plan[4].region.is_none(), "no map yet");
        s.resolve_regions(&square(7, 1.0, 0.0, 0.1), &QUERY);
        assert!(s.plan[4].region.is_some(), "the region the step names, now on the map");
        s.resolve_regions(&square(8, 1.0, 0.0, 0.1), &QUERY);
        assert!(s.plan[4].region.is_none(), "a map without it leaves the step free");
        s.resolve_regions(&square(7, 3.0, 0.0, 0.1), &QUERY);
        assert!(s.plan[4].region.is_none(), "a region of its id 2 m away (a restarted perception's) is not its region");
    }

    #[test]
    fn walking_picks_each_legs_first_step_and_standing_none() {
        let s = walking(&trot(), 0.0);
        assert_eq!(s.legs().map(|l| l.next), [Some(0), Some(2), Some(3), Some(1)]);
        let mut standing = GaitSchedule::default();
        standing.replace_plan(&trot(), false, 0.0, false);
        assert_eq!(standing.legs().map(|l| l.next), [None; LEGS]);
        assert!(!standing.allows_adjustment());
        assert_eq!(standing.planned_swing_s(0, false), None);
    }

    #[test]
    fn a_leg_lifts_off_when_its_step_is_due_and_its_foot_is_free_then_lands_on_touchdown() {
        let mut s = walking(&trot(), 0.0);
        let free = [false, true, true, false];
        assert_eq!(s.land_and_lift(0.1, DT, true, &NO_TOUCHDOWN, &free, &FEET), 0);
        assert_eq!(s.swinging(), [false; LEGS], "not due before 0.2 s");
        s.land_and_lift(0.2 - 0.4 * DT, DT, true, &NO_TOUCHDOWN, &ALL_DOWN, &FEET);
        assert_eq!(s.swinging(), [false; LEGS], "due, but contact detection holds the feet");
        s.land_and_lift(0.2 - 0.4 * DT, DT, true, &NO_TOUCHDOWN, &free, &FEET);
        assert_eq!(s.swinging(), [true, false, false, true], "due within half a tick");
        let sw = s.legs()[0].swing.expect("swinging");
        assert_eq!((sw.lift_off_world, sw.target_world, sw.touchdown_s), (FEET[0], trot()[0].step.touchdown_world, 0.5));
        assert_eq!(s.legs()[0].next, Some(4), "the leg's next step is its second");
        assert_eq!(s.planned_swing_s(0, true), Some((0.2, 0.5)));
        let landed = s.land_and_lift(0.52, DT, true, &[touchdown(0, 0.52), None, None, None], &[true, false, false, false], &FEET);
        assert_eq!(landed, 1);
        let leg = s.legs()[0];
        assert!(leg.swing.is_none());
        assert!((leg.touchdown_error_s - 0.02).abs() < 1e-12, "{}", leg.touchdown_error_s);
        assert_eq!(leg.stance_planned_height_m, Some(0.02));
    }

    #[test]
    fn a_step_whose_touchdown_passed_before_its_leg_could_lift_is_skipped() {
        let mut s = walking(&trot(), 0.0);
        s.advance(0.5, DT, LATE, &[true; LEGS]);
        assert_eq!(s.legs()[0].next, Some(4));
        assert_eq!(s.legs()[1].next, Some(2), "leg 1's step is still ahead");
        s.advance(1.3, DT, LATE, &[true; LEGS]);
        assert_eq!(s.legs().map(|l| l.next), [None; LEGS], "every step passed");
    }

    #[test]
    fn a_late_foot_holds_the_lift_offs_that_are_due_and_the_held_steps_keep_their_duration() {
        let plan = trot();
        let mut s = walking(&plan, 0.0);
        s.land_and_lift(0.2, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
        // At 0.6 s legs 0 and 3 are 0.1 s late; legs 1 and 2 are due.
        s.advance(0.6, DT, LATE, &[true; LEGS]);
        let (lift_off_s, touchdown_s) = s.planned_swing_s(1, true).expect("leg 1's next step");
        assert!((lift_off_s - (0.6 + DT)).abs() < 1e-12 && (touchdown_s - (0.9 + DT)).abs() < 1e-12, "{lift_off_s} {touchdown_s}");
        s.land_and_lift(0.6, DT, true, &NO_TOUCHDOWN, &[false; LEGS], &FEET);
        assert_eq!(s.swinging(), [true, false, false, true], "legs 1 and 2 wait");
        let mut eager = walking(&plan, 0.0);
        eager.land_and_lift(0.2, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
        eager.advance(0.6, DT, LiftOffHold { for_late_feet: false, for_unloaded_feet_s: 0.0, loading_after_landing_s: 0.0 }, &[true; LEGS]);
        assert_eq!(eager.planned_swing_s(1, true), Some((0.6, 0.9)), "without the rule the clock rules");
    }

    /// Ticks the trot's first lift-off (legs 0 and 3, due at 0.2 s) with `loaded`; when the
    /// legs lifted, and the touchdown of leg 0's step then.
    fn first_lift_off(hold: LiftOffHold, loaded: &[bool; LEGS]) -> Option<(f64, f64)> {
        let mut s = walking(&trot(), 0.0);
        let mut t = 0.2 - DT;
        while t < 0.4 {
            s.advance(t, DT, hold, loaded);
            s.land_and_lift(t, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
            if s.swinging() != [false; LEGS] {
                assert_eq!(s.swinging(), [true, false, false, true], "the pair lifts together");
                return s.legs()[0].swing.map(|sw| (t, sw.touchdown_s));
            }
            t += DT;
        }
        None
    }

    #[test]
    fn lift_offs_beside_an_unloaded_stance_foot_are_held_for_at_most_the_limit() {
        let hold = LiftOffHold { for_late_feet: true, for_unloaded_feet_s: 0.05, loading_after_landing_s: 0.05 };
        let (lifted, touchdown) = first_lift_off(hold, &[true, true, false, true]).expect("the hold ends");
        assert!((lifted - 0.25).abs() <= 2.0 * DT, "held 50 ms beside unloaded leg 2: lifted at {lifted}");
        assert!((touchdown - lifted - 0.3).abs() <= 2.0 * DT, "the held step keeps its duration: {lifted} {touchdown}");
        let (lifted, _) = first_lift_off(hold, &[true; LEGS]).expect("lifts");
        assert!((lifted - 0.2).abs() <= DT, "the feet that stay are loaded: on the clock, {lifted}");
        let (lifted, _) = first_lift_off(LATE, &[true, true, false, true]).expect("lifts");
        assert!((lifted - 0.2).abs() <= DT, "with the hold off: on the clock, {lifted}");
    }

    #[test]
    fn a_foot_later_than_the_limit_is_declared_down_with_its_lateness() {
        let mut s = walking(&trot(), 0.0);
        s.land_and_lift(0.2, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
        assert_eq!(s.overdue_touchdown(0, 0.9, 0.5), None);
        assert_eq!(s.overdue_touchdown(1, 2.0, 0.5), None, "leg 1 is not swinging");
        let t = s.overdue_touchdown(0, 1.1, 0.5).expect("declared");
        assert!(t.assumed && t.leg == 0 && (t.error_s - 0.6).abs() < 1e-12, "{t:?}");
    }

    #[test]
    fn a_new_plan_takes_over_the_swing_in_flight_when_it_has_the_legs_step_in_progress() {
        let mut s = walking(&trot(), 0.0);
        s.land_and_lift(0.2, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
        let mut replanned = trot();
        replanned[0].step.end_s = 0.45;
        replanned[0].step.touchdown_world.x = 0.5;
        s.replace_plan(&replanned[..1], true, 0.3, true);
        let sw = s.legs()[0].swing.expect("swinging");
        assert_eq!((sw.touchdown_s, sw.planned.step.touchdown_world.x), (0.45, 0.5));
        assert_eq!(s.legs()[3].swing.expect("leg 3 keeps its swing").planned, trot()[1]);
        assert_eq!(s.legs()[0].next, None, "the step in flight is not the next one");
    }

    #[test]
    fn stopping_lets_the_swings_finish_and_starts_no_step() {
        let mut s = walking(&trot(), 0.0);
        s.land_and_lift(0.2, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
        s.stop();
        assert_eq!(s.swinging(), [true, false, false, true]);
        s.land_and_lift(0.6, DT, false, &NO_TOUCHDOWN, &[false; LEGS], &FEET);
        assert_eq!(s.swinging(), [true, false, false, true]);
        let mut steps = Vec::with_capacity(8);
        s.upcoming_steps(0.6, DT, &mut steps);
        let mut legs: Vec<_> = steps.iter().map(|s| s.leg).collect();
        legs.sort_unstable();
        assert_eq!(legs, [0, 3], "only the swings in flight");
        assert!(steps.iter().all(|s| s.end_s == 0.6 + DT), "a late swing lands at least a tick from now");
    }

    #[test]
    fn the_upcoming_steps_are_the_swings_then_each_legs_steps_from_its_next_one_by_lift_off() {
        let mut s = walking(&trot(), 0.0);
        s.land_and_lift(0.2, DT, true, &NO_TOUCHDOWN, &[false, true, true, false], &FEET);
        let mut steps = Vec::with_capacity(8);
        s.upcoming_steps(0.3, DT, &mut steps);
        assert!(steps.windows(2).all(|w| w[0].start_s <= w[1].start_s), "by lift-off");
        // Steps lifting at one instant may come in either order.
        let mut starts: Vec<_> = steps.iter().map(|s| (s.start_s, s.leg)).collect();
        starts.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        assert_eq!(starts, [(0.2, 0), (0.2, 3), (0.6, 1), (0.6, 2), (1.0, 0), (1.0, 3)]);
    }
}
