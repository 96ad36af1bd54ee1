//! Tick statistics: period and compute time of a loop, as median, p99 and max, plus overruns.
//!
//! Samples go into fixed ring buffers sized at construction; [`TickStats::summary`] sorts into
//! a scratch buffer also allocated at construction, so neither recording nor summarising
//! allocates inside the loop.

/// Median, p99 and max of one quantity, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Percentiles {
    /// Samples summarised.
    pub count: usize,
    /// Median, ns.
    pub median_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// Largest, ns.
    pub max_ns: u64,
}

impl Percentiles {
    /// Summarises `values` by sorting them in place.
    pub fn of(values: &mut [u64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        values.sort_unstable();
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Self { count: values.len(), median_ns: at(0.5), p99_ns: at(0.99), max_ns: values[values.len() - 1] }
    }
}

/// Summary of a loop's recent ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct TickSummary {
    /// Time between successive ticks.
    pub period: Percentiles,
    /// Time spent computing in a tick.
    pub compute: Percentiles,
    /// Ticks whose compute time exceeded the nominal period, since start.
    pub overruns: u64,
}

/// Rolling record of a loop's period and compute time.
#[derive(Debug, Clone)]
pub struct TickStats {
    nominal_period_ns: u64,
    periods: Vec<u64>,
    computes: Vec<u64>,
    scratch: Vec<u64>,
    next: usize,
    filled: usize,
    last_start_ns: Option<u64>,
    overruns: u64,
}

impl TickStats {
    /// Keeps the last `window` ticks of a loop with period `nominal_period_ns`.
    pub fn new(nominal_period_ns: u64, window: usize) -> Self {
        let window = window.max(1);
        Self {
            nominal_period_ns,
            periods: vec![0; window],
            computes: vec![0; window],
            scratch: Vec::with_capacity(window),
            next: 0,
            filled: 0,
            last_start_ns: None,
            overruns: 0,
        }
    }

    /// Records one tick that started at `start_ns` and finished its work at `end_ns`.
    pub fn record(&mut self, start_ns: u64, end_ns: u64) {
        let compute = end_ns.saturating_sub(start_ns);
        let period = self.last_start_ns.map(|s| start_ns.saturating_sub(s)).unwrap_or(self.nominal_period_ns);
        self.last_start_ns = Some(start_ns);
        if compute > self.nominal_period_ns {
            self.overruns += 1;
        }
        self.periods[self.next] = period;
        self.computes[self.next] = compute;
        self.next = (self.next + 1) % self.periods.len();
        self.filled = (self.filled + 1).min(self.periods.len());
    }

    /// Overruns since start.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Summary of the ticks in the window.
    pub fn summary(&mut self) -> TickSummary {
        let n = self.filled;
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.periods[..n]);
        let period = Percentiles::of(&mut self.scratch);
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.computes[..n]);
        let compute = Percentiles::of(&mut self.scratch);
        TickSummary { period, compute, overruns: self.overruns }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_series() {
        let mut v: Vec<u64> = (1..=100).rev().collect();
        let p = Percentiles::of(&mut v);
        assert_eq!((p.count, p.median_ns, p.p99_ns, p.max_ns), (100, 51, 99, 100));
        assert_eq!(Percentiles::of(&mut []), Percentiles::default());
    }

    #[test]
    fn tick_stats_keep_a_window_and_count_overruns() {
        let mut s = TickStats::new(1000, 4);
        for i in 0..10u64 {
            let start = i * 1000;
            s.record(start, start + if i == 9 { 1500 } else { 100 });
        }
        let sum = s.summary();
        assert_eq!(sum.compute.count, 4);
        assert_eq!(sum.compute.max_ns, 1500);
        assert_eq!(sum.period.median_ns, 1000);
        assert_eq!(sum.overruns, 1);
    }
}
