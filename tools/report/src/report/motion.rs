//! Distance, duration and speed of the walk: the base's horizontal path from the first walking
//! tick to the end of the recording, true when ground truth is recorded, else estimated.

use serde::Serialize;

use crate::config::ReportConfig;
use crate::data::RunData;
use crate::stats::horizontal;

/// Whose base position a figure uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionSource {
    /// `sim/ground_truth`, the simulator's world frame.
    GroundTruth,
    /// `controller/estimator_state`, the estimator's world frame.
    Estimate,
}

/// The walk's extent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Motion {
    /// Whose positions.
    pub source: PositionSource,
    /// Tick time of the first walking tick, s.
    pub walk_start_s: f64,
    /// From the first walking tick to the last position, s.
    pub duration_s: f64,
    /// Horizontal path length, over positions `path_sample_period_s` apart, m.
    pub distance_m: f64,
    /// Horizontal distance from the first to the last position, m.
    pub displacement_m: f64,
    /// `distance_m / duration_s`, m/s; `None` for a walk of no duration.
    pub average_speed_m_s: Option<f64>,
    /// Base position at the first walking tick, world frame of `source`, m.
    pub start_world_m: [f64; 3],
    /// Base position at the end, m.
    pub end_world_m: [f64; 3],
}

/// (tick time, base position) samples.
pub(crate) type Path = Vec<(f64, [f64; 3])>;

/// The base positions of the best source, in time order.
pub(crate) fn base_path(data: &RunData) -> Option<(PositionSource, Path)> {
    if !data.truth.is_empty() {
        return Some((PositionSource::GroundTruth, data.truth.iter().map(|s| (s.t_s, s.sample.base_world_m)).collect()));
    }
    (!data.estimate.is_empty()).then(|| (PositionSource::Estimate, data.estimate.iter().map(|s| (s.t_s, s.sample.world_pose_base.position_m)).collect()))
}

/// Path length of `path` over points at least `period_s` apart (and the last point).
pub(crate) fn path_length(path: &[(f64, [f64; 3])], period_s: f64) -> f64 {
    let Some(&(mut t_kept, mut kept)) = path.first() else { return 0.0 };
    let mut length = 0.0;
    // Ticks are multiples of 1 ms in floating point: without the margin 0.2 - 0.1 falls short
    // of 0.1 and the next tick is taken instead.
    let period_s = period_s * (1.0 - 1e-6);
    for (i, &(t, p)) in path.iter().enumerate().skip(1) {
        if t - t_kept >= period_s || i + 1 == path.len() {
            length += horizontal(p, kept);
            (t_kept, kept) = (t, p);
        }
    }
    length
}

/// The walk's figures; `None` when the controller never walked or no base position is recorded
/// after it started.
pub(crate) fn motion(data: &RunData, config: &ReportConfig) -> Option<Motion> {
    let walk_start_s = data.first_walking()?.t_s;
    let (source, path) = base_path(data)?;
    let walk: Vec<(f64, [f64; 3])> = path.into_iter().filter(|(t, p)| *t >= walk_start_s && p.iter().all(|v| v.is_finite())).collect();
    let (first, last) = (walk.first()?, walk.last()?);
    let duration_s = last.0 - walk_start_s;
    let distance_m = path_length(&walk, config.path_sample_period_s);
    Some(Motion {
        source,
        walk_start_s,
        duration_s,
        distance_m,
        displacement_m: horizontal(last.1, first.1),
        average_speed_m_s: (duration_s > 0.0).then(|| distance_m / duration_s),
        start_world_m: first.1,
        end_world_m: last.1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sway_within_a_sample_period_does_not_add_to_the_path() {
        // 1 m along x over 1 s at 1 kHz, with 1 cm of lateral sway alternating every sample.
        let path: Vec<(f64, [f64; 3])> = (0..=1000).map(|i| (i as f64 * 1e-3, [i as f64 * 1e-3, if i % 2 == 0 { 0.0 } else { 0.01 }, 0.0])).collect();
        let raw = path_length(&path, 1e-9);
        let sampled = path_length(&path, 0.1);
        assert!(raw > 10.0, "every sample: {raw}");
        assert!((sampled - 1.0).abs() < 1e-3, "every 0.1 s: {sampled}");
        assert_eq!(path_length(&[], 0.1), 0.0);
    }
}
