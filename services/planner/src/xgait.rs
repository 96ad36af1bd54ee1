//! X-Gait (paper section 4.1, eqs 1-2, Figures 6-7): the gait cycle's timing and the preferred
//! stance rectangle every planner places steps from.
//!
//! Owns the timing of one cycle and the rectangle; it places no step (the streaming and A*
//! planners do).
//!
//! **Timing.** Each quadrant steps once per cycle of period `T = 2 (t_sw + t_ds)` (eq 1). At
//! each end the two legs are half a cycle apart, so each end has `t_ds` of double support
//! between its swings. A hind step on side `s` starting at `t_H` is followed by the front step
//! on that side at `t_F = t_H + phi / (2 pi) T` (eq 2): trot at `phi = pi`, amble at `pi / 2`,
//! pace at 0, and the continuum between. The hind left leg starts the cycle.
//!
//! **Step order** (section 4.2). Within a cycle the order has two modes: hind left, front
//! left, hind right, front right for `phi < pi`; hind left, front right, hind right, front left
//! for `phi >= pi`. At `phi = 0` and `phi = pi` two legs share a start time and the order keeps
//! the mode of `phi < pi` and `phi >= pi` respectively (the paper's rule; zero delay between
//! them).
//!
//! **Rectangle.** The preferred stance: foot `q` at `(+-length / 2, +-width / 2)` in the body
//! frame (x forward, y left), front legs at `+length / 2`, left legs at `+width / 2`.

use nalgebra::Vector2;
use serde::Deserialize;
use shared_types::{Gait, Quadrant};

/// Legs by quadrant: FL, FR, HL, HR.
pub const LEGS: usize = 4;

/// The quadrants in index order.
pub const QUADRANTS: [Quadrant; LEGS] = [Quadrant::FrontLeft, Quadrant::FrontRight, Quadrant::HindLeft, Quadrant::HindRight];

/// Whether quadrant `q` (by index) is a front leg.
pub fn is_front(q: usize) -> bool {
    q < 2
}

/// Whether quadrant `q` (by index) is a left leg.
pub fn is_left(q: usize) -> bool {
    q.is_multiple_of(2)
}

/// The leg on the other side of the same end.
pub fn opposite_side(q: usize) -> usize {
    q ^ 1
}

/// The leg at the other end on the same side.
pub fn other_end(q: usize) -> usize {
    q ^ 2
}

/// The phase of a named gait preset, rad.
pub fn preset_phase_rad(gait: Gait) -> f64 {
    match gait {
        Gait::Trot => std::f64::consts::PI,
        Gait::Amble => std::f64::consts::FRAC_PI_2,
        Gait::Pace => 0.0,
    }
}

/// The gait cycle and the stance rectangle (`[xgait]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct XGaitConfig {
    /// Front-hind phase `phi`, rad, in [0, 2 pi). Default pi (trot).
    pub phase_rad: f64,
    /// Swing duration `t_sw`, s. Default 0.35: the trot the controller is measured on (0.8 s
    /// cycle); IHMC's generic quadruped trots with 0.30 s.
    pub swing_s: f64,
    /// Double support at each end `t_ds`, s. Default 0.05 (the same 0.8 s cycle); IHMC's generic
    /// quadruped ends each step with 0.15 s.
    pub double_support_s: f64,
    /// Preferred stance length, body x, m; absent: the robot's nominal stance (LLAMA: 1.04, its
    /// hips 1.04 m apart with each foot 0.045 m ahead of its hip; IHMC's generic quadruped
    /// 1.1).
    pub stance_length_m: Option<f64>,
    /// Preferred stance width, body y, m; absent: the robot's nominal stance (LLAMA: 0.55, its
    /// hip pitch axes 0.55 m apart; IHMC's generic quadruped 0.2-0.35, a narrower robot).
    pub stance_width_m: Option<f64>,
}

impl Default for XGaitConfig {
    fn default() -> Self {
        Self { phase_rad: std::f64::consts::PI, swing_s: 0.35, double_support_s: 0.05, stance_length_m: None, stance_width_m: None }
    }
}

/// Why an [`XGaitConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum XGaitConfigError {
    /// The phase is not in [0, 2 pi).
    #[error("xgait.phase_rad must lie in [0, 2 pi)")]
    Phase,
    /// A duration or length is not positive (double support: not zero or positive).
    #[error("xgait.{0} must be a positive number")]
    NotPositive(&'static str),
}

impl XGaitConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), XGaitConfigError> {
        if !(self.phase_rad >= 0.0 && self.phase_rad < std::f64::consts::TAU) {
            return Err(XGaitConfigError::Phase);
        }
        if !(self.swing_s.is_finite() && self.swing_s > 0.0) {
            return Err(XGaitConfigError::NotPositive("swing_s"));
        }
        if !(self.double_support_s.is_finite() && self.double_support_s >= 0.0) {
            return Err(XGaitConfigError::NotPositive("double_support_s"));
        }
        for (key, v) in [("stance_length_m", self.stance_length_m), ("stance_width_m", self.stance_width_m)] {
            if v.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
                return Err(XGaitConfigError::NotPositive(key));
            }
        }
        Ok(())
    }
}

/// One gait cycle's timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XGaitTiming {
    /// `phi`, rad, in [0, 2 pi).
    pub phase_rad: f64,
    /// `t_sw`, s.
    pub swing_s: f64,
    /// `t_ds`, s.
    pub double_support_s: f64,
}

impl XGaitTiming {
    /// The timing of `config`.
    pub fn of(config: &XGaitConfig) -> Self {
        Self { phase_rad: config.phase_rad, swing_s: config.swing_s, double_support_s: config.double_support_s }
    }

    /// The period `T = 2 (t_sw + t_ds)` (eq 1), s.
    pub fn period_s(&self) -> f64 {
        2.0 * (self.swing_s + self.double_support_s)
    }

    /// The lift-off time of quadrant `q` within a cycle starting at the hind left's lift-off,
    /// s, in [0, T): hind left 0, hind right `T / 2`, and each front leg `phi / (2 pi) T` after
    /// the hind leg of its side (eq 2), wrapped into the cycle.
    pub fn lift_off_in_cycle_s(&self, q: usize) -> f64 {
        let t = self.period_s();
        let hind = if is_left(q) { 0.0 } else { 0.5 * t };
        let front_delay = if is_front(q) { self.phase_rad / std::f64::consts::TAU * t } else { 0.0 };
        (hind + front_delay).rem_euclid(t)
    }

    /// The quadrants in stepping order over one cycle, starting with hind left (module docs:
    /// the two modes of section 4.2).
    pub fn step_order(&self) -> [usize; LEGS] {
        const HL: usize = 2;
        const HR: usize = 3;
        if self.phase_rad < std::f64::consts::PI {
            [HL, 0, HR, 1]
        } else {
            [HL, 1, HR, 0]
        }
    }

    /// The quadrant that steps after `q` (the order of [`Self::step_order`]) and how long after
    /// `q`'s lift-off it lifts off, s (zero for legs that start together, never negative).
    pub fn next_step(&self, q: usize) -> (usize, f64) {
        let order = self.step_order();
        let at = order.iter().position(|&o| o == q).unwrap_or(0);
        let next = order[(at + 1) % LEGS];
        let t = self.period_s();
        let mut delay = self.lift_off_in_cycle_s(next) - self.lift_off_in_cycle_s(q);
        if delay < -1e-12 || (delay.abs() <= 1e-12 && at + 1 == LEGS) {
            delay += t;
        }
        (next, delay.max(0.0))
    }
}

/// The stance rectangle, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct XGaitRectangle {
    /// Length along body x, m.
    pub length_m: f64,
    /// Width along body y, m.
    pub width_m: f64,
}

impl XGaitRectangle {
    /// The rectangle of `config`, its absent sides taken from `nominal_feet_body` (the robot's
    /// nominal stance, by quadrant, body x-y relative to the base).
    pub fn of(config: &XGaitConfig, nominal_feet_body: &[Vector2<f64>; LEGS]) -> Self {
        let f = nominal_feet_body;
        let length = 0.5 * ((f[0].x - f[2].x) + (f[1].x - f[3].x));
        let width = 0.5 * ((f[0].y - f[1].y) + (f[2].y - f[3].y));
        Self { length_m: config.stance_length_m.unwrap_or(length), width_m: config.stance_width_m.unwrap_or(width) }
    }

    /// The rectangle of `config` for `robot`: its absent sides from the robot's nominal stance
    /// (`cairn_robots::nominal`; a robot without four feet leaves them zero).
    pub fn for_robot(config: &XGaitConfig, robot: &cairn_robots::config::Robot) -> Self {
        let feet = cairn_robots::nominal::nominal_feet_base_m(robot);
        let nominal: [Vector2<f64>; LEGS] = std::array::from_fn(|q| feet.get(q).map_or(Vector2::zeros(), |f| f.xy()));
        Self::of(config, &nominal)
    }

    /// Quadrant `q`'s vertex, body frame, relative to the rectangle's centre.
    pub fn vertex_body(&self, q: usize) -> Vector2<f64> {
        let x = if is_front(q) { 0.5 } else { -0.5 } * self.length_m;
        let y = if is_left(q) { 0.5 } else { -0.5 } * self.width_m;
        Vector2::new(x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn timing(phase_rad: f64) -> XGaitTiming {
        XGaitTiming { phase_rad, swing_s: 0.3, double_support_s: 0.1 }
    }

    /// Lift-off times in a cycle, FL FR HL HR, in units of the period.
    fn fractions(phase_rad: f64) -> [f64; 4] {
        let t = timing(phase_rad);
        std::array::from_fn(|q| t.lift_off_in_cycle_s(q) / t.period_s())
    }

    fn close(a: [f64; 4], b: [f64; 4]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn the_period_is_twice_swing_plus_double_support() {
        assert!((timing(PI).period_s() - 0.8).abs() < 1e-12);
    }

    #[test]
    fn figure_6_trot_amble_and_pace() {
        // Trot: diagonal pairs together (FR with HL, FL with HR).
        assert!(close(fractions(PI), [0.5, 0.0, 0.0, 0.5]), "{:?}", fractions(PI));
        // Amble: HL, FL, HR, FR a quarter cycle apart.
        assert!(close(fractions(FRAC_PI_2), [0.25, 0.75, 0.0, 0.5]), "{:?}", fractions(FRAC_PI_2));
        // Pace: lateral pairs together.
        assert!(close(fractions(0.0), [0.0, 0.5, 0.0, 0.5]), "{:?}", fractions(0.0));
    }

    #[test]
    fn each_end_alternates_with_its_double_support() {
        for phase in [0.0, 0.7, FRAC_PI_2, PI, 4.0, 6.0] {
            let t = timing(phase);
            for (a, b) in [(0, 1), (2, 3)] {
                let gap = (t.lift_off_in_cycle_s(b) - t.lift_off_in_cycle_s(a)).rem_euclid(t.period_s());
                assert!((gap - 0.5 * t.period_s()).abs() < 1e-12, "phase {phase}: legs {a} {b} {gap}");
                // One leg's swing ends t_ds before the other lifts off.
                assert!((gap - t.swing_s - t.double_support_s).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_continuum_moves_the_front_legs_linearly_with_phase() {
        let mut last = None;
        for k in 0..64 {
            let phase = k as f64 / 64.0 * std::f64::consts::TAU;
            let f = fractions(phase);
            assert!((f[0] - phase / std::f64::consts::TAU).abs() < 1e-12, "FL follows HL by phi / 2 pi");
            assert!((f[2], f[3]) == (0.0, 0.5), "the hind legs keep the clock");
            if let Some(prev) = last {
                assert!(f[0] > prev, "monotonic");
            }
            last = Some(f[0]);
        }
    }

    #[test]
    fn step_order_has_two_modes_and_zero_delay_at_pace_and_trot() {
        assert_eq!(timing(FRAC_PI_2).step_order(), [2, 0, 3, 1]);
        assert_eq!(timing(3.0 * FRAC_PI_2).step_order(), [2, 1, 3, 0]);
        assert_eq!(timing(0.0).next_step(2), (0, 0.0), "pace: FL with HL");
        assert_eq!(timing(PI).next_step(2), (1, 0.0), "trot: FR with HL");
        let amble = timing(FRAC_PI_2);
        let mut q = 2;
        let mut total = 0.0;
        for _ in 0..4 {
            let (next, delay) = amble.next_step(q);
            assert!((delay - 0.2).abs() < 1e-12, "a quarter of 0.8 s");
            total += delay;
            q = next;
        }
        assert_eq!(q, 2);
        assert!((total - 0.8).abs() < 1e-12, "one cycle");
        let (_, last) = timing(PI).next_step(0);
        assert!((last - 0.4).abs() < 1e-12, "trot: FL to HL of the next cycle {last}");
    }

    #[test]
    fn the_rectangle_comes_from_the_nominal_stance_unless_configured() {
        let feet = [Vector2::new(0.565, 0.275), Vector2::new(0.565, -0.275), Vector2::new(-0.475, 0.275), Vector2::new(-0.475, -0.275)];
        let r = XGaitRectangle::of(&XGaitConfig::default(), &feet);
        assert!((r.length_m - 1.04).abs() < 1e-12 && (r.width_m - 0.55).abs() < 1e-12);
        assert_eq!(r.vertex_body(3), Vector2::new(-0.52, -0.275));
        let c = XGaitConfig { stance_width_m: Some(0.3), ..Default::default() };
        assert_eq!(XGaitRectangle::of(&c, &feet).width_m, 0.3);
        assert_eq!(XGaitConfig { phase_rad: 7.0, ..Default::default() }.validate(), Err(XGaitConfigError::Phase));
        assert_eq!(XGaitConfig { stance_width_m: Some(-1.0), ..Default::default() }.validate(), Err(XGaitConfigError::NotPositive("stance_width_m")));
    }
}
