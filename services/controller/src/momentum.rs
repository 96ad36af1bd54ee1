//! Momentum-based control (paper section 5.1.2, eqs 9-14): the desired linear momentum rate from
//! the DCM error (horizontal) and a body-height PD in the support frame (vertical).
//!
//! Horizontal: the desired VRP is the reference VRP moved by `k_p` times the DCM error (eq 10)
//! and `l_dot_xy = m omega^2 (x_xy - r_vrp_d_xy)` (eq 9). Vertical: `l_dot_z = m (z_dd_d +
//! (1 - alpha) g)` (eq 13 with gravity as a positive magnitude; the paper's `-(1 - alpha) g`
//! takes `g` as the signed, negative, z component), `z_dd_d` from the height PD (eq 11).

use nalgebra::Vector3;
use serde::Deserialize;

/// Momentum-control gains (`[momentum]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MomentumConfig {
    /// DCM proportional gain `k_p` of eq 10, x and y. The error then evolves as
    /// `e_dot = omega (1 - k_p) e`, so it decays only for `k_p > 1`. Default 2.0, a decay rate of
    /// `omega` (about 4 1/s). Measured in closed loop (tests/tests/lockstep/controller_closed_loop.rs,
    /// before the estimator anchored foot heights on the plan): with 3.0 the trot at 0.45 m/s
    /// recovered from the 300 N lateral push even without step adjustment, and a 400 N push was
    /// recovered or not depending on the seed, with or without it; with 2.0 every gait and push
    /// test passes on every seed.
    pub dcm_kp: [f64; 2],
    /// Body-height stiffness, 1/s^2. Default 50.
    pub height_kp: f64,
    /// Body-height damping, 1/s. Default 14 (about critical for `height_kp` 50).
    pub height_kd: f64,
    /// Weight-compensation factor `alpha` of eq 12 (0: the model's full weight). Default 0.
    pub weight_compensation_alpha: f64,
}

impl Default for MomentumConfig {
    fn default() -> Self {
        Self { dcm_kp: [2.0, 2.0], height_kp: 50.0, height_kd: 14.0, weight_compensation_alpha: 0.0 }
    }
}

/// The state and references momentum control needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumInput {
    /// Robot mass, kg.
    pub mass_kg: f64,
    /// LIP time constant, 1/s.
    pub omega: f64,
    /// Gravity magnitude, m/s^2.
    pub gravity_m_s2: f64,
    /// Measured CoM, world frame, m.
    pub com_world: Vector3<f64>,
    /// Measured DCM, world frame, m.
    pub dcm_world: Vector3<f64>,
    /// Reference DCM, m.
    pub dcm_reference_world: Vector3<f64>,
    /// Reference VRP, m.
    pub vrp_reference_world: Vector3<f64>,
    /// Desired and measured body height in the support frame, m.
    pub height_desired_m: f64,
    /// Measured body height, m.
    pub height_m: f64,
    /// Desired and measured body-height rates, m/s.
    pub height_rate_desired_m_s: f64,
    /// Measured body-height rate, m/s.
    pub height_rate_m_s: f64,
}

/// What momentum control commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumOutput {
    /// Desired linear momentum rate, world frame, N.
    pub linear_momentum_rate_world_n: Vector3<f64>,
    /// Desired VRP with feedback (its z is the CoM height, eq 12-13), m.
    pub vrp_desired_world: Vector3<f64>,
}

/// Eq 14.
pub fn momentum_rate(config: &MomentumConfig, i: &MomentumInput) -> MomentumOutput {
    let err = i.dcm_world - i.dcm_reference_world;
    let vrp_xy = Vector3::new(
        config.dcm_kp[0] * err.x + i.vrp_reference_world.x,
        config.dcm_kp[1] * err.y + i.vrp_reference_world.y,
        i.com_world.z,
    );
    let w2 = i.omega * i.omega;
    let z_dd = config.height_kp * (i.height_desired_m - i.height_m) + config.height_kd * (i.height_rate_desired_m_s - i.height_rate_m_s);
    let l_dot = Vector3::new(
        i.mass_kg * w2 * (i.com_world.x - vrp_xy.x),
        i.mass_kg * w2 * (i.com_world.y - vrp_xy.y),
        i.mass_kg * (z_dd + (1.0 - config.weight_compensation_alpha) * i.gravity_m_s2),
    );
    MomentumOutput { linear_momentum_rate_world_n: l_dot, vrp_desired_world: vrp_xy }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> MomentumInput {
        MomentumInput {
            mass_kg: 72.0,
            omega: (9.81f64 / 0.6).sqrt(),
            gravity_m_s2: 9.81,
            com_world: Vector3::new(0.0, 0.0, 0.6),
            dcm_world: Vector3::new(0.0, 0.0, 0.6),
            dcm_reference_world: Vector3::new(0.0, 0.0, 0.6),
            vrp_reference_world: Vector3::new(0.0, 0.0, 0.6),
            height_desired_m: 0.6,
            height_m: 0.6,
            height_rate_desired_m_s: 0.0,
            height_rate_m_s: 0.0,
        }
    }

    #[test]
    fn standing_still_on_plan_carries_exactly_the_weight() {
        let o = momentum_rate(&MomentumConfig::default(), &input());
        assert!((o.linear_momentum_rate_world_n - Vector3::new(0.0, 0.0, 72.0 * 9.81)).norm() < 1e-9);
    }

    #[test]
    fn a_dcm_ahead_of_plan_pushes_it_back_and_a_low_body_pushes_up() {
        let mut i = input();
        i.dcm_world.x += 0.1;
        i.height_m -= 0.02;
        let o = momentum_rate(&MomentumConfig::default(), &i);
        assert!(o.linear_momentum_rate_world_n.x < 0.0, "force opposes the DCM error");
        assert!((o.vrp_desired_world.x - 0.2).abs() < 1e-12, "VRP moved by k_p times the error");
        assert!(o.linear_momentum_rate_world_n.z > 72.0 * 9.81);
        let half = momentum_rate(&MomentumConfig { weight_compensation_alpha: 0.5, ..Default::default() }, &input());
        assert!((half.linear_momentum_rate_world_n.z - 72.0 * 9.81 * 0.5).abs() < 1e-9);
    }
}
