//! The pipeline on sweeps of a synthetic scene: a floor with boxes, scanned line by line from
//! a sensor with range noise and mixed returns at depth edges.

use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::{PlanarRegions, MAX_POINTS};

use super::*;

/// An axis-aligned box standing on the floor at z 0: centre x, y, half x, half y, height.
type BoxXyh = (f64, f64, f64, f64, f64);

/// The scene's boxes.
const BOXES: [BoxXyh; 3] = [(1.5, 0.0, 0.2, 0.2, 0.2), (2.2, 0.8, 0.3, 0.15, 0.15), (2.5, -0.7, 0.25, 0.25, 0.3)];

/// Distance along `d` (unit) from `o` to the floor or one of `boxes`, if hit within 10 m.
fn cast(o: &Vector3<f64>, d: &Vector3<f64>, boxes: &[BoxXyh]) -> Option<f64> {
    let mut best = if d.z < -1e-9 { Some(-o.z / d.z) } else { None };
    for &(cx, cy, hx, hy, h) in boxes {
        let (lo, hi) = (Vector3::new(cx - hx, cy - hy, 0.0), Vector3::new(cx + hx, cy + hy, h));
        let (mut t0, mut t1) = (0.0f64, 10.0f64);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if o[k] < lo[k] || o[k] > hi[k] {
                    t0 = f64::INFINITY;
                }
                continue;
            }
            let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        if t0 <= t1 && best.is_none_or(|b| t0 < b) {
            best = Some(t0);
        }
    }
    best.filter(|&t| t < 10.0)
}

/// How a synthetic sweep is taken.
struct Scan<'a> {
    /// The same lines every sweep (else a random start: a spinning scanner is not
    /// phase-locked to its mount, so its sweeps interleave).
    phase_locked: bool,
    /// Range noise (sum of 12 uniforms, about Gaussian), m; with it, mixed returns at edges.
    noise_m: f64,
    /// The boxes on the floor.
    boxes: &'a [BoxXyh],
}

const REAL: Scan = Scan { phase_locked: false, noise_m: 0.01, boxes: &BOXES };

/// One sweep from a sensor at `origin` (identity orientation): lines of beams from straight
/// down to 10 deg below the horizon, one line every 1.8 deg of azimuth, beams 0.25 deg apart;
/// with noise, where two beam neighbours differ by over 5 cm, the second return is a uniform
/// mix of the two ranges half the time.
fn sweep(origin: &Vector3<f64>, rng: &mut ChaCha8Rng, scan: &Scan) -> Vec<[f32; 4]> {
    let mut pts = Vec::new();
    let phase_deg = if scan.phase_locked { 0.0 } else { rng.random::<f64>() * 1.8 };
    for line in 0..200 {
        let az = (phase_deg + line as f64 * 1.8).to_radians();
        let mut prev: Option<f64> = None;
        for beam in 0..320 {
            let el = (-90.0 + 0.25 * beam as f64).to_radians();
            let d = Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
            let Some(mut r) = cast(origin, &d, scan.boxes) else {
                prev = None;
                continue;
            };
            let true_r = r;
            if let Some(p) = prev.filter(|p| scan.noise_m > 0.0 && (p - r).abs() > 0.05) {
                if rng.random_bool(0.5) {
                    r = p + rng.random::<f64>() * (r - p);
                }
            }
            prev = Some(true_r);
            let g: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
            let p = d * (r + scan.noise_m * g);
            pts.push([p.x as f32, p.y as f32, p.z as f32, 1.0]);
        }
    }
    pts.truncate(MAX_POINTS);
    pts
}

fn perceive(sensor: &Vector3<f64>, sweeps: usize, seed: u64, scan: &Scan) -> (Perception, Vec<SweepReport>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p = Perception::new(&PerceptionConfig::default()).unwrap();
    let reports = (0..sweeps).map(|_| process(&mut p, &sweep(sensor, &mut rng, scan), sensor)).collect();
    (p, reports)
}

fn process(p: &mut Perception, pts: &[[f32; 4]], sensor: &Vector3<f64>) -> SweepReport {
    p.process(&Sweep { points_sensor: pts, ordered: true, world_pose_sensor: Isometry3::translation(sensor.x, sensor.y, sensor.z), body: None, register: true }).unwrap()
}

fn region_at(p: &Perception, x: f64, y: f64, z: f64) -> Option<&Region> {
    p.regions().into_iter().filter(|r| r.normal_world.z > 0.9).find(|r| {
        let q = r.world_pose_region.inverse() * nalgebra::Point3::new(x, y, z);
        q.z.abs() < 0.03 && r.polygons_region_m.iter().any(|poly| inside_convex(poly, [q.x, q.y]))
    })
}

fn inside_convex(poly: &[[f64; 2]], q: [f64; 2]) -> bool {
    (0..poly.len()).all(|i| {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= -1e-9
    })
}

#[test]
fn box_tops_and_the_floor_are_found_with_their_planes() {
    let (p, reports) = perceive(&Vector3::new(0.0, 0.0, 1.0), 6, 1, &REAL);
    assert!(reports.iter().all(|r| r.dropped.mixed > 0), "the mixed returns were seen and dropped");
    for &(cx, cy, _, _, h) in &BOXES {
        let r = region_at(&p, cx, cy, h).unwrap_or_else(|| panic!("no region on the box at ({cx}, {cy})"));
        let tilt = r.normal_world.angle(&Vector3::z()).to_degrees();
        let dz = (r.world_pose_region.translation.z - h).abs();
        assert!(tilt < 2.0 && dz < 0.01, "box at ({cx}, {cy}): normal {tilt:.2} deg off, height {dz:.4} m off");
    }
    assert!(region_at(&p, 0.8, -0.5, 0.0).is_some(), "the floor");
    // No region floats: every horizontal region lies on the floor or a box top.
    for r in p.regions().into_iter().filter(|r| r.normal_world.z > 0.9) {
        let z = r.world_pose_region.translation.z;
        assert!(z.abs() < 0.02 || BOXES.iter().any(|b| (z - b.4).abs() < 0.02), "a region at z {z:.3}");
    }
}

#[test]
fn a_repeated_sweep_changes_nothing_and_a_new_box_only_what_is_near_it() {
    let sensor = Vector3::new(0.0, 0.0, 1.0);
    let still = Scan { phase_locked: true, noise_m: 0.0, boxes: &BOXES };
    let (mut p, reports) = perceive(&sensor, 2, 4, &still);
    assert_eq!((reports[1].cells_updated, reports[1].regions_updated), (0, 0), "the same sweep again: {:?}", reports[1]);
    let before: Vec<(u32, usize)> = p.regions().iter().map(|r| (r.id, r.cells)).collect();
    let mut more = BOXES.to_vec();
    more.push((1.2, -1.2, 0.2, 0.2, 0.25));
    let moved = Scan { boxes: &more, ..still };
    let r = process(&mut p, &sweep(&sensor, &mut ChaCha8Rng::seed_from_u64(5), &moved), &sensor);
    assert!(r.cells_updated > 0 && r.cells_updated * 10 < r.map_cells, "refitted {} of {} cells", r.cells_updated, r.map_cells);
    assert!(r.regions_updated <= 3, "regrew {} regions (the new top, and the floor and side around it)", r.regions_updated);
    assert!(region_at(&p, 1.2, -1.2, 0.25).is_some(), "the new box is found");
    let kept = before.iter().filter(|b| p.regions().iter().any(|r| (r.id, r.cells) == **b)).count();
    assert!(kept + 3 >= before.len(), "{kept} of {} regions untouched", before.len());
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    assert_eq!(p.write_regions(&mut out), 0);
    assert_eq!(out.len as usize, p.regions().len());
    shared_types::Validate::validate(&*out).unwrap();
}

#[test]
fn bad_sweeps_are_refused_and_leave_the_map_alone() {
    let (mut p, _) = perceive(&Vector3::new(0.0, 0.0, 1.0), 2, 3, &REAL);
    let cells = p.map().len();
    let pose = Isometry3::translation(0.0, 0.0, 1.0);
    fn sweep(pts: &[[f32; 4]]) -> Sweep<'_> {
        Sweep { points_sensor: pts, ordered: true, world_pose_sensor: Isometry3::translation(0.0, 0.0, 1.0), body: None, register: true }
    }
    assert_eq!(p.process(&sweep(&[])).unwrap_err(), SweepError::Empty);
    let nan = [[1.0, 0.0, 0.0, 1.0], [f32::NAN, 0.0, 0.0, 1.0]];
    assert!(matches!(p.process(&sweep(&nan)), Err(SweepError::NonFinitePoint { index: 1, .. })));
    let many = vec![[1.0f32, 0.0, -1.0, 1.0]; MAX_POINTS + 1];
    assert!(matches!(p.process(&sweep(&many)), Err(SweepError::OverCapacity { .. })));
    let mut bad = pose;
    bad.rotation = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(2.0, 0.0, 0.0, 0.0));
    let e = p.process(&Sweep { world_pose_sensor: bad, ..sweep(&nan[..1]) }).unwrap_err();
    assert!(matches!(e, SweepError::Pose(PoseError::NotUnitQuaternion { .. })), "{e}");
    assert!(e.to_string().contains("norm 2"), "{e}");
    assert_eq!(p.map().len(), cells);
}

#[test]
fn dilating_a_square_moves_each_edge_out() {
    let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let d = dilate(&sq, 0.1);
    for (v, w) in d.iter().zip([[-0.1, -0.1], [1.1, -0.1], [1.1, 1.1], [-0.1, 1.1]]) {
        assert!((v[0] - w[0]).abs() < 1e-12 && (v[1] - w[1]).abs() < 1e-12, "{v:?}");
    }
    // A needle's tip moves at most 3 d.
    let needle = [[0.0, 0.0], [10.0, 0.05], [0.0, 0.1]];
    let t = dilate(&needle, 0.1)[1];
    assert!((t[0] - 10.0).hypot(t[1] - 0.05) <= 0.3 + 1e-9);
}
