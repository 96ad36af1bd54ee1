//! A recorded cloud through the pipeline once, offline (`cairn segment`, the real-cloud tests).
//!
//! Owns the chunking only: a file's points, in the cloud's own frame (the world here) and all
//! seen from one sensor pose, are cut into sweeps of at most `shared_types::MAX_POINTS` (what
//! a sample holds, and what [`Perception::process`] accepts) and processed in file order,
//! unordered (files keep no scan order, so the mixed-return test is skipped) and without a
//! robot body to cut out. The sensor pose places nothing: the points stay where the file has
//! them; it says where they were seen from (the range filter's distances, the side normals
//! face, the cells out of range).

use nalgebra::{Isometry3, Point3};
use shared_types::MAX_POINTS;

use crate::pipeline::{Perception, Sweep, SweepError, SweepReport};

/// Why a cloud could not be processed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OfflineError {
    /// The cloud has no points.
    #[error("the cloud has no points")]
    Empty,
    /// A chunk was refused (a non-finite point, a bad pose).
    #[error("chunk {chunk} (points {first}..{end}): {source}")]
    Sweep {
        /// The chunk, from 0.
        chunk: usize,
        /// Index of its first point in the cloud.
        first: usize,
        /// One past its last point.
        end: usize,
        /// What the pipeline said.
        source: SweepError,
    },
}

/// How many sweeps `points` take: `ceil(points / MAX_POINTS)`.
pub fn chunk_count(points: usize) -> usize {
    points.div_ceil(MAX_POINTS)
}

/// Processes `points_world_m` (x, y, z in the cloud's frame, m) as sweeps seen from
/// `world_pose_sensor`, in chunks of at most `MAX_POINTS`; `on_chunk(chunk, of)` is called
/// before each (progress for a long run). Returns each chunk's report. The first refused chunk
/// ends the run; the chunks before it stay integrated.
pub fn process_cloud(perception: &mut Perception, points_world_m: &[[f32; 3]], world_pose_sensor: &Isometry3<f64>, mut on_chunk: impl FnMut(usize, usize)) -> Result<Vec<SweepReport>, OfflineError> {
    if points_world_m.is_empty() {
        return Err(OfflineError::Empty);
    }
    let of = chunk_count(points_world_m.len());
    let mut reports = Vec::with_capacity(of);
    let sensor_pose_world = world_pose_sensor.inverse();
    let mut buffer: Vec<[f32; 4]> = Vec::with_capacity(points_world_m.len().min(MAX_POINTS));
    for (chunk, points) in points_world_m.chunks(MAX_POINTS).enumerate() {
        on_chunk(chunk, of);
        buffer.clear();
        buffer.extend(points.iter().map(|p| {
            // A non-finite point stays so, for the pipeline to refuse with its index.
            let q = sensor_pose_world * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            [q.x as f32, q.y as f32, q.z as f32, 0.0]
        }));
        let sweep = Sweep { points_sensor: &buffer, ordered: false, world_pose_sensor: *world_pose_sensor, body: None, register: false };
        let first = chunk * MAX_POINTS;
        let report = perception.process(&sweep).map_err(|source| OfflineError::Sweep { chunk, first, end: first + points.len(), source })?;
        reports.push(report);
    }
    Ok(reports)
}

/// The reports' stage times summed, us (filter, integrate, normals, segment, polygons).
pub fn total_stage_us(reports: &[SweepReport]) -> [f64; 5] {
    reports.iter().fold([0.0; 5], |mut acc, r| {
        for (a, s) in acc.iter_mut().zip(r.stage_us) {
            *a += s;
        }
        acc
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PerceptionConfig;

    /// A 2 cm grid of a floor at z = -1 under the sensor, `n` points (repeated as needed), one
    /// in the middle of each 2 cm cell (on a cell's border, rounding would pick the cell).
    fn floor(n: usize) -> Vec<[f32; 3]> {
        (0..n).map(|i| [((i % 100) as f32) * 0.02 - 0.99, (((i / 100) % 100) as f32) * 0.02 - 0.99, -1.0]).collect()
    }

    #[test]
    fn a_cloud_over_a_sample_is_processed_in_chunks_in_order() {
        let mut p = Perception::new(&PerceptionConfig::default()).unwrap();
        let points = floor(MAX_POINTS + 10);
        let mut seen = Vec::new();
        let reports = process_cloud(&mut p, &points, &Isometry3::identity(), |c, of| seen.push((c, of))).unwrap();
        assert_eq!(seen, vec![(0, 2), (1, 2)]);
        assert_eq!(reports.iter().map(|r| r.points_in).collect::<Vec<_>>(), vec![MAX_POINTS, 10]);
        assert_eq!(p.regions().len(), 1, "one floor");
        let total = total_stage_us(&reports);
        assert!((total.iter().sum::<f64>() - reports.iter().map(SweepReport::total_us).sum::<f64>()).abs() < 1e-6);
        assert_eq!(chunk_count(MAX_POINTS), 1);
        assert_eq!(chunk_count(MAX_POINTS + 1), 2);
    }

    #[test]
    fn the_sensor_pose_says_where_the_points_were_seen_from_and_moves_none() {
        let points = floor(10_000);
        let floor_seen_from = |z: f64| {
            let mut p = Perception::new(&PerceptionConfig::default()).unwrap();
            let pose = Isometry3::from_parts(nalgebra::Translation3::new(0.0, 0.0, z), nalgebra::UnitQuaternion::from_euler_angles(0.3, 0.0, 1.0));
            process_cloud(&mut p, &points, &pose, |_, _| {}).unwrap();
            let regions = p.regions();
            assert_eq!(regions.len(), 1);
            (regions[0].world_pose_region.translation.vector, regions[0].normal_world)
        };
        let (above, up) = floor_seen_from(0.0);
        let (below, down) = floor_seen_from(-3.0);
        assert!((above - below).norm() < 1e-5 && (above.z + 1.0).abs() < 1e-5, "the floor stays at z = -1: {above:?} {below:?}");
        assert!(up.z > 0.999 && down.z < -0.999, "it faces the sensor: {up:?} {down:?}");
    }

    #[test]
    fn an_empty_cloud_and_a_non_finite_point_are_refused_with_the_chunk() {
        let mut p = Perception::new(&PerceptionConfig::default()).unwrap();
        assert_eq!(process_cloud(&mut p, &[], &Isometry3::identity(), |_, _| {}), Err(OfflineError::Empty));
        let mut points = floor(MAX_POINTS + 5);
        points[MAX_POINTS + 2][1] = f32::NAN;
        match process_cloud(&mut p, &points, &Isometry3::identity(), |_, _| {}) {
            Err(OfflineError::Sweep { chunk: 1, first, end, source: SweepError::NonFinitePoint { index: 2, .. } }) => assert_eq!((first, end), (MAX_POINTS, MAX_POINTS + 5)),
            other => panic!("{other:?}"),
        }
    }
}
