//! Walking the closed loop with the planner: a [`Drive`] is what an operator would do with a
//! joystick (a velocity command held for a distance, a turn or a time), and a [`Streamer`]
//! feeds it to the streaming X-Gait planner of `cairn-planner` every
//! [`UPDATE_PERIOD_S`], sending the controller each new window, as the planner process does
//! with the velocity channel. No gait is written here: the steps are the planner's.

use cairn_planner::regions::RegionMap;
use cairn_planner::stream::{stance_yaw_rad, OnRegions, PlanOutbox, Stance, StreamCommand, StreamConfig, StreamPlanner, StreamStep};
use cairn_planner::trot_timing::TrotTimingConfig;
use cairn_planner::xgait::{preset_phase_rad, XGaitConfig, XGaitRectangle, XGaitTiming, LEGS};
use nalgebra::Vector2;
use shared_types::Gait;

use crate::closed_loop::ClosedLoop;
use crate::source::StepSource;

/// How often the streamer replans, s (the planner process replans on every estimator sample
/// it reads at this rate).
pub const UPDATE_PERIOD_S: f64 = 0.1;

/// Where the planner puts its steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footholds {
    /// On the plane through the latest footholds (blind walking).
    Blind,
    /// On the loop's planar regions ([`ClosedLoop::regions`]), the ground plane where they
    /// have none.
    Regions,
}

/// A velocity command held until a distance, a turn or a time is covered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// The gait preset.
    pub gait: Gait,
    /// Swing duration, s.
    pub swing_s: f64,
    /// Double support at each end, s.
    pub double_support_s: f64,
    /// A trot's cycle and swing follow its speed ([`TrotTimingConfig`]'s defaults).
    pub trot_timing: bool,
    /// Forward and lateral speed, body frame, m/s.
    pub linear_body_m_s: [f64; 2],
    /// Yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
    /// The body reference's acceleration limit, m/s^2 (and the yaw's, rad/s^2, at
    /// `yaw_acceleration_rad_s2`).
    pub acceleration_m_s2: f64,
    /// Yaw acceleration limit, rad/s^2.
    pub yaw_acceleration_rad_s2: f64,
    /// Stop once the body reference has travelled this far, m.
    pub distance_m: f64,
    /// Stop once it has turned this far, rad (magnitude).
    pub turn_rad: f64,
    /// Stop this long after the first lift-off, s.
    pub duration_s: f64,
    /// Step in place while the command is zero (until the duration).
    pub step_in_place: bool,
    /// Whether the controller may adjust the steps.
    pub step_adjustment: bool,
    /// Where the steps go.
    pub footholds: Footholds,
}

impl Drive {
    /// `gait` straight ahead at `speed_m_s` with swing `swing_s` and cycle `cycle_s`, the
    /// planner's default accelerations, no stop (set one), blind, step adjustment on.
    pub fn straight(gait: Gait, cycle_s: f64, swing_s: f64, speed_m_s: f64) -> Self {
        let stream = StreamConfig::default();
        Self {
            gait,
            swing_s,
            double_support_s: (0.5 * cycle_s - swing_s).max(0.0),
            trot_timing: false,
            linear_body_m_s: [speed_m_s, 0.0],
            yaw_rate_rad_s: 0.0,
            acceleration_m_s2: stream.max_linear_acceleration_m_s2,
            yaw_acceleration_rad_s2: stream.max_yaw_acceleration_rad_s2,
            distance_m: f64::INFINITY,
            turn_rad: f64::INFINITY,
            duration_s: f64::INFINITY,
            step_in_place: false,
            step_adjustment: true,
            footholds: Footholds::Blind,
        }
    }

    fn command(&self) -> StreamCommand {
        StreamCommand { linear_body_m_s: Vector2::from(self.linear_body_m_s), yaw_rate_rad_s: self.yaw_rate_rad_s }
    }
}

/// The robot's X-Gait rectangle: its nominal stance.
pub fn rectangle(l: &ClosedLoop) -> XGaitRectangle {
    XGaitRectangle::for_robot(&XGaitConfig::default(), &l.robot)
}

/// A [`Drive`] streamed through the planner.
pub struct Streamer {
    planner: StreamPlanner,
    drive: Drive,
    start_s: f64,
    next_update_s: f64,
    travelled_m: f64,
    turned_rad: f64,
    last_body: Option<(Vector2<f64>, f64)>,
    first_body: Option<(Vector2<f64>, f64)>,
    stopping: bool,
    /// Every step that has started, in lift-off order.
    pub started: Vec<StreamStep>,
    window: Vec<StreamStep>,
    outbox: PlanOutbox,
}

impl Streamer {
    /// A streamer for `drive` on loop `l` (its robot's rectangle).
    pub fn new(l: &ClosedLoop, drive: Drive) -> Self {
        let xgait = XGaitTiming { phase_rad: preset_phase_rad(drive.gait), swing_s: drive.swing_s, double_support_s: drive.double_support_s };
        let config = StreamConfig { max_linear_acceleration_m_s2: drive.acceleration_m_s2, max_yaw_acceleration_rad_s2: drive.yaw_acceleration_rad_s2, step_in_place: drive.step_in_place, ..StreamConfig::default() };
        let trot = drive.trot_timing.then(TrotTimingConfig::default);
        let planner = StreamPlanner::new(config, xgait, trot, rectangle(l));
        Self { planner, drive, start_s: f64::NAN, next_update_s: l.now_s(), travelled_m: 0.0, turned_rad: 0.0, last_body: None, first_body: None, stopping: false, started: Vec::new(), window: Vec::new(), outbox: PlanOutbox::default() }
    }


    /// How far the body reference has turned, rad.
    pub fn turned_rad(&self) -> f64 {
        self.turned_rad
    }

    /// The command now: the drive's until a limit is (about to be) reached, then zero.
    fn command(&mut self, now_s: f64) -> StreamCommand {
        let d = &self.drive;
        if let Some(b) = self.planner.body() {
            let v = b.velocity_body_m_s.norm();
            let w = b.yaw_rate_rad_s.abs();
            // Stop early enough that the ramp down ends on the limit.
            let braking_m = 0.5 * v * v / d.acceleration_m_s2 + v * UPDATE_PERIOD_S;
            let braking_rad = 0.5 * w * w / d.yaw_acceleration_rad_s2 + w * UPDATE_PERIOD_S;
            let moving = d.linear_body_m_s.iter().any(|v| v.abs() > 0.0);
            let turning = d.yaw_rate_rad_s.abs() > 0.0;
            let at_distance = moving && self.travelled_m + braking_m >= d.distance_m;
            let at_turn = turning && self.turned_rad.abs() + braking_rad >= d.turn_rad;
            let any_limit = d.distance_m.is_finite() || d.turn_rad.is_finite();
            let all_limits = (!moving || !d.distance_m.is_finite() || at_distance) && (!turning || !d.turn_rad.is_finite() || at_turn);
            if (any_limit && all_limits) || now_s >= self.start_s + d.duration_s {
                self.stopping = true;
            }
        }
        if self.stopping {
            self.planner.set_step_in_place(false);
            StreamCommand::default()
        } else {
            d.command()
        }
    }

}

impl StepSource for Streamer {
    fn start_s(&self) -> f64 {
        self.start_s
    }

    /// The stream has ended: stopped, squared up, every step landed.
    fn done(&self, _now_s: f64) -> bool {
        self.stopping && self.planner.body().is_none()
    }

    fn body_start(&self) -> Option<(Vector2<f64>, f64)> {
        self.first_body
    }

    /// Where the stream stopped (or is now).
    fn body_end(&self) -> Option<(Vector2<f64>, f64)> {
        self.last_body
    }

    /// Replans when an update is due and sends the controller the new window.
    fn step(&mut self, l: &mut ClosedLoop) {
        let now_s = l.now_s();
        if now_s + 1e-9 < self.next_update_s {
            return;
        }
        self.next_update_s += UPDATE_PERIOD_S;
        if self.start_s.is_nan() {
            self.start_s = now_s + self.planner.config().start_delay_s;
        }
        let Some(est) = l.controller.estimate() else { return };
        let contacts = l.out.status.contact.map(|c| c != 0);
        let stance = Stance { feet_world_m: est.foot_position_world_m, contacts, heading_rad: stance_yaw_rad(&est.foot_position_world_m) };
        let command = self.command(now_s);
        let sent_before = self.started.last().map_or(f64::NEG_INFINITY, |s| s.lift_off_s);
        self.started.extend(self.window.iter().filter(|s| s.lift_off_s < now_s && s.lift_off_s > sent_before));
        self.window = match self.drive.footholds {
            Footholds::Blind => self.planner.update(now_s, command, &stance, &cairn_planner::stream::Blind),
            Footholds::Regions => {
                let map = l.regions.as_deref().map(RegionMap::new).unwrap_or_else(RegionMap::empty);
                let surface = OnRegions::new(&map, self.planner.config());
                self.planner.update(now_s, command, &stance, &surface)
            }
        };
        if let Some(b) = self.planner.body() {
            if let Some((xy, yaw)) = self.last_body {
                self.travelled_m += (b.xy_world_m - xy).norm();
                self.turned_rad += b.yaw_rad - yaw;
            }
            self.last_body = Some((b.xy_world_m, b.yaw_rad));
            self.first_body.get_or_insert((b.xy_world_m, b.yaw_rad));
        }
        if let Some(plan) = self.outbox.due(&self.window, now_s, self.planner.config().preview_steps, 0, self.drive.gait as u8, self.drive.step_adjustment) {
            l.send_plan(&plan);
        }
    }
}

/// Planar regions for steps on [`Footholds::Regions`] around the loop's standing robot: region
/// `q` a flat square of half-width `half_m` centred on quadrant `q`'s X-Gait vertex of the body
/// reference a stream would start from (the stance's centre and yaw), where
/// the planner puts that leg's steps in place. Empty before there is an estimate.
pub fn squares_around_stance(l: &ClosedLoop, half_m: f64) -> Box<shared_types::PlanarRegions> {
    let mut regions: Box<shared_types::PlanarRegions> = bytemuck::zeroed_box();
    let Some(est) = l.controller.estimate() else { return regions };
    let feet = est.foot_position_world_m;
    let centre = feet.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / LEGS as f64;
    let r = nalgebra::Rotation2::new(stance_yaw_rad(&feet));
    let rect = rectangle(l);
    for (q, foot) in feet.iter().enumerate() {
        let at = centre + r * rect.vertex_body(q);
        let region = &mut regions.regions[q];
        region.id = q as u32;
        region.world_pose_region = shared_types::Pose { position_m: [at.x, at.y, foot.z], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] };
        region.polygon_count = 1;
        let h = half_m as f32;
        region.polygons[0].len = 4;
        region.polygons[0].vertices_region_m[..4].copy_from_slice(&[[-h, -h], [h, -h], [h, h], [-h, h]]);
    }
    regions.len = LEGS as u32;
    regions
}
