//! Modes and transitions: damp, stand-up, stand, walk, sit-down, as the operator asks, and the
//! joint-space posture and gain blend that make every change smooth.
//!
//! Stand-up and sit-down move the joint targets from wherever the robot is (lying, crouched,
//! or the posture a restarted controller finds) to the nominal stance or the sitting posture
//! along a minimum-jerk curve, while the joint gains ramp from zero (damping) to full over the
//! first part of the motion: a restart never jumps. Stand and walk are entered only from a
//! completed stand-up (the whole-body controller then takes over the targets); damp is always
//! allowed at once.
//!
//! A stand-up after the motors stopped following for a while (the driver damped: a killed or
//! stalled controller, a killed driver, an e-stop) is a recovery, in three phases: it settles
//! (damping only) until the robot has come to rest, tucks the legs into the sitting posture,
//! then rises from there. In the fault suite a blend straight from where a collapse left the
//! legs tilted the robot over (from a level collapse too), and one begun while the robot was
//! still falling threw it on its back. Folding only the knees, the hips left where they lay,
//! passed 21 of 30 recoveries against 43 of 45 for the tuck into the sitting posture. A robot
//! found at rest on its side is not stood up: the machine damps.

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
    /// balancing, and a recovery that finds the robot at rest tilted more than this damps
    /// instead of rising (it lies on its side: rising turned it further), rad. Default 0.6
    /// (34 deg, the fault suite's topple limit): measured, a re-armed stand-up from a robot
    /// lying askew ended at 1.0 rad, and the balance controller entered there turned the robot
    /// over within 0.7 s.
    pub max_balance_tilt_rad: f64,
    /// The motors not following for this long makes the next stand-up a recovery (settle,
    /// tuck, rise), s. Default 0.1: longer than a re-arm's bus latency (a few periods), shorter
    /// than any collapse.
    pub recovery_after_s: f64,
    /// A recovery settles until every joint turns slower than this, rad/s. Default 1.5: the
    /// joint speeds of LLAMA's simulated motors at rest read up to 0.9 rad/s (their replies'
    /// resolution), a collapsing robot's several rad/s.
    pub settled_joint_speed_rad_s: f64,
    /// ... and the body turns slower than this (IMU), rad/s. Default 0.4 (at rest: up to 0.19).
    pub settled_body_rate_rad_s: f64,
    /// ... both for this long, s. Default 0.2.
    pub settled_for_s: f64,
    /// ... or at most this long, s. Default 3.
    pub settle_max_s: f64,
    /// Duration of a recovery's tuck into the sitting posture, s. Default 1.0.
    pub tuck_duration_s: f64,
}

impl Default for ModeConfig {
    fn default() -> Self {
        Self {
            transition_duration_s: 2.0,
            gain_ramp_s: 0.5,
            max_balance_tilt_rad: 0.6,
            recovery_after_s: 0.1,
            settled_joint_speed_rad_s: 1.5,
            settled_body_rate_rad_s: 0.4,
            settled_for_s: 0.2,
            settle_max_s: 3.0,
            tuck_duration_s: 1.0,
        }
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

/// Where a stand-up is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StandUpPhase {
    /// A recovery waiting, damping only, for the robot to come to rest (still since then, s).
    Settle {
        /// When every joint and the body were last seen still, s.
        still_since_s: Option<f64>,
    },
    /// A recovery folding the legs into the sitting posture.
    Tuck,
    /// Rising to the nominal stance.
    Rise,
}

/// What the measured robot looks like this tick (for a settling recovery).
#[derive(Debug, Clone, Copy)]
pub struct Measured<'a, const N: usize> {
    /// Joint positions, rad.
    pub q: &'a [f64; N],
    /// The largest joint speed, rad/s.
    pub max_joint_speed_rad_s: f64,
    /// The body's angular rate (IMU), rad/s.
    pub body_rate_rad_s: f64,
    /// The body's tilt from upright (IMU), rad.
    pub tilt_rad: f64,
}

/// The mode state machine, with the posture transition it is in.
#[derive(Debug, Clone)]
pub struct ModeMachine<const N: usize> {
    mode: Mode,
    phase: StandUpPhase,
    start_s: f64,
    /// When the gains began to ramp from zero, s (a tuck's rise keeps the tuck's ramp).
    ramp_start_s: f64,
    from: [f64; N],
    to: [f64; N],
    sitting: [f64; N],
    stance: [f64; N],
    /// Since when the motors have not followed, s.
    not_following_since_s: Option<f64>,
}

/// Minimum-jerk progress `10 s^3 - 15 s^4 + 6 s^5`: zero velocity and acceleration at both ends.
fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

impl<const N: usize> ModeMachine<N> {
    /// A machine in damping (how every controller instance starts, including after a restart).
    pub fn new() -> Self {
        Self { mode: Mode::Damp, phase: StandUpPhase::Rise, start_s: 0.0, ramp_start_s: 0.0, from: [0.0; N], to: [0.0; N], sitting: [0.0; N], stance: [0.0; N], not_following_since_s: None }
    }

    /// Where a stand-up is (`Rise` outside stand-ups).
    pub fn phase(&self) -> StandUpPhase {
        self.phase
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Handles `request` at `now_s` with the measured joint positions `q` and the postures the
    /// transitions aim at. Returns the mode after the request.
    pub fn request(&mut self, request: ModeRequest, now_s: f64, q: &[f64; N], stance: &[f64; N], sitting: &[f64; N]) -> Mode {
        (self.stance, self.sitting) = (*stance, *sitting);
        let next = match (self.mode, request) {
            (_, ModeRequest::Damp) => Mode::Damp,
            (Mode::Damp | Mode::SitDown, ModeRequest::StandUp) => {
                self.begin(now_s, q, stance);
                self.phase = StandUpPhase::Rise;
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
        self.ramp_start_s = now_s;
        self.from = *q;
        self.to = *target;
    }

    /// The motors are not following commands (the driver damps): a posture transition restarts
    /// from the measured posture `q` at `now_s` (its gains ramp from zero again), and stand or
    /// walk, whose balance no longer holds, becomes a stand-up from `q`. So when the driver is
    /// re-armed, however late, the robot rises from where it lies instead of being handed a
    /// full-gain command for a posture it left long ago. Once they have not followed for
    /// `recovery_after_s`, the stand-up is a recovery (settle, tuck, rise). Damp stays damp.
    pub fn motors_not_following(&mut self, config: &ModeConfig, now_s: f64, q: &[f64; N]) -> Mode {
        let since = *self.not_following_since_s.get_or_insert(now_s);
        match self.mode {
            Mode::Damp => {}
            Mode::StandUp | Mode::SitDown => {
                let to = self.to;
                self.begin(now_s, q, &to);
            }
            Mode::Stand | Mode::Walk => {
                let stance = self.stance;
                self.begin(now_s, q, &stance);
                self.mode = Mode::StandUp;
                self.phase = StandUpPhase::Rise;
            }
        }
        if self.mode == Mode::StandUp && now_s - since >= config.recovery_after_s {
            self.phase = StandUpPhase::Settle { still_since_s: None };
        }
        self.mode
    }

    /// The motors follow commands again.
    pub fn motors_following(&mut self) {
        self.not_following_since_s = None;
    }

    /// Advances at `now_s`: writes the joint targets of a transition into `q_target` (left alone
    /// outside transitions, where the whole-body controller sets them) and says how much gain
    /// to apply. A finished stand-up becomes stand; a finished sit-down becomes damp. A settling
    /// recovery holds `measured`'s posture at no gain until it is still, then tucks.
    pub fn tick(&mut self, config: &ModeConfig, now_s: f64, measured: &Measured<N>, q_target: &mut [f64; N]) -> PostureBlend {
        match (self.mode, self.phase) {
            (Mode::Damp, _) => PostureBlend { gain_fraction: 0.0, progress: 1.0 },
            (Mode::Stand | Mode::Walk, _) => PostureBlend { gain_fraction: 1.0, progress: 1.0 },
            (Mode::StandUp, StandUpPhase::Settle { still_since_s }) => self.settle(config, now_s, still_since_s, measured, q_target),
            (Mode::StandUp | Mode::SitDown, _) => {
                let tucking = self.mode == Mode::StandUp && self.phase == StandUpPhase::Tuck;
                let duration = if tucking { config.tuck_duration_s } else { config.transition_duration_s };
                let s = if duration > 0.0 { (now_s - self.start_s) / duration } else { 1.0 };
                let p = min_jerk(s);
                for ((q, from), to) in q_target.iter_mut().zip(&self.from).zip(&self.to) {
                    *q = from + (to - from) * p;
                }
                let t_ramp = now_s - self.ramp_start_s;
                let gain = if config.gain_ramp_s > 0.0 { (t_ramp / config.gain_ramp_s).clamp(0.0, 1.0) } else { 1.0 };
                if s >= 1.0 && tucking {
                    // Rise from the tuck, the gains' ramp carried on.
                    let (tucked, stance, ramp) = (self.to, self.stance, self.ramp_start_s);
                    self.begin(now_s, &tucked, &stance);
                    (self.ramp_start_s, self.phase) = (ramp, StandUpPhase::Rise);
                } else if s >= 1.0 {
                    self.mode = if self.mode == Mode::StandUp { Mode::Stand } else { Mode::Damp };
                }
                PostureBlend { gain_fraction: gain, progress: s.clamp(0.0, 1.0) }
            }
        }
    }

    /// A settling recovery's tick: the measured posture at no gain; once still for
    /// `settled_for_s` (or after `settle_max_s`), the tuck begins from there, or, the robot
    /// tilted past `max_balance_tilt_rad`, the machine damps.
    fn settle(&mut self, config: &ModeConfig, now_s: f64, still_since_s: Option<f64>, measured: &Measured<N>, q_target: &mut [f64; N]) -> PostureBlend {
        let still = measured.max_joint_speed_rad_s < config.settled_joint_speed_rad_s && measured.body_rate_rad_s < config.settled_body_rate_rad_s;
        let still_since_s = if still { still_since_s.or(Some(now_s)) } else { None };
        *q_target = *measured.q;
        let settled = still_since_s.is_some_and(|s| now_s - s >= config.settled_for_s) || now_s - self.start_s >= config.settle_max_s;
        if settled && measured.tilt_rad > config.max_balance_tilt_rad {
            self.mode = Mode::Damp;
        } else if settled {
            let sitting = self.sitting;
            self.begin(now_s, measured.q, &sitting);
            self.phase = StandUpPhase::Tuck;
        } else {
            self.phase = StandUpPhase::Settle { still_since_s };
        }
        PostureBlend { gain_fraction: 0.0, progress: 0.0 }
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

    /// A robot at rest in `q`.
    fn still(q: &[f64; 3]) -> Measured<'_, 3> {
        Measured { q, max_joint_speed_rad_s: 0.0, body_rate_rad_s: 0.0, tilt_rad: 0.0 }
    }

    #[test]
    fn while_the_motors_do_not_follow_the_stand_up_waits_at_its_start() {
        let cfg = ModeConfig::default();
        let lying = [0.0, -0.87, -2.09];
        let mut m = ModeMachine::<3>::new();
        m.request(ModeRequest::StandUp, 0.0, &lying, &STANCE, &SIT);
        // The driver damps for 5 s: the transition keeps restarting from where the robot is.
        for k in 0..5000 {
            let t = k as f64 * 1e-3;
            assert_eq!(m.motors_not_following(&cfg, t, &lying), Mode::StandUp);
        }
        m.motors_following();
        let mut target = [0.0; 3];
        let b = m.tick(&cfg, 5.001, &still(&lying), &mut target);
        assert!(b.gain_fraction < 0.01 && (target[2] - lying[2]).abs() < 1e-6, "starts again from the posture, at no gain: {b:?} {target:?}");
        // Standing when the driver damps: stand-up from the sagged posture.
        let mut standing = ModeMachine::<3>::new();
        standing.request(ModeRequest::StandUp, 0.0, &STANCE, &STANCE, &SIT);
        standing.tick(&cfg, 3.0, &still(&STANCE), &mut target);
        assert_eq!(standing.mode(), Mode::Stand);
        assert_eq!(standing.motors_not_following(&cfg, 3.1, &lying), Mode::StandUp);
        let mut damp = ModeMachine::<3>::new();
        assert_eq!(damp.motors_not_following(&cfg, 0.0, &lying), Mode::Damp);
    }

    #[test]
    fn stand_up_starts_where_the_robot_is_ramps_the_gains_and_ends_standing() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        let lying = [0.3, 1.2, -2.05];
        assert_eq!(m.request(ModeRequest::StandUp, 10.0, &lying, &STANCE, &SIT), Mode::StandUp);
        let mut q = [0.0; 3];
        let first = m.tick(&cfg, 10.0, &still(&lying), &mut q);
        assert_eq!(q, lying, "no jump: the first target is the measured posture");
        assert_eq!(first.gain_fraction, 0.0, "gains start from damping");
        let mid = m.tick(&cfg, 10.25, &still(&lying), &mut q);
        assert!((mid.gain_fraction - 0.5).abs() < 1e-12);
        let mut prev = q;
        for k in 1..=200 {
            m.tick(&cfg, 10.25 + k as f64 * 0.01, &still(&lying), &mut q);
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
        m.tick(&ModeConfig::default(), 5.0, &still(&q), &mut t);
        assert_eq!(m.request(ModeRequest::Walk, 5.0, &q, &STANCE, &SIT), Mode::Walk);
        assert_eq!(m.request(ModeRequest::Damp, 5.1, &q, &STANCE, &SIT), Mode::Damp);
    }

    #[test]
    fn sit_down_ends_in_damping() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        m.request(ModeRequest::StandUp, 0.0, &SIT, &STANCE, &SIT);
        let mut q = [0.0; 3];
        m.tick(&cfg, 3.0, &still(&SIT), &mut q);
        assert_eq!(m.request(ModeRequest::SitDown, 3.0, &STANCE, &STANCE, &SIT), Mode::SitDown);
        m.tick(&cfg, 6.0, &still(&STANCE), &mut q);
        assert_eq!(m.mode(), Mode::Damp);
        assert_eq!(q, SIT);
    }

    #[test]
    fn after_a_collapse_the_stand_up_settles_until_still_tucks_then_rises() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        let mut q = [0.0; 3];
        m.request(ModeRequest::StandUp, 0.0, &STANCE, &STANCE, &SIT);
        m.tick(&cfg, 3.0, &still(&STANCE), &mut q);
        assert_eq!(m.mode(), Mode::Stand);
        // The driver damps for 0.5 s while the robot sags, then is re-armed.
        let sagged = [0.2, -0.3, -2.3];
        for k in 0..=500 {
            m.motors_not_following(&cfg, 3.0 + k as f64 * 1e-3, &sagged);
        }
        m.motors_following();
        assert_eq!((m.mode(), m.phase()), (Mode::StandUp, StandUpPhase::Settle { still_since_s: None }));
        // Still falling: held where it is, at no gain, however long it takes.
        let falling = Measured { q: &sagged, max_joint_speed_rad_s: 2.0, body_rate_rad_s: 1.0, tilt_rad: 0.0 };
        for k in 1..=1000 {
            let b = m.tick(&cfg, 3.5 + k as f64 * 1e-3, &falling, &mut q);
            assert_eq!((b.gain_fraction, q), (0.0, sagged));
        }
        assert!(matches!(m.phase(), StandUpPhase::Settle { .. }), "not before it is still");
        // At rest: after settled_for_s the tuck starts from there and the gains ramp.
        let mut t = 4.5;
        while matches!(m.phase(), StandUpPhase::Settle { .. }) {
            t += 1e-3;
            m.tick(&cfg, t, &still(&sagged), &mut q);
        }
        assert!((t - 4.5 - cfg.settled_for_s).abs() < 2e-3, "tucked {:.3} s after coming to rest", t - 4.5);
        assert_eq!(m.phase(), StandUpPhase::Tuck);
        let (mut prev, mut rose_at) = (q, None);
        while m.mode() == Mode::StandUp {
            t += 1e-3;
            let b = m.tick(&cfg, t, &still(&q.clone()), &mut q);
            assert!(q.iter().zip(&prev).all(|(a, b)| (a - b).abs() < 0.01), "smooth targets at {t:.3}: {prev:?} to {q:?}");
            if m.phase() == StandUpPhase::Rise && rose_at.is_none() {
                rose_at = Some(t);
                assert!(q.iter().zip(SIT).all(|(a, b)| (a - b).abs() < 1e-9), "the rise starts from the sitting posture: {q:?}");
                assert_eq!(b.gain_fraction, 1.0, "the gains' ramp carried on from the tuck");
            }
            prev = q;
        }
        let rose_at = rose_at.expect("a rise");
        assert!((rose_at - (4.5 + cfg.settled_for_s) - cfg.tuck_duration_s).abs() < 3e-3, "tucked for {rose_at:.3}");
        assert_eq!(m.mode(), Mode::Stand);
        assert!(q.iter().zip(STANCE).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn motors_that_follow_again_within_the_recovery_delay_leave_a_plain_stand_up() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        let lying = [0.0, -0.87, -2.09];
        m.request(ModeRequest::StandUp, 0.0, &lying, &STANCE, &SIT);
        // A re-arm's bus latency: a few periods of damping.
        for k in 0..5 {
            m.motors_not_following(&cfg, k as f64 * 1e-3, &lying);
        }
        m.motors_following();
        assert_eq!(m.phase(), StandUpPhase::Rise);
        // Settle also ends after settle_max_s when the robot never comes to rest.
        for k in 0..=100 {
            m.motors_not_following(&cfg, 1.0 + k as f64 * 1e-3, &lying);
        }
        m.motors_following();
        let mut q = [0.0; 3];
        let shaking = Measured { q: &lying, max_joint_speed_rad_s: 1.0, body_rate_rad_s: 0.0, tilt_rad: 0.0 };
        m.tick(&cfg, 1.1 + cfg.settle_max_s - 1e-3, &shaking, &mut q);
        assert!(matches!(m.phase(), StandUpPhase::Settle { .. }));
        m.tick(&cfg, 1.1 + cfg.settle_max_s + 1e-3, &shaking, &mut q);
        assert_eq!(m.phase(), StandUpPhase::Tuck);
    }

    #[test]
    fn a_recovery_that_finds_the_robot_on_its_side_damps_instead_of_rising() {
        let cfg = ModeConfig::default();
        let mut m = ModeMachine::<3>::new();
        let lying = [0.0, -0.87, -2.09];
        m.request(ModeRequest::StandUp, 0.0, &lying, &STANCE, &SIT);
        for k in 0..=200 {
            m.motors_not_following(&cfg, k as f64 * 1e-3, &lying);
        }
        m.motors_following();
        let mut q = [0.0; 3];
        let on_its_side = Measured { tilt_rad: 1.1, ..still(&lying) };
        let mut t = 0.2;
        while m.mode() == Mode::StandUp && t < 1.0 {
            t += 1e-3;
            m.tick(&cfg, t, &on_its_side, &mut q);
        }
        assert_eq!(m.mode(), Mode::Damp, "damps once settled");
        assert!((t - 0.2 - cfg.settled_for_s).abs() < 2e-3);
    }
}
