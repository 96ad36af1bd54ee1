//! How far the body must sink for the stance legs to still reach their feet when they lift
//! off: the CoM height reference follows the legs' reach instead of one height for every gait.
//!
//! A leg is its hip (the origin of the joint two above the foot: LLAMA's hip pitch) and its
//! length (hip to knee plus knee to foot, which no joint angle changes). For each leg standing
//! with a planned lift-off, the hip's position at that lift-off is predicted from the CoM
//! velocity averaged over `time_constant_s`; in the body's target frame (tilted with the ground
//! plane) `d` is its distance from the foot along the ground, and the hip may stand at most
//! `sqrt((e L)^2 - d^2)` over the foot, with `e` = `max_extension`. The body sinks by the
//! legs' largest shortfall against their height at the nominal stance, at most
//! `max_lowering_m`, weighted from 0 to 1 as the averaged speed crosses `speed_range_m_s`, and
//! averaged over the same time constant.
//!
//! **Why.** In a fast trot the feet lift off far behind the hips (0.30-0.32 m at 1.5 m/s on
//! LLAMA, its leg 0.72 m long), with the knee nearly straight at the nominal height: the leg
//! cannot shorten in time, the swing foot drags and trips the body. A lower body gives the legs
//! that reach. What the choices rest on (`cairn trial`, seeds as given):
//! - Held 6 cm lower at every speed, slope8-up-0.25 fell on 1 seed of 5; a stiffer height PD
//!   (`momentum.height_kp` 400, `height_kd` 40) held 1.5 m/s on 3 of 5 but fell after the
//!   600 N forward push on 2 of 5 (the recovery steps need the reach too).
//! - The speed range. Without it the rule also sank the slow gaits on slopes, where the legs
//!   stand extended for the terrain and not the stride: at the foot of the 8 deg ramp the hind
//!   legs, and sinking the body for them folds the front legs, already short there.
//!   slope8-up-0.5 then held 8 of 10 seeds (DCM RMS 22-48 mm against 16 mm unsunk), and the
//!   15 deg amble sank 5-6 cm. Sunk by a constant 2 cm the slope keeps 16-18 mm, by 4 cm it
//!   has 22-50 mm. Other ways tried, all
//!   on every speed: the mean of the front and the hind legs' shortfalls (slope 10 of 10,
//!   1.5 m/s 9 of 10, 1.35 m/s 4 of 5), the smaller of the two (10, 6 of 10), the mean with a
//!   pitch lowering the hind end more (9, 10 of 10).
//! - In the target frame, not from the hip's height now: the body's pitch sways at the trot's
//!   frequency and moved the reference with it (1.5 m/s held on 2 of 5 seeds).
//! - Averaged velocity: the instantaneous one carries the trot's sideways sway, which a whole
//!   stance ahead put the hips 9 cm off and sank the body by the full cap on the slope.

use cairn_robots::data::Data;
use cairn_robots::model::Model;
use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::contact::LEGS;

/// The legs' reach (`[leg_reach]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LegReachConfig {
    /// Largest hip-to-foot distance of a stance leg at its lift-off, as a fraction of the leg's
    /// length, in (0, 1]; 1 never sinks the body before the leg is straight. Cairn: 0.86,
    /// measured on earlier forms of the rule (the largest shortfall, unaveraged): 0.86 held
    /// flat-trot-1.5 on 5 of 5 seeds, 0.88 on 3 of 5; 0.82-0.84 sank the body further and held
    /// 1-2 of 5.
    pub max_extension: f64,
    /// Largest sinking of the body, m. Cairn: 0.1.
    pub max_lowering_m: f64,
    /// The averaged CoM speed below which the body never sinks, and from which it sinks by the
    /// full shortfall (linear between), m/s. Cairn: [0.8, 1.2]: the reach runs out only in
    /// the fast trots (module docs), and sinking the slow gaits on slopes cost them balance.
    pub speed_range_m_s: [f64; 2],
    /// Time constant of the CoM velocity's average and of the sinking's, s. Cairn: 0.3,
    /// measured on flat-trot-1.5 with the largest shortfall: 10 of 10 seeds, where 0.2 s held
    /// 8 of 10 and 0.4 s 4 of 5; with the sinking unaveraged, its jumps at each change of
    /// stance felled 1 seed in 5.
    pub time_constant_s: f64,
}

impl Default for LegReachConfig {
    fn default() -> Self {
        Self { max_extension: 0.86, max_lowering_m: 0.1, speed_range_m_s: [0.8, 1.2], time_constant_s: 0.3 }
    }
}

/// A foot whose leg has no hip: fewer than two joints between the base and the foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("foot {leg} (robot config [[feet]], in order) hangs less than two joints below the base: no hip and knee to measure its leg's reach by")]
pub struct LegReachCreateError {
    /// The foot, in the config's order.
    pub leg: usize,
}

/// Each leg's hip, length and height over its foot at the nominal stance, and the CoM
/// velocity's average.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegReach {
    hip_body: [usize; LEGS],
    length_m: [f64; LEGS],
    nominal_hip_height_m: [f64; LEGS],
    velocity_world_m_s: Vector3<f64>,
    lowering_m: f64,
}

/// What a leg stands on and when it lifts, for [`LegReach::lowering_m`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanceLeg {
    /// Where its foot stands, world, m.
    pub foot_world_m: Vector3<f64>,
    /// Time until its planned lift-off, s.
    pub lift_off_in_s: f64,
}

impl LegReach {
    /// The legs of `model` ending at the foot frames `feet`, measured in `data` at the nominal
    /// stance (its placements computed, the base level).
    pub fn of_stance(model: &Model, data: &Data, feet: &[usize; LEGS]) -> Result<Self, LegReachCreateError> {
        let mut reach = Self { hip_body: [0; LEGS], length_m: [0.0; LEGS], nominal_hip_height_m: [0.0; LEGS], velocity_world_m_s: Vector3::zeros(), lowering_m: 0.0 };
        for (leg, &frame) in feet.iter().enumerate() {
            let knee = model.frames[frame].body;
            let hip = model.bodies[knee].parent.filter(|&h| model.bodies[h].parent.is_some()).ok_or(LegReachCreateError { leg })?;
            let (foot, knee_at, hip_at) = (data.world_X_frame[frame].translation, data.world_X_body[knee].translation, data.world_X_body[hip].translation);
            reach.hip_body[leg] = hip;
            reach.length_m[leg] = (knee_at - hip_at).norm() + (foot - knee_at).norm();
            reach.nominal_hip_height_m[leg] = hip_at.z - foot.z;
        }
        Ok(reach)
    }

    /// Standing still (entering balance): the velocity's average restarts at zero.
    pub fn reset(&mut self) {
        self.velocity_world_m_s = Vector3::zeros();
        self.lowering_m = 0.0;
    }

    /// How far the body must sink this tick of `dt_s`, m: the standing legs' largest
    /// shortfall, weighted by the averaged speed within `speed_range_m_s`, each leg's hip in `data` (placements at the estimate) moving at the average
    /// of `com_velocity_world_m_s` until its lift-off, measured in the body's target frame (its
    /// orientation `target_world`).
    pub fn lowering_m(&mut self, config: &LegReachConfig, dt_s: f64, data: &Data, stance: &[Option<StanceLeg>; LEGS], com_velocity_world_m_s: &Vector3<f64>, target_world: &UnitQuaternion<f64>) -> f64 {
        let a = (dt_s / config.time_constant_s).min(1.0);
        if com_velocity_world_m_s.iter().all(|v| v.is_finite()) {
            self.velocity_world_m_s += a * (com_velocity_world_m_s - self.velocity_world_m_s);
        }
        let velocity = self.velocity_world_m_s;
        let mut lowering = 0.0_f64;
        for (leg, s) in stance.iter().enumerate() {
            let Some(s) = s else { continue };
            let hip = data.world_X_body[self.hip_body[leg]].translation + velocity * s.lift_off_in_s.max(0.0);
            let d = target_world.inverse_transform_vector(&(hip - s.foot_world_m)).xy().norm();
            let reach = config.max_extension * self.length_m[leg];
            let allowed = (reach * reach - d * d).max(0.0).sqrt();
            lowering = lowering.max(self.nominal_hip_height_m[leg] - allowed);
        }
        let [from, full] = config.speed_range_m_s;
        let weight = ((velocity.norm() - from) / (full - from)).clamp(0.0, 1.0);
        let target = lowering.clamp(0.0, config.max_lowering_m) * weight;
        if target.is_finite() {
            self.lowering_m += a * (target - self.lowering_m);
        }
        self.lowering_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_robots::forward_kinematics::{forward_kinematics, update_frame_placements};

    fn llama() -> cairn_robots::config::Robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
        cairn_robots::config::load_robot(&path, None).expect("llama loads")
    }

    fn at_stance(robot: &cairn_robots::config::Robot) -> (Data, [usize; LEGS]) {
        let mut data = Data::new(&robot.model);
        forward_kinematics(&robot.model, &mut data, &cairn_robots::nominal::nominal_q(robot)).expect("stance");
        update_frame_placements(&robot.model, &mut data);
        let f = &robot.foot_frames;
        (data, [f[0], f[1], f[2], f[3]])
    }

    #[test]
    fn llamas_legs_are_thigh_plus_shin_long() {
        let robot = llama();
        let (data, feet) = at_stance(&robot);
        let r = LegReach::of_stance(&robot.model, &data, &feet).expect("legs");
        for leg in 0..LEGS {
            assert!((r.length_m[leg] - 0.72).abs() < 1e-6, "{}", r.length_m[leg]);
            assert!((r.nominal_hip_height_m[leg] - 0.5942).abs() < 1e-3, "{}", r.nominal_hip_height_m[leg]);
        }
    }

    #[test]
    fn the_body_sinks_only_for_feet_left_far_behind() {
        let robot = llama();
        let (data, feet) = at_stance(&robot);
        let mut r = LegReach::of_stance(&robot.model, &data, &feet).expect("legs");
        // The velocity's average follows at once with a time constant of one tick.
        let c = LegReachConfig { time_constant_s: 1e-3, ..Default::default() };
        let foot = |leg: usize| data.world_X_frame[feet[leg]].translation;
        let standing = std::array::from_fn(|leg| Some(StanceLeg { foot_world_m: foot(leg), lift_off_in_s: 0.3 }));
        let level = UnitQuaternion::identity();
        let v = |x: f64| Vector3::new(x, 0.0, 0.0);
        assert_eq!(r.lowering_m(&c, 1e-3, &data, &standing, &v(0.0), &level), 0.0);
        // At 1.2 m/s for 0.3 s the hips pass 0.36 - 0.045 m beyond their feet, 0.5942 m over
        // them: the body sinks until the hip is e L from the foot.
        let sunk = r.lowering_m(&c, 1e-3, &data, &standing, &v(1.2), &level);
        let d: f64 = 0.36 - 0.045;
        let expected = 0.5942 - ((0.86 * 0.72_f64).powi(2) - d * d).sqrt();
        assert!((sunk - expected).abs() < 2e-3 && sunk > 0.05, "{sunk} vs {expected}");
        // Half-way through the speed range, half the shortfall; below it, none.
        let half = r.lowering_m(&c, 1e-3, &data, &standing, &v(1.0), &level);
        let d: f64 = 0.3 - 0.045;
        let expected = 0.5 * (0.5942 - ((0.86 * 0.72_f64).powi(2) - d * d).sqrt());
        assert!((half - expected).abs() < 1e-3, "{half} vs {expected}");
        assert_eq!(r.lowering_m(&c, 1e-3, &data, &standing, &v(0.8), &level), 0.0);
        // The velocity is averaged: with the shipped time constant a tick at 3 m/s barely
        // moves it.
        let mut averaged = LegReach::of_stance(&robot.model, &data, &feet).expect("legs");
        assert_eq!(averaged.lowering_m(&LegReachConfig::default(), 1e-3, &data, &standing, &v(3.0), &level), 0.0);
        // Legs in the air or without a planned lift-off do not count; the sinking is capped.
        assert_eq!(r.lowering_m(&c, 1e-3, &data, &[None; LEGS], &v(5.0), &level), 0.0);
        assert_eq!(r.lowering_m(&c, 1e-3, &data, &standing, &v(5.0), &level), c.max_lowering_m);
    }

    #[test]
    fn a_stance_tilted_with_the_ground_keeps_its_reach() {
        // The stance pitched 8 deg up a slope, the target frame with it, walking up it at
        // 1.2 m/s: the same sinking as on flat ground, where the legs judged level would not
        // give it.
        let robot = llama();
        let (flat, feet) = at_stance(&robot);
        let mut r = LegReach::of_stance(&robot.model, &flat, &feet).expect("legs");
        let standing = |data: &Data| std::array::from_fn(|leg| Some(StanceLeg { foot_world_m: data.world_X_frame[feet[leg]].translation, lift_off_in_s: 0.3 }));
        let c = LegReachConfig { time_constant_s: 1e-3, ..Default::default() };
        let on_flat = r.lowering_m(&c, 1e-3, &flat, &standing(&flat), &Vector3::new(1.2, 0.0, 0.0), &UnitQuaternion::identity());
        let pitch = UnitQuaternion::from_euler_angles(0.0, -8_f64.to_radians(), 0.0);
        let mut q = cairn_robots::nominal::nominal_q(&robot);
        q[3..7].copy_from_slice(&[pitch.i, pitch.j, pitch.k, pitch.w]);
        let mut tilted = Data::new(&robot.model);
        forward_kinematics(&robot.model, &mut tilted, &q).expect("tilted");
        update_frame_placements(&robot.model, &mut tilted);
        let up_slope = pitch * Vector3::new(1.2, 0.0, 0.0);
        let on_slope = r.lowering_m(&c, 1e-3, &tilted, &standing(&tilted), &up_slope, &pitch);
        assert!((on_slope - on_flat).abs() < 1e-9 && on_flat > 0.05, "{on_slope} vs {on_flat}");
        let judged_level = r.lowering_m(&c, 1e-3, &tilted, &standing(&tilted), &up_slope, &UnitQuaternion::identity());
        assert!((judged_level - on_flat).abs() > 0.01, "{judged_level}");
    }

    #[test]
    fn a_foot_on_the_base_has_no_leg() {
        let robot = llama();
        let (data, _) = at_stance(&robot);
        let base_frame = robot.model.frames.iter().position(|f| f.body == 0).expect("a frame on the base");
        let feet = [base_frame, robot.foot_frames[1], robot.foot_frames[2], robot.foot_frames[3]];
        assert_eq!(LegReach::of_stance(&robot.model, &data, &feet), Err(LegReachCreateError { leg: 0 }));
    }
}
