//! A walk in the closed loop, measured: stand up, stream a [`Drive`] through the planner
//! ([`crate::drive`]), and report what ground truth and the controller's status show (distance, turn, DCM
//! error, touchdown timing, QP failures, contacts of parts other than feet, falls).
//!
//! `CAIRN_TRACE_WALK=1` prints the base, DCM error, contacts, the estimated feet's heights, the
//! true feet (position and the terrain's vertical force on each: a foot the controller holds in
//! contact with no force under it is in the air or slipping off), touchdown errors, QP status and
//! the parts other than feet touching the terrain every 0.1 s of a walk
//! and whenever those parts change (for finding out why one fails).

use nalgebra::Vector3;
use shared_types::OperatorModeKind;

use crate::closed_loop::ClosedLoop;
use crate::drive::{Drive, Streamer};
use crate::source::StepSource;

/// Stands up from the simulator's start posture, lets the balance settle (3 s) and places the
/// robot on the course ([`ClosedLoop::place_on_course`]: the course's frame is the controller's).
pub fn stand_up(l: &mut ClosedLoop) {
    l.run_for(0.5, |_| {});
    l.request(OperatorModeKind::StandUp);
    // Stand-up (2 s) and the hand-over to whole-body balance.
    l.run_for(2.5, |_| {});
    assert_eq!(l.out.status.mode, OperatorModeKind::Stand as u8, "stand-up ends in stand");
    l.place_on_course().expect("a standing robot can be placed");
}

/// What a walk measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkReport {
    /// Whether the robot was down at any time of the walk ([`ClosedLoop::down_now`]).
    pub fell: bool,
    /// Straight-line distance the base moved, m (ground truth, x-y).
    pub distance_m: f64,
    /// From the first lift-off to the last touchdown, s.
    pub walk_time_s: f64,
    /// Distance from where the planner's body reference stopped to where the base ended, m
    /// (x-y; the base's offset from the reference at the start kept).
    pub end_error_m: f64,
    /// How far the base turned, rad (ground truth yaw, counting whole turns).
    pub turned_rad: f64,
    /// The plan's turn minus the base's, rad.
    pub yaw_error_rad: f64,
    /// RMS of the horizontal DCM error (estimate minus reference), m.
    pub dcm_rms_m: f64,
    /// Its peak, m.
    pub dcm_peak_m: f64,
    /// Touchdowns seen.
    pub touchdowns: usize,
    /// Their timing error, mean, s (negative: early).
    pub touchdown_error_mean_s: f64,
    /// The largest magnitude of it, s.
    pub touchdown_error_max_s: f64,
    /// Ticks whose QP failed during the walk.
    pub qp_failures: u64,
    /// Ticks with a part other than a foot touching the terrain.
    pub body_contact_ticks: u64,
    /// Of them, ticks with the base (the body's shapes) touching it.
    pub base_contact_ticks: u64,
    /// Ticks with a thigh touching it.
    pub thigh_contact_ticks: u64,
    /// Ticks with a shin touching it.
    pub shin_contact_ticks: u64,
    /// The controller's tick time, median and p99, us (this machine, this build).
    pub tick_median_us: f64,
    /// p99 of it.
    pub tick_p99_us: f64,
}

impl std::fmt::Display for WalkReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} distance {:.2} m in {:.1} s ({:.3} m/s; end off plan {:.3} m), turned {:.1} deg (off plan {:.1} deg), DCM RMS {:.1} mm peak {:.0} mm, {} touchdowns error mean {:.0} ms max {:.0} ms, {} QP failures, {} body-contact ticks (base {}, thigh {}, shin {}), tick median {:.0} us p99 {:.0} us",
            if self.fell { "FELL" } else { "ok" },
            self.distance_m,
            self.walk_time_s,
            self.distance_m / self.walk_time_s.max(1e-9),
            self.end_error_m,
            self.turned_rad.to_degrees(),
            self.yaw_error_rad.to_degrees(),
            self.dcm_rms_m * 1e3,
            self.dcm_peak_m * 1e3,
            self.touchdowns,
            self.touchdown_error_mean_s * 1e3,
            self.touchdown_error_max_s * 1e3,
            self.qp_failures,
            self.body_contact_ticks,
            self.base_contact_ticks,
            self.thigh_contact_ticks,
            self.shin_contact_ticks,
            self.tick_median_us,
            self.tick_p99_us
        )
    }
}

fn yaw_of(orientation_xyzw: [f64; 4]) -> f64 {
    cairn_robots::model::quaternion_xyzw(orientation_xyzw).euler_angles().2
}

/// Wrapped to (-pi, pi].
fn wrap(a: f64) -> f64 {
    let d = a.rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// Running sums of a walk's measurements.
#[derive(Default)]
struct Tally {
    sq: f64,
    n: usize,
    peak: f64,
    touchdowns: Vec<f64>,
    last_td: [f64; 4],
    turned_rad: f64,
    last_yaw: f64,
    body_contact_ticks: u64,
    base_contact_ticks: u64,
    thigh_contact_ticks: u64,
    shin_contact_ticks: u64,
}

impl Tally {
    fn add(&mut self, l: &ClosedLoop) {
        let s = &l.out.status;
        let e = [(s.dcm_estimate_world_m[0] - s.dcm_reference_world_m[0]), (s.dcm_estimate_world_m[1] - s.dcm_reference_world_m[1])];
        let e2 = e[0] * e[0] + e[1] * e[1];
        self.sq += e2;
        self.n += 1;
        self.peak = self.peak.max(e2.sqrt());
        for (last, &now) in self.last_td.iter_mut().zip(&s.touchdown_error_s) {
            if now != *last {
                *last = now;
                self.touchdowns.push(now);
            }
        }
        let yaw = yaw_of(l.truth().world_pose_base.orientation_xyzw);
        self.turned_rad += wrap(yaw - self.last_yaw);
        self.last_yaw = yaw;
        self.body_contact_ticks += u64::from(l.truth().body_contact != 0);
        let parts = l.sim.touching_parts();
        self.base_contact_ticks += u64::from(parts.body);
        self.thigh_contact_ticks += u64::from(parts.thighs != 0);
        self.shin_contact_ticks += u64::from(parts.shins != 0);
    }
}

fn trace(l: &ClosedLoop, t: f64) {
    let (gt, s) = (l.truth(), &l.out.status);
    eprintln!(
        "t {t:.2} base {:.3?} dcm-err {:.3?} contact {:?} est feet z {:.3?} true feet xyz {:.3?} force z {:.0?} td {:.3?} qp {} touching {:?}",
        gt.world_pose_base.position_m,
        [s.dcm_estimate_world_m[0] - s.dcm_reference_world_m[0], s.dcm_estimate_world_m[1] - s.dcm_reference_world_m[1]],
        s.contact,
        l.out.estimate.foot_pos_world_m.map(|f| f[2]),
        gt.foot_pos_world_m,
        gt.foot_force_world_n.map(|f| f[2]),
        s.touchdown_error_s,
        s.qp_status,
        l.sim.touching_parts()
    );
}

/// Longest walk, s after its start: a drive that never stops ends here.
pub const MAX_WALK_S: f64 = 600.0;

/// Walks `drive` from a standing loop: streams it through the planner until the stream has
/// ended (the robot stopped and squared up) and 2 s more. `during` runs after every period
/// with the time since the first lift-off (pushes, probes).
pub fn walk(l: &mut ClosedLoop, drive: Drive, during: impl FnMut(&mut ClosedLoop, f64)) -> (Streamer, WalkReport) {
    let mut streamer = Streamer::new(l, drive);
    let report = walk_with(l, &mut streamer, during);
    (streamer, report)
}

/// Walks the plans of `source` from a standing loop until it is done and 2 s more.
pub fn walk_with(l: &mut ClosedLoop, source: &mut impl StepSource, mut during: impl FnMut(&mut ClosedLoop, f64)) -> WalkReport {
    l.request(OperatorModeKind::Walk);
    source.step(l);
    let t0 = source.start_s();
    let (body_start, yaw_start) = source.body_start().expect("the walk starts from the stance");
    let start = Vector3::from(l.truth().world_pose_base.position_m);
    let failures_before = l.controller.counters().qp_failures;
    l.watch_for_fall();
    let tracing = std::env::var_os("CAIRN_TRACE_WALK").is_some();
    let mut touching = l.sim.touching_parts();
    let mut tally = Tally { last_yaw: yaw_of(l.truth().world_pose_base.orientation_xyzw), ..Tally::default() };
    let mut end_s = t0 + MAX_WALK_S;
    let mut done_s = None;
    let mut fell_s = None;
    while l.now_s() < end_s {
        l.step();
        source.step(l);
        if source.done(l.now_s()) && done_s.is_none() {
            done_s = Some(l.now_s());
            end_s = end_s.min(l.now_s() + 2.0);
        }
        // A robot that fell walks no further (the stream would run on to MAX_WALK_S): 2 s
        // more, as after a finished plan, to report where it ended.
        if l.fell() && fell_s.is_none() {
            fell_s = Some(l.now_s());
            end_s = end_s.min(l.now_s() + 2.0);
        }
        if l.now_s() > t0 {
            tally.add(l);
        }
        let t = l.now_s() - t0;
        let now_touching = l.sim.touching_parts();
        if tracing && (l.sim.time_ns().is_multiple_of(100_000_000) || now_touching != touching) {
            trace(l, t);
        }
        touching = now_touching;
        during(l, t);
    }
    let end = Vector3::from(l.truth().world_pose_base.position_m);
    let (body_end, yaw_end) = source.body_end().unwrap_or((body_start, yaw_start));
    // The plan's body reference is the stance centre; the base's start offset from it turns
    // with the plan.
    let offset_body = nalgebra::Rotation2::new(-yaw_start) * (start.xy() - body_start);
    let (median, p99) = l.tick_percentiles_us();
    let td = &tally.touchdowns;
    let report = WalkReport {
        fell: l.fell(),
        distance_m: (end - start).xy().norm(),
        walk_time_s: done_s.unwrap_or(end_s) - t0,
        end_error_m: (end.xy() - (body_end + nalgebra::Rotation2::new(yaw_end) * offset_body)).norm(),
        turned_rad: tally.turned_rad,
        yaw_error_rad: (yaw_end - yaw_start) - tally.turned_rad,
        dcm_rms_m: (tally.sq / tally.n.max(1) as f64).sqrt(),
        dcm_peak_m: tally.peak,
        touchdowns: td.len(),
        touchdown_error_mean_s: td.iter().sum::<f64>() / td.len().max(1) as f64,
        touchdown_error_max_s: td.iter().fold(0.0f64, |a, b| a.max(b.abs())),
        qp_failures: l.controller.counters().qp_failures - failures_before,
        body_contact_ticks: tally.body_contact_ticks,
        base_contact_ticks: tally.base_contact_ticks,
        thigh_contact_ticks: tally.thigh_contact_ticks,
        shin_contact_ticks: tally.shin_contact_ticks,
        tick_median_us: median,
        tick_p99_us: p99,
    };
    report
}
