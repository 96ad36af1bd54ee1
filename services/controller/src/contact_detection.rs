//! Contact detection without force sensors (paper section 5.3).
//!
//! Two virtual switches per foot: a force switch on the vertical virtual foot force (the
//! Jacobian-transpose estimate from current-sensed joint torques, computed by the caller) and a
//! kinematic switch on the foot's speed and vertical speed. A swinging foot is declared in
//! contact when both close, after the first part of the swing (lift-off transients look like
//! contact), or at once when the force is certain. A stance foot is released by the plan's
//! lift-off, or when the force falls below a release level (hysteresis). When neither switch
//! closes by the planned touchdown plus a timeout, the configured fallback policy decides.
//! Every touchdown is reported with its timing error against the plan (negative: early).

use nalgebra::Vector3;
use serde::Deserialize;

use crate::contact::LEGS;

/// What to do when a foot has not touched down by its planned time plus the timeout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LateTouchdownPolicy {
    /// Keep waiting for the switches (the swing keeps reaching down); safest on rough terrain.
    Wait,
    /// Declare contact on the gait clock.
    AssumeContact,
}

/// Contact-detection thresholds (`[contact_detection]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactDetectionConfig {
    /// Vertical virtual force that closes the force switch, N. Default 50: IHMC's sensitive
    /// 20 N m knee-torque threshold over LLAMA's 0.4 m shank.
    pub force_threshold_n: f64,
    /// Vertical virtual force that means contact whatever the foot's motion, N. Default 190:
    /// IHMC's certain 75 N m knee-torque threshold over the 0.4 m shank.
    pub force_certain_n: f64,
    /// A stance foot is released when its force falls below this fraction of
    /// `force_threshold_n` (hysteresis). Default 0.3.
    pub release_fraction: f64,
    /// Largest foot speed of the kinematic switch, m/s. Default 0.3.
    pub max_foot_speed_m_s: f64,
    /// Largest vertical foot speed of the kinematic switch, m/s. Default 0.1.
    pub max_vertical_speed_m_s: f64,
    /// Fraction of the planned swing during which no touchdown is accepted. Default 0.6: past
    /// the apex (at half the swing), where the foot is still in the kinematic switch's sense
    /// (vertical speed zero) and, on a short step, horizontally slow too.
    pub ignore_swing_fraction: f64,
    /// Time after the planned touchdown at which `late_policy` applies, s. Default 0.1.
    pub late_timeout_s: f64,
    /// Fallback when the switches stay open. Default `wait`.
    pub late_policy: LateTouchdownPolicy,
    /// Past the planned touchdown, let the force switch alone land the foot. Default off:
    /// measured in closed loop it saves a trot pushed at speed (a dragged foot is never still)
    /// but loses the same push trotting in place.
    pub land_late_on_force: bool,
    /// Past the planned touchdown, let the kinematic switch alone land the foot. Default on:
    /// measured in closed loop, a swing foot that had landed with too little sensed force (its
    /// own feed-forward pushing it down hides the contact from the force switch) stayed "in
    /// swing", the swing task drove it into the ground and threw the robot.
    pub land_late_when_still: bool,
}

impl Default for ContactDetectionConfig {
    fn default() -> Self {
        Self {
            force_threshold_n: 50.0,
            force_certain_n: 190.0,
            release_fraction: 0.3,
            max_foot_speed_m_s: 0.3,
            max_vertical_speed_m_s: 0.1,
            ignore_swing_fraction: 0.6,
            late_timeout_s: 0.1,
            late_policy: LateTouchdownPolicy::Wait,
            land_late_on_force: false,
            land_late_when_still: true,
        }
    }
}

/// One foot's measurements and plan for a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootObservation {
    /// Vertical component of the virtual foot force (world z, up positive), N.
    pub virtual_force_z_n: f64,
    /// Foot velocity, world frame, m/s.
    pub velocity_world_m_s: Vector3<f64>,
    /// The current or next planned swing of this leg: `(lift_off_s, touchdown_s)`.
    pub planned_swing_s: Option<(f64, f64)>,
    /// No touchdown is accepted before this time, s: a swing over an edge
    /// ([`crate::swing`]) stops in the air over its target before it descends, and there the
    /// foot is still and the leg braking, which the two switches take for contact.
    pub no_touchdown_before_s: f64,
}

/// A detected touchdown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touchdown {
    /// Leg.
    pub leg: usize,
    /// When it was detected, s.
    pub time_s: f64,
    /// Actual minus planned touchdown time, s (negative: early).
    pub error_s: f64,
    /// Declared by the gait-clock fallback, not by the switches.
    pub assumed: bool,
}

/// Per-foot contact state with hysteresis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactDetector {
    in_contact: [bool; LEGS],
}

impl Default for ContactDetector {
    fn default() -> Self {
        Self { in_contact: [true; LEGS] }
    }
}

impl ContactDetector {
    /// Feet in contact now.
    pub fn contacts(&self) -> [bool; LEGS] {
        self.in_contact
    }

    /// Declares `leg` in or out of contact whatever the switches say (the controller's fallback
    /// for a foot that never finds the ground).
    pub fn set_contact(&mut self, leg: usize, in_contact: bool) {
        if let Some(c) = self.in_contact.get_mut(leg) {
            *c = in_contact;
        }
    }

    /// Updates every foot at time `now_s`; returns the touchdowns detected in this tick (at most
    /// one per leg, written into `touchdowns`, whose length is returned).
    pub fn update(&mut self, config: &ContactDetectionConfig, now_s: f64, feet: &[FootObservation; LEGS], touchdowns: &mut [Option<Touchdown>; LEGS]) -> usize {
        let mut n = 0;
        for leg in 0..LEGS {
            touchdowns[leg] = None;
            let f = &feet[leg];
            let force_closed = f.virtual_force_z_n >= config.force_threshold_n;
            let certain = f.virtual_force_z_n >= config.force_certain_n;
            let still = f.velocity_world_m_s.norm() <= config.max_foot_speed_m_s && f.velocity_world_m_s.z.abs() <= config.max_vertical_speed_m_s;
            if self.in_contact[leg] {
                let lifted = f.planned_swing_s.is_some_and(|(lift, land)| now_s >= lift && now_s < land);
                let unloaded = f.virtual_force_z_n < config.release_fraction * config.force_threshold_n;
                // Leave contact only when the plan lifts the foot: an unloaded stance foot is
                // slipping or on a moving surface, which the plan must see as contact lost.
                if lifted || (unloaded && f.planned_swing_s.is_some_and(|(lift, _)| now_s >= lift)) {
                    self.in_contact[leg] = false;
                }
                continue;
            }
            let Some((lift, land)) = f.planned_swing_s else {
                // Swinging with no plan left: only a certain force ends it.
                if certain {
                    self.in_contact[leg] = true;
                }
                continue;
            };
            let past_ignore = now_s >= lift + config.ignore_swing_fraction * (land - lift) && now_s >= f.no_touchdown_before_s;
            // Both switches (section 5.3), and never in the first part of the swing, where the
            // sensed torques (one bus cycle old) still carry the stance load. A certain force
            // alone is not enough: a swing leg braking at its apex reaches it in the air. Once
            // the planned touchdown has passed, the force switch alone lands the foot: a foot
            // that lands while the body is thrown sideways (a push) is dragged, never still, and
            // waiting for stillness left the robot with no foot down.
            let late = now_s >= land;
            let detected = past_ignore && ((force_closed && (still || (late && config.land_late_on_force))) || (late && still && config.land_late_when_still));
            let assumed = !detected && config.late_policy == LateTouchdownPolicy::AssumeContact && now_s >= land + config.late_timeout_s;
            if detected || assumed {
                self.in_contact[leg] = true;
                touchdowns[leg] = Some(Touchdown { leg, time_s: now_s, error_s: now_s - land, assumed });
                n += 1;
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(force: f64, vel: Vector3<f64>, swing: Option<(f64, f64)>) -> FootObservation {
        FootObservation { virtual_force_z_n: force, velocity_world_m_s: vel, planned_swing_s: swing, no_touchdown_before_s: f64::NEG_INFINITY }
    }

    fn still(force: f64, swing: Option<(f64, f64)>) -> [FootObservation; LEGS] {
        [obs(force, Vector3::zeros(), swing), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None)]
    }

    #[test]
    fn a_foot_held_over_its_target_before_an_edge_descent_is_not_landed() {
        let cfg = ContactDetectionConfig::default();
        let mut d = ContactDetector::default();
        let mut td = [None; LEGS];
        let swing = Some((1.0, 1.4));
        d.update(&cfg, 1.01, &still(0.0, swing), &mut td);
        // Still and braking past the ignored part of the swing, but before the descent.
        let mut held = still(80.0, swing);
        held[0].no_touchdown_before_s = 1.28;
        assert_eq!(d.update(&cfg, 1.27, &held, &mut td), 0);
        assert_eq!(d.update(&cfg, 1.29, &held, &mut td), 1);
    }

    #[test]
    fn a_foot_lifts_on_the_plan_and_lands_only_when_both_switches_close() {
        let cfg = ContactDetectionConfig::default();
        let mut d = ContactDetector::default();
        let mut td = [None; LEGS];
        let swing = Some((1.0, 1.4));
        d.update(&cfg, 1.01, &still(0.0, swing), &mut td);
        assert!(!d.contacts()[0], "lifted at the planned lift-off");
        // Early in the swing a force spike (fast leg motion) is not contact.
        assert_eq!(d.update(&cfg, 1.05, &still(80.0, swing), &mut td), 0);
        // Late in the swing, force without stillness is not contact either.
        let moving = [obs(80.0, Vector3::new(0.0, 0.0, -0.5), swing), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None)];
        assert_eq!(d.update(&cfg, 1.3, &moving, &mut td), 0);
        assert_eq!(d.update(&cfg, 1.35, &still(80.0, swing), &mut td), 1);
        let t = td[0].unwrap();
        assert!(d.contacts()[0] && !t.assumed);
        assert!((t.error_s + 0.05).abs() < 1e-12, "50 ms early: {}", t.error_s);
    }

    #[test]
    fn a_certain_force_alone_is_not_a_touchdown_while_the_foot_moves() {
        let cfg = ContactDetectionConfig::default();
        let mut d = ContactDetector { in_contact: [false, true, true, true] };
        let mut td = [None; LEGS];
        let others = [obs(180.0, Vector3::zeros(), None); 3];
        let hard = |v: Vector3<f64>| [obs(250.0, v, Some((1.0, 1.4))), others[0], others[1], others[2]];
        assert_eq!(d.update(&cfg, 1.01, &hard(Vector3::zeros()), &mut td), 0, "just after lift-off the old stance load is not a touchdown");
        assert_eq!(d.update(&cfg, 1.25, &hard(Vector3::new(1.0, 0.0, 0.0)), &mut td), 0, "a leg braking at its apex is in the air");
        assert_eq!(d.update(&cfg, 1.3, &hard(Vector3::zeros()), &mut td), 1);
    }

    #[test]
    fn a_late_foot_waits_or_is_assumed_down_as_the_policy_says() {
        let mut d = ContactDetector { in_contact: [false, true, true, true] };
        let mut td = [None; LEGS];
        // The foot keeps reaching down (not still) and feels nothing.
        let reaching = [obs(0.0, Vector3::new(0.0, 0.0, -0.1 - 1e-3), Some((1.0, 1.4))), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None)];
        let wait = ContactDetectionConfig::default();
        assert_eq!(d.update(&wait, 1.6, &reaching, &mut td), 0, "waits past the timeout");
        let assume = ContactDetectionConfig { late_policy: LateTouchdownPolicy::AssumeContact, ..Default::default() };
        assert_eq!(d.update(&assume, 1.45, &reaching, &mut td), 0, "within the timeout");
        assert_eq!(d.update(&assume, 1.6, &reaching, &mut td), 1);
        let t = td[0].unwrap();
        assert!(t.assumed && (t.error_s - 0.2).abs() < 1e-12);
    }

    #[test]
    fn after_the_planned_touchdown_a_dragged_foot_lands_on_force_alone() {
        let cfg = ContactDetectionConfig { land_late_on_force: true, ..Default::default() };
        let mut d = ContactDetector { in_contact: [false, true, true, true] };
        let mut td = [None; LEGS];
        let dragged = [obs(80.0, Vector3::new(0.6, 0.0, 0.0), Some((1.0, 1.4))), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None), obs(180.0, Vector3::zeros(), None)];
        assert_eq!(d.update(&cfg, 1.35, &dragged, &mut td), 0, "before the plan's touchdown a moving foot is not down");
        assert_eq!(d.update(&cfg, 1.41, &dragged, &mut td), 1);
    }

    #[test]
    fn after_the_planned_touchdown_a_still_foot_lands_without_force() {
        let cfg = ContactDetectionConfig::default();
        let mut d = ContactDetector { in_contact: [false, true, true, true] };
        let mut td = [None; LEGS];
        let resting = still(10.0, Some((1.0, 1.4)));
        assert_eq!(d.update(&cfg, 1.35, &resting, &mut td), 0, "before the plan's touchdown the force switch is needed");
        assert_eq!(d.update(&cfg, 1.41, &resting, &mut td), 1, "after it, a foot that stopped has landed");
        let off = ContactDetectionConfig { land_late_when_still: false, ..cfg };
        let mut d = ContactDetector { in_contact: [false, true, true, true] };
        assert_eq!(d.update(&off, 1.41, &resting, &mut td), 0);
    }
}
