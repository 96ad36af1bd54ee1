//! The joint command: the whole-body controller's feed-forward torque plus a joint impedance
//! around the leakily integrated set points (paper section 5.2, the paragraph after eq 29:
//! "augment the feedforward torques with closed loop position and velocity feedback").
//!
//! Owns [`JointCommand`], which carries exactly what an MIT-mode actuator takes (`q_d, qd_d, kp,
//! kd, tau_ff`), so the impedance closes at the motor's rate rather than the controller's; and
//! the torque that command produces at a measured state, for logging and tests. It does not
//! clamp to actuator limits (the motor driver owns those).

use serde::Deserialize;

/// Impedance gains (`[joint_impedance]` of the controller config). Cairn's starting values
/// inside the MIT-mode gain ranges of `robots/llama/llama.toml` (kp 0..500, kd 0..5): stiff
/// enough to beat the 1 N m stiction with 0.02 rad of error, soft enough that the feed-forward
/// torque does the work.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JointImpedanceConfig {
    /// Joint stiffness, N m/rad. Default 50.
    pub stiffness_nm_per_rad: f64,
    /// Joint damping, N m s/rad. Default 2.
    pub damping_nm_s_per_rad: f64,
}

impl Default for JointImpedanceConfig {
    fn default() -> Self {
        Self { stiffness_nm_per_rad: 50.0, damping_nm_s_per_rad: 2.0 }
    }
}

/// One joint's command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointCommand {
    /// Desired position `q_d`, rad.
    pub position_rad: f64,
    /// Desired velocity `qd_d`, rad/s.
    pub velocity_rad_s: f64,
    /// Stiffness, N m/rad.
    pub stiffness_nm_per_rad: f64,
    /// Damping, N m s/rad.
    pub damping_nm_s_per_rad: f64,
    /// Feed-forward torque from the inverse dynamics, N m.
    pub feedforward_torque_nm: f64,
}

impl JointCommand {
    /// The torque this command produces at measured position `q` (rad) and velocity `qd` (rad/s):
    /// `tau_ff + kp (q_d - q) + kd (qd_d - qd)`, N m.
    pub fn torque_nm(&self, q: f64, qd: f64) -> f64 {
        self.feedforward_torque_nm + self.stiffness_nm_per_rad * (self.position_rad - q) + self.damping_nm_s_per_rad * (self.velocity_rad_s - qd)
    }
}

/// Fills `out` (one per joint) from the set points `q_d`, `qd_d` and the feed-forward torques
/// `tau_ff` (all n, in the model's joint order). Slices shorter than `out` leave the remaining
/// commands unchanged; the caller passes equal lengths.
pub fn joint_impedance_command(config: &JointImpedanceConfig, q_d: &[f64], qd_d: &[f64], tau_ff: &[f64], out: &mut [JointCommand]) {
    for (k, c) in out.iter_mut().enumerate().take(q_d.len().min(qd_d.len()).min(tau_ff.len())) {
        *c = JointCommand {
            position_rad: q_d[k],
            velocity_rad_s: qd_d[k],
            stiffness_nm_per_rad: config.stiffness_nm_per_rad,
            damping_nm_s_per_rad: config.damping_nm_s_per_rad,
            feedforward_torque_nm: tau_ff[k],
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_the_set_point_the_command_is_the_feed_forward_torque_alone() {
        let mut out = [JointCommand::default(); 2];
        joint_impedance_command(&JointImpedanceConfig::default(), &[0.6, -1.2], &[0.0, 0.1], &[12.0, -30.0], &mut out);
        assert_eq!(out[0].torque_nm(0.6, 0.0), 12.0);
        assert_eq!(out[1].torque_nm(-1.2, 0.1), -30.0);
    }

    #[test]
    fn position_and_velocity_errors_add_the_impedance_torque() {
        let mut out = [JointCommand::default(); 1];
        joint_impedance_command(&JointImpedanceConfig::default(), &[0.5], &[1.0], &[3.0], &mut out);
        // 3 + 50 * (0.5 - 0.4) + 2 * (1.0 - 0.0) = 10.
        assert!((out[0].torque_nm(0.4, 0.0) - 10.0).abs() < 1e-12);
    }
}
