//! Leaky integration of the optimal joint accelerations into desired joint velocities and
//! positions (paper section 5.2, eqs 28-29):
//!
//! ```text
//! qd_d[k+1] = alpha_rate qd_d[k] + dt qdd*[k+1]                              (28)
//! q_d[k+1]  = alpha_pos q_d[k] + (1 - alpha_pos) q[k+1] + dt qd_d[k+1]       (29)
//! ```
//!
//! Owns the integrator state `(q_d, qd_d)` of the actuated joints. Plain integration would let
//! the set points run away whenever a joint does not reach its commanded acceleration (stiction,
//! the paper's reason); the leaks pull `qd_d` towards zero and `q_d` towards the measured `q`.
//! With `qdd* = 0` and `q` held, `qd_d` decays as `alpha_rate^k` and `q_d - q` as
//! `alpha_pos^k` (plus the velocity's contribution), so both converge. It does not compute the
//! impedance torque ([`crate::joint_impedance`] does).

use serde::Deserialize;

/// Leak rates (`[leaky_integration]` of the controller config). Cairn's starting values, to be
/// tuned in closed loop: the paper gives none.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeakyIntegrationConfig {
    /// `alpha_rate` of eq 28, in [0, 1]. Default 0.99: at 1 kHz the desired velocity forgets an
    /// acceleration with a time constant `dt / (1 - alpha)` of 0.1 s.
    pub velocity_leak_alpha: f64,
    /// `alpha_pos` of eq 29, in [0, 1]. Default 0.999: the desired position relaxes onto the
    /// measured one with a time constant of 1 s at 1 kHz.
    pub position_leak_alpha: f64,
}

impl Default for LeakyIntegrationConfig {
    fn default() -> Self {
        Self { velocity_leak_alpha: 0.99, position_leak_alpha: 0.999 }
    }
}

/// Why [`LeakyIntegrator::step`] or [`LeakyIntegrator::reset`] refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LeakyIntegrationStepError {
    /// A slice does not have one entry per joint.
    #[error("argument `{argument}` has length {got}, the integrator has {expected} joints")]
    WrongLength {
        /// Argument name.
        argument: &'static str,
        /// Joints of the integrator.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A leak rate is outside [0, 1] or the time step is not positive and finite.
    #[error("leak rates must be in [0, 1] and dt positive: alpha_rate {alpha_rate}, alpha_pos {alpha_pos}, dt {dt_s} s")]
    BadParameter {
        /// `alpha_rate` given.
        alpha_rate: f64,
        /// `alpha_pos` given.
        alpha_pos: f64,
        /// Time step given, s.
        dt_s: f64,
    },
}

/// Desired joint positions and velocities, integrated with leaks.
#[derive(Debug, Clone)]
pub struct LeakyIntegrator {
    q_desired: Vec<f64>,
    qd_desired: Vec<f64>,
}

impl LeakyIntegrator {
    /// An integrator for `joints` joints with `q_d = 0`, `qd_d = 0`; call [`Self::reset`] with
    /// the measured posture before the first step. The only allocating call.
    pub fn new(joints: usize) -> Self {
        Self { q_desired: vec![0.0; joints], qd_desired: vec![0.0; joints] }
    }

    /// Sets `q_d = q` and `qd_d = 0` (on start-up or when the controller takes over).
    pub fn reset(&mut self, q: &[f64]) -> Result<(), LeakyIntegrationStepError> {
        self.check("q", q)?;
        self.q_desired.copy_from_slice(q);
        self.qd_desired.fill(0.0);
        Ok(())
    }

    /// One step of eqs 28-29: `q` the measured joint positions at `k+1` (n, rad), `qdd` the QP's
    /// joint accelerations `qdd*[k+1]` (n, rad/s^2), `dt_s` the control period. Allocates nothing.
    pub fn step(&mut self, config: &LeakyIntegrationConfig, dt_s: f64, q: &[f64], qdd: &[f64]) -> Result<(), LeakyIntegrationStepError> {
        let (ar, ap) = (config.velocity_leak_alpha, config.position_leak_alpha);
        if !((0.0..=1.0).contains(&ar) && (0.0..=1.0).contains(&ap) && dt_s.is_finite() && dt_s > 0.0) {
            return Err(LeakyIntegrationStepError::BadParameter { alpha_rate: ar, alpha_pos: ap, dt_s });
        }
        self.check("q", q)?;
        self.check("qdd", qdd)?;
        for k in 0..q.len() {
            self.qd_desired[k] = ar * self.qd_desired[k] + dt_s * qdd[k];
            self.q_desired[k] = ap * self.q_desired[k] + (1.0 - ap) * q[k] + dt_s * self.qd_desired[k];
        }
        Ok(())
    }

    /// Desired joint positions `q_d`, rad.
    pub fn q_desired(&self) -> &[f64] {
        &self.q_desired
    }

    /// Desired joint velocities `qd_d`, rad/s.
    pub fn qd_desired(&self) -> &[f64] {
        &self.qd_desired
    }

    fn check(&self, argument: &'static str, x: &[f64]) -> Result<(), LeakyIntegrationStepError> {
        if x.len() == self.q_desired.len() {
            Ok(())
        } else {
            Err(LeakyIntegrationStepError::WrongLength { argument, expected: self.q_desired.len(), got: x.len() })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    #[test]
    fn with_zero_acceleration_the_set_points_converge_to_q_and_zero_velocity() {
        let config = LeakyIntegrationConfig::default();
        let mut li = LeakyIntegrator::new(2);
        li.reset(&[0.3, -0.2]).unwrap();
        // A burst of acceleration moves the set points away from the measured posture...
        for _ in 0..50 {
            li.step(&config, DT, &[0.0, 0.0], &[20.0, -10.0]).unwrap();
        }
        let v0 = li.qd_desired()[0];
        assert!(v0 > 0.5, "the burst built up a desired velocity: {v0}");
        // ...then with qdd* = 0 and q held, eq 28 is a pure geometric decay of the velocity.
        let q = [0.1, 0.05];
        for _ in 0..100 {
            li.step(&config, DT, &q, &[0.0, 0.0]).unwrap();
        }
        assert!((li.qd_desired()[0] - v0 * 0.99f64.powi(100)).abs() < 1e-12, "qd_d = alpha_rate^k qd_d0");
        for _ in 0..20_000 {
            li.step(&config, DT, &q, &[0.0, 0.0]).unwrap();
        }
        for (k, q_k) in q.iter().enumerate() {
            assert!(li.qd_desired()[k].abs() < 1e-12, "velocity leaked to zero");
            assert!((li.q_desired()[k] - q_k).abs() < 1e-6, "position leaked onto q: {} vs {q_k}", li.q_desired()[k]);
        }
    }

    #[test]
    fn a_held_acceleration_settles_at_the_fixed_point_of_the_equations() {
        // Fixed point of eqs 28-29 with constant qdd and q: qd = dt qdd / (1 - alpha_rate) and
        // q_d = q + dt qd / (1 - alpha_pos). The integrator must settle there, not run away.
        let config = LeakyIntegrationConfig { velocity_leak_alpha: 0.9, position_leak_alpha: 0.95 };
        let mut li = LeakyIntegrator::new(1);
        li.reset(&[0.0]).unwrap();
        for _ in 0..2_000 {
            li.step(&config, DT, &[0.2], &[3.0]).unwrap();
        }
        let qd = DT * 3.0 / (1.0 - 0.9);
        assert!((li.qd_desired()[0] - qd).abs() < 1e-12);
        assert!((li.q_desired()[0] - (0.2 + DT * qd / (1.0 - 0.95))).abs() < 1e-12);
    }

    #[test]
    fn no_leak_is_plain_euler_integration() {
        let config = LeakyIntegrationConfig { velocity_leak_alpha: 1.0, position_leak_alpha: 1.0 };
        let mut li = LeakyIntegrator::new(1);
        li.reset(&[0.0]).unwrap();
        li.step(&config, 0.1, &[5.0], &[2.0]).unwrap();
        li.step(&config, 0.1, &[5.0], &[2.0]).unwrap();
        assert!((li.qd_desired()[0] - 0.4).abs() < 1e-12);
        assert!((li.q_desired()[0] - (0.1 * 0.2 + 0.1 * 0.4)).abs() < 1e-12, "measured q ignored when alpha_pos = 1");
    }

    #[test]
    fn wrong_lengths_and_leaks_outside_the_unit_interval_are_refused() {
        let mut li = LeakyIntegrator::new(2);
        assert!(matches!(li.reset(&[0.0]), Err(LeakyIntegrationStepError::WrongLength { argument: "q", .. })));
        let bad = LeakyIntegrationConfig { velocity_leak_alpha: 1.5, ..Default::default() };
        assert!(matches!(li.step(&bad, DT, &[0.0; 2], &[0.0; 2]), Err(LeakyIntegrationStepError::BadParameter { .. })));
        assert!(matches!(
            li.step(&LeakyIntegrationConfig::default(), DT, &[0.0; 2], &[0.0; 3]),
            Err(LeakyIntegrationStepError::WrongLength { argument: "qdd", .. })
        ));
    }
}
