//! The controller's TOML config (`services/controller/controller.toml`): one section per
//! algorithm, each the config struct of its module, plus the tick-level settings of
//! [`crate::controller`].
//!
//! Every key has a default named with its source in the owning struct's docs (the paper, IHMC's
//! open-source quadruped defaults as listed in issue 6, or Cairn's choice with its reason).
//! Unknown keys are refused and every value error names its key.

use std::path::{Path, PathBuf};

use cairn_runtime::config::{ConfigLoadError, ConfigValueError, ValidateConfig};
use serde::Deserialize;

use crate::contact_detection::ContactDetectionConfig;
use crate::cop::CopConfig;
use crate::dcm::DcmConfig;
use crate::estimator::EstimatorConfig;
use crate::ground_plane::GroundPlaneConfig;
use crate::inverse_dynamics_qp::InverseDynamicsQpConfig;
use crate::joint_impedance::JointImpedanceConfig;
use crate::leaky_integration::LeakyIntegrationConfig;
use crate::leg_reach::LegReachConfig;
use crate::modes::ModeConfig;
use crate::momentum::MomentumConfig;
use crate::step_adjustment::StepAdjustmentConfig;
use crate::swing::SwingConfig;

/// Joint-space gains outside whole-body control (`[posture]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PostureConfig {
    /// Stiffness of the stand-up and sit-down posture blends at full gain, N m/rad. Cairn: 300:
    /// the knee's static load standing (about 60 N m) then bends it 0.2 rad at most, and the
    /// MIT protocol allows 500.
    pub transition_kp_nm_per_rad: f64,
    /// Damping of the posture blends, N m s/rad. Cairn: 5, the MIT protocol's largest.
    pub transition_kd_nm_s_per_rad: f64,
    /// Damping in damp mode, N m s/rad. Cairn: 2, the motor-driver's own damping.
    pub damping_kd_nm_s_per_rad: f64,
    /// Sitting posture (sit-down's target): hip pitch and knee of every leg, rad. Cairn: the
    /// knee near its URDF limit (-2.09) with the hip pitched so the foot stays under the hip:
    /// the body then rests 0.37 m up on folded legs, from where stand-up is short.
    pub sitting_hip_pitch_rad: f64,
    /// Knee angle of the sitting posture, rad.
    pub sitting_knee_rad: f64,
}

impl Default for PostureConfig {
    fn default() -> Self {
        Self {
            transition_kp_nm_per_rad: 300.0,
            transition_kd_nm_s_per_rad: 5.0,
            damping_kd_nm_s_per_rad: 2.0,
            sitting_hip_pitch_rad: 1.05,
            sitting_knee_rad: -2.0,
        }
    }
}

/// Balance references of stand and walk (`[balance]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BalanceConfig {
    /// Length of the standing phase that ends every DCM plan, s: the reference comes to rest
    /// over the final stance. Cairn: 1.0, four LIP time constants (1 / omega = 0.25 s).
    pub final_stance_s: f64,
    /// Step adjustment (eqs 15-18) and swing speed-up on plans that allow them. Cairn: on; a plan
    /// switches them off with `step_adjustment = 0`.
    pub step_adjustment: bool,
    /// Longest time a swing may run past its planned touchdown before the foot is declared down
    /// anyway (`wait` policy of contact detection included), s: a foot that never finds ground
    /// must not leave the robot on fewer legs for ever. Cairn: 0.5.
    pub max_late_touchdown_s: f64,
    /// Hold the lift-offs that are due while a foot is late (past its planned touchdown and
    /// still in the air); the held steps move later whole. Cairn: on (measured in closed loop:
    /// trotting in place, a late foot and the next pair lifting on the clock left the robot on
    /// one foot, and it fell).
    pub hold_lift_off_for_late_feet: bool,
    /// Longest time the lift-offs that are due are held while a stance foot that stays bears no
    /// load (a virtual force under contact detection's release level, `release_fraction` of
    /// `force_threshold_n`), s; 0 turns the hold off. Such a foot lost its foothold: knocked off
    /// by an early, hard landing beside it and sliding, and lifting another leaves the robot on
    /// one foot (measured on the perceived rock field: an amble's double swing lifted on the
    /// clock so, and the robot fell). Cairn: 0.15, a double swing of the amble.
    pub hold_lift_off_for_unloaded_feet_s: f64,
    /// For that hold, a foot that landed less than this long ago is not taken as unloaded
    /// whatever its force, s: its load is still rising. Cairn: 0.05 (measured in closed loop:
    /// without it, the 1.2 m/s trot, which lifts one pair as the other lands, was held on every
    /// step and fell).
    pub loading_after_landing_s: f64,
}

impl Default for BalanceConfig {
    fn default() -> Self {
        Self { final_stance_s: 1.0, step_adjustment: true, max_late_touchdown_s: 0.5, hold_lift_off_for_late_feet: true, hold_lift_off_for_unloaded_feet_s: 0.15, loading_after_landing_s: 0.05 }
    }
}

/// `controller.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Robot config, relative to this file. Default `../../robots/llama/llama.toml`, the LLAMA
    /// robot of DESIGN.md section 3.
    pub robot_config: PathBuf,
    /// Control rate, Hz: one tick per joint-state sample. Default 1000 (DESIGN.md section 1;
    /// the paper's 1 kHz).
    pub control_rate_hz: f64,
    /// The longest interval a tick integrates, control periods. The estimator, swing and leaky
    /// integrators step by the time between joint-state stamps, so that a tick late by a few
    /// periods (a starved loop, a lost sample) covers the time that passed instead of one
    /// period of it; a longer gap is a stall the driver damps for (its command timeout), and
    /// integrating across it would only carry the estimate further off. Default 10.
    pub max_tick_interval_periods: f64,
    /// Mode and transition timing.
    pub modes: ModeConfig,
    /// Joint-space gains of damping and the posture blends.
    pub posture: PostureConfig,
    /// Balance references.
    pub balance: BalanceConfig,
    /// The ground plane under the feet, which the body's orientation and height follow.
    pub ground_plane: GroundPlaneConfig,
    /// State estimator.
    pub estimator: EstimatorConfig,
    /// Contact detection (section 5.3).
    pub contact_detection: ContactDetectionConfig,
    /// Swing trajectories.
    pub swing: SwingConfig,
    /// Reference CoP waypoints (eqs 3-4).
    pub cop: CopConfig,
    /// DCM plan (eqs 5-8).
    pub dcm: DcmConfig,
    /// Momentum control (eqs 9-14).
    pub momentum: MomentumConfig,
    /// The legs' reach, which sinks the CoM height reference when steps need it.
    pub leg_reach: LegReachConfig,
    /// Step adjustment and swing speed-up (eqs 15-18).
    pub step_adjustment: StepAdjustmentConfig,
    /// Whole-body QP (eqs 19-27).
    pub inverse_dynamics_qp: InverseDynamicsQpConfig,
    /// Leaky integration (eqs 28-29).
    pub leaky_integration: LeakyIntegrationConfig,
    /// Joint impedance of the whole-body command.
    pub joint_impedance: JointImpedanceConfig,
    /// Real-time setup of the process (memory locking, scheduling, affinity).
    pub realtime: cairn_runtime::rt::RealtimeConfig,
    /// Operator mode requested at start, as if sent on `operator/mode` (`none` to wait for
    /// the operator). Default `none`: a controller starts in damping and moves only when told.
    pub start_mode: StartMode,
    /// The controller's clock (that of the plans and the mode transitions).
    pub clock: ClockSource,
}

/// Where the controller's time comes from (`clock`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockSource {
    /// The joint-state sample's stamp (`CLOCK_MONOTONIC`, the clock footstep plans count from).
    /// Default: the robot, and a simulator running in real time.
    #[default]
    Stamp,
    /// The first stamp plus one control period per joint-state sample: simulated time when the
    /// simulator runs in lockstep slower or faster than the wall clock (plans must then count
    /// from the same origin).
    Ticks,
}

/// The mode a controller asks for by itself at start (`start_mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartMode {
    /// Wait for the operator.
    #[default]
    None,
    /// Stand up at once (the demo and tests: a restarted controller brings the robot back up).
    StandUp,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            robot_config: PathBuf::from("../../robots/llama/llama.toml"),
            control_rate_hz: 1000.0,
            max_tick_interval_periods: 10.0,
            modes: ModeConfig::default(),
            posture: PostureConfig::default(),
            balance: BalanceConfig::default(),
            ground_plane: GroundPlaneConfig::default(),
            estimator: EstimatorConfig::default(),
            contact_detection: ContactDetectionConfig::default(),
            swing: SwingConfig::default(),
            cop: CopConfig::default(),
            dcm: DcmConfig::default(),
            momentum: MomentumConfig::default(),
            leg_reach: LegReachConfig::default(),
            step_adjustment: StepAdjustmentConfig::default(),
            inverse_dynamics_qp: InverseDynamicsQpConfig::default(),
            leaky_integration: LeakyIntegrationConfig::default(),
            joint_impedance: JointImpedanceConfig::default(),
            realtime: cairn_runtime::rt::RealtimeConfig::default(),
            start_mode: StartMode::None,
            clock: ClockSource::Stamp,
        }
    }
}

impl ControllerConfig {
    /// Loads and validates `path`; `robot_config` is resolved against the file's directory.
    pub fn load(path: &Path) -> Result<Self, ConfigLoadError> {
        let mut c: Self = cairn_runtime::config::load(path)?;
        c.robot_config = path.parent().unwrap_or(Path::new(".")).join(&c.robot_config);
        Ok(c)
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        1.0 / self.control_rate_hz
    }

    /// The control period, whole ns (truncated): the step of `clock = "ticks"` and the
    /// overrun limit of the tick timing.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.control_rate_hz) as u64
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must be a positive number, got {v}")))
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must be zero or positive, got {v}")))
    }
}

fn unit(key: &str, v: f64) -> Result<(), ConfigValueError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(ConfigValueError::new(key, format!("must lie in [0, 1], got {v}")))
    }
}

/// The `[contact_detection]` and `[swing]` sections (when a swing may touch down is in both).
fn validate_contact_and_swing(c: &ContactDetectionConfig, sw: &SwingConfig) -> Result<(), ConfigValueError> {
        non_negative("contact_detection.force_threshold_n", c.force_threshold_n)?;
        if !(c.force_certain_n.is_finite() && c.force_certain_n >= c.force_threshold_n) {
            return Err(ConfigValueError::new("contact_detection.force_certain_n", "must be at least force_threshold_n"));
        }
        unit("contact_detection.release_fraction", c.release_fraction)?;
        non_negative("contact_detection.max_foot_speed_m_s", c.max_foot_speed_m_s)?;
        non_negative("contact_detection.max_vertical_speed_m_s", c.max_vertical_speed_m_s)?;
        unit("contact_detection.ignore_swing_fraction", c.ignore_swing_fraction)?;
        non_negative("contact_detection.late_timeout_s", c.late_timeout_s)?;
        non_negative("swing.step_height_m", sw.step_height_m)?;
        non_negative("swing.touchdown_speed_m_s", sw.touchdown_speed_m_s)?;
        non_negative("swing.edge_height_change_m", sw.edge_height_change_m)?;
        non_negative("swing.edge_clearance_m", sw.edge_clearance_m)?;
        if !(sw.edge_lift_fraction > 0.0 && sw.edge_lift_fraction < sw.edge_cross_fraction && sw.edge_cross_fraction < 1.0) {
            return Err(ConfigValueError::new("swing.edge_lift_fraction", format!("({}) must be above 0 and below swing.edge_cross_fraction ({}), itself below 1", sw.edge_lift_fraction, sw.edge_cross_fraction)));
        }
        if !(sw.edge_touchdown_after_fraction >= sw.edge_cross_fraction && sw.edge_touchdown_after_fraction < 1.0) {
            return Err(ConfigValueError::new("swing.edge_touchdown_after_fraction", format!("({}) must be at least swing.edge_cross_fraction ({}) and below 1", sw.edge_touchdown_after_fraction, sw.edge_cross_fraction)));
        }
    Ok(())
}

impl ValidateConfig for ControllerConfig {
    fn validate(&self) -> Result<(), ConfigValueError> {
        if !(self.control_rate_hz.is_finite() && self.control_rate_hz >= 10.0 && self.control_rate_hz <= 10_000.0) {
            return Err(ConfigValueError::new("control_rate_hz", format!("must be in [10, 10000] Hz, got {}", self.control_rate_hz)));
        }
        if !(self.max_tick_interval_periods.is_finite() && self.max_tick_interval_periods >= 1.0) {
            return Err(ConfigValueError::new("max_tick_interval_periods", format!("must be at least 1, got {}", self.max_tick_interval_periods)));
        }
        positive("modes.transition_duration_s", self.modes.transition_duration_s)?;
        non_negative("modes.gain_ramp_s", self.modes.gain_ramp_s)?;
        positive("modes.max_balance_tilt_rad", self.modes.max_balance_tilt_rad)?;
        non_negative("modes.recovery_after_s", self.modes.recovery_after_s)?;
        positive("modes.settled_joint_speed_rad_s", self.modes.settled_joint_speed_rad_s)?;
        positive("modes.settled_body_rate_rad_s", self.modes.settled_body_rate_rad_s)?;
        non_negative("modes.settled_for_s", self.modes.settled_for_s)?;
        non_negative("modes.settle_max_s", self.modes.settle_max_s)?;
        positive("modes.tuck_duration_s", self.modes.tuck_duration_s)?;
        let p = &self.posture;
        non_negative("posture.transition_kp_nm_per_rad", p.transition_kp_nm_per_rad)?;
        non_negative("posture.transition_kd_nm_s_per_rad", p.transition_kd_nm_s_per_rad)?;
        non_negative("posture.damping_kd_nm_s_per_rad", p.damping_kd_nm_s_per_rad)?;
        for (k, v) in [("posture.sitting_hip_pitch_rad", p.sitting_hip_pitch_rad), ("posture.sitting_knee_rad", p.sitting_knee_rad)] {
            if !v.is_finite() {
                return Err(ConfigValueError::new(k, "must be finite"));
            }
        }
        positive("balance.final_stance_s", self.balance.final_stance_s)?;
        non_negative("balance.max_late_touchdown_s", self.balance.max_late_touchdown_s)?;
        non_negative("balance.hold_lift_off_for_unloaded_feet_s", self.balance.hold_lift_off_for_unloaded_feet_s)?;
        non_negative("balance.loading_after_landing_s", self.balance.loading_after_landing_s)?;
        positive("ground_plane.time_constant_s", self.ground_plane.time_constant_s)?;
        unit("ground_plane.body_tilt_fraction", self.ground_plane.body_tilt_fraction)?;
        positive("estimator.velocity_time_constant_s", self.estimator.velocity_time_constant_s)?;
        positive("estimator.position_time_constant_s", self.estimator.position_time_constant_s)?;
        positive("estimator.gravity_m_s2", self.estimator.gravity_m_s2)?;
        non_negative("estimator.anchor_settle_s", self.estimator.anchor_settle_s)?;
        unit("estimator.plan_height_weight", self.estimator.plan_height_weight)?;
        positive("estimator.velocity_load_floor_n", self.estimator.velocity_load_floor_n)?;
        non_negative("estimator.velocity_outlier_scale_m_s", self.estimator.velocity_outlier_scale_m_s)?;
        if !self.estimator.start_position_world_m.iter().all(|v| v.is_finite() && v.abs() <= shared_types::MAX_WORLD_COORD_M) {
            return Err(ConfigValueError::new("estimator.start_position_world_m", format!("must be finite and within +-{} m", shared_types::MAX_WORLD_COORD_M)));
        }
        validate_contact_and_swing(&self.contact_detection, &self.swing)?;
        non_negative("cop.support_margin_m", self.cop.support_margin_m)?;
        non_negative("cop.max_cop_shift_m", self.cop.max_cop_shift_m)?;
        for (k, v) in [("cop.stance_width_cop_shift_factor", self.cop.stance_width_cop_shift_factor), ("cop.step_length_cop_shift_factor", self.cop.step_length_cop_shift_factor)] {
            if !v.is_finite() {
                return Err(ConfigValueError::new(k, "must be finite"));
            }
        }
        positive("dcm.vrp_height_m", self.dcm.vrp_height_m)?;
        positive("dcm.gravity_m_s2", self.dcm.gravity_m_s2)?;
        non_negative("dcm.spline_duration_s", self.dcm.spline_duration_s)?;
        non_negative("dcm.min_spline_duration_s", self.dcm.min_spline_duration_s)?;
        let m = &self.momentum;
        for (i, k) in m.dcm_kp.iter().enumerate() {
            if !(k.is_finite() && *k > 1.0) {
                return Err(ConfigValueError::new(format!("momentum.dcm_kp[{i}]"), format!("must exceed 1 for the DCM error to decay (eq 10), got {k}")));
            }
        }
        non_negative("momentum.height_kp", m.height_kp)?;
        non_negative("momentum.height_kd", m.height_kd)?;
        if !(self.leg_reach.max_extension > 0.0 && self.leg_reach.max_extension <= 1.0) {
            return Err(ConfigValueError::new("leg_reach.max_extension", format!("must lie in (0, 1], got {}", self.leg_reach.max_extension)));
        }
        non_negative("leg_reach.max_lowering_m", self.leg_reach.max_lowering_m)?;
        positive("leg_reach.time_constant_s", self.leg_reach.time_constant_s)?;
        let [from, full] = self.leg_reach.speed_range_m_s;
        if !(from.is_finite() && full.is_finite() && from >= 0.0 && full > from) {
            return Err(ConfigValueError::new("leg_reach.speed_range_m_s", format!("must be [from, full] with 0 <= from < full, got [{from}, {full}]")));
        }
        if !(m.weight_compensation_alpha.is_finite() && (0.0..1.0).contains(&m.weight_compensation_alpha)) {
            return Err(ConfigValueError::new("momentum.weight_compensation_alpha", "must lie in [0, 1)"));
        }
        let s = &self.step_adjustment;
        non_negative("step_adjustment.gain", s.gain)?;
        non_negative("step_adjustment.rate_limit_m_s", s.rate_limit_m_s)?;
        non_negative("step_adjustment.region_margin_m", s.region_margin_m)?;
        non_negative("step_adjustment.riser_clearance_m", s.riser_clearance_m)?;
        non_negative("step_adjustment.max_region_offset_m", s.max_region_offset_m)?;
        non_negative("step_adjustment.riser_height_m", s.riser_height_m)?;
        non_negative("step_adjustment.speedup_error_threshold_m[0]", s.speedup_error_threshold_m[0])?;
        non_negative("step_adjustment.speedup_error_threshold_m[1]", s.speedup_error_threshold_m[1])?;
        non_negative("step_adjustment.min_swing_remaining_s", s.min_swing_remaining_s)?;
        non_negative("step_adjustment.dead_band_m", s.dead_band_m)?;
        non_negative("step_adjustment.max_adjustment_m", s.max_adjustment_m)?;
        unit("leaky_integration.velocity_leak_alpha", self.leaky_integration.velocity_leak_alpha)?;
        unit("leaky_integration.position_leak_alpha", self.leaky_integration.position_leak_alpha)?;
        non_negative("joint_impedance.stiffness_nm_per_rad", self.joint_impedance.stiffness_nm_per_rad)?;
        non_negative("joint_impedance.damping_nm_s_per_rad", self.joint_impedance.damping_nm_s_per_rad)?;
        // The QP checks its own section when it is built (InverseDynamicsQp::new names the key).
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ControllerConfig, String> {
        cairn_runtime::config::parse::<ControllerConfig>(text, Path::new("controller.toml")).map_err(|e| e.to_string())
    }

    #[test]
    fn the_shipped_config_loads_and_bad_values_name_their_key() {
        let shipped = ControllerConfig::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("controller.toml")).unwrap();
        assert!(shipped.robot_config.ends_with("robots/llama/llama.toml"));
        assert_eq!(shipped.period_s(), 1e-3);
        let e = parse("[momentum]\ndcm_kp = [0.5, 2.0]\n").unwrap_err();
        assert!(e.contains("momentum.dcm_kp[0]") && e.contains("exceed 1"), "{e}");
        let e = parse("[swing]\nstep_hieght_m = 0.1\n").unwrap_err();
        assert!(e.contains("swing") && e.contains("step_hieght_m"), "{e}");
        let e = parse("control_rate_hz = \"fast\"\n").unwrap_err();
        assert!(e.contains("control_rate_hz"), "{e}");
        let e = parse("[contact_detection]\nforce_threshold_n = 80.0\nforce_certain_n = 60.0\n").unwrap_err();
        assert!(e.contains("contact_detection.force_certain_n"), "{e}");
        for bad in ["max_extension = 0.0", "max_extension = 1.2", "time_constant_s = 0.0", "max_lowering_m = -0.1", "speed_range_m_s = [1.0, 0.5]"] {
            let e = parse(&format!("[leg_reach]\n{bad}\n")).unwrap_err();
            assert!(e.contains(&format!("leg_reach.{}", bad.split(' ').next().unwrap_or_default())), "{bad}: {e}");
        }
    }
}
