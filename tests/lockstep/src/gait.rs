//! Hand-written footstep plans for the closed-loop tests (not the planner): periodic trot,
//! pace and amble along a straight line from the robot's estimated stance, streamed as windows
//! of at most `MAX_STEPS` steps.
//!
//! Leg `l` lifts off at `start + (k + phase_l) T` and lands `swing_s` later, on the body
//! reference at touchdown plus the leg's offset in the starting stance plus half a stance
//! duration of travel (the neutral point, so the foot spends its stance centred under its hip).
//! The body reference accelerates to `speed` over `ramp_s`.

use nalgebra::Vector3;
use shared_types::{Footstep, FootstepPlan, PlanarRegions, Pose, MAX_STEPS};

/// Gaits by leg phase offset (legs by quadrant: FL, FR, HL, HR).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gait {
    /// Diagonal pairs half a cycle apart.
    Trot,
    /// Lateral pairs half a cycle apart.
    Pace,
    /// Four beats, a quarter cycle apart, hind left, front left, hind right, front right.
    Amble,
}

impl Gait {
    fn phase(self, leg: usize) -> f64 {
        match self {
            Gait::Trot => [0.0, 0.5, 0.5, 0.0][leg],
            Gait::Pace => [0.0, 0.5, 0.0, 0.5][leg],
            Gait::Amble => [0.25, 0.75, 0.0, 0.5][leg],
        }
    }

    fn code(self) -> u8 {
        (match self {
            Gait::Trot => shared_types::Gait::Trot,
            Gait::Pace => shared_types::Gait::Pace,
            Gait::Amble => shared_types::Gait::Amble,
        }) as u8
    }
}

/// A periodic gait along world x.
#[derive(Debug, Clone, Copy)]
pub struct GaitPlan {
    /// The gait.
    pub gait: Gait,
    /// Cycle period `T`, s.
    pub cycle_s: f64,
    /// Swing duration, s.
    pub swing_s: f64,
    /// Forward speed, m/s.
    pub speed_m_s: f64,
    /// Time to reach the speed, s.
    pub ramp_s: f64,
    /// When the first cycle starts, s (the plans' clock).
    pub start_s: f64,
    /// Stop after this distance, m.
    pub distance_m: f64,
    /// Or after this long, s (for trotting in place).
    pub duration_s: f64,
    /// Stance at the start: each foot, world (from the controller's estimate).
    pub feet_world: [Vector3<f64>; 4],
    /// Whether the controller may adjust the steps.
    pub step_adjustment: bool,
    /// Each leg's steps lie on the planar region whose id is the leg's index (quadrant);
    /// otherwise on none.
    pub region_per_leg: bool,
}

impl GaitPlan {
    /// Distance the body reference has travelled at `t`.
    pub fn travel_m(&self, t: f64) -> f64 {
        let t = (t - self.start_s).max(0.0);
        let v = self.speed_m_s;
        let d = if t < self.ramp_s { 0.5 * v * t * t / self.ramp_s } else { 0.5 * v * self.ramp_s + v * (t - self.ramp_s) };
        d.min(self.distance_m)
    }

    /// Every step, in lift-off order, until the distance is covered (plus one cycle to close
    /// the stance).
    pub fn steps(&self) -> Vec<(usize, f64, f64, Vector3<f64>)> {
        let mut out = Vec::new();
        let stance_s = self.cycle_s - self.swing_s;
        let mut k = 0;
        loop {
            let mut any = false;
            for leg in 0..4 {
                let lift = self.start_s + (k as f64 + self.gait.phase(leg)) * self.cycle_s;
                let land = lift + self.swing_s;
                // The last step lands where the body reference stops.
                let before = self.travel_m(lift);
                if before >= self.distance_m - 1e-9 || lift > self.start_s + self.duration_s {
                    continue;
                }
                any = true;
                let travel = self.travel_m(land + 0.5 * stance_s);
                out.push((leg, lift, land, self.feet_world[leg] + Vector3::new(travel, 0.0, 0.0)));
            }
            if !any {
                break;
            }
            k += 1;
        }
        out.sort_by(|a, b| a.1.total_cmp(&b.1));
        out
    }

    /// The plan sample with the next steps lifting off at or after `now_s` (at most
    /// `MAX_STEPS`), times counted from 0 of the plans' clock.
    pub fn window(&self, plan_id: u64, now_s: f64) -> FootstepPlan {
        let mut p: FootstepPlan = bytemuck::Zeroable::zeroed();
        p.plan_id = plan_id;
        p.start_ns = 0;
        p.gait = self.gait.code();
        p.step_adjustment = u8::from(self.step_adjustment);
        let mut n = 0;
        for (leg, lift, land, at) in self.steps().into_iter().filter(|s| s.1 >= now_s).take(MAX_STEPS) {
            p.steps[n] = Footstep {
                quadrant: leg as u8,
                _pad: [0; 3],
                region_id: if self.region_per_leg { leg as u32 } else { shared_types::NO_REGION },
                start_time_s: lift,
                end_time_s: land,
                touchdown_world_m: at.into(),
                surface_normal_world: [0.0, 0.0, 1.0],
            };
            n += 1;
        }
        p.len = n as u32;
        p
    }
}

/// Planar regions for a plan made with `region_per_leg`: region `l` a flat square of half-width
/// `half_m` centred on foot `l`.
pub fn squares_around(feet_world: &[Vector3<f64>; 4], half_m: f64) -> Box<PlanarRegions> {
    let mut regions: Box<PlanarRegions> = bytemuck::zeroed_box();
    for (leg, foot) in feet_world.iter().enumerate() {
        let r = &mut regions.regions[leg];
        r.id = leg as u32;
        r.world_pose_region = Pose { position_m: [foot.x, foot.y, foot.z], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        r.polygon_count = 1;
        let h = half_m as f32;
        r.polygons[0].len = 4;
        r.polygons[0].vertices_region_m[..4].copy_from_slice(&[[-h, -h], [h, -h], [h, h], [-h, h]]);
    }
    regions.len = 4;
    regions
}
