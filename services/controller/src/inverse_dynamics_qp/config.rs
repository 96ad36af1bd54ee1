//! The QP's configuration (`[inverse_dynamics_qp]` of the controller config): task weights and
//! gains, limits, the formulation and the solver, with the defaults and their sources, and the
//! validation [`InverseDynamicsQp::new`](super::InverseDynamicsQp::new) runs on them.

use serde::Deserialize;

use super::error::InverseDynamicsQpCreateError;
use crate::dense_qp::DenseQpSettings;

/// How the QP treats the floating-base rows of eq 19.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpFormulation {
    /// Variables `[qdd; rho]` as written in eq 27, the floating-base rows as 6 equalities
    /// (sparse rows). The returned base acceleration is recomputed from the floating-base rows,
    /// so the dynamics hold to rounding. Cairn's default: the faster with clarabel, and the one
    /// the dense solver needs ([`crate::inverse_dynamics_qp`]).
    #[default]
    FullAcceleration,
    /// Variables `[qdd_j; rho]`: the base acceleration is solved from the floating-base rows
    /// and substituted (6 variables and 6 equalities fewer, rows dense over all variables).
    EliminatedBase,
}

/// Which solver solves the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpSolver {
    /// Clarabel's interior-point method (sparse LDL of the KKT system): the reference, and the
    /// fallback of the dense solver.
    Clarabel,
    /// The dense primal-dual active-set solver of [`crate::dense_qp`], warm-started from the
    /// last tick's working set; on any error that tick falls back to clarabel. Needs the full
    /// acceleration formulation (its constraints are equalities and bounds only). Cairn's
    /// default: faster than clarabel on the recorded QPs of a trot, at the same optimum
    /// (`services/controller/README.md`).
    #[default]
    DenseActiveSet,
}

/// Weights, gains and limits of the QP (`[inverse_dynamics_qp]` of the controller config).
///
/// "IHMC" below marks the quadruped defaults of IHMC's open-source controller as listed in
/// issue 6; "Cairn" marks values chosen here, with the reason.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InverseDynamicsQpConfig {
    /// Weight of the linear momentum rate task, world x y z, 1/N^2. IHMC: (5, 5, 2.5).
    pub linear_momentum_weight: [f64; 3],
    /// Weight of the body orientation task, base-frame x y z, s^4/rad^2. IHMC: (2.5, 2.5, 1).
    pub body_orientation_weight: [f64; 3],
    /// Orientation stiffness, 1/s^2. IHMC: 1000.
    pub body_orientation_kp: f64,
    /// Orientation damping, 1/s. IHMC: 250.
    pub body_orientation_kd: f64,
    /// Weight of the swing-foot (sole position) acceleration task, s^4/m^2. IHMC: 30.
    pub sole_position_weight: f64,
    /// Swing-foot stiffness, world x y z, 1/s^2. IHMC: (10000, 10000, 5000).
    pub sole_position_kp: [f64; 3],
    /// Swing-foot damping, world x y z, 1/s. IHMC: 200 on each axis.
    pub sole_position_kd: [f64; 3],
    /// Joint acceleration regularisation `lambda_qdd` of eq 27, on all nv coordinates. IHMC: 0.005.
    pub joint_acceleration_weight: f64,
    /// Joint acceleration rate weight `lambda_qdd_prev` of eq 27. Cairn: 1e-4, a twentieth of the
    /// regularisation, enough to damp tick-to-tick chatter without lagging the swing tasks.
    pub joint_acceleration_rate_weight: f64,
    /// Regularisation `lambda_rho` of eq 27, 1/N^2. Cairn: 1e-5: a 1 N momentum error (weight
    /// 2.5 to 5) outweighs the cost of 500 N of extra basis force, so the forces spread over the
    /// feet without giving up momentum tracking.
    pub rho_weight: f64,
    /// Rate weight `lambda_rho_prev` of eq 27, 1/N^2. Cairn: 1e-6.
    pub rho_rate_weight: f64,
    /// Lower bound of every basis magnitude, N (eq 27's `rho_min`; the paper gives no value).
    /// Cairn: 2.5, so a foot in contact pushes at least about 8 N along its normal (four basis
    /// vectors at 0.7 friction) until it lifts: with 0, a foot about to lift was unloaded to
    /// nothing and had no friction left (measured: the controller README).
    pub rho_min_n: f64,
    /// Upper bound of every basis magnitude, N. Cairn: 1000, above the 706 N a trotting foot
    /// pushes (robots/llama/llama.toml) even if one basis vector carried it alone.
    pub rho_max_n: f64,
    /// Coulomb friction coefficient of the contact cones. Cairn: 0.7 (dry rubber on concrete or
    /// wood, the lab and field surfaces of the paper's experiments). Set it below the friction
    /// of the ground walked: a pyramid's edges reach the full coefficient. A course names its
    /// ground's (`hints.contact_friction`, the rock field's sand 0.55), and the demo and the
    /// trials set it from there (measured: the controller README).
    pub friction_coefficient: f64,
    /// Basis vectors per contact point (`m` of eq 23), at least 3. IHMC: 4.
    pub basis_vectors_per_contact: usize,
    /// Weight of the privileged-configuration task, s^4/rad^2. Cairn: 5: it acts only in the
    /// damped null space of the other tasks, so it can be as strong as a primary task there.
    pub privileged_weight: f64,
    /// Privileged posture stiffness (eq 25), 1/s^2. Cairn: 40.
    pub privileged_kp: f64,
    /// Privileged posture damping (eq 25), 1/s. Cairn: 6.
    pub privileged_kd: f64,
    /// Damping `lambda` of the pseudo-inverse of eq 26, in the units of the stacked Jacobian
    /// (m/rad for foot and CoM rows, 1 for orientation rows). Cairn: 0.02, small against the
    /// foot Jacobians' singular values (about 0.3 m at the nominal stance) so that the
    /// privileged task only acts near a singularity.
    pub privileged_null_space_damping: f64,
    /// Acceleration limit of each joint, rad/s^2. Cairn: 500 (the 160 N m actuator on the 0.05
    /// kg m^2 reflected rotor inertia reaches about 3000; 500 keeps the QP away from that).
    pub joint_acceleration_limit_rad_s2: f64,
    /// Deceleration a joint keeps in reserve to stop at a URDF position limit, rad/s^2: its
    /// velocity towards the limit, `d` away, is held under the braking speed `sqrt(2 a d)`,
    /// so it comes to rest there instead of striking it (see `joint_limit_time_constant_s`).
    /// Cairn: 300 (60 % of `joint_acceleration_limit_rad_s2`). Measured without a limit bound
    /// (`cairn trial slope15-amble-up`, `slope8-up-0.5`): the QP, blind to the limits, drove
    /// every front swing's hip pitch into its 1.22 rad stop at 1-4 rad/s (the foothold up the
    /// ramp ahead of a body pitched nose-up with it), the hind ones later; over the strikes the
    /// base's vertical speed grew to 0.2 m/s, and 8 of the 25 slope runs fell. A stiffness
    /// bound, `kp (limit - q) - kd qd` with 400 and 40, stopped that but also braked joints far
    /// from their limits (at 10 rad/s it bites 1 rad away): the knees of the 1.35 m/s trot,
    /// straightening at 10 rad/s 0.33 rad from their stop, fell on 4 of 5 seeds. The braking
    /// speed at 300 lets that knee move at 14 rad/s. 0 switches the bound off.
    pub joint_limit_braking_rad_s2: f64,
    /// Time constant in which a joint's velocity is brought back under its braking speed, s.
    /// Cairn: 0.01 (ten ticks: a tighter bound would ask for the whole acceleration limit at
    /// each tick a joint crosses its braking curve).
    pub joint_limit_time_constant_s: f64,
    /// Distance inside each URDF position limit where the braking bound stops a joint, rad.
    /// Cairn: 0.03, for the tracking error of the joint impedance between the QP's
    /// acceleration and the real joint.
    pub joint_limit_margin_rad: f64,
    /// Base linear acceleration limit, base frame, m/s^2. Cairn: 50 (5 g).
    pub base_linear_acceleration_limit_m_s2: f64,
    /// Base angular acceleration limit, base frame, rad/s^2. Cairn: 200.
    pub base_angular_acceleration_limit_rad_s2: f64,
    /// Which variables the QP keeps. Cairn: full acceleration, measured faster with clarabel
    /// ([`crate::inverse_dynamics_qp`]).
    pub formulation: QpFormulation,
    /// Which solver solves the QP. Cairn: the dense active-set solver, with clarabel as the
    /// fallback of every tick it fails and as the reference (`solver = "clarabel"`). On the QPs
    /// of a closed-loop trot it is several times faster than clarabel at the median
    /// (benches/qp_recorded.rs of cairn-tests) and reaches the same optimum
    /// (tests/qp_solvers_agree.rs); the measurements are in `services/controller/README.md`.
    pub solver: QpSolver,
    /// Iteration limit of the dense solver, for the warm start and again for the cold retry;
    /// reaching it falls back to clarabel for the tick. Cairn: 20: the recorded trot needs 16 at
    /// most, and 20 iterations (about 11 us each) cost about what clarabel's p99 does.
    pub dense_solver_max_iterations: u32,
    /// Relative tolerance of the dense solver ([`DenseQpSettings::tolerance`]): bounds and
    /// multiplier signs to 1e-9 of (1 + bound), about 1e-6 rad/s^2 or N here. Cairn: 1e-9; the
    /// KKT residuals of its solutions are about 1e-12 relative, far inside it.
    pub dense_solver_tolerance: f64,
    /// Clarabel's gap and feasibility tolerances (absolute and relative). Issue 6 measured 1e-5;
    /// the dynamics do not depend on it (see [`crate::inverse_dynamics_qp`]).
    pub solver_tolerance: f64,
    /// Clarabel's iteration limit. Cairn: 50 (the standing QP takes 5, one foot in swing 9).
    pub solver_max_iterations: u32,
    /// Keep clarabel's solver between ticks and only overwrite its data (`update_P`, `update_q`,
    /// `update_A`, `update_b`) when the sparsity pattern and cones are those of a kept solver,
    /// skipping the ordering, symbolic factorisation and allocation of a fresh setup. The
    /// interior-point solve itself starts cold either way (clarabel has no warm start). Cairn:
    /// on; off reproduces the reference path of issue 6 (setup and solve every tick).
    pub solver_reuse_setup: bool,
    /// Clarabel's iterative refinement of each KKT solve. Cairn: off, measured on LLAMA: the
    /// solve is about a third faster, with the same iteration counts and solutions that agree
    /// with the refined ones to 1e-7 (the dynamics do not depend on it, see
    /// [`crate::inverse_dynamics_qp`]).
    pub solver_iterative_refinement: bool,
}

impl InverseDynamicsQpConfig {
    /// The dense solver's settings (`dense_solver_*`).
    pub fn dense_solver_settings(&self) -> DenseQpSettings {
        DenseQpSettings { max_iterations: self.dense_solver_max_iterations, tolerance: self.dense_solver_tolerance }
    }
}

impl Default for InverseDynamicsQpConfig {
    fn default() -> Self {
        Self {
            linear_momentum_weight: [5.0, 5.0, 2.5],
            body_orientation_weight: [2.5, 2.5, 1.0],
            body_orientation_kp: 1000.0,
            body_orientation_kd: 250.0,
            sole_position_weight: 30.0,
            sole_position_kp: [10000.0, 10000.0, 5000.0],
            sole_position_kd: [200.0, 200.0, 200.0],
            joint_acceleration_weight: 0.005,
            joint_acceleration_rate_weight: 1e-4,
            rho_weight: 1e-5,
            rho_rate_weight: 1e-6,
            rho_min_n: 2.5,
            rho_max_n: 1000.0,
            friction_coefficient: 0.7,
            basis_vectors_per_contact: 4,
            privileged_weight: 5.0,
            privileged_kp: 40.0,
            privileged_kd: 6.0,
            privileged_null_space_damping: 0.02,
            joint_acceleration_limit_rad_s2: 500.0,
            joint_limit_braking_rad_s2: 300.0,
            joint_limit_time_constant_s: 0.01,
            joint_limit_margin_rad: 0.03,
            base_linear_acceleration_limit_m_s2: 50.0,
            base_angular_acceleration_limit_rad_s2: 200.0,
            formulation: QpFormulation::FullAcceleration,
            solver: QpSolver::DenseActiveSet,
            dense_solver_max_iterations: 20,
            dense_solver_tolerance: 1e-9,
            solver_tolerance: 1e-5,
            solver_max_iterations: 50,
            solver_iterative_refinement: false,
            solver_reuse_setup: true,
        }
    }
}

/// Checks every value against its range; the first one out of it is the error.
pub(super) fn validate(c: &InverseDynamicsQpConfig) -> Result<(), InverseDynamicsQpCreateError> {
    let bad = |key: &'static str, message: String| Err(InverseDynamicsQpCreateError::BadConfig { key, message });
    let non_negative: [(&'static str, f64); 16] = [
        ("linear_momentum_weight", c.linear_momentum_weight.iter().cloned().fold(f64::INFINITY, f64::min)),
        ("body_orientation_weight", c.body_orientation_weight.iter().cloned().fold(f64::INFINITY, f64::min)),
        ("body_orientation_kp", c.body_orientation_kp),
        ("body_orientation_kd", c.body_orientation_kd),
        ("sole_position_weight", c.sole_position_weight),
        ("sole_position_kp", c.sole_position_kp.iter().cloned().fold(f64::INFINITY, f64::min)),
        ("sole_position_kd", c.sole_position_kd.iter().cloned().fold(f64::INFINITY, f64::min)),
        ("joint_acceleration_rate_weight", c.joint_acceleration_rate_weight),
        ("rho_rate_weight", c.rho_rate_weight),
        ("rho_min_n", c.rho_min_n),
        ("friction_coefficient", c.friction_coefficient),
        ("privileged_weight", c.privileged_weight),
        ("privileged_kp", c.privileged_kp),
        ("privileged_kd", c.privileged_kd),
        ("joint_limit_braking_rad_s2", c.joint_limit_braking_rad_s2),
        ("joint_limit_margin_rad", c.joint_limit_margin_rad),
    ];
    for (key, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return bad(key, format!("must be finite and non-negative, got {v}"));
        }
    }
    // Strictly positive regularisation keeps P positive definite: every variable has a cost.
    let positive: [(&'static str, f64); 9] = [
        ("joint_acceleration_weight", c.joint_acceleration_weight),
        ("joint_limit_time_constant_s", c.joint_limit_time_constant_s),
        ("rho_weight", c.rho_weight),
        ("privileged_null_space_damping", c.privileged_null_space_damping),
        ("joint_acceleration_limit_rad_s2", c.joint_acceleration_limit_rad_s2),
        ("base_linear_acceleration_limit_m_s2", c.base_linear_acceleration_limit_m_s2),
        ("base_angular_acceleration_limit_rad_s2", c.base_angular_acceleration_limit_rad_s2),
        ("solver_tolerance", c.solver_tolerance),
        ("dense_solver_tolerance", c.dense_solver_tolerance),
    ];
    for (key, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return bad(key, format!("must be finite and positive, got {v}"));
        }
    }
    if !(c.rho_max_n.is_finite() && c.rho_max_n > c.rho_min_n) {
        return bad("rho_max_n", format!("must be finite and above rho_min_n ({}), got {}", c.rho_min_n, c.rho_max_n));
    }
    if c.basis_vectors_per_contact < 3 {
        return bad("basis_vectors_per_contact", format!("needs at least 3 to span a cone, got {}", c.basis_vectors_per_contact));
    }
    if c.solver_max_iterations == 0 {
        return bad("solver_max_iterations", "must be at least 1".to_string());
    }
    if c.solver == QpSolver::DenseActiveSet && c.formulation != QpFormulation::FullAcceleration {
        return bad("solver", "dense_active_set needs formulation = \"full_acceleration\" (the eliminated base has general inequalities)".to_string());
    }
    if c.dense_solver_max_iterations == 0 {
        return bad("dense_solver_max_iterations", "must be at least 1".to_string());
    }
    Ok(())
}

