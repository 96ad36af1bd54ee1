//! The whole-body inverse-dynamics quadratic program of paper section 5.2 (eqs 19-27), solved
//! with clarabel or a dense active-set solver (clarabel then the fallback), and the joint
//! torques that follow from its solution.
//!
//! Owns the QP's formulation (tasks, constraints, variables), its configuration, the choice of
//! solver with the warm start and fallback around it, and the torque computation
//! `tau = (M qdd + h - J^T f)` on the actuated rows (eq 19). The dense solver's method is
//! [`crate::dense_qp`]'s, the recorded copies tests and benches compare are
//! [`crate::recorded_qp`]'s. It does not compute the
//! task references (the momentum rate comes from [`crate::momentum`], swing and body references
//! from their planners), does not integrate set points ([`crate::leaky_integration`]) and does
//! not touch the rigid-body algorithms, which it only calls (`cairn_robots`).
//!
//! # Formulation
//!
//! Decision variables of eq 27: the joint accelerations `qdd` (nv = 6 + n, base first, in
//! Pinocchio's layout: base linear and angular acceleration in the base frame) and the
//! friction-basis magnitudes `rho` (eq 23, `m` basis vectors per contact, one contact point per
//! foot, only the feet in contact).
//!
//! **The floating-base rows of eq 19 are the centroidal equality.** The six rows
//! `M_b qdd + h_b = Phi_b rho` (with `Phi = sum_c J_c^T beta_c`) are the centroidal dynamics
//! equality of eq 27 (`A qdd + dA v = Q beta rho + w_g`) written at the base instead of the CoM:
//! the same constraint, an invertible 6x6 change of coordinates apart. Two formulations use
//! them ([`QpFormulation`]):
//! - **full acceleration** (default): variables `[qdd; rho]` as in eq 27, the six rows as
//!   equalities;
//! - **eliminated base**: the rows solved for `qdd_b = T_b x + t0_b` (`x = [qdd_j; rho]`) and
//!   substituted, 6 variables and 6 equalities fewer.
//!
//! Both give the same solution (to about 1e-8 in the test
//! `the_full_acceleration_formulation_agrees_with_the_eliminated_one`, 1e-11 with clarabel's
//! iterative refinement on: Newton steps are invariant under the substitution). The elimination was measured slower with clarabel, about
//! 1.8 times (benches/wbc.rs): it turns every task and contact row touching the base, and the
//! base acceleration limits, into rows dense over all of `x`, and the sparse LDL of the KKT
//! system pays more for that fill than it saves on 6 variables. Either way, the returned base
//! acceleration is recomputed from the floating-base rows given the solver's `qdd_j` and `rho`,
//! so the dynamics hold to rounding error rather than to the interior-point tolerance: the
//! torques reproduce `M qdd + h = S^T tau + J^T f` to about 1e-15 relative even at the 1e-5
//! solver tolerance that keeps the solve fast. The test
//! `the_solution_satisfies_the_centroidal_dynamics_of_eq_20_21` checks the result against
//! `A_g qdd + dA_g v` computed independently by `cairn_robots`.
//!
//! With the dynamics built in, the linear momentum rate is `sum_c f_c + m g` exactly, so the
//! momentum task is written on `rho` alone (`sum_c beta_c rho_c = l_d`, three rows over the
//! basis magnitudes) instead of through the dense `A_g`.
//!
//! Tasks in the cost (each a weighted least-squares row `w (k^T x - t)^2`):
//! - linear momentum rate, 3 rows on `rho`;
//! - body orientation, 3 rows: the base angular acceleration (base frame) tracks a PD on the
//!   orientation error plus a feed-forward (gains `kp`, `kd`);
//! - swing-foot linear acceleration (world axes), 3 rows per foot not in contact (eq 22);
//! - privileged configuration (eqs 25-26), nv rows `N qdd = N qdd_p`, with `N` the damped
//!   null-space projector of the stacked motion-task Jacobian;
//! - regularisation and rate of eq 27: `lambda ||qdd||^2 + lambda_prev ||qdd - qdd_prev||^2` and
//!   the same on `rho`.
//!
//! Constraints: stance feet do not accelerate (`J_c qdd + dJ_c v = 0`, 3 equalities per foot in
//! contact: the rigid-contact assumption under eq 19's `J_c f_c`, which the paper leaves
//! implicit in eq 27; without it the torques would accelerate the stance feet),
//! `rho_min <= rho <= rho_max`, and acceleration limits on all of `qdd` (the base rows through
//! `T_b` when the base is eliminated). Constraint rows are handed to clarabel sparse (exact
//! zeros are never stored), and to the dense solver as the equality rows and the bounds.
//!
//! The momentum input is what [`crate::momentum::momentum_rate`] returns, which (paper eq 13)
//! carries the weight: standing still it is `m g` up. It is the desired sum of contact forces;
//! the true rate of change of momentum it asks for is that minus the weight.
//!
//! # Solvers
//!
//! `solver` ([`QpSolver`]) picks one. In the full formulation the QP is `min 0.5 x^T P x + q^T x`
//! subject to `A x = b` (contact and floating-base rows) and bounds on every variable, with `P`
//! dense and positive definite: the form [`crate::dense_qp`] solves, by a primal-dual active set
//! on the bounds, warm-started from the last tick's working set. The rho slots of that working
//! set move when the contact set changes, so it is kept with the rho part by foot (like
//! `rho_prev`); a foot that lands starts free. If the warm start fails the tick retries cold
//! (all free), and if that fails too the tick is solved by clarabel and counted
//! ([`InverseDynamicsQp::dense_fallbacks`]; the output's `solver_used` and `dense_error` say
//! which solver and why); the next tick then starts cold. The eliminated formulation has general
//! inequalities (the base limits through `T_b`) and is clarabel's only.
//!
//! Measured on every tick's QP of a closed-loop trot at 0.45 m/s (5 000 QPs, `cargo bench -p
//! cairn-tests --bench qp_recorded`, 2026-12-12, this 2-core machine under other builds), the
//! dense solver takes a median of 11.5 us and a p99 of 55 us warm-started, against
//! 105 us and 221 us for clarabel set up afresh (issue 6's reference path) and 78 us and 167 us
//! for clarabel kept; 1.09 iterations on average. The whole tick (benches/controller_tick.rs)
//! went from a median of 127 us to 72 us while trotting. On the same kind of recording
//! (tests/qp_solvers_agree.rs, 4 000 QPs) both reach the same optimum: objectives within
//! 4.2e-10 relative of clarabel's at 1e-9, the dense one never worse beyond rounding; the
//! solutions differ by up to 1.7 % of their size where clarabel's interior point stays off an
//! active force bound (a basis magnitude at 1.7 N that the optimum has at 0), a difference that
//! shrinks about a hundredfold with clarabel at 1e-12. Fallbacks are rare: 1 tick in 4 000 in
//! that test (the working set cycled at a touchdown, from the warm and the cold start alike), 3
//! in the bench's 5 000, 4 over the standing and 10 s of trotting of
//! benches/controller_tick.rs. From a cold start with many force bounds active the dense solver
//! can need more iterations (21 for one swing case of the unit tests), so a reset or the first
//! tick of balance may fall back.
//!
//! **The dense solver is the default.** Before the estimator anchored foot heights on the plan
//! and weighted stance velocities by load, two closed-loop push tests failed with it (at
//! 0.45 m/s seed 2, in place seed 3) and passed with clarabel: the pushed loop was marginal
//! enough to respond to the difference between the exact optimum and clarabel's interior point
//! (checked then on two pushed trots, 7 000 QPs: every dense objective within [-1e-12, 1e-9] of
//! clarabel's at 1e-9). With those estimator changes every closed-loop test passes with it
//! (tests/controller_closed_loop.rs, seeds 1-3), and the pushes on seeds 4-7 are recovered with
//! step adjustment every time. Clarabel stays in the code path as the fallback of every failed
//! dense tick and as the reference (`solver = "clarabel"`).
//!
//! # Recording
//!
//! [`InverseDynamicsQp::last_problem`] copies the last formulated QP with the tick's warm start
//! ([`RecordedQp`]) for tests and benches; it allocates, the tick never calls it.
//!
//! # Allocation and setup
//!
//! [`InverseDynamicsQp::new`] sizes every buffer of the formulation and of the dense solver;
//! [`InverseDynamicsQp::solve`] writes into them, and a tick solved by the dense solver
//! allocates nothing (tests/wbc_allocation.rs). Clarabel's `DefaultSolver::new` copies the
//! problem, orders and symbolically factors the KKT system, and allocates: issue 6's reference
//! path does that every tick. With `solver_reuse_setup` (the default) a solver is kept per sparsity pattern and cone
//! set seen (they change with the contact set; up to eight are kept, least recently used
//! evicted), and a tick whose pattern has a kept solver only overwrites its data, which skips
//! that work; a new pattern gets a fresh setup. A walk cycles through a few contact sets, so
//! after its first cycle no tick sets clarabel up afresh. The
//! interior-point iterations start cold either way. A kept tick then allocates once, inside
//! clarabel's `solve` (its timers), against about a hundred allocations for a fresh setup
//! (tests/wbc_allocation.rs).

use cairn_robots::centroidal::ccrba;
use cairn_robots::crba::crba;
use cairn_robots::forward_kinematics::{forward_kinematics_acceleration, update_frame_placements};
use cairn_robots::jacobian::{compute_joint_jacobians, frame_classical_acceleration, frame_jacobian, frame_velocity};
use cairn_robots::model::JointKind;
use cairn_robots::rnea::nonlinear_effects;
use cairn_robots::{Data, DynamicsInputError, Model, ReferenceFrame};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolution, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DMatrixView, DVector, Matrix6, UnitQuaternion, Vector3, Vector6};
use serde::Deserialize;

use crate::dense_qp::{BoundState, DenseQp, DenseQpProblem, DenseQpSettings, DenseQpSolveError};
use crate::friction_cone::friction_pyramid_basis;
use crate::privileged_configuration::{privileged_acceleration, NullSpaceProjectError, NullSpaceProjector};
use crate::recorded_qp::RecordedQp;

/// How the QP treats the floating-base rows of eq 19.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpFormulation {
    /// Variables `[qdd; rho]` as written in eq 27, the floating-base rows as 6 equalities
    /// (sparse rows). The returned base acceleration is recomputed from the floating-base rows,
    /// so the dynamics hold to rounding. Cairn's default: the faster with clarabel (module docs).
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
    /// default: about nine times faster on the recorded QPs of a trot, the same optimum (module
    /// docs).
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
    /// Lower bound of every basis magnitude, N. Cairn: 0 (a contact cannot pull).
    pub rho_min_n: f64,
    /// Upper bound of every basis magnitude, N. Cairn: 1000, above the 706 N a trotting foot
    /// pushes (robots/llama/llama.toml) even if one basis vector carried it alone.
    pub rho_max_n: f64,
    /// Coulomb friction coefficient of the contact cones. Cairn: 0.7 (dry rubber on concrete or
    /// wood, the lab and field surfaces of the paper's experiments).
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
    /// Base linear acceleration limit, base frame, m/s^2. Cairn: 50 (5 g).
    pub base_linear_acceleration_limit_m_s2: f64,
    /// Base angular acceleration limit, base frame, rad/s^2. Cairn: 200.
    pub base_angular_acceleration_limit_rad_s2: f64,
    /// Which variables the QP keeps. Cairn: full acceleration, measured faster (module docs).
    pub formulation: QpFormulation,
    /// Which solver solves the QP. Cairn: clarabel. The dense active-set solver is measured
    /// about nine times faster than clarabel set up afresh and seven times faster than clarabel
    /// kept, at the median, on the QPs of a closed-loop trot (benches/qp_recorded.rs of
    /// cairn-tests), at the same optimum (tests/qp_solvers_agree.rs), but two closed-loop push
    /// tests fail with it (module docs).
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
    /// the dynamics do not depend on it (see the module docs).
    pub solver_tolerance: f64,
    /// Clarabel's iteration limit. Cairn: 50 (the standing QP takes 5, one foot in swing 9).
    pub solver_max_iterations: u32,
    /// Keep clarabel's solver between ticks and only overwrite its data (`update_P`, `update_q`,
    /// `update_A`, `update_b`) when the sparsity pattern and cones are those of the last tick,
    /// skipping the ordering, symbolic factorisation and allocation of a fresh setup. The
    /// interior-point solve itself starts cold either way (clarabel has no warm start). Cairn:
    /// on; off reproduces the reference path of issue 6 (setup and solve every tick).
    pub solver_reuse_setup: bool,
    /// Clarabel's iterative refinement of each KKT solve. Cairn: off, measured on LLAMA: the
    /// solve is about a third faster, with the same iteration counts and solutions that agree
    /// with the refined ones to 1e-7 (the dynamics do not depend on it, see the module docs).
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
            rho_min_n: 0.0,
            rho_max_n: 1000.0,
            friction_coefficient: 0.7,
            basis_vectors_per_contact: 4,
            privileged_weight: 5.0,
            privileged_kp: 40.0,
            privileged_kd: 6.0,
            privileged_null_space_damping: 0.02,
            joint_acceleration_limit_rad_s2: 500.0,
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

/// One foot's contact state and swing reference, in world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootInput {
    /// True when the foot is in contact: it gets friction-basis forces and may not accelerate.
    /// False: it gets no force and tracks the swing reference below.
    pub in_contact: bool,
    /// Contact surface normal, world frame (need not be unit length). Used in contact.
    pub contact_normal_world: Vector3<f64>,
    /// Desired foot position, world frame, m. Used in swing.
    pub position_world: Vector3<f64>,
    /// Desired foot velocity, world frame, m/s. Used in swing.
    pub velocity_world: Vector3<f64>,
    /// Feed-forward foot acceleration, world frame, m/s^2. Used in swing.
    pub acceleration_world: Vector3<f64>,
}

impl FootInput {
    /// A foot in contact with flat ground (normal world +z).
    pub fn in_contact_flat() -> Self {
        Self {
            in_contact: true,
            contact_normal_world: Vector3::z(),
            position_world: Vector3::zeros(),
            velocity_world: Vector3::zeros(),
            acceleration_world: Vector3::zeros(),
        }
    }
}

/// Desired body orientation and its derivatives.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyOrientationTarget {
    /// Desired orientation of the base in world (`world_R_base`).
    pub world_R_base: UnitQuaternion<f64>,
    /// Desired angular velocity, world frame, rad/s.
    pub angular_velocity_world: Vector3<f64>,
    /// Feed-forward angular acceleration, world frame, rad/s^2.
    pub angular_acceleration_world: Vector3<f64>,
}

/// What one QP tick needs.
#[derive(Debug, Clone, Copy)]
pub struct InverseDynamicsQpInput<'a> {
    /// Configuration, nq = 7 + n (Pinocchio free flyer: base position, quaternion x y z w, joints).
    pub q: &'a [f64],
    /// Velocity, nv = 6 + n (base linear and angular velocity in the base frame, joints).
    pub v: &'a [f64],
    /// One entry per foot, in the order of the foot frames given to [`InverseDynamicsQp::new`].
    pub feet: &'a [FootInput],
    /// Desired linear momentum rate from [`crate::momentum::momentum_rate`], world frame, N: the
    /// desired sum of contact forces (it includes the weight, see the module docs).
    pub linear_momentum_rate_world_n: Vector3<f64>,
    /// Body orientation reference.
    pub body_orientation: BodyOrientationTarget,
    /// Privileged joint positions `q_p` of eq 25, n, rad, in the model's joint order (that of
    /// `q[7..]`; the nominal stance, usually). The privileged velocity `qd_p` is zero.
    pub privileged_joint_positions_rad: &'a [f64],
}

/// Solver outcome, clarabel's status in Cairn's terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpStatus {
    /// No solve has run yet.
    #[default]
    Unsolved,
    /// Solved to the configured tolerance.
    Solved,
    /// Solved to clarabel's reduced tolerances: usable.
    AlmostSolved,
    /// The constraints cannot all hold (e.g. the limits forbid carrying the weight).
    PrimalInfeasible,
    /// The cost is unbounded below (cannot happen with positive regularisation weights).
    DualInfeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// Anything else clarabel reports (time limit, numerical error, insufficient progress).
    NumericalTrouble,
}

impl QpStatus {
    /// True when the solution may be used.
    pub fn is_usable(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }
}

impl From<SolverStatus> for QpStatus {
    fn from(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Unsolved => QpStatus::Unsolved,
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => QpStatus::DualInfeasible,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            _ => QpStatus::NumericalTrouble,
        }
    }
}

/// What one QP tick produces. Sized by [`InverseDynamicsQp::new_output`].
#[derive(Debug, Clone)]
pub struct InverseDynamicsQpOutput {
    /// Solver outcome of the last solve.
    pub status: QpStatus,
    /// Iterations of the solver that produced the last solution ([`Self::solver_used`]):
    /// clarabel's interior-point iterations or the dense solver's active-set iterations.
    pub iterations: u32,
    /// The solver whose solution this is: clarabel when configured, or when the dense solver
    /// failed this tick (then [`Self::dense_error`] says why).
    pub solver_used: QpSolver,
    /// Why the dense solver failed this tick (the tick fell back to clarabel); `None` when it
    /// succeeded or is not configured.
    pub dense_error: Option<DenseQpSolveError>,
    /// Joint accelerations `qdd*`, nv (base first, base frame).
    pub qdd: DVector<f64>,
    /// Contact force of each foot, world frame, N (zero for feet not in contact).
    pub contact_forces_world_n: Vec<Vector3<f64>>,
    /// Basis magnitudes `rho` of each foot (`m` per foot, zero for feet not in contact), N.
    pub rho_n: Vec<f64>,
    /// Feed-forward joint torques `tau` of eq 19, n, N m, in the model's joint order.
    pub joint_torques_nm: DVector<f64>,
    /// Floating-base rows of `M qdd + h - J^T f` (should be zero: the base is unactuated), for
    /// monitoring: `[force; torque]` in the base frame.
    pub base_wrench_residual: Vector6<f64>,
    /// Desired minus achieved sum of contact forces, world frame, N: nonzero when the request
    /// exceeds what friction, the force bounds or the other tasks allow.
    pub linear_momentum_error_n: Vector3<f64>,
    /// True when this tick set clarabel up afresh (first tick, contact change, reuse off);
    /// false when it overwrote the kept solver's data or did not use clarabel.
    pub fresh_setup: bool,
}

/// Why [`InverseDynamicsQp::new`] refused to build a solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseDynamicsQpCreateError {
    /// The model's root joint is not a free flyer.
    #[error("the whole-body QP needs a floating-base model (free-flyer root joint)")]
    NotFloatingBase,
    /// A foot frame index is out of range.
    #[error("foot frame {frame} is out of range: the model has {count} frames")]
    UnknownFootFrame {
        /// Index given.
        frame: usize,
        /// Frames of the model.
        count: usize,
    },
    /// A configuration value is out of its range.
    #[error("inverse_dynamics_qp config `{key}`: {message}")]
    BadConfig {
        /// Key name.
        key: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// Why [`InverseDynamicsQp::solve`] produced no usable solution. The output keeps the previous
/// solution except for `status` and `iterations`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseDynamicsQpSolveError {
    /// `q`, `v` or the data do not fit the model.
    #[error(transparent)]
    Dynamics(#[from] DynamicsInputError),
    /// An input slice has the wrong length.
    #[error("input `{argument}` has length {got}, expected {expected}")]
    WrongLength {
        /// Argument name.
        argument: &'static str,
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An input holds a NaN or infinity.
    #[error("input `{argument}` is not finite")]
    NotFinite {
        /// Argument name.
        argument: &'static str,
    },
    /// A foot in contact has a zero or non-finite contact normal.
    #[error("foot {foot} is in contact but its contact normal is zero or not finite")]
    BadContactNormal {
        /// Foot index.
        foot: usize,
    },
    /// The floating-base inertia is not positive definite (a broken model).
    #[error("the floating-base block of the mass matrix is not positive definite")]
    SingularBaseInertia,
    /// The null-space projector failed.
    #[error(transparent)]
    NullSpace(#[from] NullSpaceProjectError),
    /// Clarabel refused the problem data.
    #[error("clarabel refused the problem: {message}")]
    SolverSetup {
        /// Clarabel's message.
        message: String,
    },
    /// Clarabel ran but returned no usable solution.
    #[error("the QP was not solved: {status:?}")]
    NotSolved {
        /// Clarabel's outcome.
        status: QpStatus,
    },
}

/// Solvers kept by [`InverseDynamicsQp`]: a trot or an amble cycles through at most five contact
/// sets (each its own sparsity pattern), standing is one more.
const KEPT_SOLVERS: usize = 8;

/// The whole-body QP solver: model-sized buffers, built once.
pub struct InverseDynamicsQp {
    config: InverseDynamicsQpConfig,
    foot_frames: Vec<usize>,
    nv: usize,
    /// Index of the first rho in x (nj eliminated, nv full).
    rho_offset: usize,
    data: Data,
    zero_nv: Vec<f64>,
    frame_jacobian_6: DMatrix<f64>,
    /// Linear Jacobian rows of every foot, world axes at the foot point, 3 per foot x nv.
    foot_jacobians: DMatrix<f64>,
    foot_drift: Vec<Vector3<f64>>,
    foot_position: Vec<Vector3<f64>>,
    foot_velocity: Vec<Vector3<f64>>,
    /// Friction basis of each foot (m per foot), world frame.
    basis: Vec<Vector3<f64>>,
    /// Which foot each contact slot is (the feet in contact, in order).
    contact_feet: Vec<usize>,
    /// Affine map of the base acceleration: `qdd_b = t_b x + t0_b`.
    t_b: DMatrix<f64>,
    t0_b: Vector6<f64>,
    /// Stacked motion-task Jacobian for the null space (3 per foot + 3 orientation + 3 CoM).
    task_stack: DMatrix<f64>,
    null_space: DMatrix<f64>,
    projector: NullSpaceProjector,
    qdd_privileged: DVector<f64>,
    n_qdd_privileged: DVector<f64>,
    qdd_prev: DVector<f64>,
    rho_prev: Vec<f64>,
    row_nv: DVector<f64>,
    row_x: DVector<f64>,
    p_dense: DMatrix<f64>,
    q_vec: Vec<f64>,
    a_dense: DMatrix<f64>,
    b_vec: Vec<f64>,
    /// Bounds of every variable (the box rows of `a_dense`), n.
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Size and equality rows of the last formulated QP (for [`Self::last_problem`]).
    n: usize,
    n_eq: usize,
    p_csc: CscMatrix<f64>,
    a_csc: CscMatrix<f64>,
    cones: Vec<SupportedConeT<f64>>,
    clarabel: ClarabelSolvers,
    dense: DenseQp,
    /// The dense solver's starting working set this tick, in this tick's variables.
    warm_start: Vec<BoundState>,
    /// All free: the dense solver's cold start.
    cold_start: Vec<BoundState>,
    /// The last dense solution's working set with the rho part by foot (`nv + foot * nb + k`,
    /// like `rho_prev`): contact slots move when the contact set changes, feet do not.
    working_set_by_foot: Vec<BoundState>,
    dense_fallbacks: u64,
    /// The solution of the solver used, n.
    x: Vec<f64>,
    generalized: DVector<f64>,
}

/// Clarabel solvers for the whole-body QP: the settings and, with `solver_reuse_setup`, one
/// solver kept per sparsity pattern and cone set seen (a walk cycles through a few contact
/// sets), most recently used last.
pub struct ClarabelSolvers {
    settings: DefaultSettings<f64>,
    reuse_setup: bool,
    kept: Vec<KeptSolver>,
}

/// A clarabel solver with the sparsity (colptr, rowval) of P and A and the cones it was set up
/// with.
struct KeptSolver {
    solver: DefaultSolver<f64>,
    pattern_p: (Vec<usize>, Vec<usize>),
    pattern_a: (Vec<usize>, Vec<usize>),
    pattern_cones: Vec<SupportedConeT<f64>>,
}

impl std::fmt::Debug for InverseDynamicsQp {
    // clarabel's solver has no Debug; show what identifies this one.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InverseDynamicsQp")
            .field("config", &self.config)
            .field("foot_frames", &self.foot_frames)
            .field("nv", &self.nv)
            .field("clarabel", &self.clarabel)
            .field("dense_fallbacks", &self.dense_fallbacks)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for ClarabelSolvers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelSolvers").field("reuse_setup", &self.reuse_setup).field("solvers_kept", &self.kept.len()).finish_non_exhaustive()
    }
}

impl ClarabelSolvers {
    /// Clarabel with gap and feasibility tolerance `tolerance` (absolute and relative), at most
    /// `max_iterations`, iterative refinement of each KKT solve on or off; `reuse_setup` keeps
    /// a solver per sparsity pattern (off: a fresh setup every solve, issue 6's reference path).
    pub fn new(tolerance: f64, max_iterations: u32, iterative_refinement: bool, reuse_setup: bool) -> Self {
        let settings = DefaultSettings {
            verbose: false,
            max_iter: max_iterations,
            tol_gap_abs: tolerance,
            tol_gap_rel: tolerance,
            tol_feas: tolerance,
            tol_ktratio: tolerance.max(1e-6),
            equilibrate_enable: false,
            presolve_enable: false,
            iterative_refinement_enable: iterative_refinement,
            ..DefaultSettings::default()
        };
        Self { settings, reuse_setup, kept: Vec::with_capacity(KEPT_SOLVERS) }
    }

    /// Solves `min 0.5 x^T P x + q^T x` s.t. `A x + s = b`, `s` in `cones` (`p` upper
    /// triangle) with a kept solver of the same pattern if there is one, else a fresh setup.
    /// Returns clarabel's solution (any status) and whether the setup was fresh.
    // `Vec`s: clarabel's `update_q` and `update_b` take sized types only.
    #[allow(clippy::ptr_arg)]
    pub(crate) fn solve(
        &mut self,
        p: &CscMatrix<f64>,
        q: &Vec<f64>,
        a: &CscMatrix<f64>,
        b: &Vec<f64>,
        cones: &[SupportedConeT<f64>],
    ) -> Result<(&DefaultSolution<f64>, bool), InverseDynamicsQpSolveError> {
        let kept = if self.reuse_setup {
            self.kept.iter().position(|k| {
                k.pattern_p.0 == p.colptr && k.pattern_p.1 == p.rowval && k.pattern_a.0 == a.colptr && k.pattern_a.1 == a.rowval && k.pattern_cones == cones
            })
        } else {
            None
        };
        if let Some(i) = kept {
            // Same sparsity: overwrite the values, keep the ordering and symbolic factor.
            let solver = &mut self.kept[i].solver;
            let update = |e: clarabel::solver::DataUpdateError| InverseDynamicsQpSolveError::SolverSetup { message: e.to_string() };
            solver.update_P(&p.nzval).map_err(update)?;
            solver.update_q(q).map_err(update)?;
            solver.update_A(&a.nzval).map_err(update)?;
            solver.update_b(b).map_err(update)?;
            // Most recently used last: the first is the one to evict.
            let k = self.kept.remove(i);
            self.kept.push(k);
        } else {
            let solver = DefaultSolver::new(p, q, a, b, cones, self.settings.clone()).map_err(|e| InverseDynamicsQpSolveError::SolverSetup { message: e.to_string() })?;
            if (!self.reuse_setup || self.kept.len() == KEPT_SOLVERS) && !self.kept.is_empty() {
                self.kept.remove(0);
            }
            self.kept.push(KeptSolver {
                solver,
                pattern_p: (p.colptr.clone(), p.rowval.clone()),
                pattern_a: (a.colptr.clone(), a.rowval.clone()),
                pattern_cones: cones.to_vec(),
            });
        }
        let Some(solver) = self.kept.last_mut().map(|k| &mut k.solver) else {
            return Err(InverseDynamicsQpSolveError::NotSolved { status: QpStatus::Unsolved });
        };
        solver.solve();
        Ok((&solver.solution, kept.is_none()))
    }
}

impl InverseDynamicsQp {
    /// Builds the solver for `model` with one contact point per foot at the frames
    /// `foot_frames` (e.g. `cairn_robots::config::Robot::foot_frames`). The only allocating call
    /// besides clarabel's setup inside [`Self::solve`] (see the module docs).
    pub fn new(model: &Model, foot_frames: &[usize], config: InverseDynamicsQpConfig) -> Result<Self, InverseDynamicsQpCreateError> {
        if model.bodies.first().map(|b| b.joint) != Some(JointKind::FreeFlyer) || model.nv < 6 {
            return Err(InverseDynamicsQpCreateError::NotFloatingBase);
        }
        if let Some(&frame) = foot_frames.iter().find(|&&f| f >= model.frames.len()) {
            return Err(InverseDynamicsQpCreateError::UnknownFootFrame { frame, count: model.frames.len() });
        }
        validate(&config)?;
        let nv = model.nv;
        let nj = nv - 6;
        let nf = foot_frames.len();
        let nb = config.basis_vectors_per_contact;
        let rho_offset = match config.formulation {
            QpFormulation::EliminatedBase => nj,
            QpFormulation::FullAcceleration => nv,
        };
        let n_max = rho_offset + nf * nb;
        // Rows: contact equalities, floating-base rows (full formulation), base limits
        // (two-sided), joint limits (two-sided), rho bounds.
        let m_max = 3 * nf + 6 + 12 + 2 * nj + 2 * nf * nb;
        let stack_rows = 3 * nf + 6;
        let c = &config;
        let clarabel = ClarabelSolvers::new(c.solver_tolerance, c.solver_max_iterations, c.solver_iterative_refinement, c.solver_reuse_setup);
        // Equality rows of the full formulation: contact rows and the floating-base rows.
        let dense = DenseQp::new(n_max, 3 * nf + 6, c.dense_solver_settings());
        Ok(Self {
            clarabel,
            dense,
            warm_start: vec![BoundState::Free; n_max],
            cold_start: vec![BoundState::Free; n_max],
            working_set_by_foot: vec![BoundState::Free; nv + nf * nb],
            dense_fallbacks: 0,
            x: vec![0.0; n_max],
            lower: Vec::with_capacity(n_max),
            upper: Vec::with_capacity(n_max),
            n: 0,
            n_eq: 0,
            foot_frames: foot_frames.to_vec(),
            nv,
            rho_offset,
            data: Data::new(model),
            zero_nv: vec![0.0; nv],
            frame_jacobian_6: DMatrix::zeros(6, nv),
            foot_jacobians: DMatrix::zeros(3 * nf, nv),
            foot_drift: vec![Vector3::zeros(); nf],
            foot_position: vec![Vector3::zeros(); nf],
            foot_velocity: vec![Vector3::zeros(); nf],
            basis: vec![Vector3::zeros(); nf * nb],
            contact_feet: Vec::with_capacity(nf),
            t_b: DMatrix::zeros(6, nj + nf * nb),
            t0_b: Vector6::zeros(),
            task_stack: DMatrix::zeros(stack_rows, nv),
            null_space: DMatrix::zeros(nv, nv),
            projector: NullSpaceProjector::new(stack_rows, nv),
            qdd_privileged: DVector::zeros(nv),
            n_qdd_privileged: DVector::zeros(nv),
            qdd_prev: DVector::zeros(nv),
            rho_prev: vec![0.0; nf * nb],
            row_nv: DVector::zeros(nv),
            row_x: DVector::zeros(n_max),
            p_dense: DMatrix::zeros(n_max, n_max),
            q_vec: Vec::with_capacity(n_max),
            a_dense: DMatrix::zeros(m_max, n_max),
            b_vec: Vec::with_capacity(m_max),
            p_csc: empty_csc(n_max, n_max * n_max),
            a_csc: empty_csc(n_max, m_max * n_max),
            cones: Vec::with_capacity(2),
            generalized: DVector::zeros(nv),
            config,
        })
    }

    /// An output sized for this solver.
    pub fn new_output(&self) -> InverseDynamicsQpOutput {
        let nf = self.foot_frames.len();
        InverseDynamicsQpOutput {
            status: QpStatus::Unsolved,
            iterations: 0,
            solver_used: self.config.solver,
            dense_error: None,
            qdd: DVector::zeros(self.nv),
            contact_forces_world_n: vec![Vector3::zeros(); nf],
            rho_n: vec![0.0; nf * self.config.basis_vectors_per_contact],
            joint_torques_nm: DVector::zeros(self.nv - 6),
            base_wrench_residual: Vector6::zeros(),
            linear_momentum_error_n: Vector3::zeros(),
            fresh_setup: false,
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &InverseDynamicsQpConfig {
        &self.config
    }

    /// Forgets the previous solution (the rate terms of eq 27 then pull towards zero, the
    /// dense solver starts cold).
    pub fn reset(&mut self) {
        self.qdd_prev.fill(0.0);
        self.rho_prev.fill(0.0);
        self.working_set_by_foot.fill(BoundState::Free);
    }

    /// Ticks on which the dense solver failed and clarabel solved instead, since construction.
    pub fn dense_fallbacks(&self) -> u64 {
        self.dense_fallbacks
    }

    /// A copy of the QP formulated by the last [`Self::solve`] that got that far, with the dense
    /// solver's starting working set of that tick; `None` before the first or in the
    /// eliminated-base formulation (its base limits are general inequalities, not bounds).
    /// Allocates: for tests and benches, not for the tick.
    pub fn last_problem(&self) -> Option<RecordedQp> {
        let (n, n_eq) = (self.n, self.n_eq);
        if n == 0 || self.config.formulation != QpFormulation::FullAcceleration {
            return None;
        }
        Some(RecordedQp {
            p: self.p_dense.view((0, 0), (n, n)).into_owned(),
            q: self.q_vec[..n].to_vec(),
            a: self.a_dense.view((0, 0), (n_eq, n)).into_owned(),
            b: self.b_vec[..n_eq].to_vec(),
            lower: self.lower[..n].to_vec(),
            upper: self.upper[..n].to_vec(),
            warm_start: self.warm_start[..n].to_vec(),
        })
    }

    /// One tick: formulates eq 27 at `(q, v)`, solves it with clarabel and writes `qdd*`, the
    /// contact forces and the joint torques of eq 19 into `out` (from [`Self::new_output`]).
    ///
    /// On a usable solution (`Solved` or `AlmostSolved`) returns `Ok` and stores it for the rate
    /// terms; otherwise returns [`InverseDynamicsQpSolveError::NotSolved`] and leaves `out`'s
    /// solution unchanged (only `status` and `iterations` are written).
    pub fn solve(&mut self, model: &Model, input: &InverseDynamicsQpInput, out: &mut InverseDynamicsQpOutput) -> Result<(), InverseDynamicsQpSolveError> {
        self.check_input(model, input, out)?;
        let nv = self.nv;
        let nj = nv - 6;
        let nb = self.config.basis_vectors_per_contact;
        let cfg = self.config.clone();

        // Rigid-body quantities at (q, v).
        crba(model, &mut self.data, input.q)?;
        nonlinear_effects(model, &mut self.data, input.q, input.v)?;
        compute_joint_jacobians(model, &mut self.data, input.q)?;
        for (i, &frame) in self.foot_frames.iter().enumerate() {
            frame_jacobian(model, &self.data, frame, ReferenceFrame::LocalWorldAligned, &mut self.frame_jacobian_6)?;
            for r in 0..3 {
                for c in 0..nv {
                    self.foot_jacobians[(3 * i + r, c)] = self.frame_jacobian_6[(r, c)];
                }
            }
        }
        forward_kinematics_acceleration(model, &mut self.data, input.q, input.v, &self.zero_nv)?;
        update_frame_placements(model, &mut self.data);
        for (i, &frame) in self.foot_frames.iter().enumerate() {
            // With a = 0 the classical acceleration is the drift dJ v (world axes, foot point).
            self.foot_drift[i] = frame_classical_acceleration(model, &self.data, frame, ReferenceFrame::LocalWorldAligned)?.linear;
            self.foot_velocity[i] = frame_velocity(model, &self.data, frame, ReferenceFrame::LocalWorldAligned)?.linear;
            self.foot_position[i] = self.data.world_X_frame[frame].translation;
        }
        ccrba(model, &mut self.data, input.q, input.v)?;

        // Contacts and their friction bases (eq 23).
        self.contact_feet.clear();
        for (i, foot) in input.feet.iter().enumerate() {
            if foot.in_contact {
                let ok = friction_pyramid_basis(&foot.contact_normal_world, cfg.friction_coefficient, &mut self.basis[i * nb..(i + 1) * nb]);
                if !ok {
                    return Err(InverseDynamicsQpSolveError::BadContactNormal { foot: i });
                }
                self.contact_feet.push(i);
            }
        }
        let nc = self.contact_feet.len();
        let ro = self.rho_offset;
        let n = ro + nc * nb;

        self.eliminate_base_acceleration(nj, nb)?;

        self.p_dense.fill(0.0);
        self.q_vec.clear();
        self.q_vec.resize(n, 0.0);

        // Body orientation: base angular acceleration (base frame) = PD + feed-forward.
        let (_, world_q_base) = cairn_robots::model::base_placement(input.q);
        let base_r_world = world_q_base.inverse();
        let target = &input.body_orientation;
        let error_base = (world_q_base.inverse() * target.world_R_base).scaled_axis();
        let omega_base = Vector3::new(input.v[3], input.v[4], input.v[5]);
        let omega_d_base = base_r_world * target.angular_velocity_world;
        let alpha_ff_base = base_r_world * target.angular_acceleration_world;
        let alpha_d = alpha_ff_base + error_base * cfg.body_orientation_kp + (omega_d_base - omega_base) * cfg.body_orientation_kd;
        for a in 0..3 {
            self.row_nv.fill(0.0);
            self.row_nv[3 + a] = 1.0;
            self.add_qdd_cost_row(n, nj, cfg.body_orientation_weight[a], alpha_d[a]);
        }

        // Swing feet: J qdd + dJ v = a_ff + Kp (p_d - p) + Kd (v_d - v) (eq 22).
        for (i, foot) in input.feet.iter().enumerate() {
            if foot.in_contact {
                continue;
            }
            for a in 0..3 {
                let desired = foot.acceleration_world[a]
                    + cfg.sole_position_kp[a] * (foot.position_world[a] - self.foot_position[i][a])
                    + cfg.sole_position_kd[a] * (foot.velocity_world[a] - self.foot_velocity[i][a]);
                for c in 0..nv {
                    self.row_nv[c] = self.foot_jacobians[(3 * i + a, c)];
                }
                self.add_qdd_cost_row(n, nj, cfg.sole_position_weight, desired - self.foot_drift[i][a]);
            }
        }

        // Regularisation and rate on qdd, merged into one identity block:
        // l ||x||^2 + lp ||x - p||^2 = (l + lp) ||x - lp p / (l + lp)||^2 + const.
        let (l, lp) = (cfg.joint_acceleration_weight, cfg.joint_acceleration_rate_weight);
        if l + lp > 0.0 {
            for k in 0..nv {
                self.row_nv.fill(0.0);
                self.row_nv[k] = 1.0;
                let t = lp * self.qdd_prev[k] / (l + lp);
                self.add_qdd_cost_row(n, nj, l + lp, t);
            }
        }

        // Privileged configuration (eqs 25-26) in the damped null space of the motion tasks.
        if cfg.privileged_weight > 0.0 {
            self.privileged_task(model, input, n, nj)?;
        }

        // Momentum rate on rho: sum_c beta_c rho_c = l_d (the dynamics make it exact).
        for a in 0..3 {
            self.row_x.fill(0.0);
            for (slot, &foot) in self.contact_feet.iter().enumerate() {
                for k in 0..nb {
                    self.row_x[ro + slot * nb + k] = self.basis[foot * nb + k][a];
                }
            }
            add_cost_row(&mut self.p_dense, &mut self.q_vec, &self.row_x, n, cfg.linear_momentum_weight[a], input.linear_momentum_rate_world_n[a]);
        }
        // rho regularisation and rate, diagonal.
        for (slot, &foot) in self.contact_feet.iter().enumerate() {
            for k in 0..nb {
                let x = ro + slot * nb + k;
                self.p_dense[(x, x)] += cfg.rho_weight + cfg.rho_rate_weight;
                self.q_vec[x] -= cfg.rho_rate_weight * self.rho_prev[foot * nb + k];
            }
        }

        let (m_general, n_eq) = self.build_constraints(n, nj);
        self.n = n;
        self.n_eq = n_eq;
        out.dense_error = None;
        out.solver_used = QpSolver::Clarabel;
        let dense = match cfg.solver {
            QpSolver::DenseActiveSet => Some(self.solve_dense(n, n_eq, nb)),
            QpSolver::Clarabel => None,
        };
        match dense {
            Some(Ok(iterations)) => {
                out.status = QpStatus::Solved;
                out.iterations = iterations;
                out.fresh_setup = false;
                out.solver_used = QpSolver::DenseActiveSet;
            }
            Some(Err(e)) => {
                self.dense_fallbacks += 1;
                out.dense_error = Some(e);
                self.solve_clarabel(n, m_general, n_eq, out)?;
            }
            None => self.solve_clarabel(n, m_general, n_eq, out)?,
        }
        let x = &self.x[..n];

        // qdd: joints from x, base from the floating-base rows (exact dynamics). `xe` is x in
        // the eliminated layout [qdd_j; rho], which the full layout has after its 6 base entries.
        let xe = &x[ro - nj..];
        out.qdd.as_mut_slice()[6..].copy_from_slice(&xe[..nj]);
        for r in 0..6 {
            let mut s = self.t0_b[r];
            for (c, xc) in xe.iter().enumerate().take(nj + nc * nb) {
                s += self.t_b[(r, c)] * xc;
            }
            out.qdd[r] = s;
        }
        out.rho_n.fill(0.0);
        for f in out.contact_forces_world_n.iter_mut() {
            *f = Vector3::zeros();
        }
        for (slot, &foot) in self.contact_feet.iter().enumerate() {
            for k in 0..nb {
                let rho = x[ro + slot * nb + k];
                out.rho_n[foot * nb + k] = rho;
                out.contact_forces_world_n[foot] += self.basis[foot * nb + k] * rho;
            }
        }

        // Eq 19: M qdd + h - sum_c J_c^T f_c = [0; tau].
        self.generalized.copy_from(&self.data.nle);
        self.generalized.gemv(1.0, &self.data.mass_matrix, &out.qdd, 1.0);
        for &foot in &self.contact_feet {
            let f = out.contact_forces_world_n[foot];
            for c in 0..nv {
                self.generalized[c] -= self.foot_jacobians[(3 * foot, c)] * f.x
                    + self.foot_jacobians[(3 * foot + 1, c)] * f.y
                    + self.foot_jacobians[(3 * foot + 2, c)] * f.z;
            }
        }
        for r in 0..6 {
            out.base_wrench_residual[r] = self.generalized[r];
        }
        for j in 0..nj {
            out.joint_torques_nm[j] = self.generalized[6 + j];
        }
        let force_sum: Vector3<f64> = out.contact_forces_world_n.iter().sum();
        out.linear_momentum_error_n = input.linear_momentum_rate_world_n - force_sum;

        self.qdd_prev.copy_from(&out.qdd);
        self.rho_prev.copy_from_slice(&out.rho_n);
        Ok(())
    }

    /// The dense solver on the formulated QP, warm-started from the last dense solution's
    /// working set (rho by foot), then cold if that fails; on success the solution is in `x`,
    /// the working set is kept and the iterations of both attempts are returned. On failure the
    /// next tick starts cold.
    fn solve_dense(&mut self, n: usize, n_eq: usize, nb: usize) -> Result<u32, DenseQpSolveError> {
        let ro = self.rho_offset;
        self.warm_start[..ro].copy_from_slice(&self.working_set_by_foot[..ro]);
        for (slot, &foot) in self.contact_feet.iter().enumerate() {
            let from = ro + foot * nb;
            self.warm_start[ro + slot * nb..ro + (slot + 1) * nb].copy_from_slice(&self.working_set_by_foot[from..from + nb]);
        }
        let problem = DenseQpProblem {
            p: self.p_dense.view((0, 0), (n, n)),
            q: &self.q_vec[..n],
            a: self.a_dense.view((0, 0), (n_eq, n)),
            b: &self.b_vec[..n_eq],
            lower: &self.lower[..n],
            upper: &self.upper[..n],
        };
        let mut iterations = 0;
        let warm = self.dense.solve(&problem, &self.warm_start[..n]);
        let warmed = self.warm_start[..n].iter().any(|s| *s != BoundState::Free);
        let result = match warm {
            // A warm start can lead the iteration astray (a wrong turn from another contact
            // state); the cold start, all free, is the method's own and usually one iteration.
            Err(_) if warmed => {
                iterations += self.dense.iterations();
                self.dense.solve(&problem, &self.cold_start[..n])
            }
            result => result,
        };
        let report = match result {
            Ok(report) => report,
            Err(e) => {
                self.working_set_by_foot.fill(BoundState::Free);
                return Err(e);
            }
        };
        iterations += report.iterations;
        self.x[..n].copy_from_slice(self.dense.x());
        let set = self.dense.working_set();
        self.working_set_by_foot[..ro].copy_from_slice(&set[..ro]);
        // A foot out of contact has no variables; it lands free.
        self.working_set_by_foot[ro..].fill(BoundState::Free);
        for (slot, &foot) in self.contact_feet.iter().enumerate() {
            let to = ro + foot * nb;
            self.working_set_by_foot[to..to + nb].copy_from_slice(&set[ro + slot * nb..ro + (slot + 1) * nb]);
        }
        Ok(iterations)
    }

    /// Clarabel on the formulated QP (kept or fresh setup); on a usable solution it is in `x`.
    /// Writes `status`, `iterations` and `fresh_setup` of `out` either way. The bounds become
    /// constraint rows (after the `m_general` rows of [`Self::build_constraints`]) only here: the
    /// dense solver takes them as bounds, and a dense tick need not write them.
    fn solve_clarabel(&mut self, n: usize, m_general: usize, n_eq: usize, out: &mut InverseDynamicsQpOutput) -> Result<(), InverseDynamicsQpSolveError> {
        self.b_vec.truncate(m_general);
        let m = write_box_rows(&mut self.a_dense, &mut self.b_vec, m_general, &self.lower[..n], &self.upper[..n]);
        fill_cones(&mut self.cones, n_eq, m);
        self.fill_csc(n, m);
        let (solution, fresh) = self.clarabel.solve(&self.p_csc, &self.q_vec, &self.a_csc, &self.b_vec, &self.cones)?;
        let status = QpStatus::from(solution.status);
        out.fresh_setup = fresh;
        out.status = status;
        out.iterations = solution.iterations;
        if !status.is_usable() || solution.x.iter().any(|v| !v.is_finite()) {
            return Err(InverseDynamicsQpSolveError::NotSolved { status });
        }
        self.x[..n].copy_from_slice(&solution.x);
        Ok(())
    }

    fn check_input(&self, model: &Model, input: &InverseDynamicsQpInput, out: &InverseDynamicsQpOutput) -> Result<(), InverseDynamicsQpSolveError> {
        let nj = self.nv - 6;
        let nf = self.foot_frames.len();
        let lengths = [
            ("q", model.nq, input.q.len()),
            ("v", self.nv, input.v.len()),
            ("feet", nf, input.feet.len()),
            ("privileged_joint_positions_rad", nj, input.privileged_joint_positions_rad.len()),
            ("out.qdd", self.nv, out.qdd.len()),
            ("out.contact_forces_world_n", nf, out.contact_forces_world_n.len()),
            ("out.rho_n", nf * self.config.basis_vectors_per_contact, out.rho_n.len()),
            ("out.joint_torques_nm", nj, out.joint_torques_nm.len()),
        ];
        for (argument, expected, got) in lengths {
            if expected != got {
                return Err(InverseDynamicsQpSolveError::WrongLength { argument, expected, got });
            }
        }
        let finite = |x: &[f64]| x.iter().all(|v| v.is_finite());
        let t = &input.body_orientation;
        let checks: [(&'static str, bool); 7] = [
            ("q", finite(input.q)),
            ("v", finite(input.v)),
            ("privileged_joint_positions_rad", finite(input.privileged_joint_positions_rad)),
            ("linear_momentum_rate_world_n", finite(input.linear_momentum_rate_world_n.as_slice())),
            ("body_orientation", finite(t.world_R_base.coords.as_slice()) && finite(t.angular_velocity_world.as_slice()) && finite(t.angular_acceleration_world.as_slice())),
            (
                "feet",
                input.feet.iter().all(|f| {
                    finite(f.position_world.as_slice()) && finite(f.velocity_world.as_slice()) && finite(f.acceleration_world.as_slice())
                }),
            ),
            ("q quaternion", input.q.len() >= 7 && input.q[3..7].iter().map(|x| x * x).sum::<f64>() > 0.0),
        ];
        if let Some((argument, _)) = checks.iter().find(|(_, ok)| !ok) {
            return Err(InverseDynamicsQpSolveError::NotFinite { argument });
        }
        Ok(())
    }

    /// Solves the floating-base rows of eq 19 for the base acceleration:
    /// `qdd_b = M_bb^-1 (Phi_b rho - M_bj qdd_j - h_b) = t_b x + t0_b`.
    fn eliminate_base_acceleration(&mut self, nj: usize, nb: usize) -> Result<(), InverseDynamicsQpSolveError> {
        let m = &self.data.mass_matrix;
        let m_bb = Matrix6::from_fn(|r, c| m[(r, c)]);
        let chol = m_bb.cholesky().ok_or(InverseDynamicsQpSolveError::SingularBaseInertia)?;
        let mut col = Vector6::zeros();
        for j in 0..nj {
            for r in 0..6 {
                col[r] = -m[(r, 6 + j)];
            }
            chol.solve_mut(&mut col);
            for r in 0..6 {
                self.t_b[(r, j)] = col[r];
            }
        }
        for (slot, &foot) in self.contact_feet.iter().enumerate() {
            for k in 0..nb {
                // Base rows of J_c^T beta_ck.
                let beta = self.basis[foot * nb + k];
                for r in 0..6 {
                    col[r] = self.foot_jacobians[(3 * foot, r)] * beta.x
                        + self.foot_jacobians[(3 * foot + 1, r)] * beta.y
                        + self.foot_jacobians[(3 * foot + 2, r)] * beta.z;
                }
                chol.solve_mut(&mut col);
                for r in 0..6 {
                    self.t_b[(r, nj + slot * nb + k)] = col[r];
                }
            }
        }
        let h = &self.data.nle;
        let mut t0 = Vector6::new(-h[0], -h[1], -h[2], -h[3], -h[4], -h[5]);
        chol.solve_mut(&mut t0);
        self.t0_b = t0;
        Ok(())
    }

    /// Maps the qdd-space row in `row_nv` to x-space (`row_x`, length n) and returns the
    /// constant it picks up: `row_nv . [t0_b; 0]` when the base is eliminated, 0 otherwise.
    fn map_row(&mut self, n: usize, nj: usize) -> f64 {
        if self.config.formulation == QpFormulation::FullAcceleration {
            for c in 0..n {
                self.row_x[c] = if c < self.nv { self.row_nv[c] } else { 0.0 };
            }
            return 0.0;
        }
        let mut offset = 0.0;
        for c in 0..n {
            let mut s = if c < nj { self.row_nv[6 + c] } else { 0.0 };
            for r in 0..6 {
                s += self.row_nv[r] * self.t_b[(r, c)];
            }
            self.row_x[c] = s;
        }
        for r in 0..6 {
            offset += self.row_nv[r] * self.t0_b[r];
        }
        offset
    }

    /// Adds the cost `0.5 w (row_nv . qdd - target)^2`, qdd expressed through x.
    fn add_qdd_cost_row(&mut self, n: usize, nj: usize, weight: f64, target: f64) {
        if weight == 0.0 {
            return;
        }
        let offset = self.map_row(n, nj);
        add_cost_row(&mut self.p_dense, &mut self.q_vec, &self.row_x, n, weight, target - offset);
    }

    fn privileged_task(&mut self, model: &Model, input: &InverseDynamicsQpInput, n: usize, nj: usize) -> Result<(), InverseDynamicsQpSolveError> {
        let nv = self.nv;
        let nf = self.foot_frames.len();
        // Stack: foot rows (contact constraint or swing task alike), base angular rows, CoM
        // rows. The CoM Jacobian A_g[0..3] / m, not A_g itself, so that all rows are in m/rad
        // or rad/rad and one damping fits them.
        self.task_stack.fill(0.0);
        for r in 0..3 * nf {
            for c in 0..nv {
                self.task_stack[(r, c)] = self.foot_jacobians[(r, c)];
            }
        }
        for a in 0..3 {
            self.task_stack[(3 * nf + a, 3 + a)] = 1.0;
        }
        let inv_mass = 1.0 / model.total_mass();
        for a in 0..3 {
            for c in 0..nv {
                self.task_stack[(3 * nf + 3 + a, c)] = self.data.ag[(a, c)] * inv_mass;
            }
        }
        self.projector.project(&self.task_stack, self.config.privileged_null_space_damping, &mut self.null_space)?;
        self.qdd_privileged.fill(0.0);
        // qd_p = 0: the privileged posture is a rest posture. Base entries stay zero.
        privileged_acceleration(
            self.config.privileged_kp,
            self.config.privileged_kd,
            input.privileged_joint_positions_rad,
            &input.q[7..],
            &self.zero_nv[..nj],
            &input.v[6..],
            &mut self.qdd_privileged.as_mut_slice()[6..],
        );
        self.n_qdd_privileged.gemv(1.0, &self.null_space, &self.qdd_privileged, 0.0);
        let w = self.config.privileged_weight;
        for r in 0..nv {
            for c in 0..nv {
                self.row_nv[c] = self.null_space[(r, c)];
            }
            let t = self.n_qdd_privileged[r];
            self.add_qdd_cost_row(n, nj, w, t);
        }
        Ok(())
    }

    /// Fills the general rows of `a_dense` and `b_vec`, `A x + s = b` with `s` in (zero cone for
    /// the contact and floating-base equalities) x (non-negative orthant for the eliminated
    /// formulation's base limits), and `lower`, `upper` with the variable bounds; returns the
    /// general rows and the equality rows. The bounds' own rows are clarabel's alone
    /// ([`Self::solve_clarabel`]).
    fn build_constraints(&mut self, n: usize, nj: usize) -> (usize, usize) {
        let cfg = self.config.clone();
        let (lim_j, lim_lin, lim_ang) =
            (cfg.joint_acceleration_limit_rad_s2, cfg.base_linear_acceleration_limit_m_s2, cfg.base_angular_acceleration_limit_rad_s2);
        let (rho_min, rho_max) = (cfg.rho_min_n, cfg.rho_max_n);
        let nb = cfg.basis_vectors_per_contact;
        let nc = self.contact_feet.len();
        let nv = self.nv;
        self.b_vec.clear();
        let mut row = 0;
        // Stance feet do not accelerate: J_c qdd = -dJ_c v.
        for slot in 0..nc {
            let foot = self.contact_feet[slot];
            for a in 0..3 {
                for c in 0..nv {
                    self.row_nv[c] = self.foot_jacobians[(3 * foot + a, c)];
                }
                let offset = self.map_row(n, nj);
                for c in 0..n {
                    self.a_dense[(row, c)] = self.row_x[c];
                }
                self.b_vec.push(-self.foot_drift[foot][a] - offset);
                row += 1;
            }
        }
        let full = cfg.formulation == QpFormulation::FullAcceleration;
        if full {
            // Floating-base rows of eq 19: M_b qdd - Phi_b rho = -h_b, Phi_b the base rows of
            // sum_c J_c^T beta_c.
            let m = &self.data.mass_matrix;
            for r in 0..6 {
                for c in 0..nv {
                    self.a_dense[(row, c)] = m[(r, c)];
                }
                for (slot, &foot) in self.contact_feet.iter().enumerate() {
                    for k in 0..nb {
                        let beta = self.basis[foot * nb + k];
                        let phi = self.foot_jacobians[(3 * foot, r)] * beta.x
                            + self.foot_jacobians[(3 * foot + 1, r)] * beta.y
                            + self.foot_jacobians[(3 * foot + 2, r)] * beta.z;
                        self.a_dense[(row, nv + slot * nb + k)] = -phi;
                    }
                }
                self.b_vec.push(-self.data.nle[r]);
                row += 1;
            }
        }
        let n_eq = row;
        if !full {
            // Base acceleration limits through t_b: -lim <= t_b x + t0_b <= lim.
            for r in 0..6 {
                let lim = if r < 3 { lim_lin } else { lim_ang };
                for sign in [1.0, -1.0] {
                    for c in 0..n {
                        self.a_dense[(row, c)] = sign * self.t_b[(r, c)];
                    }
                    self.b_vec.push(lim - sign * self.t0_b[r]);
                    row += 1;
                }
            }
        }
        // Acceleration limits of the coordinates in x and rho bounds.
        let ro = self.rho_offset;
        self.lower.clear();
        self.upper.clear();
        for c in 0..n {
            let (lo, hi) = if c >= ro {
                (rho_min, rho_max)
            } else if full && c < 3 {
                (-lim_lin, lim_lin)
            } else if full && c < 6 {
                (-lim_ang, lim_ang)
            } else {
                (-lim_j, lim_j)
            };
            self.lower.push(lo);
            self.upper.push(hi);
        }
        (row, n_eq)
    }

    /// Dense P (upper triangle) and A to CSC, dropping exact zeros.
    fn fill_csc(&mut self, n: usize, m: usize) {
        dense_to_csc(self.p_dense.view((0, 0), (n, n)), true, &mut self.p_csc);
        dense_to_csc(self.a_dense.view((0, 0), (m, n)), false, &mut self.a_csc);
    }
}

/// Writes the box `lower <= x <= upper` as rows `x_c <= upper_c`, `-x_c <= -lower_c` (c in
/// order, each pair in that order) of `A x + s = b` from row `row` on; returns the row after.
pub(crate) fn write_box_rows(a: &mut DMatrix<f64>, b: &mut Vec<f64>, mut row: usize, lower: &[f64], upper: &[f64]) -> usize {
    let n = lower.len();
    for c in 0..n {
        for (sign, bound) in [(1.0, upper[c]), (-1.0, -lower[c])] {
            for k in 0..n {
                a[(row, k)] = 0.0;
            }
            a[(row, c)] = sign;
            b.push(bound);
            row += 1;
        }
    }
    row
}

/// The cones of `m` constraint rows, the first `n_eq` equalities, the rest inequalities.
pub(crate) fn fill_cones(cones: &mut Vec<SupportedConeT<f64>>, n_eq: usize, m: usize) {
    cones.clear();
    if n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(n_eq));
    }
    cones.push(SupportedConeT::NonnegativeConeT(m - n_eq));
}

/// `dense` to CSC in `csc` (its upper triangle only if `upper`), dropping exact zeros; reuses
/// `csc`'s buffers.
pub(crate) fn dense_to_csc(dense: DMatrixView<f64>, upper: bool, csc: &mut CscMatrix<f64>) {
    csc.m = dense.nrows();
    csc.n = dense.ncols();
    csc.colptr.clear();
    csc.rowval.clear();
    csc.nzval.clear();
    csc.colptr.push(0);
    for c in 0..dense.ncols() {
        let rows = if upper { (c + 1).min(dense.nrows()) } else { dense.nrows() };
        for r in 0..rows {
            let v = dense[(r, c)];
            if v != 0.0 {
                csc.rowval.push(r);
                csc.nzval.push(v);
            }
        }
        csc.colptr.push(csc.rowval.len());
    }
}

/// An empty 0 x 0 CSC matrix with room for `cols` columns and `nnz` entries, so that refilling
/// it every tick does not reallocate.
pub(crate) fn empty_csc(cols: usize, nnz: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(cols + 1);
    colptr.push(0);
    CscMatrix::new(0, 0, colptr, Vec::with_capacity(nnz), Vec::with_capacity(nnz))
}

/// Adds `0.5 w (k . x - t)^2` to the cost `0.5 x^T P x + q^T x` (P's upper triangle suffices,
/// but both are written so the dense P stays symmetric for inspection).
fn add_cost_row(p: &mut DMatrix<f64>, q: &mut [f64], k: &DVector<f64>, n: usize, weight: f64, target: f64) {
    for c in 0..n {
        let kc = k[c];
        if kc == 0.0 {
            continue;
        }
        let wkc = weight * kc;
        for r in 0..n {
            p[(r, c)] += wkc * k[r];
        }
        q[c] -= wkc * target;
    }
}

fn validate(c: &InverseDynamicsQpConfig) -> Result<(), InverseDynamicsQpCreateError> {
    let bad = |key: &'static str, message: String| Err(InverseDynamicsQpCreateError::BadConfig { key, message });
    let non_negative: [(&'static str, f64); 14] = [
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
    ];
    for (key, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return bad(key, format!("must be finite and non-negative, got {v}"));
        }
    }
    // Strictly positive regularisation keeps P positive definite: every variable has a cost.
    let positive: [(&'static str, f64); 8] = [
        ("joint_acceleration_weight", c.joint_acceleration_weight),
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

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_robots::centroidal::centroidal_momentum_time_variation;
    use cairn_robots::config::{load_robot, Robot};
    use cairn_robots::rnea::rnea;
    use std::path::Path;

    const G: f64 = 9.81;

    fn llama() -> Robot {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
        load_robot(&path, None).expect("the LLAMA model loads")
    }

    /// The nominal stance of robots/llama/llama.toml: base at `base_height_m`, level, joints at
    /// `joint_positions_rad`.
    fn nominal_q(robot: &Robot) -> Vec<f64> {
        let model = &robot.model;
        let mut q = model.neutral();
        q[2] = robot.config.nominal_stance.base_height_m;
        for (name, &value) in &robot.config.nominal_stance.joint_positions_rad {
            let body = model.body_of_joint(name).expect("stance joint in the model");
            q[model.bodies[body].idx_q] = value;
        }
        q
    }

    struct Rig {
        robot: Robot,
        qp: InverseDynamicsQp,
        out: InverseDynamicsQpOutput,
        q: Vec<f64>,
        v: Vec<f64>,
        feet: Vec<FootInput>,
        privileged: Vec<f64>,
    }

    impl Rig {
        fn new(config: InverseDynamicsQpConfig) -> Self {
            let robot = llama();
            let qp = InverseDynamicsQp::new(&robot.model, &robot.foot_frames, config).unwrap();
            let out = qp.new_output();
            let q = nominal_q(&robot);
            let v = vec![0.0; robot.model.nv];
            let feet = vec![FootInput::in_contact_flat(); robot.foot_frames.len()];
            let privileged = q[7..].to_vec();
            Self { robot, qp, out, q, v, feet, privileged }
        }

        fn weight(&self) -> f64 {
            self.robot.model.total_mass() * G
        }

        fn solve(&mut self, l_dot: Vector3<f64>) -> Result<(), InverseDynamicsQpSolveError> {
            let input = InverseDynamicsQpInput {
                q: &self.q,
                v: &self.v,
                feet: &self.feet,
                linear_momentum_rate_world_n: l_dot,
                body_orientation: BodyOrientationTarget {
                    world_R_base: UnitQuaternion::identity(),
                    angular_velocity_world: Vector3::zeros(),
                    angular_acceleration_world: Vector3::zeros(),
                },
                privileged_joint_positions_rad: &self.privileged,
            };
            self.qp.solve(&self.robot.model, &input, &mut self.out)
        }

        /// `max |M qdd + h - S^T tau - sum J^T f| / max |M qdd + h|` with M qdd + h from RNEA,
        /// J from fresh Jacobians: an independent check of eq 19.
        fn dynamics_residual(&self) -> f64 {
            let model = &self.robot.model;
            let mut data = Data::new(model);
            rnea(model, &mut data, &self.q, &self.v, self.out.qdd.as_slice()).unwrap();
            let lhs = data.tau.clone();
            compute_joint_jacobians(model, &mut data, &self.q).unwrap();
            let mut rhs = DVector::zeros(model.nv);
            for j in 0..model.nv - 6 {
                rhs[6 + j] = self.out.joint_torques_nm[j];
            }
            let mut jac = DMatrix::zeros(6, model.nv);
            for (i, &frame) in self.robot.foot_frames.iter().enumerate() {
                frame_jacobian(model, &data, frame, ReferenceFrame::LocalWorldAligned, &mut jac).unwrap();
                let f = self.out.contact_forces_world_n[i];
                for c in 0..model.nv {
                    rhs[c] += jac[(0, c)] * f.x + jac[(1, c)] * f.y + jac[(2, c)] * f.z;
                }
            }
            (&lhs - &rhs).amax() / lhs.amax()
        }

        fn force_sum(&self) -> Vector3<f64> {
            self.out.contact_forces_world_n.iter().sum()
        }

        fn assert_forces_in_friction_cones(&self, mu: f64) {
            for (i, f) in self.out.contact_forces_world_n.iter().enumerate() {
                let tangential = (f.x * f.x + f.y * f.y).sqrt();
                assert!(f.z >= -1e-6, "foot {i} pulls: {f:?}");
                assert!(tangential <= mu * f.z + 1e-6, "foot {i} outside its friction cone: {f:?}");
            }
        }
    }

    #[test]
    fn standing_with_the_weight_requested_carries_exactly_the_weight_without_moving() {
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        let w = rig.weight();
        rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        assert_eq!(rig.out.status, QpStatus::Solved);
        let sum = rig.force_sum();
        eprintln!(
            "standing: weight {w:.3} N, force sum {sum:?}, error {:.2e} N, iterations {}",
            (sum - Vector3::new(0.0, 0.0, w)).norm(),
            rig.out.iterations
        );
        assert!((sum - Vector3::new(0.0, 0.0, w)).norm() < 1e-3 * w, "forces sum to the weight: {sum:?}");
        rig.assert_forces_in_friction_cones(0.7);
        for (i, f) in rig.out.contact_forces_world_n.iter().enumerate() {
            assert!(f.z > 0.1 * w / 4.0, "every foot carries part of the weight: foot {i} {f:?}");
        }
        let base = rig.out.qdd.rows(0, 6).amax();
        // Linear: the momentum task is met to the solver tolerance. Angular: the orientation task
        // is soft (weight 2.5) and trades a little pitch acceleration against the force and
        // acceleration regularisation; a 1000 times stronger weight makes it 1000 times smaller.
        assert!(rig.out.qdd.rows(0, 3).amax() < 1e-4, "base linear acceleration {:?}", rig.out.qdd.rows(0, 3));
        assert!(base < 2e-3, "base acceleration {:?}", rig.out.qdd.rows(0, 6));
        let mut stiff = Rig::new(InverseDynamicsQpConfig { body_orientation_weight: [2500.0; 3], ..Default::default() });
        stiff.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        let stiff_base = stiff.out.qdd.rows(0, 6).amax();
        assert!(stiff_base < 1e-2 * base.max(1e-9) || stiff_base < 1e-5, "soft-task trade-off: {base:e} -> {stiff_base:e}");
        let residual = rig.dynamics_residual();
        eprintln!("standing: dynamics residual {residual:.2e} relative, base acceleration {base:.2e}");
        assert!(residual < 1e-6, "M qdd + h = S^T tau + J^T f: residual {residual:e}");
        assert!(rig.out.base_wrench_residual.amax() < 1e-9 * w);
    }

    #[test]
    fn the_solution_satisfies_the_centroidal_dynamics_of_eq_20_21() {
        // A moving state, so that dA_g v and the Coriolis terms are not zero, and a lateral
        // request, so that the forces are not symmetric.
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        for (k, v) in rig.v.iter_mut().enumerate() {
            *v = 0.3 * ((k as f64) * 1.7).sin();
        }
        let w = rig.weight();
        rig.solve(Vector3::new(0.05 * w, -0.1 * w, w)).unwrap();
        let model = &rig.robot.model;
        let mut data = Data::new(model);
        centroidal_momentum_time_variation(model, &mut data, &rig.q, &rig.v, rig.out.qdd.as_slice()).unwrap();
        let com = data.com;
        compute_joint_jacobians(model, &mut data, &rig.q).unwrap();
        let mut wrench = Vector6::new(0.0, 0.0, -w, 0.0, 0.0, 0.0);
        for (i, &frame) in rig.robot.foot_frames.iter().enumerate() {
            let f = rig.out.contact_forces_world_n[i];
            let arm = data.world_X_frame[frame].translation - com;
            let n = arm.cross(&f);
            wrench += Vector6::new(f.x, f.y, f.z, n.x, n.y, n.z);
        }
        let err = (data.dhg - wrench).amax() / w;
        eprintln!("centroidal: |A_g qdd + dA_g v - (sum Q f + w_g)| / mg = {err:.2e}");
        assert!(err < 1e-9, "eq 20-21: {:?} vs {:?}", data.dhg, wrench);
        assert!(rig.dynamics_residual() < 1e-6);
    }

    #[test]
    fn a_lateral_request_within_friction_produces_that_net_force() {
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        let w = rig.weight();
        let wanted = Vector3::new(0.0, 0.3 * w, w);
        rig.solve(wanted).unwrap();
        assert_eq!(rig.out.status, QpStatus::Solved);
        let sum = rig.force_sum();
        eprintln!("lateral: wanted {wanted:?}, got {sum:?}");
        assert!((sum - wanted).norm() < 1e-3 * w, "{sum:?} vs {wanted:?}");
        rig.assert_forces_in_friction_cones(0.7);
        assert!(rig.dynamics_residual() < 1e-6);
    }

    #[test]
    fn a_request_beyond_friction_is_solved_saturated_and_reported() {
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        let w = rig.weight();
        // 1.5 g sideways on mu = 0.7: impossible; the QP trades it off and says by how much.
        let wanted = Vector3::new(0.0, 1.5 * w, w);
        rig.solve(wanted).unwrap();
        assert!(rig.out.status.is_usable(), "{:?}", rig.out.status);
        let sum = rig.force_sum();
        eprintln!("beyond friction: wanted {wanted:?}, got {sum:?}, error {:?}", rig.out.linear_momentum_error_n);
        assert!(rig.out.qdd.iter().chain(rig.out.joint_torques_nm.iter()).all(|x| x.is_finite()));
        rig.assert_forces_in_friction_cones(0.7);
        assert!(sum.y <= 0.7 * sum.z + 1e-6, "net force inside the aggregate cone");
        // The shortfall is reported as it is (the vertical force grows too: the cost trades the
        // weighted errors, y weighing twice z).
        assert!((rig.out.linear_momentum_error_n - (wanted - sum)).norm() < 1e-9 * w);
        assert!(rig.out.linear_momentum_error_n.y > 0.1 * w, "shortfall reported: {:?}", rig.out.linear_momentum_error_n);
        assert!(rig.dynamics_residual() < 1e-6, "the dynamics still hold");
    }

    #[test]
    fn constraints_that_cannot_all_hold_are_reported_and_leave_the_output_as_it_was() {
        // Basis forces capped at 5 N cannot carry 700 N, and a 0.5 m/s^2 base limit forbids
        // falling: primal infeasible.
        let config = InverseDynamicsQpConfig { rho_max_n: 5.0, base_linear_acceleration_limit_m_s2: 0.5, ..Default::default() };
        let mut rig = Rig::new(config);
        let w = rig.weight();
        let err = rig.solve(Vector3::new(0.0, 0.0, w)).unwrap_err();
        eprintln!("infeasible: {err}");
        assert!(matches!(err, InverseDynamicsQpSolveError::NotSolved { status } if !status.is_usable()), "{err:?}");
        assert!(!rig.out.status.is_usable());
        assert!(rig.out.qdd.iter().all(|x| *x == 0.0), "previous (initial) solution kept");
        assert!(rig.out.joint_torques_nm.iter().all(|x| *x == 0.0));
    }

    #[test]
    fn a_swing_foot_tracks_its_acceleration_and_carries_no_force() {
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        let w = rig.weight();
        // Lift the front-left foot: reference at its current position and velocity, so the
        // wanted acceleration is the feed-forward alone.
        let model = &rig.robot.model;
        let mut data = Data::new(model);
        compute_joint_jacobians(model, &mut data, &rig.q).unwrap();
        let frame = rig.robot.foot_frames[0];
        let wanted = Vector3::new(1.0, -0.5, 3.0);
        rig.feet[0] = FootInput {
            in_contact: false,
            contact_normal_world: Vector3::z(),
            position_world: data.world_X_frame[frame].translation,
            velocity_world: Vector3::zeros(),
            acceleration_world: wanted,
        };
        rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        assert_eq!(rig.out.status, QpStatus::Solved);
        assert_eq!(rig.out.contact_forces_world_n[0], Vector3::zeros());
        let model = &rig.robot.model;
        forward_kinematics_acceleration(model, &mut data, &rig.q, &rig.v, rig.out.qdd.as_slice()).unwrap();
        let got = frame_classical_acceleration(model, &data, frame, ReferenceFrame::LocalWorldAligned).unwrap().linear;
        eprintln!("swing: wanted {wanted:?}, got {got:?}");
        // Soft task (weight 30) against the regularisation and the privileged task: about 2 %
        // off at the weights.
        assert!((got - wanted).norm() < 0.03 * wanted.norm(), "{got:?} vs {wanted:?}");
        // The stance feet do not accelerate.
        for &f in &rig.robot.foot_frames[1..] {
            let a = frame_classical_acceleration(model, &data, f, ReferenceFrame::LocalWorldAligned).unwrap().linear;
            assert!(a.norm() < 1e-4, "stance foot accelerates: {a:?}");
        }
        assert!((rig.force_sum() - Vector3::new(0.0, 0.0, w)).norm() < 1e-2 * w);
        assert!(rig.dynamics_residual() < 1e-6);
    }

    #[test]
    fn the_orientation_task_turns_an_orientation_error_into_an_angular_acceleration() {
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        let w = rig.weight();
        // The base is yawed by 0.01 rad while the reference is level: the PD asks for
        // kp * (-0.01) = -10 rad/s^2 of yaw acceleration, which the legs can give.
        let yaw = UnitQuaternion::from_euler_angles(0.0, 0.0, 0.01);
        rig.q[3] = yaw.i;
        rig.q[4] = yaw.j;
        rig.q[5] = yaw.k;
        rig.q[6] = yaw.w;
        rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        let yaw_acc = rig.out.qdd[5];
        eprintln!("orientation: yaw acceleration {yaw_acc} rad/s^2");
        assert!(yaw_acc < -5.0 && yaw_acc > -10.5, "{yaw_acc}");
        assert!(rig.dynamics_residual() < 1e-6);
    }

    #[test]
    fn the_full_acceleration_formulation_agrees_with_the_eliminated_one() {
        // Same QP, two sets of variables: the solutions agree to the solver tolerance, and both
        // reproduce the dynamics to rounding (the full one through the final base recompute).
        for swing in [false, true] {
            let mut rigs = [QpFormulation::EliminatedBase, QpFormulation::FullAcceleration]
                .map(|formulation| Rig::new(InverseDynamicsQpConfig { formulation, solver: QpSolver::Clarabel, ..Default::default() }));
            for rig in rigs.iter_mut() {
                for (k, v) in rig.v.iter_mut().enumerate() {
                    *v = 0.2 * ((k as f64) * 0.9).cos();
                }
                if swing {
                    rig.feet[3] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.0, 0.5, 2.0), ..FootInput::in_contact_flat() };
                }
                let w = rig.weight();
                rig.solve(Vector3::new(0.1 * w, 0.05 * w, w)).unwrap();
                assert!(rig.dynamics_residual() < 1e-6, "{:?}", rig.qp.config().formulation);
            }
            let [a, b] = &rigs;
            let w = a.weight();
            for f in 0..4 {
                let d = (a.out.contact_forces_world_n[f] - b.out.contact_forces_world_n[f]).norm();
                assert!(d < 1e-3 * w, "swing {swing}: foot {f} forces differ by {d} N");
            }
            let dq = (&a.out.qdd - &b.out.qdd).amax();
            let dtau = (&a.out.joint_torques_nm - &b.out.joint_torques_nm).amax();
            eprintln!("formulations (swing {swing}): max |dqdd| {dq:.2e}, max |dtau| {dtau:.2e} N m, iterations {} vs {}", a.out.iterations, b.out.iterations);
            assert!(dq < 1e-2 && dtau < 1e-1, "qdd {dq}, tau {dtau}");
        }
    }

    #[test]
    fn reusing_the_solver_setup_gives_the_solutions_of_a_fresh_setup_every_tick() {
        // A walk-like sequence: moving state, a foot lifting and landing. With reuse the kept
        // solver only gets new values; the solutions must be those of a fresh setup.
        let mut fresh = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::Clarabel, solver_reuse_setup: false, ..Default::default() });
        let mut kept = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::Clarabel, ..Default::default() });
        let w = fresh.weight();
        let mut reused_ticks = 0;
        for tick in 0..12 {
            for rig in [&mut fresh, &mut kept] {
                for (k, v) in rig.v.iter_mut().enumerate() {
                    *v = 0.1 * ((k + tick) as f64 * 0.7).sin();
                }
                rig.feet[1].in_contact = !(4..8).contains(&tick);
                rig.feet[1].acceleration_world = Vector3::new(0.0, 0.0, 1.0);
                rig.solve(Vector3::new(0.02 * w * (tick as f64).cos(), 0.0, w)).unwrap();
            }
            assert!(fresh.out.fresh_setup);
            if !kept.out.fresh_setup {
                reused_ticks += 1;
            }
            let dq = (&fresh.out.qdd - &kept.out.qdd).amax();
            let dtau = (&fresh.out.joint_torques_nm - &kept.out.joint_torques_nm).amax();
            assert!(dq < 1e-9 && dtau < 1e-8, "tick {tick}: qdd differs by {dq}, tau by {dtau}");
        }
        // Ticks 0 and 4 meet a pattern for the first time (start, lift-off); at the touchdown of
        // tick 8 the four-foot solver of tick 0 is still kept. The rest reuse.
        assert_eq!(reused_ticks, 10);
    }

    #[test]
    fn at_a_straight_leg_singularity_the_privileged_task_bends_the_swing_knee_back() {
        // Front-left leg straight (hip pitch and knee at 0) and in swing, its reference where it
        // is: the swing task leaves the bend-the-knee direction free (singular), so only the
        // privileged task of eqs 25-26 moves it, towards the nominal knee of -1.2 rad.
        let knee_v = |rig: &Rig| {
            let m = &rig.robot.model;
            m.bodies[m.body_of_joint("fl_knee").unwrap()].idx_v
        };
        let mut knee_qdd = [0.0; 2];
        for (k, weight) in [5.0, 0.0].into_iter().enumerate() {
            let mut rig = Rig::new(InverseDynamicsQpConfig { privileged_weight: weight, ..Default::default() });
            for joint in ["fl_hip_pitch", "fl_knee"] {
                let m = &rig.robot.model;
                let iq = m.bodies[m.body_of_joint(joint).unwrap()].idx_q;
                rig.q[iq] = 0.0;
            }
            let model = &rig.robot.model;
            let mut data = Data::new(model);
            compute_joint_jacobians(model, &mut data, &rig.q).unwrap();
            let frame = rig.robot.foot_frames[0];
            rig.feet[0] = FootInput {
                in_contact: false,
                contact_normal_world: Vector3::z(),
                position_world: data.world_X_frame[frame].translation,
                velocity_world: Vector3::zeros(),
                acceleration_world: Vector3::zeros(),
            };
            let w = rig.weight();
            rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
            knee_qdd[k] = rig.out.qdd[knee_v(&rig)];
            let model = &rig.robot.model;
            forward_kinematics_acceleration(model, &mut data, &rig.q, &rig.v, rig.out.qdd.as_slice()).unwrap();
            let a = frame_classical_acceleration(model, &data, frame, ReferenceFrame::LocalWorldAligned).unwrap().linear;
            assert!(a.norm() < 0.5, "the swing task still holds the foot (first order): {a:?}");
        }
        eprintln!("singular leg: knee acceleration {:.3} rad/s^2 with the privileged task, {:.3} without", knee_qdd[0], knee_qdd[1]);
        assert!(knee_qdd[0] < -1.0, "bends towards the nominal knee: {}", knee_qdd[0]);
        assert!(knee_qdd[1].abs() < 0.1 * knee_qdd[0].abs(), "nothing else bends it: {}", knee_qdd[1]);
    }

    #[test]
    fn bad_inputs_are_refused_before_the_solver_runs() {
        let mut rig = Rig::new(InverseDynamicsQpConfig::default());
        rig.q[8] = f64::NAN;
        assert!(matches!(rig.solve(Vector3::zeros()), Err(InverseDynamicsQpSolveError::NotFinite { argument: "q" })));
        rig.q = nominal_q(&rig.robot);
        rig.feet[2].contact_normal_world = Vector3::zeros();
        assert!(matches!(rig.solve(Vector3::zeros()), Err(InverseDynamicsQpSolveError::BadContactNormal { foot: 2 })));
        rig.feet.pop();
        assert!(matches!(rig.solve(Vector3::zeros()), Err(InverseDynamicsQpSolveError::WrongLength { argument: "feet", .. })));
        assert_eq!(rig.out.status, QpStatus::Unsolved);
    }

    /// A rig with `solver`, clarabel tight (1e-12, iterative refinement) so that its solutions
    /// are the reference: at 1e-9 its interior point still holds basis magnitudes that the
    /// optimum has at their bound about 1e-2 N off it (tests/tests/qp_solvers_agree.rs). The
    /// dense solver may take 50 iterations: from a cold start with eight basis magnitudes on
    /// their bound (the swing case below) it takes 21, one more than the default allows.
    fn rig_with(solver: QpSolver) -> Rig {
        Rig::new(InverseDynamicsQpConfig { solver, solver_tolerance: 1e-12, solver_iterative_refinement: true, dense_solver_max_iterations: 50, ..Default::default() })
    }

    #[test]
    fn the_dense_solver_gives_clarabels_solution_with_and_without_active_bounds() {
        // Standing, a lateral request, a swing foot, and a request beyond friction (which puts
        // basis magnitudes on their lower bound), on a moving state.
        for case in 0..4 {
            let mut rigs = [QpSolver::Clarabel, QpSolver::DenseActiveSet].map(rig_with);
            for rig in rigs.iter_mut() {
                for (k, v) in rig.v.iter_mut().enumerate() {
                    *v = 0.2 * ((k as f64) * 1.3).sin();
                }
                if case == 2 {
                    rig.feet[1] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.5, 0.0, 2.0), ..FootInput::in_contact_flat() };
                }
                let w = rig.weight();
                let lateral = [0.0, 0.3, 0.0, 1.5][case] * w;
                rig.solve(Vector3::new(0.0, lateral, w)).unwrap();
            }
            let [clarabel, dense] = &rigs;
            assert_eq!(clarabel.out.solver_used, QpSolver::Clarabel);
            assert_eq!(dense.out.solver_used, QpSolver::DenseActiveSet, "case {case}: {:?}", dense.out.dense_error);
            assert_eq!(dense.out.status, QpStatus::Solved);
            let w = dense.weight();
            let df = (0..4).map(|f| (clarabel.out.contact_forces_world_n[f] - dense.out.contact_forces_world_n[f]).norm()).fold(0.0, f64::max);
            let dtau = (&clarabel.out.joint_torques_nm - &dense.out.joint_torques_nm).amax();
            let dqdd = (&clarabel.out.qdd - &dense.out.qdd).amax();
            let zero_rho = dense.out.rho_n.iter().filter(|r| **r == 0.0).count();
            eprintln!(
                "case {case}: dense {} iterations, clarabel {}; force difference {df:.1e} N, torque {dtau:.1e} N m, qdd {dqdd:.1e}; {zero_rho} basis magnitudes exactly 0",
                dense.out.iterations, clarabel.out.iterations
            );
            assert!(df < 1e-6 * w && dtau < 1e-4 && dqdd < 1e-5, "case {case}: forces {df}, torques {dtau}, qdd {dqdd}");
            assert!(dense.dynamics_residual() < 1e-6);
            if case == 3 {
                assert!(zero_rho > 0, "beyond friction some basis magnitudes sit on their bound");
            }
        }
    }

    #[test]
    fn a_dense_solver_failure_falls_back_to_clarabel_for_the_tick_and_is_counted() {
        // One iteration cannot find the saturated working set of a request beyond friction.
        let mut rig = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::DenseActiveSet, dense_solver_max_iterations: 1, ..Default::default() });
        let w = rig.weight();
        rig.solve(Vector3::new(0.0, 1.5 * w, w)).unwrap();
        assert_eq!(rig.out.solver_used, QpSolver::Clarabel);
        assert!(matches!(rig.out.dense_error, Some(DenseQpSolveError::MaxIterations { iterations: 1 })), "{:?}", rig.out.dense_error);
        assert!(rig.out.status.is_usable());
        assert_eq!(rig.qp.dense_fallbacks(), 1);
        // Standing needs no bound: one iteration does, and nothing more is counted.
        rig.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        assert_eq!((rig.out.solver_used, rig.out.iterations, rig.out.dense_error), (QpSolver::DenseActiveSet, 1, None));
        assert_eq!(rig.qp.dense_fallbacks(), 1);
    }

    #[test]
    fn the_next_tick_starts_from_the_last_working_set_with_the_force_bounds_kept_by_foot() {
        // Beyond friction some basis magnitudes sit at 0. Repeated, the request is solved from
        // the right working set at once. Lifting foot 0 moves the other feet's rho slots down
        // by one; their bounds move with them.
        let mut rig = rig_with(QpSolver::DenseActiveSet);
        let w = rig.weight();
        let beyond = Vector3::new(0.0, 1.5 * w, w);
        rig.solve(beyond).unwrap();
        let cold = rig.out.iterations;
        rig.solve(beyond).unwrap();
        let again = rig.out.iterations;
        let four_feet = rig.qp.last_problem().expect("formulated").warm_start;
        rig.feet[0] = FootInput { in_contact: false, ..FootInput::in_contact_flat() };
        rig.solve(beyond).unwrap();
        let three_feet = rig.qp.last_problem().expect("formulated").warm_start;
        eprintln!("warm start: {cold} iterations cold, {again} repeated; four feet {four_feet:?}");
        assert!(cold > 1 && again == 1, "cold {cold}, repeated {again}");
        let nv = rig.robot.model.nv;
        let nb = rig.qp.config().basis_vectors_per_contact;
        assert!(four_feet[nv..].iter().any(|s| *s != BoundState::Free), "some force bounds active");
        assert_eq!(three_feet.len(), nv + 3 * nb);
        assert_eq!(three_feet[..nv], four_feet[..nv]);
        assert_eq!(three_feet[nv..], four_feet[nv + nb..]);
    }

    #[test]
    fn the_recorded_problem_solved_by_clarabel_reproduces_the_ticks_solution() {
        let mut rig = Rig::new(InverseDynamicsQpConfig { solver: QpSolver::Clarabel, solver_reuse_setup: false, ..Default::default() });
        assert!(rig.qp.last_problem().is_none(), "nothing formulated yet");
        let w = rig.weight();
        rig.feet[2] = FootInput { in_contact: false, acceleration_world: Vector3::new(0.0, 0.0, 1.0), ..FootInput::in_contact_flat() };
        rig.solve(Vector3::new(0.1 * w, 0.0, w)).unwrap();
        let problem = rig.qp.last_problem().expect("formulated");
        let c = rig.qp.config();
        let mut clarabel = ClarabelSolvers::new(c.solver_tolerance, c.solver_max_iterations, c.solver_iterative_refinement, false);
        let x = problem.solve_clarabel(&mut clarabel).unwrap().x;
        let nv = rig.robot.model.nv;
        let nb = c.basis_vectors_per_contact;
        // Joints as solved; rho of the feet in contact (0, 1, 3) in their slots.
        assert_eq!(&x[6..nv], &rig.out.qdd.as_slice()[6..]);
        for (slot, foot) in [0, 1, 3].into_iter().enumerate() {
            assert_eq!(&x[nv + slot * nb..nv + (slot + 1) * nb], &rig.out.rho_n[foot * nb..(foot + 1) * nb]);
        }
        let mut eliminated = Rig::new(InverseDynamicsQpConfig { formulation: QpFormulation::EliminatedBase, solver: QpSolver::Clarabel, ..Default::default() });
        eliminated.solve(Vector3::new(0.0, 0.0, w)).unwrap();
        assert!(eliminated.qp.last_problem().is_none(), "general inequalities: no box-and-equality copy");
    }

    #[test]
    fn the_config_reads_from_toml_with_documented_defaults_and_refuses_unknown_keys() {
        let c: InverseDynamicsQpConfig = toml::from_str("friction_coefficient = 0.5\nformulation = \"full_acceleration\"").unwrap();
        assert_eq!(c.formulation, QpFormulation::FullAcceleration);
        assert_eq!(c.friction_coefficient, 0.5);
        assert_eq!(c.linear_momentum_weight, [5.0, 5.0, 2.5]);
        assert_eq!(c.sole_position_kp, [10000.0, 10000.0, 5000.0]);
        assert!(toml::from_str::<InverseDynamicsQpConfig>("friction = 0.5").is_err());
        let robot = llama();
        let bad = InverseDynamicsQpConfig { basis_vectors_per_contact: 2, ..Default::default() };
        assert!(matches!(
            InverseDynamicsQp::new(&robot.model, &robot.foot_frames, bad),
            Err(InverseDynamicsQpCreateError::BadConfig { key: "basis_vectors_per_contact", .. })
        ));
        assert!(matches!(
            InverseDynamicsQp::new(&robot.model, &[usize::MAX], InverseDynamicsQpConfig::default()),
            Err(InverseDynamicsQpCreateError::UnknownFootFrame { .. })
        ));
        let c: InverseDynamicsQpConfig = toml::from_str("solver = \"dense_active_set\"\nformulation = \"eliminated_base\"").unwrap();
        assert_eq!(c.solver, QpSolver::DenseActiveSet);
        assert!(matches!(InverseDynamicsQp::new(&robot.model, &robot.foot_frames, c), Err(InverseDynamicsQpCreateError::BadConfig { key: "solver", .. })));
        assert!(toml::from_str::<InverseDynamicsQpConfig>("solver = \"osqp\"").is_err());
        let bad = InverseDynamicsQpConfig { dense_solver_max_iterations: 0, ..Default::default() };
        assert!(matches!(
            InverseDynamicsQp::new(&robot.model, &robot.foot_frames, bad),
            Err(InverseDynamicsQpCreateError::BadConfig { key: "dense_solver_max_iterations", .. })
        ));
    }
}
