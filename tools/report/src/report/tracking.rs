//! How well the controller tracks its DCM reference, and how far the state estimate drifts from
//! ground truth.
//!
//! DCM: the horizontal distance from `dcm_reference_world_m` to `dcm_estimate_world_m`, over the
//! ticks the controller balances (mode stand or walk: before, the reference is not driven).
//!
//! Drift: each estimate is paired with the ground-truth sample nearest its header stamp (within
//! `pairing_tolerance_s`), from the first walking tick on (the first balancing tick when it never
//! walked). Drift at a pair is the change of (estimate minus truth) since the first pair, so a
//! constant offset between the estimator's and the simulator's world frames is not drift (a yaw
//! between the frames is not removed: it would show as drift growing with distance).

use serde::Serialize;
use shared_types::OperatorModeKind;

use crate::config::ReportConfig;
use crate::data::RunData;
use crate::stats::rms;

/// DCM tracking.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DcmTracking {
    /// RMS of the horizontal reference-minus-estimate distance, m.
    pub rms_m: f64,
    /// Largest such distance, m.
    pub max_m: f64,
    /// Ticks it is over.
    pub ticks: usize,
}

/// Estimator drift against ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Drift {
    /// Horizontal drift at the last pair, m.
    pub horizontal_end_m: f64,
    /// Largest horizontal drift, m.
    pub horizontal_max_m: f64,
    /// |vertical drift| at the last pair, m.
    pub vertical_end_m: f64,
    /// Largest |vertical drift|, m.
    pub vertical_max_m: f64,
    /// Estimate and truth samples paired.
    pub pairs: usize,
}

pub(crate) fn dcm(data: &RunData) -> Option<DcmTracking> {
    let balancing = [OperatorModeKind::Stand.code(), OperatorModeKind::Walk.code()];
    let errors: Vec<f64> = data
        .status
        .iter()
        .filter(|s| balancing.contains(&s.sample.mode))
        .map(|s| {
            let (r, e) = (s.sample.dcm_reference_world_m, s.sample.dcm_estimate_world_m);
            (r[0] - e[0]).hypot(r[1] - e[1])
        })
        .filter(|e| e.is_finite())
        .collect();
    Some(DcmTracking { rms_m: rms(errors.iter().copied())?, max_m: errors.iter().copied().fold(0.0, f64::max), ticks: errors.len() })
}

pub(crate) fn drift(data: &RunData, config: &ReportConfig) -> Option<Drift> {
    let pairs = data.pairs(config.pairing_tolerance_s);
    let (_, e0, t0) = *pairs.first()?;
    let mut d = Drift { horizontal_end_m: 0.0, horizontal_max_m: 0.0, vertical_end_m: 0.0, vertical_max_m: 0.0, pairs: pairs.len() };
    for (_, e, t) in &pairs {
        let delta: [f64; 3] = std::array::from_fn(|k| (e[k] - t[k]) - (e0[k] - t0[k]));
        let (h, v) = (delta[0].hypot(delta[1]), delta[2].abs());
        if !(h.is_finite() && v.is_finite()) {
            continue;
        }
        d.horizontal_end_m = h;
        d.vertical_end_m = v;
        d.horizontal_max_m = d.horizontal_max_m.max(h);
        d.vertical_max_m = d.vertical_max_m.max(v);
    }
    Some(d)
}
