//! Hand-written footstep plans for the closed-loop trials (not the planner): periodic trot,
//! pace and amble from the robot's estimated stance along a path of constant curvature, with a
//! turn in place on top, streamed as windows of at most `MAX_STEPS` steps.
//!
//! Leg `l` lifts off at `start + (k + phase_l) T` and lands `swing_s` later, where the body
//! reference will be half a stance duration after touchdown (the neutral point, so the foot
//! spends its stance centred under its hip) carries the leg's offset in the starting stance. The
//! body reference starts at the stance's centre heading `heading_rad`; it travels `s(t)` along
//! the path, accelerating to `speed_m_s` over `ramp_s`, and turns by `curvature_1_m s(t)` plus a
//! turn in place `psi(t)` at `yaw_rate_rad_s` (same ramp) up to `turn_rad`. Touchdown heights
//! and normals are the start stance's (flat ground) or, with a terrain, the terrain's under
//! each foothold.

use nalgebra::{Rotation2, Vector2, Vector3};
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

/// The terrain under world (x, y): its height, m, and upward unit normal; `None` where there
/// is none (the foothold then keeps the start stance's height on flat ground).
pub type Ground<'a> = &'a dyn Fn(f64, f64) -> Option<(f64, [f64; 3])>;

/// A step of a plan: leg, lift-off and touchdown time (s), touchdown position and surface
/// normal, world.
pub type PlannedStep = (usize, f64, f64, Vector3<f64>, [f64; 3]);

/// A periodic gait along a path.
#[derive(Debug, Clone, Copy)]
pub struct GaitPlan {
    /// The gait.
    pub gait: Gait,
    /// Cycle period `T`, s.
    pub cycle_s: f64,
    /// Swing duration, s.
    pub swing_s: f64,
    /// Speed along the path, m/s.
    pub speed_m_s: f64,
    /// Time to reach the speed (and the yaw rate), s.
    pub ramp_s: f64,
    /// When the first cycle starts, s (the plans' clock).
    pub start_s: f64,
    /// Stop after this distance along the path, m (and the turn in place).
    pub distance_m: f64,
    /// Or after this long, s (for trotting in place).
    pub duration_s: f64,
    /// Stance at the start: each foot, world (from the controller's estimate).
    pub feet_world: [Vector3<f64>; 4],
    /// Direction of travel at the start, world yaw, rad (0: along world x).
    pub heading_rad: f64,
    /// Curvature of the path, 1/m (positive turns left; 0 straight).
    pub curvature_1_m: f64,
    /// Rate of the turn in place, rad/s (positive left).
    pub yaw_rate_rad_s: f64,
    /// Total turn in place, rad (its magnitude; the sign is the rate's).
    pub turn_rad: f64,
    /// Whether the controller may adjust the steps.
    pub step_adjustment: bool,
    /// Each leg's steps lie on the planar region whose id is the leg's index (quadrant);
    /// otherwise on none.
    pub region_per_leg: bool,
}

/// Distance covered at `t` s into a motion accelerating uniformly to `rate` over `ramp_s`,
/// capped at `cap`.
fn ramped(rate: f64, ramp_s: f64, t: f64, cap: f64) -> f64 {
    let t = t.max(0.0);
    let d = if t < ramp_s { 0.5 * rate * t * t / ramp_s } else { 0.5 * rate * ramp_s + rate * (t - ramp_s) };
    d.min(cap)
}

impl GaitPlan {
    /// A plan of `gait` straight along world x at `speed_m_s` from the stance `feet_world`,
    /// starting at `start_s`, with a 2 s speed ramp, step adjustment allowed, no distance or
    /// duration limit (set them).
    pub fn straight(gait: Gait, cycle_s: f64, swing_s: f64, speed_m_s: f64, start_s: f64, feet_world: [Vector3<f64>; 4]) -> Self {
        Self {
            gait,
            cycle_s,
            swing_s,
            speed_m_s,
            ramp_s: 2.0,
            start_s,
            distance_m: f64::INFINITY,
            duration_s: f64::INFINITY,
            feet_world,
            heading_rad: 0.0,
            curvature_1_m: 0.0,
            yaw_rate_rad_s: 0.0,
            turn_rad: 0.0,
            step_adjustment: true,
            region_per_leg: false,
        }
    }

    /// Distance the body reference has travelled along the path at `t`.
    pub fn travel_m(&self, t: f64) -> f64 {
        ramped(self.speed_m_s, self.ramp_s, t - self.start_s, self.distance_m)
    }

    /// The turn in place at `t` (signed), rad.
    pub fn turned_rad(&self, t: f64) -> f64 {
        ramped(self.yaw_rate_rad_s.abs(), self.ramp_s, t - self.start_s, self.turn_rad.abs()) * self.yaw_rate_rad_s.signum()
    }

    /// The body reference at `t`: position (x, y) and yaw, world.
    pub fn body_at(&self, t: f64) -> (Vector2<f64>, f64) {
        let centre = self.feet_world.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / 4.0;
        let s = self.travel_m(t);
        let k = self.curvature_1_m;
        let along = if k.abs() < 1e-9 { Vector2::new(s, 0.0) } else { Vector2::new((k * s).sin() / k, (1.0 - (k * s).cos()) / k) };
        (centre + Rotation2::new(self.heading_rad) * along, self.heading_rad + k * s + self.turned_rad(t))
    }

    /// Whether the plan has covered its distance and its turn by `t`.
    fn done_at(&self, t: f64) -> bool {
        self.travel_m(t) >= self.distance_m - 1e-9 && self.turned_rad(t).abs() >= self.turn_rad.abs() - 1e-9
    }

    /// Every step, in lift-off order, until the distance and turn are covered (plus one cycle
    /// to close the stance), with its touchdown on `ground` when given.
    pub fn steps(&self, ground: Option<Ground>) -> Vec<PlannedStep> {
        let mut out = Vec::new();
        let stance_s = self.cycle_s - self.swing_s;
        let (centre, yaw0) = self.body_at(self.start_s);
        let offsets = self.feet_world.map(|f| Rotation2::new(-yaw0) * (f.xy() - centre));
        let mut k = 0;
        loop {
            let mut any = false;
            for (leg, offset) in offsets.iter().enumerate() {
                let lift = self.start_s + (k as f64 + self.gait.phase(leg)) * self.cycle_s;
                let land = lift + self.swing_s;
                // The last step lands where the body reference stops.
                if self.done_at(lift) || lift > self.start_s + self.duration_s {
                    continue;
                }
                any = true;
                let (body, yaw) = self.body_at(land + 0.5 * stance_s);
                let xy = body + Rotation2::new(yaw) * offset;
                let (z, normal) = ground.and_then(|g| g(xy.x, xy.y)).unwrap_or((self.feet_world[leg].z, [0.0, 0.0, 1.0]));
                out.push((leg, lift, land, Vector3::new(xy.x, xy.y, z), normal));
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
    /// `MAX_STEPS`), times counted from 0 of the plans' clock, footholds on `ground` when given.
    pub fn window(&self, plan_id: u64, now_s: f64, ground: Option<Ground>) -> FootstepPlan {
        let mut p: FootstepPlan = bytemuck::Zeroable::zeroed();
        p.plan_id = plan_id;
        p.start_ns = 0;
        p.gait = self.gait.code();
        p.step_adjustment = u8::from(self.step_adjustment);
        let mut n = 0;
        for (leg, lift, land, at, normal) in self.steps(ground).into_iter().filter(|s| s.1 >= now_s).take(MAX_STEPS) {
            p.steps[n] = Footstep {
                quadrant: leg as u8,
                _pad: [0; 3],
                region_id: if self.region_per_leg { leg as u32 } else { shared_types::NO_REGION },
                start_time_s: lift,
                end_time_s: land,
                touchdown_world_m: at.into(),
                surface_normal_world: normal,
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
