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
//!
//! A swing between footholds whose heights differ by `edge_height_change_m` or more crosses a
//! step's edge somewhere between them, and the apex at mid-swing does not keep the foot off it:
//! the foot moves forward from lift-off while it is still rising, and descends while it is still
//! moving, so near a riser it hits the edge. Such a swing goes through two waypoints raised
//! `edge_clearance_m` over the higher of the two surfaces (the paper's swing over obstacles,
//! IHMC's obstacle-clearance swing): straight up over the lift-off point by
//! `edge_lift_fraction` of the swing, across to over the touchdown point by
//! `edge_cross_fraction`, then down onto it, each leg a Hermite from the current reference so a
//! moved target or an earlier touchdown (speed-up) is still followed smoothly.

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
    /// Height difference between lift-off and touchdown, beyond what the touchdown surface's
    /// slope explains, from which a swing is one over an edge, m. Default 0.03: below the
    /// foot's radius (0.025 m) plus a margin an edge is no obstacle to the ordinary swing. The
    /// slope is taken out because on a ramp the two footholds differ by the ramp's rise, not by
    /// an edge: measured with the plain height difference, the 15 deg amble (4.8 cm a stride)
    /// flew edge swings all the way up and fell on one seed of five.
    pub edge_height_change_m: f64,
    /// Over an edge: height of both waypoints above the higher surface, m. Default 0.06: the
    /// sole a foot diameter above the edge, with room for the foothold-height error.
    pub edge_clearance_m: f64,
    /// Over an edge: fraction of the swing by which the foot has risen to the first waypoint,
    /// over the lift-off point. Default 0.3.
    pub edge_lift_fraction: f64,
    /// Over an edge: fraction of the swing by which the foot is at the second waypoint, over
    /// the touchdown point. Default 0.7.
    pub edge_cross_fraction: f64,
    /// Over an edge: fraction of the swing before which no touchdown is accepted. Default 0.8,
    /// a third of the way down: at the second waypoint the foot is still and the leg braking,
    /// and measured in closed loop contact detection's two switches closed there, in the air.
    pub edge_touchdown_after_fraction: f64,
}

impl Default for SwingConfig {
    fn default() -> Self {
        Self { step_height_m: 0.1, touchdown_speed_m_s: 0.1, edge_height_change_m: 0.03, edge_clearance_m: 0.06, edge_lift_fraction: 0.3, edge_cross_fraction: 0.7, edge_touchdown_after_fraction: 0.8 }
    }
}

impl SwingConfig {
    /// Whether a swing from the surface point `lift_off_world` to `touchdown_world`, on a
    /// surface of unit normal `touchdown_normal_world`, crosses an edge: whether the lift-off
    /// point is off the touchdown surface's plane by `edge_height_change_m` or more (a normal
    /// within 84 deg of horizontal is taken as level).
    pub fn crosses_edge(&self, lift_off_world: &Vector3<f64>, touchdown_world: &Vector3<f64>, touchdown_normal_world: &Vector3<f64>) -> bool {
        let n = if touchdown_normal_world.z > 0.1 { *touchdown_normal_world } else { Vector3::z() };
        let d = lift_off_world - touchdown_world;
        let plane_z = -(n.x * d.x + n.y * d.y) / n.z;
        (d.z - plane_z).abs() >= self.edge_height_change_m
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

/// The desired state `dt_s` after `current` on the swing from the surface at height
/// `lift_off_z_m` to `target_world`, which lands at `touchdown_s` (`now_s` is the time of
/// `current`, `lift_off_s` the swing's start), over an edge when `over_edge`
/// ([`SwingConfig::crosses_edge`]).
#[allow(clippy::too_many_arguments)]
pub fn swing_step(
    config: &SwingConfig,
    current: &FootState,
    lift_off_z_m: f64,
    over_edge: bool,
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
    if over_edge {
        return edge_swing_step(config, current, lift_off_z_m, target_world, lift_off_s, touchdown_s, now_s, dt_s);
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
    let apex_z = lift_off_z_m.max(target_world.z) + config.step_height_m;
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

/// [`swing_step`] over an edge (not late): through the two raised waypoints.
#[allow(clippy::too_many_arguments)]
fn edge_swing_step(
    config: &SwingConfig,
    current: &FootState,
    lift_off_z_m: f64,
    target_world: &Vector3<f64>,
    lift_off_s: f64,
    touchdown_s: f64,
    now_s: f64,
    dt_s: f64,
) -> FootState {
    let duration = touchdown_s - lift_off_s;
    let up_s = lift_off_s + config.edge_lift_fraction * duration;
    let over_s = lift_off_s + config.edge_cross_fraction * duration;
    let clear_z = lift_off_z_m.max(target_world.z) + config.edge_clearance_m;
    let remaining = (touchdown_s - now_s).max(1e-3);
    let t = dt_s.min(remaining);
    let (p, v) = (&current.position_world_m, &current.velocity_world_m_s);
    let mut out = FootState { position_world_m: Vector3::zeros(), velocity_world_m_s: Vector3::zeros(), acceleration_world_m_s2: Vector3::zeros() };
    let mut set = |k: usize, (pk, vk, ak): (f64, f64, f64)| {
        out.position_world_m[k] = pk;
        out.velocity_world_m_s[k] = vk;
        out.acceleration_world_m_s2[k] = ak;
    };
    for k in 0..2 {
        set(
            k,
            if now_s < up_s {
                // Rising: no forward motion yet (a foot at rest stays; one still moving stops
                // where its speed carries it).
                let d = (up_s - now_s).max(1e-3);
                hermite(p[k], v[k], p[k] + 0.5 * v[k] * d, 0.0, d, t)
            } else {
                // Across by the second waypoint; past it, a moved target is followed until
                // touchdown.
                let d = if now_s < over_s { over_s - now_s } else { remaining };
                hermite(p[k], v[k], target_world[k], 0.0, d.max(1e-3), t)
            },
        );
    }
    set(
        2,
        if now_s < over_s {
            // Up by the first waypoint, then held there (to the second waypoint's time, so an
            // earlier touchdown does not make it jump).
            let d = if now_s < up_s { up_s - now_s } else { over_s - now_s };
            hermite(p.z, v.z, clear_z, 0.0, d.max(1e-3), t)
        } else {
            hermite(p.z, v.z, target_world.z, -config.touchdown_speed_m_s, remaining, t)
        },
    );
    out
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
            s = swing_step(&cfg, &s, start.z, cfg.crosses_edge(&start, &target_at(now), &Vector3::z()), &target_at(now), 0.0, 0.4, now, dt);
            apex = apex.max(s.position_world_m.z);
            out.push(s);
        }
        (out, apex)
    }

    #[test]
    fn the_foot_lands_on_target_at_touchdown_speed_after_clearing_the_step_height() {
        // 2 cm up: below `edge_height_change_m`, the ordinary swing.
        let target = Vector3::new(0.3, 0.05, 0.02);
        let (states, apex) = run(|_| target);
        let last = states.last().unwrap();
        assert!((last.position_world_m - target).norm() < 1e-9, "{}", last.position_world_m);
        assert!((last.velocity_world_m_s.z + 0.1).abs() < 1e-9 && last.velocity_world_m_s.xy().norm() < 1e-9);
        assert!((apex - 0.12).abs() < 1e-3, "apex {apex}");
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
            let next = swing_step(&cfg, &s, start.z, cfg.crosses_edge(&start, &moved, &Vector3::z()), &moved, 0.0, 0.4, now, 0.001);
            assert!((next.position_world_m.xy() - landed.position_world_m.xy()).norm() < 1e-12, "held horizontally");
            assert!((next.position_world_m.z - (s.position_world_m.z - 1e-4)).abs() < 1e-12, "descends 0.1 m/s");
            assert!(next.acceleration_world_m_s2.norm() == 0.0);
            s = next;
        }
    }

    /// A swing from `start` to `target` over 0.4 s, ticked at 1 ms.
    fn fly(start: Vector3<f64>, target: Vector3<f64>) -> Vec<FootState> {
        let cfg = SwingConfig::default();
        let mut s = FootState { position_world_m: start, velocity_world_m_s: Vector3::zeros(), acceleration_world_m_s2: Vector3::zeros() };
        (0..400).map(|k| {
            s = swing_step(&cfg, &s, start.z, cfg.crosses_edge(&start, &target, &Vector3::z()), &target, 0.0, 0.4, k as f64 * 0.001, 0.001);
            s
        }).collect()
    }

    #[test]
    fn over_an_edge_the_foot_rises_before_it_moves_and_is_over_the_target_before_it_descends() {
        let cfg = SwingConfig::default();
        // Up 14 cm and down 14 cm, 12 cm forward.
        for (start, target) in [(Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.12, 0.01, 0.14)), (Vector3::new(0.0, 0.0, 0.14), Vector3::new(0.12, 0.01, 0.0))] {
            let states = fly(start, target);
            let clear = 0.14 + cfg.edge_clearance_m;
            for s in &states {
                let p = s.position_world_m;
                // Anywhere between the two footholds (1 mm in from either), the sole is over
                // the higher surface plus the clearance (1 mm of Hermite overshoot allowed).
                if p.x > start.x + 1e-3 && p.x < target.x - 1e-3 {
                    assert!(p.z > clear - 1e-3, "from {start} to {target}: at x {} the foot is at z {}", p.x, p.z);
                }
            }
            let last = states.last().unwrap();
            assert!((last.position_world_m - target).norm() < 1e-9, "{}", last.position_world_m);
            assert!((last.velocity_world_m_s.z + cfg.touchdown_speed_m_s).abs() < 1e-9);
            for w in states.windows(2) {
                assert!((w[1].position_world_m - w[0].position_world_m).norm() < 0.01, "no jump between ticks");
            }
        }
    }

    #[test]
    fn a_small_height_change_keeps_the_ordinary_swing() {
        let cfg = SwingConfig::default();
        let at = |z: f64| Vector3::new(0.0, 0.0, z);
        let ahead = |z: f64| Vector3::new(0.2, 0.0, z);
        assert!(!cfg.crosses_edge(&at(0.0), &ahead(0.02), &Vector3::z()) && cfg.crosses_edge(&at(0.0), &ahead(0.08), &Vector3::z()) && cfg.crosses_edge(&at(0.14), &ahead(0.0), &Vector3::z()));
        // Up a 15 deg ramp the 0.2 m stride rises 5.4 cm: the ramp's own rise, no edge; onto a
        // level step of that height it is one.
        let a = 15f64.to_radians();
        let ramp_normal = Vector3::new(-a.sin(), 0.0, a.cos());
        assert!(!cfg.crosses_edge(&at(0.0), &ahead(0.2 * a.tan()), &ramp_normal));
        assert!(cfg.crosses_edge(&at(0.0), &ahead(0.2 * a.tan()), &Vector3::z()));
        // The ordinary swing moves forward from the start (the edge swing would not).
        let states = fly(Vector3::zeros(), Vector3::new(0.12, 0.0, 0.02));
        assert!(states[100].position_world_m.x > 0.005);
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
