//! Per perceived region: which truth faces it lies on, its area over gaps (and over gaps
//! between two faces it touches), and whether it is spurious.

use std::collections::HashMap;

use super::geometry::{RegionGeom, Sample};
use super::report::RegionRow;
use super::EvalConfig;

/// Grid directions walked from a gap sample, each both ways: x, y and the two diagonals.
const DIRECTIONS: [(i64, i64); 4] = [(1, 0), (0, 1), (1, 1), (1, -1)];

/// The row of perceived region `index`.
pub(super) fn evaluate_region(index: usize, r: &RegionGeom, truth: &[RegionGeom], config: &EvalConfig) -> RegionRow {
    let (samples, step) = r.samples(config.grid_m, 0.0, config.max_samples);
    let cell_m2 = step * step;
    let labels: HashMap<(i64, i64), Option<usize>> = samples.iter().map(|s| (s.cell, face_under(s, truth, config.match_distance_m, config.unresolved_gap_m / 2.0))).collect();
    let mut on_face = vec![0usize; truth.len()];
    for f in labels.values().flatten() {
        on_face[*f] += 1;
    }
    let touches: Vec<usize> = (0..truth.len()).filter(|&f| on_face[f] as f64 * cell_m2 >= config.touch_area_m2).collect();
    let gap: Vec<&Sample> = samples.iter().filter(|s| labels.get(&s.cell).is_some_and(Option::is_none)).collect();
    let reach = (config.gap_search_m / step).ceil() as i64;
    // Count gap samples between two touched faces, by pair.
    let mut pairs: HashMap<(usize, usize), usize> = HashMap::new();
    for s in &gap {
        if let Some(pair) = between(s.cell, &labels, &touches, reach) {
            *pairs.entry(pair).or_default() += 1;
        }
    }
    let between_count: usize = pairs.values().sum();
    // The pair with the most samples (lowest indices on a tie), for the report.
    let pair = pairs.iter().max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0))).map(|(&(a, b), _)| (truth[a].id, truth[b].id));
    let total = samples.len();
    let gap_fraction = if total == 0 { 0.0 } else { gap.len() as f64 / total as f64 };
    let gap_between_area_m2 = between_count as f64 * cell_m2;
    RegionRow {
        index,
        id: r.id,
        area_m2: total as f64 * cell_m2,
        tilt_deg: r.tilt_deg(),
        touches: touches.iter().map(|&f| truth[f].id).collect(),
        on_face_fraction: if total == 0 { 0.0 } else { 1.0 - gap_fraction },
        gap_area_m2: gap.len() as f64 * cell_m2,
        gap_between_area_m2,
        gap_between: pair,
        spans_gap: gap_between_area_m2 > config.max_gap_area_m2,
        spurious: total > 0 && gap_fraction > config.spurious_fraction,
    }
}

/// The truth face within `tol` vertically of the sample (the nearest), its polygons grown by
/// `grow_m`, if any.
fn face_under(s: &Sample, truth: &[RegionGeom], tol: f64, grow_m: f64) -> Option<usize> {
    truth
        .iter()
        .enumerate()
        .filter_map(|(j, f)| f.grown_surface_z(s.world.x, s.world.y, grow_m).map(|z| (j, (z - s.world.z).abs())))
        .filter(|&(_, d)| d <= tol)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(j, _)| j)
}

/// The two touched faces a gap cell lies between, ordered: walking the region's grid from it
/// both ways along one direction meets a different touched face on each side within `reach`
/// cells (leaving the region, or meeting an untouched face, ends a walk).
fn between(cell: (i64, i64), labels: &HashMap<(i64, i64), Option<usize>>, touches: &[usize], reach: i64) -> Option<(usize, usize)> {
    let walk = |d: (i64, i64)| {
        for k in 1..=reach {
            match labels.get(&(cell.0 + k * d.0, cell.1 + k * d.1)) {
                None => return None,
                Some(None) => continue,
                Some(Some(f)) => return touches.contains(f).then_some(*f),
            }
        }
        None
    };
    DIRECTIONS.iter().find_map(|&(dx, dy)| match (walk((dx, dy)), walk((-dx, -dy))) {
        (Some(a), Some(b)) if a != b => Some((a.min(b), a.max(b))),
        _ => None,
    })
}
