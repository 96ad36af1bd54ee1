//! Control tick timing from `controller/status`: compute time per tick, the period between
//! consecutive status stamps (wall `CLOCK_MONOTONIC`: in lockstep the simulator's pace), overruns
//! and QP failures.

use serde::Serialize;

use super::steps::per_writer_total;
use crate::data::RunData;
use crate::stats::Spread;

/// Tick timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TickTiming {
    /// Status samples.
    pub ticks: usize,
    /// `tick_compute_ns` per tick, s.
    pub compute: Option<Spread>,
    /// Differences of consecutive status header stamps of one writer with consecutive sequence
    /// numbers (a lost sample or a restart is not a period), s.
    pub period: Option<Spread>,
    /// Overruns: the last count of each controller instance, summed.
    pub overruns: u64,
    /// Ticks whose QP ended primal or dual infeasible, at its iteration limit or in numerical
    /// trouble (`qp_status` 3-6).
    pub qp_failures: u64,
}

pub(crate) fn timing(data: &RunData) -> Option<TickTiming> {
    if data.status.is_empty() {
        return None;
    }
    let compute = Spread::of(data.status.iter().map(|s| s.sample.tick_compute_ns as f64 * 1e-9));
    let period = Spread::of(data.status.windows(2).filter_map(|w| {
        let (a, b) = (&w[0].sample.header, &w[1].sample.header);
        (a.writer_id == b.writer_id && b.seq == a.seq + 1 && b.stamp_ns >= a.stamp_ns).then(|| (b.stamp_ns - a.stamp_ns) as f64 * 1e-9)
    }));
    Some(TickTiming {
        ticks: data.status.len(),
        compute,
        period,
        overruns: per_writer_total(data, |s| s.overruns),
        qp_failures: data.status.iter().filter(|s| (3..=6).contains(&s.sample.qp_status)).count() as u64,
    })
}
