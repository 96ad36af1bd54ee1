//! Swing-foot trajectories: from the foot's current desired state to its (possibly adjusted)
//! touchdown, replanned every tick so a moved target is followed smoothly.
//!
//! Horizontally a cubic Hermite curve from the current desired position and velocity to the
//! target at rest at touchdown. Vertically two legs: up to an apex `step_height_m` above the
//! higher of lift-off and touchdown, reached at mid-swing with zero vertical speed, then down to
//! the target arriving at `touchdown_speed_m_s` (a gentle downward speed makes the landing, and
//! its detection, happen even when the ground is a little lower than planned). Past the
//! touchdown time a foot still in the air holds its horizontal position and keeps descending at
//! touchdown speed. Each tick gives the desired position, velocity and acceleration the
//! whole-body QP tracks.

use nalgebra::Vector3;
use serde::Deserialize;

/// Swing parameters (`[swing]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SwingConfig {
    /// Apex above the higher end point, m. Default 0.1 (IHMC's quadruped swing height).
    pub step_height_m: f64,
    /// Downward speed at touchdown, m/s. Default 0.1.
    pub touchdown_speed_m_s: f64,
}

impl Default for SwingConfig {
    fn default() -> Self {
        Self { step_height_m: 0.1, touchdown_speed_m_s: 0.1 }
    }
}

/// A desired foot state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootState {
    /// Position, world frame, m.
    pub position_world_m: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity_world_m_s: Vector3<f64>,
    /// Acceleration, m/s^2.
    pub acceleration_world_m_s2: Vector3<f64>,
}

/// Position, velocity and acceleration at `t` of the cubic Hermite from `(p0, v0)` at 0 to
/// `(p1, v1)` at `d`.
fn hermite(p0: f64, v0: f64, p1: f64, v1: f64, d: f64, t: f64) -> (f64, f64, f64) {
    let s = (t / d).clamp(0.0, 1.0);
    let a = 2.0 * (p0 - p1) + (v0 + v1) * d;
    let b = 3.0 * (p1 - p0) - (2.0 * v0 + v1) * d;
    let p = a * s * s * s + b * s * s + v0 * d * s + p0;
    let v = (3.0 * a * s * s + 2.0 * b * s) / d + v0;
    let acc = (6.0 * a * s + 2.0 * b) / (d * d);
    (p, v, acc)
}

/// The desired state `dt_s` after `current` on the swing from `lift_off_world` to `target_world`,
/// which lands at `touchdown_s` (`now_s` is the time of `current`, `lift_off_s` the swing's start).
#[allow(clippy::too_many_arguments)]
pub fn swing_step(
    config: &SwingConfig,
    current: &FootState,
    lift_off_world: &Vector3<f64>,
    target_world: &Vector3<f64>,
    lift_off_s: f64,
    touchdown_s: f64,
    now_s: f64,
    dt_s: f64,
) -> FootState {
    if now_s + dt_s > touchdown_s {
        // Late: the ground is lower than planned. Keep the foot where it is horizontally and keep
        // lowering it at touchdown speed until contact is detected. Re-aiming at the target over
        // the last millisecond would make the reference jump (the QP then throws the leg).
        let v = Vector3::new(0.0, 0.0, -config.touchdown_speed_m_s);
        return FootState { position_world_m: current.position_world_m + v * dt_s, velocity_world_m_s: v, acceleration_world_m_s2: Vector3::zeros() };
    }
    let remaining = (touchdown_s - now_s).max(1e-3);
    let t = dt_s.min(remaining);
    let mut p = Vector3::zeros();
    let mut v = Vector3::zeros();
    let mut a = Vector3::zeros();
    for k in 0..2 {
        let (pk, vk, ak) = hermite(current.position_world_m[k], current.velocity_world_m_s[k], target_world[k], 0.0, remaining, t);
        p[k] = pk;
        v[k] = vk;
        a[k] = ak;
    }
    let apex_s = 0.5 * (lift_off_s + touchdown_s);
    let apex_z = lift_off_world.z.max(target_world.z) + config.step_height_m;
    let (z, vz, az) = if now_s < apex_s {
        hermite(current.position_world_m.z, current.velocity_world_m_s.z, apex_z, 0.0, (apex_s - now_s).max(1e-3), t)
    } else {
        hermite(current.position_world_m.z, current.velocity_world_m_s.z, target_world.z, -config.touchdown_speed_m_s, remaining, t)
    };
    p.z = z;
    v.z = vz;
    a.z = az;
    FootState { position_world_m: p, velocity_world_m_s: v, acceleration_world_m_s2: a }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(target_at: impl Fn(f64) -> Vector3<f64>) -> (Vec<FootState>, f64) {
        let cfg = SwingConfig::default();
        let start = Vector3::new(0.0, 0.0, 0.0);
        let mut s = FootState { position_world_m: start, velocity_world_m_s: Vector3::zeros(), acceleration_world_m_s2: Vector3::zeros() };
        let mut out = Vec::new();
        let mut apex = f64::NEG_INFINITY;
        let dt = 0.001;
        for k in 0..400 {
            let now = k as f64 * dt;
            s = swing_step(&cfg, &s, &start, &target_at(now), 0.0, 0.4, now, dt);
            apex = apex.max(s.position_world_m.z);
            out.push(s);
        }
        (out, apex)
    }

    #[test]
    fn the_foot_lands_on_target_at_touchdown_speed_after_clearing_the_step_height() {
        let target = Vector3::new(0.3, 0.05, 0.08);
        let (states, apex) = run(|_| target);
        let last = states.last().unwrap();
        assert!((last.position_world_m - target).norm() < 1e-9, "{}", last.position_world_m);
        assert!((last.velocity_world_m_s.z + 0.1).abs() < 1e-9 && last.velocity_world_m_s.xy().norm() < 1e-9);
        assert!((apex - 0.18).abs() < 1e-3, "apex {apex}");
    }

    #[test]
    fn a_late_foot_holds_its_place_and_keeps_descending_at_touchdown_speed() {
        let cfg = SwingConfig::default();
        let start = Vector3::zeros();
        let landed = FootState { position_world_m: Vector3::new(0.3, 0.0, 0.0), velocity_world_m_s: Vector3::new(0.0, 0.0, -0.1), acceleration_world_m_s2: Vector3::zeros() };
        // The target has moved 5 cm since: a late foot must not be re-aimed at it.
        let moved = Vector3::new(0.3, 0.05, 0.0);
        let mut s = landed;
        for k in 0..50 {
            let now = 0.4 + k as f64 * 0.001;
            let next = swing_step(&cfg, &s, &start, &moved, 0.0, 0.4, now, 0.001);
            assert!((next.position_world_m.xy() - landed.position_world_m.xy()).norm() < 1e-12, "held horizontally");
            assert!((next.position_world_m.z - (s.position_world_m.z - 1e-4)).abs() < 1e-12, "descends 0.1 m/s");
            assert!(next.acceleration_world_m_s2.norm() == 0.0);
            s = next;
        }
    }

    #[test]
    fn a_target_moved_mid_swing_is_reached_without_a_jump() {
        let (states, _) = run(|t| if t < 0.25 { Vector3::new(0.3, 0.0, 0.0) } else { Vector3::new(0.35, -0.04, 0.0) });
        let last = states.last().unwrap();
        assert!((last.position_world_m - Vector3::new(0.35, -0.04, 0.0)).norm() < 1e-9);
        for w in states.windows(2) {
            assert!((w[1].position_world_m - w[0].position_world_m).norm() < 0.01, "no jump between ticks");
        }
    }
}
