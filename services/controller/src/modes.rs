//! Modes and transitions: damp, stand-up, stand, walk, sit-down, as the operator asks, and the
//! joint-space posture and gain blend that make every change smooth.
//!
//! Stand-up and sit-down move the joint targets from wherever the robot is (lying, crouched,
//! or the posture a restarted controller finds) to the nominal stance or the sitting posture
//! along a minimum-jerk curve, while the joint gains ramp from zero (damping) to full over the
//! first part of the motion: a restart never jumps. Stand and walk are entered only from a
//! completed stand-up (the whole-body controller then takes over the targets); damp is always
//! allowed at once.

use serde::Deserialize;

/// The controller's modes (`shared_types::OperatorModeKind` codes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every joint in damping.
    Damp,
    /// Rising to the nominal stance.
    StandUp,
    /// Standing, balanced by the whole-body controller.
    Stand,
    /// Walking the active footstep plan.
    Walk,
    /// Lowering to the sitting posture.
    SitDown,
}

/// Transition timing (`[modes]` of the controller config).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModeConfig {
    /// Duration of stand-up and sit-down, s. Default 2.0.
    pub transition_duration_s: f64,
    /// Time over which the joint gains ramp from zero to full at the start of a transition, s.
    /// Default 0.5.
    pub gain_ramp_s: f64,
    /// A stand-up that ends with the base tilted more than this from upright damps instead of
    /// balancing, rad. Default 0.6 (34 deg, the fault suite's topple limit): measured, a
    /// re-armed stand-up from a robot lying askew ended at 1.0 rad, and the balance controller
    /// entered there turned the robot over within 0.7 s.
    pub max_balance_tilt_rad: f64,
}

impl Default for ModeConfig {
    fn default() -> Self {
        Self { transition_duration_s: 2.0, gain_ramp_s: 0.5, max_balance_tilt_rad: 0.6 }
    }
}

/// What the operator asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeRequest {
    /// Damp every joint.
    Damp,
    /// Stand up (from any posture).
    StandUp,
    /// Walk the active plan (from standing).
    Walk,
    /// Stop walking and stand.
    Stand,
    /// Sit down.
    SitDown,
}

/// The joint-space part of a tick: targets and the fraction of full gain to apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostureBlend {
    /// Fraction of the full joint gains, 0 (damping only) to 1.
    pub gain_fraction: f64,
    /// Progress of the transition, 0 to 1 (1 outside transitions).
    pub progress: f64,
}

/// The mode state machine, with the posture transition it is in.
#[derive(Debug, Clone)]
pub struct ModeMachine<const N: usize> {
    mode: Mode,
    start_s: f64,
    from: [f64; N],
    to: [f64; N],
}

/// Minimum-jerk progress `10 s^3 - 15 s^4 + 6 s^5`: zero velocity and acceleration at both ends.
fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

impl<const N: usize> ModeMachine<N> {
    /// A machine in damping (how every controller instance starts, including after a restart).
    pub fn new() -> Self {
        Self { mode: Mode::Damp, start_s: 0.0, from: [0.0; N], to: [0.0; N] }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Handles `request` at `now_s` with the measured joint positions `q` and the postures the
    /// transitions aim at. Returns the mode after the request.
    pub fn request(&mut self, request: ModeRequest, now_s: f64, q: &[f64; N], stance: &[f64; N], sitting: &[f64; N]) -> Mode {
        let next = match (self.mode, request) {
            (_, ModeRequest::Damp) => Mode::Damp,
            (Mode::Damp | Mode::SitDown, ModeRequest::StandUp) => {
                self.begin(now_s, q, stance);
                Mode::StandUp
            }
            (Mode::Stand | Mode::Walk, ModeRequest::SitDown) | (Mode::StandUp, ModeRequest::SitDown) => {
                self.begin(now_s, q, sitting);
                Mode::SitDown
            }
            (Mode::Stand, ModeRequest::Walk) => Mode::Walk,
            (Mode::Walk, ModeRequest::Stand) => Mode::Stand,
            (mode, _) => mode,
        };
        self.mode = next;
        next
    }

    fn begin(&mut self, now_s: f64, q: &[f64; N], target: &[f64; N]) {
        self.start_s = now_s;
        self.from = *q;
        self.to = *target;
    }

    /// The motors are not following commands (the driver damps): a posture transition restarts
    /// from the measured posture `q` at `now_s` (its gains ramp from zero again), and stand or
    /// walk, whose balance no longer holds, becomes a stand-up from `q`. So when the driver is
    /// re-armed, however late, the robot rises from where it lies instead of being handed a
    /// full-gain command for a posture it left long ago. Damp stays damp.
    pub fn motors_not_following(&mut self, now_s: f64, q: &[f64; N], stance: &[f64; N]) -> Mode {
        match self.mode {
            Mode::Damp => {}
            Mode::StandUp | Mode::SitDown => {
                let to = self.to;
                self.begin(now_s, q, &to);
            }
            Mode::Stand | Mode::Walk => {
                self.begin(now_s, q, stance);
                self.mode = Mode::StandUp;
            }
        }
        self.mode
    }

    /// Advances at `now_s`: writes the joint targets of a transition into `q_target` (left alone
    /// outside transitions, where the whole-body controller sets them) and says how much gain
    /// to apply. A finished stand-up becomes stand; a finished sit-down becomes damp.
    pub fn tick(&mut self, config: &ModeConfig, now_s: f64, q_target: &mut [f64; N]) -> PostureBlend {
        match self.mode {
            Mode::Damp => PostureBlend { gain_fraction: 0.0, progress: 1.0 },
            Mode::Stand | Mode::Walk => PostureBlend { gain_fraction: 1.0, progress: 1.0 },
            Mode::StandUp | Mode::SitDown => {
                let t = now_s - self.start_s;
                let s = if config.transition_duration_s > 0.0 { t / config.transition_duration_s } else { 1.0 };
                let p = min_jerk(s);
                for ((q, from), to) in q_target.iter_mut().zip(&self.from).zip(&self.to) {
                    *q = from + (to - from) * p;
                }
                let gain = if config.gain_ramp_s > 0.0 { (t / config.gain_ramp_s).clamp(0.0, 1.0) } else { 1.0 };
                if s >= 1.0 {
                    self.mode = if self.mode == Mode::StandUp { Mode::Stand } else { Mode::Damp };
                }
                PostureBlend { gain_fraction: gain, progress: s.clamp(0.0, 1.0) }
            }
        }
    }
}

impl<const N: usize> Default for ModeMachine<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STANCE: [f64; 3] = [0.0, 0.6, -1.2];
    const SIT: [f64; 3] = [0.0, 1.1, -2.0];

    #[test]
    fn while_the_motors_do_not_follow_the_stand_up_waits_at_its_start() {
        let cfg = ModeConfig::default();
        let lying = [0.0, -0.87, -2.09];
        let mut m = ModeMachine::<3>::new();
        m.request(ModeRequest::StandUp, 0.0, &lying, &STANCE, &SIT);
        // The driver damps for 5 s: the transition keeps restarting from where the robot is.
        for k in 0..5000 {
            let t = k as f64 * 1e-3;
            assert_eq!(m.motors_not_following(t, &lying, &STANCE), Mode::StandUp);
        }
        let mut target = [0.0; 3];
        let b = m.tick(&cfg, 5.001, &mut target);
        assert!(b.gain_fraction < 0.01 && (target[2] - lying[2]).abs() < 1e-6, "starts again from the posture, at no gain: {b:?} {target:?}");
        // Standing when the driver damps: stand-up from the sagged posture.
        let mut standing = ModeMachine::<3>::new();
        standing.request(ModeRequest::StandUp, 0.0, &STANCE, &STANCE, &SIT);
        standing.tick(&cfg, 3.0, &mut target);
        assert_eq!(standing.mode(), Mode::Stand);
        assert_eq!(standing.motors_not_following(3.1, &lying, &STANCE), Mode::StandUp);
        let mut damp = ModeMachine::<3>::new();
        assert_eq!(damp.motors_not_following(0.0, &lying, &STANCE), Mode::Damp);
    }

    #[test]
    fn stand_up_starts_where_the_robot_is_ramps_the_gains_and_ends_standing() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        let lying = [0.3, 1.2, -2.05];
        assert_eq!(m.request(ModeRequest::StandUp, 10.0, &lying, &STANCE, &SIT), Mode::StandUp);
        let mut q = [0.0; 3];
        let first = m.tick(&cfg, 10.0, &mut q);
        assert_eq!(q, lying, "no jump: the first target is the measured posture");
        assert_eq!(first.gain_fraction, 0.0, "gains start from damping");
        let mid = m.tick(&cfg, 10.25, &mut q);
        assert!((mid.gain_fraction - 0.5).abs() < 1e-12);
        let mut prev = q;
        for k in 1..=200 {
            m.tick(&cfg, 10.25 + k as f64 * 0.01, &mut q);
            for i in 0..3 {
                assert!((q[i] - prev[i]).abs() < 0.02, "smooth targets");
            }
            prev = q;
        }
        assert_eq!(m.mode(), Mode::Stand);
        assert!(q.iter().zip(STANCE).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn walk_needs_a_finished_stand_up_and_damp_is_always_at_once() {
        let mut m = ModeMachine::<3>::new();
        let q = [0.0; 3];
        assert_eq!(m.request(ModeRequest::Walk, 0.0, &q, &STANCE, &SIT), Mode::Damp, "cannot walk from damping");
        m.request(ModeRequest::StandUp, 0.0, &q, &STANCE, &SIT);
        assert_eq!(m.request(ModeRequest::Walk, 0.1, &q, &STANCE, &SIT), Mode::StandUp, "not before standing");
        let mut t = [0.0; 3];
        m.tick(&ModeConfig::default(), 5.0, &mut t);
        assert_eq!(m.request(ModeRequest::Walk, 5.0, &q, &STANCE, &SIT), Mode::Walk);
        assert_eq!(m.request(ModeRequest::Damp, 5.1, &q, &STANCE, &SIT), Mode::Damp);
    }

    #[test]
    fn sit_down_ends_in_damping() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        m.request(ModeRequest::StandUp, 0.0, &SIT, &STANCE, &SIT);
        let mut q = [0.0; 3];
        m.tick(&cfg, 3.0, &mut q);
        assert_eq!(m.request(ModeRequest::SitDown, 3.0, &STANCE, &STANCE, &SIT), Mode::SitDown);
        m.tick(&cfg, 6.0, &mut q);
        assert_eq!(m.mode(), Mode::Damp);
        assert_eq!(q, SIT);
    }
}
