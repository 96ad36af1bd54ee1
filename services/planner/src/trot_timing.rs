//! Trot timing as a function of the commanded speed: the cycle and swing durations a plan
//! writer gives its steps so that the trot holds its speed.
//!
//! **Why it lives in the planner.** The controller executes any timing a footstep plan carries
//! and never chooses one; timing is a planning decision, made by whoever writes the steps (the
//! streaming planner, [`crate::stream`], when its config has a `[trot_timing]` section).
//! [`TrotTimingConfig`] deserialises with defaults and validates with the key named.
//!
//! **The rule.** [`trot_timing`] keeps the stride (the distance the body travels in one cycle,
//! `v T`) at most `max_stride_m` by shortening the cycle, down to `min_cycle_s`, and makes the
//! swing a fixed fraction of the cycle, so both shorten together: `T = clamp(max_stride_m / v,
//! min_cycle_s, max_cycle_s)`, `t_sw = swing_fraction T`. Below `max_stride_m / max_cycle_s`
//! the slow trot's cycle is kept.
//!
//! **What the defaults rest on** (lockstep harness, flat ground, straight trots; `cairn
//! trial flat-trot-0.8 flat-trot-1.0 flat-trot-1.2 flat-trot-1.35 flat-trot-1.5`): with the
//! controller's leg-reach rule (`cairn_controller::leg_reach`, which sinks the body when the
//! stance legs would lift off nearly straight) these defaults hold 0.8, 1.0, 1.2, 1.35 and 1.5
//! m/s on seeds 1-5; without it they fell at 1.35 and 1.5 m/s on every seed.
//! The stance length is bounded by the legs' reach and the swing duration by the knee
//! actuators' speed (measured before the leg-reach rule):
//! - Reach. The stance is centred 0.11-0.12 m behind the hip at every speed measured (0.45 to
//!   1.5 m/s; the base runs ahead of its feet by about the DCM plan's forward CoP shift, which
//!   saturates at `cop.max_cop_shift_m` = 0.1 m), so at 1.5 m/s the foot lifts off 0.30-0.32 m
//!   behind its hip (0.5 s cycle). There the knee is at -0.33 rad and still straightening at
//!   10 rad/s (-0.05 rad 50 ms later; its limit is 0): the leg cannot shorten, the swing foot
//!   stays on the ground for 0.16 s, 16 cm behind its reference and loaded up to 890 N, trips
//!   the body into a 0.17 rad roll within 0.1 s, and the late touchdowns and failed QPs that
//!   follow end in a fall (seed 1, 6 s into the walk).
//! - Knee speed. A shorter stance needs a shorter swing, but the knee already reaches 17-20
//!   rad/s of its 20 rad/s limit (where its torque falls to zero) in the swings of every timing
//!   tried at 1.0-1.5 m/s: on seed 1, cycles of 0.40 and 0.45 s (swing 0.20 s) fall at
//!   1.2 m/s, and so does a 0.5 s cycle with a 0.22 s swing, where 0.5 s with a 0.25 s swing
//!   holds. Half the cycle is the longest swing a trot without a flight phase allows.
//! - Not the cause: less forward CoP shift (`cop.step_length_cop_shift_factor` 0, or
//!   `cop.max_cop_shift_m` 0.05) centres the stance 0.05-0.09 m further forward, but no shift
//!   falls at 1.0 and 1.2 m/s (seed 1) where the shipped one holds, and neither holds 1.5 m/s
//!   (seeds 1-3); cycles of 0.44-0.46 s with step heights of 0.07-0.08 m also fall at 1.5 m/s
//!   (seeds 1 and 2).
//! - What does raise it: the base rises 1.4 cm over the stance before the foot drags (0.615 to
//!   0.629 m on seed 1), extending the legs further. A stiffer body-height PD (`momentum.
//!   height_kp` 400, `height_kd` 40 instead of 50 and 14) holds flat-trot-1.5 on seeds 1-5
//!   (20.05-20.06 m, DCM RMS 14.2-17.1 mm, touchdowns -9 to -13 ms mean, 20-131 ms max, no QP
//!   failure), but the 600 N forward push at 0.45 m/s then falls on seeds 1-2 (with the shipped
//!   gains it stands, 0.84 m off the plan's end), and so do 300/35 and 400/28 (which hold 1.5
//!   m/s on 3 of 5 seeds): it is not shipped. The controller's height reference follows the
//!   legs' reach instead.

use serde::Deserialize;

/// Speed-dependent trot timing (`[trot_timing]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrotTimingConfig {
    /// Longest cycle, s: the slow trot's. Cairn: 0.8, the closed-loop tests' trot.
    pub max_cycle_s: f64,
    /// Shortest cycle, s. Cairn: 0.5, measured (module docs): 0.40 and 0.45 s fall at 1.2 m/s.
    pub min_cycle_s: f64,
    /// Largest stride `v T`, m. Cairn: 0.5: the 0.8 s cycle up to 0.625 m/s, 0.5 s from 1 m/s.
    pub max_stride_m: f64,
    /// Swing duration as a fraction of the cycle. Cairn: 0.5, the longest swing of a trot
    /// without a flight phase (module docs: 0.44 of a 0.5 s cycle falls at 1.2 m/s where 0.5
    /// holds).
    pub swing_fraction: f64,
}

impl Default for TrotTimingConfig {
    fn default() -> Self {
        Self { max_cycle_s: 0.8, min_cycle_s: 0.5, max_stride_m: 0.5, swing_fraction: 0.5 }
    }
}

/// Why a [`TrotTimingConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TrotTimingConfigError {
    /// A duration or length is not a positive number.
    #[error("trot_timing.{0} must be a positive number")]
    NotPositive(&'static str),
    /// The shortest cycle is longer than the longest.
    #[error("trot_timing.min_cycle_s must not exceed trot_timing.max_cycle_s")]
    CycleRange,
    /// The swing fraction leaves no stance overlap or no swing (a trot needs (0, 0.5]).
    #[error("trot_timing.swing_fraction must lie in (0, 0.5]")]
    SwingFraction,
}

impl TrotTimingConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), TrotTimingConfigError> {
        for (key, v) in [("max_cycle_s", self.max_cycle_s), ("min_cycle_s", self.min_cycle_s), ("max_stride_m", self.max_stride_m)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrotTimingConfigError::NotPositive(key));
            }
        }
        if self.min_cycle_s > self.max_cycle_s {
            return Err(TrotTimingConfigError::CycleRange);
        }
        if !(self.swing_fraction > 0.0 && self.swing_fraction <= 0.5) {
            return Err(TrotTimingConfigError::SwingFraction);
        }
        Ok(())
    }
}

/// The trot's `(cycle_s, swing_s)` at forward speed `speed_m_s` (its magnitude; a non-finite
/// speed is taken as standing).
pub fn trot_timing(config: &TrotTimingConfig, speed_m_s: f64) -> (f64, f64) {
    let v = if speed_m_s.is_finite() { speed_m_s.abs() } else { 0.0 };
    let cycle = if v * config.max_cycle_s <= config.max_stride_m { config.max_cycle_s } else { (config.max_stride_m / v).max(config.min_cycle_s) };
    (cycle, config.swing_fraction * cycle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slow_trots_keep_the_longest_cycle() {
        let c = TrotTimingConfig::default();
        assert_eq!(trot_timing(&c, 0.0), (0.8, 0.4));
        assert_eq!(trot_timing(&c, 0.45), (0.8, 0.4));
        assert_eq!(trot_timing(&c, f64::NAN), (0.8, 0.4));
    }

    #[test]
    fn faster_trots_shorten_cycle_and_swing_together_keeping_the_stride() {
        let c = TrotTimingConfig::default();
        let (cycle, swing) = trot_timing(&c, 0.8);
        assert!((cycle * 0.8 - c.max_stride_m).abs() < 1e-12, "stride {}", cycle * 0.8);
        assert!((swing / cycle - c.swing_fraction).abs() < 1e-12);
        let (faster, _) = trot_timing(&c, 0.9);
        assert!(faster < cycle);
        assert_eq!(trot_timing(&c, -1.0), trot_timing(&c, 1.0), "backwards as forwards");
    }

    #[test]
    fn the_cycle_never_drops_below_its_shortest() {
        let c = TrotTimingConfig::default();
        assert_eq!(trot_timing(&c, 10.0).0, c.min_cycle_s);
    }

    #[test]
    fn a_bad_key_is_named() {
        let bad = TrotTimingConfig { min_cycle_s: 1.0, ..Default::default() };
        assert_eq!(bad.validate(), Err(TrotTimingConfigError::CycleRange));
        let bad = TrotTimingConfig { max_stride_m: -1.0, ..Default::default() };
        assert_eq!(bad.validate().map_err(|e| e.to_string()), Err("trot_timing.max_stride_m must be a positive number".into()));
        assert_eq!(TrotTimingConfig { swing_fraction: 0.6, ..Default::default() }.validate(), Err(TrotTimingConfigError::SwingFraction));
        assert_eq!(TrotTimingConfig::default().validate(), Ok(()));
    }
}
