//! The body's yaw reference: the body turns as its footholds do, so a plan turns the robot by
//! its steps alone (the footstep format carries no body pose).
//!
//! Each leg has a reference point: the planned touchdown it last landed from (the foot where
//! balance started, before any step), moving along a straight line to the next planned touchdown
//! while the leg swings, in proportion to the swing's time. The stance's yaw is the direction
//! from the hind pair's midpoint to the front pair's; the reference yaw is the body yaw when
//! balance started plus how far that direction has turned since, and its rate the change per
//! tick. Planned, not adjusted, touchdowns: a step moved sideways to catch a push must not turn
//! the body. Legs by quadrant (FL, FR, HL, HR).

use nalgebra::{Vector2, Vector3};

use crate::contact::LEGS;
use crate::gait_schedule::Leg;

/// The yaw of the stance `points` (by quadrant): of the hind midpoint to the front midpoint.
fn stance_yaw_rad(points: &[Vector2<f64>; LEGS]) -> f64 {
    let d = (points[0] + points[1] - points[2] - points[3]) * 0.5;
    d.y.atan2(d.x)
}

/// `a - b` wrapped to (-pi, pi].
fn angle_difference(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// The yaw reference of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingReference {
    /// Body yaw, world, rad (not wrapped: it counts whole turns).
    pub yaw_rad: f64,
    /// Its rate, rad/s.
    pub yaw_rate_rad_s: f64,
}

/// The yaw reference's state between ticks.
#[derive(Debug, Clone, Copy, Default)]
pub struct Heading {
    start_yaw_rad: f64,
    start_stance_yaw_rad: f64,
    /// Each leg's last planned touchdown (where the reference point rests), world x-y.
    footholds: [Vector2<f64>; LEGS],
    /// Each leg's planned touchdown while it swings.
    targets: [Option<Vector2<f64>>; LEGS],
    last: Option<HeadingReference>,
}

impl Heading {
    /// Starts the reference at `body_yaw_rad` with the feet at `feet_world`.
    pub fn reset(&mut self, body_yaw_rad: f64, feet_world: &[Vector3<f64>; LEGS]) {
        self.footholds = feet_world.map(|f| f.xy());
        self.targets = [None; LEGS];
        self.start_yaw_rad = body_yaw_rad;
        self.start_stance_yaw_rad = stance_yaw_rad(&self.footholds);
        self.last = None;
    }

    /// Moves the legs' reference points by `delta_world_m` (the estimate moved on a map fix).
    pub fn shift(&mut self, delta_world_m: &Vector2<f64>) {
        for p in &mut self.footholds {
            *p += delta_world_m;
        }
        for t in self.targets.iter_mut().flatten() {
            *t += delta_world_m;
        }
    }

    /// Whether a reference has been given since the last [`Heading::reset`] (or since
    /// construction): until then the controller must reset it.
    pub fn started(&self) -> bool {
        self.last.is_some()
    }

    /// The reference at `now_s` for the schedule's `legs`, a tick of `dt_s` after the last.
    pub fn update(&mut self, legs: &[Leg; LEGS], now_s: f64, dt_s: f64) -> HeadingReference {
        let mut points = self.footholds;
        for (leg, l) in legs.iter().enumerate() {
            match &l.swing {
                Some(sw) => {
                    let target = sw.planned.step.touchdown_world.xy();
                    self.targets[leg] = Some(target);
                    let span = sw.touchdown_s - sw.planned.step.start_s;
                    let s = if span > 0.0 { ((now_s - sw.planned.step.start_s) / span).clamp(0.0, 1.0) } else { 1.0 };
                    points[leg] = self.footholds[leg] + (target - self.footholds[leg]) * s;
                }
                None => {
                    if let Some(target) = self.targets[leg].take() {
                        self.footholds[leg] = target;
                    }
                    points[leg] = self.footholds[leg];
                }
            }
        }
        let turned = angle_difference(stance_yaw_rad(&points), self.start_stance_yaw_rad);
        let previous = self.last.map_or(self.start_yaw_rad, |r| r.yaw_rad);
        // Unwrapped: whole turns add up instead of jumping back at +-pi.
        let yaw_rad = previous + angle_difference(self.start_yaw_rad + turned, previous);
        let yaw_rate_rad_s = if self.last.is_some() && dt_s > 0.0 { (yaw_rad - previous) / dt_s } else { 0.0 };
        let r = HeadingReference { yaw_rad, yaw_rate_rad_s };
        self.last = Some(r);
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::Step;
    use crate::gait_schedule::{PlanStep, Swing};
    use crate::step_adjustment::StepAdjuster;
    use crate::swing::FootState;

    /// A square stance of half-size 0.5 x 0.2 m centred at the origin, turned by `yaw`.
    fn stance(yaw: f64) -> [Vector3<f64>; LEGS] {
        let (c, s) = (yaw.cos(), yaw.sin());
        [(0.5, 0.2), (0.5, -0.2), (-0.5, 0.2), (-0.5, -0.2)].map(|(x, y)| Vector3::new(c * x - s * y, s * x + c * y, 0.0))
    }

    fn swinging(from: Vector3<f64>, to: Vector3<f64>, start_s: f64, end_s: f64) -> Swing {
        let at_rest = FootState { position_world_m: from, velocity_world_m_s: Vector3::zeros(), acceleration_world_m_s2: Vector3::zeros() };
        Swing {
            planned: PlanStep { step: Step { leg: 0, start_s, end_s, touchdown_world: to }, normal: Vector3::z(), region: None, region_id: shared_types::NO_REGION, walls: crate::foothold_region::NO_WALLS },
            touchdown_s: end_s,
            lift_off_world: from,
            lift_off_surface_z_m: from.z,
            target_world: to,
            desired: at_rest,
            adjuster: StepAdjuster::default(),
        }
    }

    #[test]
    fn standing_still_holds_the_yaw_balance_started_with() {
        let mut h = Heading::default();
        h.reset(0.3, &stance(0.0));
        let legs = [Leg::default(); LEGS];
        for k in 0..10 {
            assert_eq!(h.update(&legs, k as f64 * 1e-3, 1e-3), HeadingReference { yaw_rad: 0.3, yaw_rate_rad_s: 0.0 });
        }
    }

    #[test]
    fn a_diagonal_pair_stepping_to_a_turned_stance_turns_the_reference_smoothly_by_half_of_it() {
        let (from, to) = (stance(0.0), stance(0.2));
        let mut h = Heading::default();
        h.reset(0.0, &from);
        let mut legs = [Leg::default(); LEGS];
        for leg in [0, 3] {
            legs[leg].swing = Some(swinging(from[leg], to[leg], 0.0, 0.4));
        }
        let mut last = 0.0;
        for k in 0..=400 {
            let r = h.update(&legs, k as f64 * 1e-3, 1e-3);
            assert!(r.yaw_rad >= last - 1e-12 && r.yaw_rad - last < 1e-3, "monotone, no jump: {last} -> {}", r.yaw_rad);
            last = r.yaw_rad;
        }
        // Half the legs turned 0.2 rad: about half of it, exactly once all four have.
        assert!((last - 0.1).abs() < 0.01, "{last}");
        legs[0].swing = None;
        legs[3].swing = None;
        for leg in [1, 2] {
            legs[leg].swing = Some(swinging(from[leg], to[leg], 0.4, 0.8));
        }
        for k in 400..=800 {
            last = h.update(&legs, k as f64 * 1e-3, 1e-3).yaw_rad;
        }
        assert!((last - 0.2).abs() < 1e-12, "{last}");
    }

    #[test]
    fn turning_past_half_a_turn_counts_on_instead_of_wrapping() {
        let mut h = Heading::default();
        h.reset(3.0, &stance(3.0));
        let mut legs = [Leg::default(); LEGS];
        let (from, to) = (stance(3.0), stance(3.4));
        for leg in 0..LEGS {
            legs[leg].swing = Some(swinging(from[leg], to[leg], 0.0, 0.1));
        }
        let mut r = h.update(&legs, 0.0, 1e-3);
        for k in 1..=100 {
            r = h.update(&legs, k as f64 * 1e-3, 1e-3);
            assert!(r.yaw_rate_rad_s.abs() < 10.0, "no jump at pi: {r:?}");
        }
        assert!((r.yaw_rad - 3.4).abs() < 1e-9, "{r:?}");
    }
}
