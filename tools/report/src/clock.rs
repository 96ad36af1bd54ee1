//! The run's time axis: controller ticks.
//!
//! Header stamps are `CLOCK_MONOTONIC` publish times: wall time. In a lockstep simulation the
//! controller runs one tick per joint-state sample however fast or slow the simulator is, and
//! plans count ticks (`clock = "ticks"`), so wall time is not the run's time there. The tick
//! clock is: the controller status's sequence number times the status channel's nominal period
//! (1 ms), from the first status sample. A lost status sample leaves its slot (the sequence
//! jumps), and a controller restart (a new writer id, or the sequence going back) continues the
//! clock by the wall time between the two writers. On the robot, and a simulator in real time,
//! tick time equals wall time since the first status sample; in lockstep it equals simulated
//! time.
//!
//! Samples of other channels are placed on the tick clock through their header stamp,
//! interpolated between the status samples around it (beyond them: wall seconds from the
//! nearest one). Without any status sample the clock is wall seconds from the recording's first
//! stamp.

/// Maps `CLOCK_MONOTONIC` stamps to tick time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickClock {
    /// (stamp ns, tick time s), sorted by stamp, tick time non-decreasing.
    knots: Vec<(u64, f64)>,
    /// Stamp at tick time 0 when there are no knots.
    origin_ns: u64,
}

fn secs(a: u64, b: u64) -> f64 {
    // Signed difference in seconds without overflowing on u64 stamps.
    if a >= b {
        (a - b) as f64 * 1e-9
    } else {
        -((b - a) as f64 * 1e-9)
    }
}

impl TickClock {
    /// The clock of status samples `(stamp_ns, seq, writer_id)` in file order, `period_s` apart
    /// per sequence number; `fallback_origin_ns` is tick 0 when there are none.
    pub fn from_ticks(ticks: impl IntoIterator<Item = (u64, u64, u64)>, period_s: f64, fallback_origin_ns: Option<u64>) -> Self {
        let mut knots: Vec<(u64, f64)> = Vec::new();
        // (writer, first seq of the segment, tick time of the segment's first sample)
        let mut segment: Option<(u64, u64, f64)> = None;
        let mut last: Option<(u64, u64, f64)> = None; // (stamp, seq, tick)
        for (stamp, seq, writer) in ticks {
            let t = match (segment, last) {
                (Some((w, seq0, t0)), Some((_, last_seq, _))) if w == writer && seq > last_seq => t0 + (seq - seq0) as f64 * period_s,
                (_, Some((last_stamp, _, last_t))) => {
                    // A new writer: continue by the wall time since the last sample, at least a period.
                    let t = last_t + secs(stamp, last_stamp).max(period_s);
                    segment = Some((writer, seq, t));
                    t
                }
                (_, None) => {
                    segment = Some((writer, seq, 0.0));
                    0.0
                }
            };
            last = Some((stamp, seq, t));
            knots.push((stamp, t));
        }
        knots.sort_by_key(|k| k.0);
        let mut running = f64::NEG_INFINITY;
        for k in &mut knots {
            running = running.max(k.1);
            k.1 = running;
        }
        Self { knots, origin_ns: fallback_origin_ns.unwrap_or(0) }
    }

    /// Tick time of a sample stamped `stamp_ns`, s.
    pub fn at(&self, stamp_ns: u64) -> f64 {
        let (Some(first), Some(last)) = (self.knots.first(), self.knots.last()) else {
            return secs(stamp_ns, self.origin_ns);
        };
        if stamp_ns <= first.0 {
            return first.1 + secs(stamp_ns, first.0);
        }
        if stamp_ns >= last.0 {
            return last.1 + secs(stamp_ns, last.0);
        }
        let i = self.knots.partition_point(|k| k.0 <= stamp_ns);
        let (a, b) = (self.knots[i - 1], self.knots[i]);
        let span = secs(b.0, a.0);
        if span <= 0.0 {
            return a.1;
        }
        a.1 + (b.1 - a.1) * secs(stamp_ns, a.0) / span
    }

    /// Whether the clock comes from status samples (else it is wall time).
    pub fn is_ticks(&self) -> bool {
        !self.knots.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_count_sequence_numbers_not_wall_time() {
        // A lockstep run twice slower than real time: 2 ms of wall time per 1 ms tick; seq 4 lost.
        let ticks = [(1_000_000, 1, 9), (3_000_000, 2, 9), (5_000_000, 3, 9), (9_000_000, 5, 9)];
        let c = TickClock::from_ticks(ticks, 0.001, None);
        assert!((c.at(5_000_000) - 0.002).abs() < 1e-12);
        assert!((c.at(9_000_000) - 0.004).abs() < 1e-12, "a lost sample keeps its slot");
        assert!((c.at(4_000_000) - 0.0015).abs() < 1e-12, "between two ticks: interpolated");
        assert!((c.at(10_000_000) - 0.005).abs() < 1e-12, "after the last: wall seconds");
        assert!((c.at(0) + 0.001).abs() < 1e-12, "before the first: wall seconds, negative");
    }

    #[test]
    fn a_restarted_controller_continues_the_clock_by_the_wall_gap() {
        let ticks = [(1_000_000, 1, 1), (2_000_000, 2, 1), (502_000_000, 1, 2), (503_000_000, 2, 2)];
        let c = TickClock::from_ticks(ticks, 0.001, None);
        assert!((c.at(502_000_000) - 0.501).abs() < 1e-9);
        assert!((c.at(503_000_000) - 0.502).abs() < 1e-9);
    }

    #[test]
    fn without_status_it_is_wall_time_from_the_origin() {
        let c = TickClock::from_ticks([], 0.001, Some(2_000_000_000));
        assert!(!c.is_ticks());
        assert!((c.at(3_500_000_000) - 1.5).abs() < 1e-12);
    }
}
