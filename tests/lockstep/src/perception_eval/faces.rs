//! Per truth face: the matched perceived region, its normal and height errors, and coverage.

use super::geometry::{RegionGeom, Sample};
use super::report::{FaceMatch, FaceRow};
use super::EvalConfig;

/// One row per truth face large enough to judge, and how many were too small.
pub(super) fn evaluate_faces(perceived: &[RegionGeom], truth: &[RegionGeom], observed: &dyn Fn([f64; 3]) -> bool, config: &EvalConfig) -> (Vec<FaceRow>, usize) {
    let mut rows = Vec::new();
    let mut small = 0;
    for (index, face) in truth.iter().enumerate() {
        let min_side_m = face.min_side_m();
        if min_side_m < config.min_face_side_m {
            small += 1;
            continue;
        }
        let ground = config.ground_id == Some(face.id);
        let grid = if ground { config.ground_grid_m } else { config.grid_m };
        let (samples, step) = face.samples(grid, config.inset_m, config.max_samples);
        let samples: Vec<Sample> = samples.into_iter().filter(|s| !buried(s, index, truth, config)).collect();
        let seen: Vec<bool> = samples.iter().map(|s| observed([s.world.x, s.world.y, s.world.z])).collect();
        rows.push(face_row(index, face, ground, min_side_m, &samples, &seen, step * step, perceived, config));
    }
    (rows, small)
}

/// True when another truth face lies above the sample (by `buried_above_m`), at it
/// or within the inset of it: the ground under a box, and the ground along a box's foot.
fn buried(s: &Sample, index: usize, truth: &[RegionGeom], config: &EvalConfig) -> bool {
    let d = config.inset_m;
    let offsets = [(0.0, 0.0), (d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d)];
    truth.iter().enumerate().any(|(j, other)| {
        j != index && offsets.iter().any(|(dx, dy)| other.surface_z(s.world.x + dx, s.world.y + dy).is_some_and(|z| z > s.world.z + config.buried_above_m))
    })
}

/// Vertical distance of region `r`'s surface from the sample, when `r` covers its x-y.
fn surface_gap(r: &RegionGeom, s: &Sample) -> Option<f64> {
    r.surface_z(s.world.x, s.world.y).map(|z| (z - s.world.z).abs())
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

#[allow(clippy::too_many_arguments)]
fn face_row(index: usize, face: &RegionGeom, ground: bool, min_side_m: f64, samples: &[Sample], seen: &[bool], cell_m2: f64, perceived: &[RegionGeom], config: &EvalConfig) -> FaceRow {
    let on = |r: &RegionGeom, s: &Sample, tol: f64| surface_gap(r, s).is_some_and(|d| d <= tol);
    // The region on the most samples; the first such in order on a tie.
    let best = perceived
        .iter()
        .enumerate()
        .map(|(i, r)| (i, samples.iter().filter(|s| on(r, s, config.match_distance_m)).count()))
        .filter(|&(_, n)| n > 0)
        .fold(None, |acc: Option<(usize, usize)>, (i, n)| if acc.is_none_or(|(_, m)| n > m) { Some((i, n)) } else { acc });
    let observed_samples = seen.iter().filter(|&&v| v).count();
    let count = |hit: &dyn Fn(&Sample) -> bool, only_seen: bool| samples.iter().zip(seen).filter(|(s, &v)| (!only_seen || v) && hit(s)).count();
    let any = |s: &Sample| perceived.iter().any(|r| on(r, s, config.any_region_distance_m));
    let coverage_any = ratio(count(&any, false), samples.len());
    let coverage_any_observed = ratio(count(&any, true), observed_samples);
    let (matched, coverage, coverage_observed) = match best {
        Some((i, overlap)) => {
            let r = &perceived[i];
            let hit = |s: &Sample| on(r, s, config.match_distance_m);
            let (mean, max) = height_errors(r, samples);
            let m = FaceMatch { index: i, id: r.id, overlap_m2: overlap as f64 * cell_m2, normal_error_deg: face.angle_to_deg(r), height_error_m: mean, height_error_max_m: max };
            (Some(m), ratio(overlap, samples.len()), ratio(count(&hit, true), observed_samples))
        }
        None => (None, 0.0, 0.0),
    };
    FaceRow {
        index,
        id: face.id,
        ground,
        min_side_m,
        samples: samples.len(),
        area_m2: samples.len() as f64 * cell_m2,
        observed_samples,
        observed_area_m2: observed_samples as f64 * cell_m2,
        matched,
        coverage,
        coverage_observed,
        coverage_any,
        coverage_any_observed,
    }
}

/// |mean| and largest |vertical difference| between `r`'s plane and the face's samples, m:
/// the mean is the difference at the samples' centroid (the difference of two planes is
/// linear in x-y). Infinite for a vertical region; zero over no samples.
fn height_errors(r: &RegionGeom, samples: &[Sample]) -> (f64, f64) {
    if samples.is_empty() {
        return (0.0, 0.0);
    }
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    for s in samples {
        let Some(z) = r.plane_z(s.world.x, s.world.y) else {
            return (f64::INFINITY, f64::INFINITY);
        };
        let dz = z - s.world.z;
        sum += dz;
        max = max.max(dz.abs());
    }
    ((sum / samples.len() as f64).abs(), max)
}
