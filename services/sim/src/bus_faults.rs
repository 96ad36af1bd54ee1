//! Bus fault injection: frames lost or corrupted at random, in both directions, for the
//! fault-injection suite (`[bus_faults]`, [`BusFaultsConfig`]).
//!
//! Each frame, command or reply, is dropped with `drop_rate` (it simply does not arrive) and
//! otherwise corrupted with `corrupt_rate`, the two drawn independently per frame. A corrupted
//! frame is what reaches software on a real CAN bus: a payload bit flip fails the CRC and the
//! controller discards the frame in hardware (a drop), so what gets through is a frame the
//! receiver's protocol layer can detect and refuse. The kinds, each refused and counted:
//! - a wrong data length code: `mit::decode_command` and `mit::decode_reply` refuse it (the
//!   sim's motors count `malformed`, the motor-driver `replies_malformed`);
//! - the extended-id flag: refused by both decoders likewise;
//! - commands only: an id of no motor on the frame's bus (the sim counts `unknown_id`). Not
//!   for replies: the driver matches a reply by its first data byte and never reads its CAN
//!   id, so a reply with another id would be taken as good.
//!
//! Deterministic: one ChaCha8 generator of its own, seeded with the sim's seed on a stream of
//! its own, so the same seed gives the same faults and turning faults on never changes the
//! sensor noise; two draws per frame whatever its fate, so the drops do not move with
//! `corrupt_rate`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::CanFrame;

use crate::config::BusFaultsConfig;

/// The stream of the seed the faults draw from (the sim's noise draws from stream 0).
const FAULT_STREAM: u64 = 1;

/// The standard (11-bit) CAN ids.
const STANDARD_IDS: u32 = 0x800;

/// Which way frames go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Command and special frames to the motors (`bus/can_tx`).
    Command,
    /// The motors' replies (`bus/can_rx`).
    Reply,
}

/// What the injector did since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BusFaultStats {
    /// Command frames dropped.
    pub dropped_commands: u64,
    /// Command frames corrupted.
    pub corrupted_commands: u64,
    /// Reply frames dropped.
    pub dropped_replies: u64,
    /// Reply frames corrupted.
    pub corrupted_replies: u64,
}

/// The injector.
#[derive(Clone, Debug)]
pub struct BusFaults {
    drop_rate: f64,
    corrupt_rate: f64,
    /// (bus, CAN id) of every motor, sorted: the ids a corrupted command must avoid.
    motor_ids: Vec<(u8, u32)>,
    rng: ChaCha8Rng,
    /// Counters.
    pub stats: BusFaultStats,
}

impl BusFaults {
    /// An injector with `config`'s rates, drawing from `seed`, on a bus of motors at
    /// `motor_ids` (bus, CAN id).
    pub fn new(config: &BusFaultsConfig, seed: u64, motor_ids: impl IntoIterator<Item = (u8, u32)>) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(FAULT_STREAM);
        let mut motor_ids: Vec<(u8, u32)> = motor_ids.into_iter().collect();
        motor_ids.sort_unstable();
        motor_ids.dedup();
        Self { drop_rate: config.drop_rate, corrupt_rate: config.corrupt_rate, motor_ids, rng, stats: BusFaultStats::default() }
    }

    /// Applies the faults to `frames` going `direction`, in place: dropped frames are removed,
    /// corrupted ones altered, the order kept. Nothing is drawn when both rates are zero.
    pub fn apply(&mut self, direction: Direction, frames: &mut Vec<CanFrame>) {
        if self.drop_rate <= 0.0 && self.corrupt_rate <= 0.0 {
            return;
        }
        frames.retain_mut(|f| {
            let (drop_u, corrupt_u): (f64, f64) = (self.rng.random(), self.rng.random());
            if drop_u < self.drop_rate {
                match direction {
                    Direction::Command => self.stats.dropped_commands += 1,
                    Direction::Reply => self.stats.dropped_replies += 1,
                }
                return false;
            }
            if corrupt_u < self.corrupt_rate {
                self.corrupt(direction, f);
            }
            true
        });
    }

    /// Turns `f` into a frame of one of the kinds its receiver refuses (module docs).
    fn corrupt(&mut self, direction: Direction, f: &mut CanFrame) {
        let kinds = match direction {
            Direction::Command => {
                self.stats.corrupted_commands += 1;
                3
            }
            Direction::Reply => {
                self.stats.corrupted_replies += 1;
                2
            }
        };
        match self.rng.random_range(0..kinds) {
            0 => {
                // Any classic length code (0 to 8) but the frame's own.
                let d = self.rng.random_range(0..8u8);
                f.dlc = if d >= f.dlc { d + 1 } else { d };
            }
            1 => f.extended = 1,
            _ => f.id = self.unknown_id(f.bus),
        }
    }

    /// A standard id no motor on `bus` has, uniformly among those.
    fn unknown_id(&mut self, bus: u8) -> u32 {
        let used = self.motor_ids.iter().filter(|&&(b, id)| b == bus && id < STANDARD_IDS).map(|&(_, id)| id);
        let free = STANDARD_IDS - used.clone().count() as u32;
        // The r-th free id: step over each used id at or below it (they come sorted).
        let mut id = self.rng.random_range(0..free);
        for u in used {
            if u <= id {
                id += 1;
            }
        }
        id
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::{Measured, MotorBus, SimMotor};
    use cairn_bus_protocol::actuator::{Actuator, WireSide};
    use cairn_bus_protocol::mit::{self, MitCommand, MitReply, MitScale, MitSpecial};

    const S: MitScale = MitScale::MINI_CHEETAH;
    /// Motors 1 to 6 on bus 0 and 1 to 6 on bus 1, as LLAMA's.
    const IDS: [(u8, u32); 12] = [(0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (0, 6), (1, 1), (1, 2), (1, 3), (1, 4), (1, 5), (1, 6)];

    fn faults(drop_rate: f64, corrupt_rate: f64, seed: u64) -> BusFaults {
        BusFaults::new(&BusFaultsConfig { drop_rate, corrupt_rate, start_s: 0.0, stop_s: 0.0 }, seed, IDS)
    }

    /// `periods` periods of one command (or, every tenth, an enter frame) per motor.
    fn commands(periods: usize) -> Vec<CanFrame> {
        let c = MitCommand { position_rad: 0.3, velocity_rad_s: 0.0, kp_nm_per_rad: 50.0, kd_nms_per_rad: 1.0, torque_nm: 2.0 };
        (0..periods)
            .flat_map(|k| IDS.map(move |(bus, id)| if k % 10 == 0 { mit::encode_special(bus, id, MitSpecial::EnterMotorMode) } else { mit::encode_command(&S, bus, id, &c) }))
            .map(Result::unwrap)
            .collect()
    }

    fn replies(periods: usize) -> Vec<CanFrame> {
        let r = |id: u32| MitReply { motor_id: id as u8, position_rad: 0.1, velocity_rad_s: -1.0, torque_nm: 3.0 };
        (0..periods).flat_map(|_| IDS.map(|(bus, id)| mit::encode_reply(&S, bus, 0, &r(id)).unwrap())).collect()
    }

    #[test]
    fn zero_rates_pass_every_frame_untouched() {
        let mut f = faults(0.0, 0.0, 1);
        let (mut c, mut r) = (commands(100), replies(100));
        f.apply(Direction::Command, &mut c);
        f.apply(Direction::Reply, &mut r);
        assert_eq!((c, r), (commands(100), replies(100)));
        assert_eq!(f.stats, BusFaultStats::default());
    }

    #[test]
    fn a_drop_rate_of_one_drops_every_frame_both_ways() {
        let mut f = faults(1.0, 1.0, 1);
        let (mut c, mut r) = (commands(10), replies(10));
        f.apply(Direction::Command, &mut c);
        f.apply(Direction::Reply, &mut r);
        assert!(c.is_empty() && r.is_empty());
        assert_eq!(f.stats, BusFaultStats { dropped_commands: 120, corrupted_commands: 0, dropped_replies: 120, corrupted_replies: 0 });
    }

    #[test]
    fn every_corrupted_command_is_refused_and_counted_by_the_motors() {
        let mut f = faults(0.0, 1.0, 3);
        let mut c = commands(1000);
        f.apply(Direction::Command, &mut c);
        assert_eq!((c.len(), f.stats.corrupted_commands), (12_000, 12_000));
        let wire = IDS.map(|(bus, id)| SimMotor::new(Actuator::new("j", bus, id as u8, 1.0, 1.0, S, WireSide::Joint)));
        let mut motors = MotorBus::new(wire.to_vec(), 0, 50);
        let rest = [Measured { position_rad: 0.0, velocity_rad_s: 0.0, torque_nm: 0.0 }; 12];
        let mut answers = Vec::new();
        motors.deliver(&c, &rest, &mut answers);
        let s = motors.stats;
        assert_eq!((s.accepted, s.replies, s.malformed + s.unknown_id), (0, 0, 12_000), "{s:?}");
        // All three kinds occur: wrong length and extended id are malformed, a stranger's id unknown.
        assert!(s.unknown_id > 3000 && s.malformed > 7000, "{s:?}");
        assert!(c.iter().any(|f| f.extended != 0) && c.iter().any(|f| f.dlc != 8));
    }

    #[test]
    fn every_corrupted_reply_is_refused_by_the_drivers_decoder() {
        let mut f = faults(0.0, 1.0, 4);
        let mut r = replies(1000);
        f.apply(Direction::Reply, &mut r);
        assert_eq!((r.len(), f.stats.corrupted_replies), (12_000, 12_000));
        for (frame, good) in r.iter().zip(replies(1000)) {
            assert!(mit::decode_reply(&S, frame).is_err(), "accepted {frame:?}");
            // The driver finds the motor by bus and first byte, then refuses it (malformed).
            assert_eq!((frame.bus, frame.data, frame.id), (good.bus, good.data, good.id));
        }
        assert!(r.iter().any(|f| f.extended != 0) && r.iter().any(|f| f.dlc != 6));
    }

    #[test]
    fn the_same_seed_gives_the_same_faults_and_another_seed_others() {
        let run = |seed| {
            let mut f = faults(0.1, 0.1, seed);
            let (mut c, mut r) = (commands(200), replies(200));
            f.apply(Direction::Command, &mut c);
            f.apply(Direction::Reply, &mut r);
            (c, r, f.stats)
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn the_dropped_and_corrupted_fractions_match_the_rates() {
        let n = 120_000.0;
        for rate in [0.01, 0.1] {
            let mut f = faults(rate, rate, 11);
            let mut c = commands(10_000);
            f.apply(Direction::Command, &mut c);
            let dropped = f.stats.dropped_commands as f64 / n;
            let corrupted = f.stats.corrupted_commands as f64 / n;
            // Five standard deviations of a binomial fraction over 120 000 frames.
            let tol = 5.0 * (rate * (1.0 - rate) / n).sqrt();
            assert!((dropped - rate).abs() < tol, "rate {rate}: dropped {dropped}");
            // Corruption is drawn only for frames that arrive.
            assert!((corrupted - rate * (1.0 - rate)).abs() < tol, "rate {rate}: corrupted {corrupted}");
            assert_eq!(c.len() as u64, 120_000 - f.stats.dropped_commands);
        }
    }

    #[test]
    fn an_unknown_id_is_never_a_motors_on_that_bus() {
        let mut f = BusFaults::new(&BusFaultsConfig { drop_rate: 0.0, corrupt_rate: 1.0, start_s: 0.0, stop_s: 0.0 }, 1, (0..0x7FF).map(|id| (0u8, id)));
        // Bus 0 has every id but 0x7FF: the only free one.
        for _ in 0..100 {
            assert_eq!(f.unknown_id(0), 0x7FF);
        }
        assert!((0..1000).map(|_| f.unknown_id(1)).any(|id| id < 0x7FF), "bus 1 has every id free");
    }
}
