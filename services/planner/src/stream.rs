//! The streaming X-Gait planner (paper section 4.1): timed steps from a velocity command,
//! updated as the robot walks.
//!
//! Owns the body reference (a pose in SE(2) moving with the command), the step clock and the
//! steps planned so far. Each [`StreamPlanner::update`]:
//! - keeps every step that has started (lifted off before `now`) as it was, and replans the
//!   rest: a new command changes only steps not yet started;
//! - moves the body reference from its pose at `now` along the commanded SE(2) path, its
//!   velocity approaching the command within acceleration limits (so a joystick's step change
//!   becomes a ramp the controller can follow);
//! - schedules the steps after the last started one in X-Gait order and timing
//!   ([`crate::xgait`]; with `[trot_timing]`, a trot's cycle follows the commanded speed);
//! - places each step at its X-Gait rectangle vertex around the body reference at the step's
//!   keyframe, `keyframe_stance_fraction` of the stance after touchdown (module docs of
//!   [`StreamConfig`]), and projects it onto the terrain: a [`StepSurface`] (planar regions)
//!   where it has one, else the least-squares plane through each leg's most recent foothold in
//!   contact (blind walking, the paper's slope experiment);
//! - returns the window the controller gets: the steps in progress, unchanged, and the next
//!   `preview_steps` steps.
//!
//! With a zero command the legs square up under the stopped body and the stream ends (the
//! robot stands), unless `step_in_place` keeps it stepping; the next command starts again from
//! the estimated stance. Deterministic: no clock is read, time comes in as arguments.

use nalgebra::{Rotation2, Vector2, Vector3};
use serde::Deserialize;
use shared_types::{Footstep, FootstepPlan, NO_REGION};

use crate::regions::{RegionMap, Risers};
use crate::trot_timing::{trot_timing, TrotTimingConfig};
use crate::xgait::{XGaitRectangle, XGaitTiming, LEGS};

/// The streaming planner's settings (`[stream]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StreamConfig {
    /// Steps in the window sent to the controller. Default 16 (IHMC's step stream keeps 16).
    pub preview_steps: usize,
    /// Delay from the first command to the first lift-off, s. Default 0.5: the controller plans
    /// its DCM over the steps ahead, and a step due at once leaves it no time to shift weight.
    pub start_delay_s: f64,
    /// Largest linear acceleration of the body reference, m/s^2. Default 0.25: the closed-loop
    /// trots reach 0.45 m/s in about 2 s, which the controller tracks on every seed measured.
    pub max_linear_acceleration_m_s2: f64,
    /// Largest yaw acceleration of the body reference, rad/s^2. Default 0.15 (0.3 rad/s in 2 s,
    /// the closed-loop turn in place).
    pub max_yaw_acceleration_rad_s2: f64,
    /// Where in its stance a step's rectangle vertex is taken: the body reference at touchdown
    /// plus this fraction of the stance duration, 0 to 1. Default 0.5: the foot then spends its
    /// stance centred under its hip (the paper takes the vertex at the step's start, which on
    /// a 0.8 s trot at 0.45 m/s lands the foot 0.26 m further back).
    pub keyframe_stance_fraction: f64,
    /// Keep stepping in place under a zero command (pushes while standing still are caught by
    /// stepping). Default false: a zero command squares the feet up and stands.
    pub step_in_place: bool,
    /// A leg whose foot is within this of its rectangle vertex under a stopped body needs no
    /// step to square up, m. Default 0.02.
    pub square_up_tolerance_m: f64,
    /// Time step of the body reference's integration, s. Default 0.01.
    pub integration_step_s: f64,
    /// On planar regions, how far inside a region's edge a step must land, m. Default 0.02
    /// (IHMC's paw planner projects 0.02 m inside the edge).
    pub region_margin_m: f64,
    /// How far a step may be moved to get inside a region by the margin, m. Default 0.03
    /// (IHMC's wiggle); a step that cannot is put on the ground plane.
    pub region_max_shift_m: f64,
    /// On planar regions, how far a step must stay from a riser (the edge of a region rising
    /// more than `riser_height_m` beside it), m. Default 0.07: LLAMA's shin is a 0.03 m
    /// capsule, wider than its 0.025 m foot, and leans a few degrees at stance. Measured on the
    /// steps trials: a step 2.5 mm short of a 14 cm riser put the foot against its wall and the
    /// shin on its edge, and every walk fell there; at 0.05 a foot 3.2-3.7 cm past a 14 cm
    /// step-down (5 cm planned, less after step adjustment) had its shin on the edge above it
    /// (seeds 2-3 of 5 on course a); 0.07 took the steps trials from 4 to 11 of 15 with the
    /// controller's own riser clearance (`step_adjustment.riser_clearance_m`).
    pub riser_clearance_m: f64,
    /// A region this much higher than a step is a riser to it, m. Default 0.03.
    pub riser_height_m: f64,
    /// How far a step may be moved off a riser, m; a step that would need more stays. Default 0.1.
    pub riser_max_shift_m: f64,
}

impl Default for StreamConfig {
    fn default() -> Self {
        Self {
            preview_steps: 16,
            start_delay_s: 0.5,
            max_linear_acceleration_m_s2: 0.25,
            max_yaw_acceleration_rad_s2: 0.15,
            keyframe_stance_fraction: 0.5,
            step_in_place: false,
            square_up_tolerance_m: 0.02,
            integration_step_s: 0.01,
            region_margin_m: 0.02,
            region_max_shift_m: 0.03,
            riser_clearance_m: 0.07,
            riser_height_m: 0.03,
            riser_max_shift_m: 0.1,
        }
    }
}

/// Why a [`StreamConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StreamConfigError {
    /// A value is not a positive number.
    #[error("stream.{0} must be a positive number")]
    NotPositive(&'static str),
    /// The window cannot hold a step, or more than a plan sample holds.
    #[error("stream.preview_steps must lie in 1..={max}")]
    PreviewSteps {
        /// The largest window.
        max: usize,
    },
    /// A distance is negative or not a number.
    #[error("stream.{0} must be zero or a positive number")]
    Negative(&'static str),
    /// The keyframe fraction is not in [0, 1].
    #[error("stream.keyframe_stance_fraction must lie in [0, 1]")]
    KeyframeFraction,
}

impl StreamConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), StreamConfigError> {
        if !(1..=shared_types::MAX_STEPS).contains(&self.preview_steps) {
            return Err(StreamConfigError::PreviewSteps { max: shared_types::MAX_STEPS });
        }
        let positive = [
            ("start_delay_s", self.start_delay_s),
            ("max_linear_acceleration_m_s2", self.max_linear_acceleration_m_s2),
            ("max_yaw_acceleration_rad_s2", self.max_yaw_acceleration_rad_s2),
            ("square_up_tolerance_m", self.square_up_tolerance_m),
            ("integration_step_s", self.integration_step_s),
        ];
        for (key, v) in [("region_margin_m", self.region_margin_m), ("region_max_shift_m", self.region_max_shift_m), ("riser_clearance_m", self.riser_clearance_m), ("riser_height_m", self.riser_height_m), ("riser_max_shift_m", self.riser_max_shift_m)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(StreamConfigError::Negative(key));
            }
        }
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(StreamConfigError::NotPositive(key));
            }
        }
        if !(0.0..=1.0).contains(&self.keyframe_stance_fraction) {
            return Err(StreamConfigError::KeyframeFraction);
        }
        Ok(())
    }
}

/// A velocity command: body frame, x forward, y left.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StreamCommand {
    /// Forward and lateral speed, body frame, m/s.
    pub linear_body_m_s: Vector2<f64>,
    /// Yaw rate, rad/s (positive left).
    pub yaw_rate_rad_s: f64,
}

impl StreamCommand {
    fn is_zero(&self) -> bool {
        self.linear_body_m_s.norm() < 1e-9 && self.yaw_rate_rad_s.abs() < 1e-9
    }
}

/// The body reference at a time: SE(2) pose and body-frame velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyReference {
    /// When, s.
    pub time_s: f64,
    /// Position, world x-y, m.
    pub xy_world_m: Vector2<f64>,
    /// Yaw, world, rad (not wrapped).
    pub yaw_rad: f64,
    /// Velocity, body frame, m/s.
    pub velocity_body_m_s: Vector2<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
}

/// A surface point a step is projected to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// The touchdown, world, m.
    pub point_world_m: Vector3<f64>,
    /// Upward unit normal, world.
    pub normal_world: Vector3<f64>,
    /// The planar region it lies on, or [`NO_REGION`].
    pub region_id: u32,
}

/// Terrain a step can be projected onto (planar regions); `None` where it has nothing, and the
/// step falls back to the ground plane.
pub trait StepSurface {
    /// The point under world `xy`, if any.
    fn project(&self, xy_world_m: Vector2<f64>) -> Option<SurfacePoint>;
}

/// No terrain model: every step goes on the ground plane (blind walking).
#[derive(Debug, Clone, Copy, Default)]
pub struct Blind;

impl StepSurface for Blind {
    fn project(&self, _: Vector2<f64>) -> Option<SurfacePoint> {
        None
    }
}

/// Planar regions as a step surface: a step lands `min_inside_m` inside the highest region
/// under it, moved by at most `max_shift_m` to get there (the A* planner's `doProjection`).
#[derive(Debug, Clone, Copy)]
pub struct OnRegions<'a> {
    /// The regions.
    pub map: &'a RegionMap,
    /// Margin from a region's edge, m.
    pub min_inside_m: f64,
    /// Largest move, m.
    pub max_shift_m: f64,
    /// The risers steps keep off (`StreamConfig::riser_*`).
    pub risers: Risers,
}

impl<'a> OnRegions<'a> {
    /// `map` with the margins of `config`.
    pub fn new(map: &'a RegionMap, config: &StreamConfig) -> Self {
        Self { map, min_inside_m: config.region_margin_m, max_shift_m: config.region_max_shift_m, risers: Risers { clearance_m: config.riser_clearance_m, height_m: config.riser_height_m, max_shift_m: config.riser_max_shift_m } }
    }
}

impl StepSurface for OnRegions<'_> {
    fn project(&self, xy_world_m: Vector2<f64>) -> Option<SurfacePoint> {
        let p = self.map.project_inside(xy_world_m, self.min_inside_m, self.max_shift_m)?;
        let p = self.map.away_from_risers(p, &self.risers);
        Some(SurfacePoint { point_world_m: p.point_world_m, normal_world: p.normal_world, region_id: p.region_id })
    }
}

/// A timed step of the stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamStep {
    /// Quadrant index (FL, FR, HL, HR).
    pub quadrant: usize,
    /// Lift-off, s.
    pub lift_off_s: f64,
    /// Touchdown, s.
    pub touchdown_s: f64,
    /// Touchdown position, world, m.
    pub touchdown_world_m: Vector3<f64>,
    /// Upward unit normal there, world.
    pub normal_world: Vector3<f64>,
    /// Planar region, or [`NO_REGION`].
    pub region_id: u32,
}

/// Where the robot's feet are: estimated positions, world, and which are in contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    /// Each foot, world, m (by quadrant).
    pub feet_world_m: [Vector3<f64>; LEGS],
    /// Which feet are in contact.
    pub contacts: [bool; LEGS],
    /// The heading a stream starts in, world, rad: the stance's own yaw ([`stance_yaw_rad`]).
    /// The controller turns the body by how far the footholds' stance turns, so a stream
    /// started along the stance keeps the body's yaw; started along the base's yaw instead
    /// (1.8 deg off the stance after the lockstep stand-up) the first steps turned the body by
    /// the difference, and the 450 N lateral push at 0.45 m/s fell on seed 1.
    pub heading_rad: f64,
}

/// The yaw of a stance (by quadrant): from the hind pair's midpoint to the front pair's.
pub fn stance_yaw_rad(feet_world_m: &[Vector3<f64>; LEGS]) -> f64 {
    let d = (feet_world_m[0] + feet_world_m[1] - feet_world_m[2] - feet_world_m[3]).xy();
    d.y.atan2(d.x)
}

/// The streaming planner (module docs).
#[derive(Debug, Clone)]
pub struct StreamPlanner {
    config: StreamConfig,
    xgait: XGaitTiming,
    trot: Option<TrotTimingConfig>,
    rectangle: XGaitRectangle,
    command: StreamCommand,
    /// The body reference at the last update; `None` while standing (not streaming).
    body: Option<BodyReference>,
    /// Steps planned, by lift-off; the started ones first.
    steps: Vec<StreamStep>,
    /// Each leg's foothold before the kept steps (the last landed step, or the stance).
    settled_world_m: [Vector3<f64>; LEGS],
    /// Each leg's most recent position in contact, for the ground plane.
    ground_points_world_m: [Option<Vector3<f64>>; LEGS],
    /// Whether the last update squared up and ended the stream.
    rested: bool,
    /// The first lift-off of a stream that has not stepped yet, s.
    first_lift_off_s: f64,
}

impl StreamPlanner {
    /// A planner with gait timing `xgait` (and, given, the trot's speed-dependent timing) and
    /// the stance `rectangle`; configs are validated by the caller.
    pub fn new(config: StreamConfig, xgait: XGaitTiming, trot: Option<TrotTimingConfig>, rectangle: XGaitRectangle) -> Self {
        Self {
            config,
            xgait,
            trot,
            rectangle,
            command: StreamCommand::default(),
            body: None,
            steps: Vec::with_capacity(4 * config.preview_steps),
            settled_world_m: [Vector3::zeros(); LEGS],
            ground_points_world_m: [None; LEGS],
            rested: false,
            first_lift_off_s: 0.0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &StreamConfig {
        &self.config
    }

    /// Turns stepping in place under a zero command on or off (an operator letting go of the
    /// stick: the next zero-command update squares up and stands).
    pub fn set_step_in_place(&mut self, on: bool) {
        self.config.step_in_place = on;
    }

    /// The body reference at the last update, if streaming.
    pub fn body(&self) -> Option<&BodyReference> {
        self.body.as_ref()
    }

    /// The gait timing a step lifting off under `command` gets.
    pub fn timing_for(&self, command: &StreamCommand) -> XGaitTiming {
        match self.trot {
            Some(t) if (self.xgait.phase_rad - std::f64::consts::PI).abs() < 1e-9 => {
                let (cycle, swing) = trot_timing(&t, command.linear_body_m_s.norm());
                XGaitTiming { phase_rad: self.xgait.phase_rad, swing_s: swing, double_support_s: (0.5 * cycle - swing).max(0.0) }
            }
            _ => self.xgait,
        }
    }

    /// Replans at `now_s` for `command`, the robot standing as `stance`, steps projected onto
    /// `surface` where it has terrain; returns the window ([`Self::window`]).
    pub fn update(&mut self, now_s: f64, command: StreamCommand, stance: &Stance, surface: &dyn StepSurface) -> Vec<StreamStep> {
        self.observe(stance);
        // A stream that squared up ends once its last planned step has landed.
        let pending = self.steps.iter().any(|s| s.touchdown_s >= now_s);
        self.settle(now_s);
        if self.body.is_none() || (self.rested && !pending) {
            if command.is_zero() && !self.config.step_in_place {
                self.body = None;
                self.command = command;
                return Vec::new();
            }
            // The body reference starts moving with the first step: a body that ran ahead of
            // feet still standing would put every foothold a start delay's travel further on.
            self.first_lift_off_s = now_s + self.config.start_delay_s;
            self.body = Some(stance_body(self.first_lift_off_s, &stance.feet_world_m, stance.heading_rad));
            self.settled_world_m = stance.feet_world_m;
            self.steps.clear();
        } else if let Some(b) = self.body {
            self.body = Some(advance(&self.config, &b, &self.command, now_s));
        }
        self.command = command;
        self.generate(now_s, surface);
        self.window(now_s)
    }

    /// Each leg in contact and not in a planned swing gives its position to the ground plane.
    fn observe(&mut self, stance: &Stance) {
        for q in 0..LEGS {
            if stance.contacts[q] && stance.feet_world_m[q].iter().all(|v| v.is_finite()) {
                self.ground_points_world_m[q] = Some(stance.feet_world_m[q]);
            }
        }
    }

    /// Drops the steps not yet started (they are replanned) and folds landed ones into the
    /// settled footholds, keeping the last started step as the clock's reference.
    fn settle(&mut self, now_s: f64) {
        self.steps.retain(|s| s.lift_off_s < now_s);
        let last_start = self.steps.last().map(|s| s.lift_off_s);
        let settled = &mut self.settled_world_m;
        self.steps.retain(|s| {
            let keep = s.touchdown_s >= now_s || Some(s.lift_off_s) == last_start;
            if !keep {
                settled[s.quadrant] = s.touchdown_world_m;
            }
            keep
        });
    }

    /// Schedules and places the steps after the last started one until the window is full.
    fn generate(&mut self, now_s: f64, surface: &dyn StepSurface) {
        let Some(body_now) = self.body else { return };
        // A trot slowing down keeps the timing of the speed it still has: the slow trot's long
        // cycle at speed would stretch the strides (measured: every trot stopped from 1.2 m/s
        // fell in its last steps).
        let speed = StreamCommand { linear_body_m_s: Vector2::new(self.command.linear_body_m_s.norm().max(body_now.velocity_body_m_s.norm()), 0.0), yaw_rate_rad_s: 0.0 };
        let timing = self.timing_for(&speed);
        let mut feet = self.settled_world_m;
        for s in &self.steps {
            feet[s.quadrant] = s.touchdown_world_m;
        }
        let earliest = if self.steps.is_empty() { self.first_lift_off_s.max(now_s) } else { now_s };
        let (mut q, mut lift) = match self.steps.last() {
            Some(s) => {
                let (next, delay) = timing.next_step(s.quadrant);
                (next, (s.lift_off_s + delay).max(earliest))
            }
            None => (timing.step_order()[0], earliest),
        };
        let (mut planned, mut resting) = (0, 0);
        self.rested = false;
        while planned < self.config.preview_steps {
            let land = lift + timing.swing_s;
            let keyframe = land + self.config.keyframe_stance_fraction * (timing.period_s() - timing.swing_s);
            let trajectory = advance(&self.config, &body_now, &self.command, keyframe);
            let xy = trajectory.xy_world_m + Rotation2::new(trajectory.yaw_rad) * self.rectangle.vertex_body(q);
            let at = surface.project(xy).unwrap_or_else(|| self.on_ground_plane(xy));
            let stopped = self.command.is_zero() && !self.config.step_in_place && trajectory.velocity_body_m_s.norm() < 1e-6 && trajectory.yaw_rate_rad_s.abs() < 1e-6;
            let (next, delay) = timing.next_step(q);
            if stopped && (feet[q].xy() - at.point_world_m.xy()).norm() <= self.config.square_up_tolerance_m {
                resting += 1;
                if resting >= LEGS {
                    self.rested = true;
                    break;
                }
                // A foot that stays takes no time: were its slot kept, a replan would put the
                // next foot's square-up a slot later every time, and it would never lift
                // (measured: a trot stopped with two feet squared stepped in place for minutes).
                q = next;
                continue;
            } else {
                resting = 0;
                feet[q] = at.point_world_m;
                let step = StreamStep { quadrant: q, lift_off_s: lift, touchdown_s: land, touchdown_world_m: at.point_world_m, normal_world: at.normal_world, region_id: at.region_id };
                self.steps.push(step);
                planned += 1;
            }
            q = next;
            lift += delay;
        }
    }

    /// The point under `xy` on the plane through the legs' latest footholds (level through
    /// their mean height when they span no plane; at 0 before any foothold).
    fn on_ground_plane(&self, xy: Vector2<f64>) -> SurfacePoint {
        let mut points = [Vector3::zeros(); LEGS];
        let mut n = 0;
        for p in self.ground_points_world_m.iter().flatten() {
            points[n] = *p;
            n += 1;
        }
        let (centre, slope) = match cairn_robots::ground_fit::fit_plane(&points[..n]) {
            Some(plane) => plane,
            None if n > 0 => (points[..n].iter().sum::<Vector3<f64>>() / n as f64, Vector2::zeros()),
            None => (Vector3::zeros(), Vector2::zeros()),
        };
        let z = centre.z + slope.dot(&(xy - centre.xy()));
        SurfacePoint { point_world_m: Vector3::new(xy.x, xy.y, z), normal_world: Vector3::new(-slope.x, -slope.y, 1.0).normalize(), region_id: NO_REGION }
    }

    /// The steps in progress at `now_s` and the next `preview_steps` after them. Steps in
    /// progress are sent again, unchanged: a leg whose lift-off falls on the update's instant
    /// may not have lifted yet in the controller, which then still finds its step (without
    /// them, updates that coincide with lift-offs silently dropped every step).
    pub fn window(&self, now_s: f64) -> Vec<StreamStep> {
        let in_progress = self.steps.iter().filter(|s| s.lift_off_s < now_s && s.touchdown_s > now_s);
        let ahead = self.steps.iter().filter(|s| s.lift_off_s >= now_s).take(self.config.preview_steps);
        in_progress.chain(ahead).copied().collect()
    }
}

/// What goes to the controller: a window is sent when [`needs_resend`] says it changed, each as
/// a plan sample with the next id. Every planner loop (the processes and the lockstep walks)
/// sends through one.
#[derive(Debug, Clone, Default)]
pub struct PlanOutbox {
    sent: Vec<StreamStep>,
    plan_id: u64,
}

impl PlanOutbox {
    /// The plan sample to send for `window` at `now_s` (times from `start_ns`), or `None` when
    /// the controller already has it; `preview_steps` is the window's length when full.
    pub fn due(&mut self, window: &[StreamStep], now_s: f64, preview_steps: usize, start_ns: u64, gait: u8, step_adjustment: bool) -> Option<FootstepPlan> {
        if window.is_empty() || !needs_resend(&self.sent, window, now_s, preview_steps) {
            return None;
        }
        self.sent.clear();
        self.sent.extend_from_slice(window);
        self.plan_id += 1;
        Some(plan_sample(window, self.plan_id, start_ns, gait, step_adjustment))
    }

    /// The plan [`Self::due`] last returned did not reach the controller: the next window is
    /// sent whatever it holds.
    pub fn undelivered(&mut self) {
        self.sent.clear();
    }
}

/// Whether a new window must be sent to the controller, given the window it was last sent:
/// when a step not yet started differs from the sent one (a new command, a new map) or the sent
/// window has fewer than half of `preview_steps` steps left to start. Sending only changes
/// keeps the plan channel (and its recording) to a few samples a second.
fn needs_resend(sent: &[StreamStep], window: &[StreamStep], now_s: f64, preview_steps: usize) -> bool {
    let ahead = |w: &[StreamStep]| w.iter().filter(|s| s.lift_off_s >= now_s).count();
    if ahead(sent) * 2 < preview_steps.min(ahead(window)) {
        return true;
    }
    let same = |a: &StreamStep, b: &StreamStep| {
        a.quadrant == b.quadrant && (a.lift_off_s - b.lift_off_s).abs() < 1e-6 && (a.touchdown_s - b.touchdown_s).abs() < 1e-6 && (a.touchdown_world_m - b.touchdown_world_m).norm() < 1e-3 && a.region_id == b.region_id
    };
    // Every step of the new window that the sent one also covers must be unchanged.
    let horizon_s = sent.last().map_or(f64::NEG_INFINITY, |s| s.lift_off_s);
    window.iter().filter(|w| w.lift_off_s >= now_s && w.lift_off_s <= horizon_s).any(|w| !sent.iter().any(|s| same(s, w)))
}

/// The body reference of a robot standing on `feet` facing `yaw_rad`, at rest until `time_s`:
/// over the feet's centre.
fn stance_body(time_s: f64, feet: &[Vector3<f64>; LEGS], yaw_rad: f64) -> BodyReference {
    let centre = feet.iter().map(|f| f.xy()).sum::<Vector2<f64>>() / LEGS as f64;
    BodyReference { time_s, xy_world_m: centre, yaw_rad, velocity_body_m_s: Vector2::zeros(), yaw_rate_rad_s: 0.0 }
}

/// `from` moved to `to_s` under `command` (unchanged for a `to_s` before it): the velocity
/// approaches the command within the
/// acceleration limits, the pose integrates it (midpoint rule, steps of `integration_step_s`).
fn advance(config: &StreamConfig, from: &BodyReference, command: &StreamCommand, to_s: f64) -> BodyReference {
    let mut b = *from;
    while b.time_s < to_s - 1e-12 {
        // Steps end on a grid of absolute times, so that the reference at a time is the same
        // whichever update it was integrated from.
        let step = config.integration_step_s;
        let next_grid_s = ((b.time_s / step + 1e-9).floor() + 1.0) * step;
        let dt = (next_grid_s - b.time_s).min(to_s - b.time_s);
        let dv = command.linear_body_m_s - b.velocity_body_m_s;
        let max_dv = config.max_linear_acceleration_m_s2 * dt;
        let v_new = if dv.norm() > max_dv { b.velocity_body_m_s + dv * (max_dv / dv.norm()) } else { command.linear_body_m_s };
        let dw = (command.yaw_rate_rad_s - b.yaw_rate_rad_s).clamp(-config.max_yaw_acceleration_rad_s2 * dt, config.max_yaw_acceleration_rad_s2 * dt);
        let w_new = b.yaw_rate_rad_s + dw;
        let yaw_mid = b.yaw_rad + 0.25 * (b.yaw_rate_rad_s + w_new) * dt;
        b.xy_world_m += Rotation2::new(yaw_mid) * (0.5 * (b.velocity_body_m_s + v_new)) * dt;
        b.yaw_rad += 0.5 * (b.yaw_rate_rad_s + w_new) * dt;
        b.velocity_body_m_s = v_new;
        b.yaw_rate_rad_s = w_new;
        b.time_s += dt;
    }
    b
}

/// A plan sample of `steps` with id `plan_id`, times counted from `start_ns` (the clock the
/// step times `*_s` share, s = ns * 1e-9).
pub fn plan_sample(steps: &[StreamStep], plan_id: u64, start_ns: u64, gait: u8, step_adjustment: bool) -> FootstepPlan {
    let mut p: FootstepPlan = bytemuck::Zeroable::zeroed();
    p.plan_id = plan_id;
    p.start_ns = start_ns;
    p.gait = gait;
    p.step_adjustment = u8::from(step_adjustment);
    let origin_s = start_ns as f64 * 1e-9;
    let n = steps.len().min(shared_types::MAX_STEPS);
    for (slot, s) in p.steps.iter_mut().zip(&steps[..n]) {
        *slot = Footstep {
            quadrant: s.quadrant as u8,
            _pad: [0; 3],
            region_id: s.region_id,
            start_time_s: s.lift_off_s - origin_s,
            end_time_s: s.touchdown_s - origin_s,
            touchdown_world_m: s.touchdown_world_m.into(),
            surface_normal_world: s.normal_world.into(),
        };
    }
    p.len = n as u32;
    p
}

/// The steps of a plan sample in absolute time: [`plan_sample`] undone (a hot-swapped planner
/// takes over the plan its predecessor sent).
pub fn sample_steps(plan: &FootstepPlan) -> Vec<StreamStep> {
    let origin_s = plan.start_ns as f64 * 1e-9;
    let n = (plan.len as usize).min(shared_types::MAX_STEPS);
    plan.steps[..n]
        .iter()
        .map(|s| StreamStep {
            quadrant: usize::from(s.quadrant),
            lift_off_s: origin_s + s.start_time_s,
            touchdown_s: origin_s + s.end_time_s,
            touchdown_world_m: Vector3::from(s.touchdown_world_m),
            normal_world: Vector3::from(s.surface_normal_world),
            region_id: s.region_id,
        })
        .collect()
}

#[cfg(test)]
#[path = "stream_tests.rs"]
mod tests;
