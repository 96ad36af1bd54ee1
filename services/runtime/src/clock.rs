//! Monotonic time and the periodic loop on an absolute clock.
//!
//! [`PeriodicTimer`] sleeps with `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` until the next
//! multiple of its period, so a loop's phase never drifts with its compute time, and a late tick
//! is counted as an overrun and re-phased instead of bursting to catch up.

/// `CLOCK_MONOTONIC` now, ns. Every sample stamp uses this clock.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC is always available on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until the absolute monotonic time `deadline_ns`; returns early only on a signal.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec { tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t, tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long };
    // SAFETY: `ts` is valid; a null remainder is allowed with TIMER_ABSTIME.
    unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, core::ptr::null_mut()) };
}

/// A tick of a [`PeriodicTimer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// The deadline this tick was scheduled for, ns.
    pub scheduled_ns: u64,
    /// When the loop woke, ns.
    pub woke_ns: u64,
    /// Periods skipped because the previous tick ran late (0 normally).
    pub missed: u64,
}

/// A periodic loop on the absolute monotonic clock.
#[derive(Debug, Clone)]
pub struct PeriodicTimer {
    period_ns: u64,
    next_ns: u64,
    overruns: u64,
}

impl PeriodicTimer {
    /// A timer whose first tick is one period from now.
    pub fn new(period_ns: u64) -> Self {
        let period_ns = period_ns.max(1);
        Self { period_ns, next_ns: monotonic_ns() + period_ns, overruns: 0 }
    }

    /// A timer at `rate_hz`.
    pub fn from_rate_hz(rate_hz: f64) -> Self {
        Self::new((1e9 / rate_hz).round() as u64)
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Ticks that started a whole period or more late.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Sleeps until the next tick and returns it.
    pub fn wait(&mut self) -> Tick {
        let scheduled = self.next_ns;
        sleep_until_ns(scheduled);
        let woke = monotonic_ns();
        self.advance(scheduled, woke)
    }

    /// Schedules the tick after the one at `scheduled` that woke at `woke`: the next multiple of
    /// the period, skipping (and counting) those already past.
    fn advance(&mut self, scheduled: u64, woke: u64) -> Tick {
        let late_periods = woke.saturating_sub(scheduled) / self.period_ns;
        if late_periods > 0 {
            self.overruns += 1;
        }
        self.next_ns = scheduled + (late_periods + 1) * self.period_ns;
        Tick { scheduled_ns: scheduled, woke_ns: woke, missed: late_periods }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_tick_is_counted_and_rephased_instead_of_bursting() {
        let mut t = PeriodicTimer { period_ns: 1000, next_ns: 10_000, overruns: 0 };
        let tick = t.advance(10_000, 10_100);
        assert_eq!((tick.missed, t.next_ns, t.overruns), (0, 11_000, 0));
        let tick = t.advance(11_000, 13_500);
        assert_eq!((tick.missed, t.next_ns, t.overruns), (2, 14_000, 1));
    }

    #[test]
    fn the_timer_keeps_its_phase() {
        let mut t = PeriodicTimer::new(1_000_000);
        let first = t.wait();
        let second = t.wait();
        // The second tick is scheduled after the periods the first one overran, if any.
        assert_eq!(second.scheduled_ns - first.scheduled_ns, 1_000_000 * (1 + first.missed));
        assert!(second.woke_ns >= second.scheduled_ns);
    }
}
