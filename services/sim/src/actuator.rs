//! The actuator model of one joint, from the robot TOML plus the simulator's settings: torque
//! limit with a torque-speed curve, Coulomb and viscous friction with stiction, rotor inertia
//! and encoder quantisation.
//!
//! Pure arithmetic: it owns no physics state. Friction and rotor inertia are not applied as
//! torques here but handed to rapier's multibody as per-joint dry friction, damping and
//! armature, which the solver treats implicitly: a dry-friction bound above the applied torque
//! holds the joint exactly still (stiction), with no chatter at zero speed, which an explicit
//! `-sign(qd) F` would not.

use cairn_robots::config::ActuatorType;

use crate::config::ActuatorSimConfig;

/// One joint's actuator.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    /// Peak joint torque, N m.
    pub torque_limit_nm: f64,
    /// Joint speed at which the motor can give no more torque, rad/s.
    pub speed_limit_rad_s: f64,
    /// Speed up to which full torque is available, rad/s.
    pub corner_speed_rad_s: f64,
    /// Viscous friction, N m s/rad.
    pub viscous_nm_s_per_rad: f64,
    /// Coulomb friction while moving, N m.
    pub coulomb_nm: f64,
    /// Breakaway friction at rest, N m.
    pub stiction_nm: f64,
    /// Below this speed the joint counts as at rest, rad/s.
    pub stiction_speed_rad_s: f64,
    /// Rotor inertia reflected to the joint (rotor inertia times gear ratio squared), kg m^2.
    pub reflected_inertia_kg_m2: f64,
    /// One encoder count at the joint, rad.
    pub encoder_step_rad: f64,
}

impl Actuator {
    /// The model of an actuator of type `t`.
    pub fn new(t: &ActuatorType, sim: &ActuatorSimConfig) -> Self {
        Self {
            torque_limit_nm: t.torque_limit_nm,
            speed_limit_rad_s: t.speed_limit_rad_s,
            corner_speed_rad_s: t.speed_limit_rad_s * sim.torque_speed_corner_fraction,
            viscous_nm_s_per_rad: t.viscous_friction_nm_s_per_rad,
            coulomb_nm: t.coulomb_friction_nm,
            stiction_nm: t.stiction_nm,
            stiction_speed_rad_s: sim.stiction_speed_rad_s,
            reflected_inertia_kg_m2: t.rotor_inertia_kg_m2 * t.gear_ratio * t.gear_ratio,
            encoder_step_rad: std::f64::consts::TAU / (f64::from(sim.encoder_counts_per_rev) * t.gear_ratio),
        }
    }

    /// The torque the motor delivers when asked for `tau_nm` at joint speed `qd_rad_s`: the
    /// peak torque, and when motoring (torque and speed of one sign) a line falling from the
    /// peak at the corner speed to zero at the speed limit. Braking always has the peak torque.
    pub fn deliverable_torque(&self, tau_nm: f64, qd_rad_s: f64) -> f64 {
        let mut limit = self.torque_limit_nm;
        if tau_nm * qd_rad_s > 0.0 {
            let s = qd_rad_s.abs();
            if s >= self.speed_limit_rad_s {
                limit = 0.0;
            } else if s > self.corner_speed_rad_s {
                limit *= (self.speed_limit_rad_s - s) / (self.speed_limit_rad_s - self.corner_speed_rad_s);
            }
        }
        tau_nm.clamp(-limit, limit)
    }

    /// The dry-friction bound at joint speed `qd_rad_s`: stiction at rest, Coulomb in motion.
    pub fn dry_friction_nm(&self, qd_rad_s: f64) -> f64 {
        if qd_rad_s.abs() < self.stiction_speed_rad_s {
            self.stiction_nm
        } else {
            self.coulomb_nm
        }
    }

    /// The position the encoder reports for joint position `q_rad`: the nearest count.
    pub fn encoder(&self, q_rad: f64) -> f64 {
        (q_rad / self.encoder_step_rad).round() * self.encoder_step_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_robots::config::MitRanges;

    fn qdd() -> Actuator {
        let t = ActuatorType {
            torque_limit_nm: 160.0,
            speed_limit_rad_s: 20.0,
            gear_ratio: 9.0,
            rotor_inertia_kg_m2: 6.4e-4,
            viscous_friction_nm_s_per_rad: 0.05,
            coulomb_friction_nm: 0.8,
            stiction_nm: 1.0,
            mit: MitRanges {
                position_range_rad: [-12.5, 12.5],
                velocity_range_rad_s: [-25.0, 25.0],
                torque_range_nm: [-180.0, 180.0],
                kp_range_nm_per_rad: [0.0, 500.0],
                kd_range_nm_s_per_rad: [0.0, 5.0],
            },
        };
        Actuator::new(&t, &ActuatorSimConfig::default())
    }

    #[test]
    fn torque_falls_to_zero_at_the_speed_limit_only_when_motoring() {
        let a = qdd();
        assert_eq!(a.deliverable_torque(500.0, 0.0), 160.0);
        assert_eq!(a.deliverable_torque(500.0, 10.0), 160.0);
        assert!((a.deliverable_torque(500.0, 15.0) - 80.0).abs() < 1e-12);
        assert_eq!(a.deliverable_torque(500.0, 20.0), 0.0);
        assert_eq!(a.deliverable_torque(-500.0, 15.0), -160.0, "braking keeps the peak torque");
    }

    #[test]
    fn the_encoder_reports_whole_counts_at_the_joint() {
        let a = qdd();
        let step = std::f64::consts::TAU / (16384.0 * 9.0);
        assert!((a.encoder(0.3) - 0.3).abs() <= step / 2.0);
        assert!(((a.encoder(0.3) / step).round() * step - a.encoder(0.3)).abs() < 1e-15);
        assert!((a.reflected_inertia_kg_m2 - 0.05184).abs() < 1e-12);
    }

    #[test]
    fn friction_is_stiction_at_rest_and_coulomb_in_motion() {
        let a = qdd();
        assert_eq!(a.dry_friction_nm(0.0), 1.0);
        assert_eq!(a.dry_friction_nm(0.5), 0.8);
    }
}
