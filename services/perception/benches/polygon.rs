//! Polygonisation of one planar region of about 5 000 LIDAR-like points (2 cm grid, 30 %
//! jitter, a tenth dropped): a 1.5 m square with a 0.4 m hole, an L of two 2 x 0.6 m arms, and
//! a ring of radii 0.55 and 1.0 m. `polygonise` end to end, and its stages on the square with
//! the hole (`cargo bench -p cairn-perception --bench polygon`).
//!
//! Before criterion, a plain loop prints the median and p99 of 200 runs of each case and the
//! median of each stage, so the figures do not depend on criterion's sampling.
//!
//! Measured 2026-12-17 on this 2-core machine (load average 1.3 to 2 from other builds), four
//! runs: square with hole (5 430 points, 8 polygons) median 3.0-3.7 ms, p99 4.3-8.1 ms; L (4 603
//! points, 3-4 polygons) 2.3 ms, p99 2.6-3.3 ms; ring (4 964 points, 16 polygons) 2.6-2.7 ms,
//! p99 3.1-3.8 ms (criterion: 3.0, 2.5 and 3.0 ms). The concave hull is 85-95 % of it, and
//! spade's Delaunay bulk load alone 1.9-2.9 ms of that; simplification takes 9-16 us and the
//! decomposition 6-40 us.

use std::hint::black_box;
use std::time::Instant;

use cairn_perception::polygon::{concave_hull, convex_decomposition, polygonise, simplify, PolygonConfig};
use criterion::Criterion;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const SPACING_M: f64 = 0.02;
const TIMED_RUNS: usize = 200;

fn scan(size_m: f64, seed: u64, inside: impl Fn([f64; 2]) -> bool) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = (size_m / SPACING_M).round() as usize;
    let mut pts = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let p = [i as f64 * SPACING_M + rng.random_range(-0.3..0.3) * SPACING_M, j as f64 * SPACING_M + rng.random_range(-0.3..0.3) * SPACING_M];
            if rng.random_range(0.0..1.0) > 0.1 && inside(p) {
                pts.push(p);
            }
        }
    }
    pts
}

fn in_rect(p: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1]
}

fn cases() -> Vec<(&'static str, Vec<[f64; 2]>)> {
    vec![
        ("square_hole", scan(1.6, 1, |p| in_rect(p, [0.0, 0.0], [1.6, 1.6]) && !in_rect(p, [0.6, 0.6], [1.0, 1.0]))),
        ("l_shape", scan(2.0, 2, |p| in_rect(p, [0.0, 0.0], [2.0, 0.6]) || in_rect(p, [0.0, 0.0], [0.6, 2.0]))),
        ("ring", scan(2.0, 3, |p| (0.55..=1.0).contains(&(p[0] - 1.0).hypot(p[1] - 1.0)))),
    ]
}

fn median_p99_us(mut f: impl FnMut()) -> (f64, f64) {
    let mut t: Vec<f64> = (0..TIMED_RUNS)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[TIMED_RUNS / 2], t[TIMED_RUNS * 99 / 100])
}

fn print_timings(config: &PolygonConfig) {
    for (name, pts) in cases() {
        let r = polygonise(&pts, config).expect("case polygonises");
        let (med, p99) = median_p99_us(|| {
            black_box(polygonise(black_box(&pts), config).ok());
        });
        println!(
            "{name}: {} points, hull {} vertices, {} holes, {} polygons ({} dropped): median {med:.0} us, p99 {p99:.0} us",
            pts.len(),
            r.hull.len(),
            r.holes.len(),
            r.polygons.len(),
            r.dropped_polygons
        );
        let alpha = concave_hull(&pts, config.edge_length_m).expect("hull");
        let hull = simplify(&alpha.outer, config.simplify_tolerance_m, config.max_hull_vertices);
        let (h, _) = median_p99_us(|| {
            black_box(concave_hull(black_box(&pts), config.edge_length_m).ok());
        });
        let (s, _) = median_p99_us(|| {
            black_box(simplify(black_box(&alpha.outer), config.simplify_tolerance_m, config.max_hull_vertices));
        });
        let (d, _) = median_p99_us(|| {
            black_box(convex_decomposition(black_box(&hull), &r.holes, config));
        });
        println!("  stages (median): concave hull {h:.0} us, simplify {s:.0} us, decomposition {d:.0} us");
    }
}

fn main() {
    let config = PolygonConfig::default();
    print_timings(&config);
    let mut c = Criterion::default().configure_from_args();
    for (name, pts) in cases() {
        c.bench_function(&format!("polygonise/{name}"), |b| b.iter(|| polygonise(black_box(&pts), &config)));
    }
    let pts = cases().swap_remove(0).1;
    let alpha = concave_hull(&pts, config.edge_length_m).expect("hull");
    let hull = simplify(&alpha.outer, config.simplify_tolerance_m, config.max_hull_vertices);
    let holes = polygonise(&pts, &config).expect("case polygonises").holes;
    c.bench_function("stage/concave_hull", |b| b.iter(|| concave_hull(black_box(&pts), config.edge_length_m)));
    c.bench_function("stage/simplify", |b| b.iter(|| simplify(black_box(&alpha.outer), config.simplify_tolerance_m, config.max_hull_vertices)));
    c.bench_function("stage/convex_decomposition", |b| b.iter(|| convex_decomposition(black_box(&hull), &holes, &config)));
    c.final_summary();
}
