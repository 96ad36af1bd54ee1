//! The foothold height map: the simpler terrain model the paper's section 7 suggests would do
//! for point feet. A square grid of `HEIGHT_MAP_CELLS` cells a side around a centre (the
//! robot), each holding the highest surface seen in its column and a foothold score in [0, 1]:
//! the product of a slope term, a roughness term and a distance-to-edge term, each 1 where the
//! cell is ideal and falling linearly to 0 at its limit.
//!
//! Built from the cell map's cells that have a usable normal (isolated returns have none, so
//! flying points raise no cell).

use nalgebra::Vector3;
use serde::Deserialize;
use shared_types::{HeightMap, HEIGHT_MAP_CELLS};

use crate::cell_map::CellMap;
use crate::config_check::{check_range, PerceptionConfigError};

const N: usize = HEIGHT_MAP_CELLS;

/// The height map's settings (`[height_map]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeightMapConfig {
    /// Cell edge, m. Default 0.04: 128 cells cover 5.1 m, the LIDAR's useful range ahead and
    /// behind, and a 4 cm cell is under LLAMA's 6 cm foot.
    pub resolution_m: f64,
    /// Slope at which the score reaches 0, deg. Default 30 (steeper than any course ramp).
    pub max_slope_deg: f64,
    /// Roughness (largest height residual of the 3 x 3 cells about their plane) at which the
    /// score reaches 0, m. Default 0.03.
    pub max_roughness_m: f64,
    /// A height change between neighbouring cells larger than this is an edge, m. Default 0.05
    /// (the segmentation's plane distance).
    pub edge_step_m: f64,
    /// Distance from an edge or unknown cell at which the edge term reaches 1, m. Default 0.10
    /// (the planners' inward shift from region edges is of this order).
    pub edge_clear_m: f64,
}

impl Default for HeightMapConfig {
    fn default() -> Self {
        Self { resolution_m: 0.04, max_slope_deg: 30.0, max_roughness_m: 0.03, edge_step_m: 0.05, edge_clear_m: 0.10 }
    }
}

impl HeightMapConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("height_map.resolution_m", self.resolution_m, 0.005, 1.0)?;
        check_range("height_map.max_slope_deg", self.max_slope_deg, 1.0, 89.0)?;
        check_range("height_map.max_roughness_m", self.max_roughness_m, 0.001, 1.0)?;
        check_range("height_map.edge_step_m", self.edge_step_m, 0.001, 1.0)?;
        check_range("height_map.edge_clear_m", self.edge_clear_m, 0.0, 5.0)
    }
}

/// Fills `out` (heights, scores, known) for a grid centred at `center_world_m` (snapped to
/// the grid so cells do not shimmer as the robot moves), each cell of `map` moved by `shift_m`
/// first (the map's frame into the estimator's). Leaves the header to the caller.
pub fn build_height_map(map: &CellMap, center_world_m: [f64; 2], shift_m: &Vector3<f64>, config: &HeightMapConfig, out: &mut HeightMap) {
    let res = config.resolution_m;
    let center = center_world_m.map(|c| (c / res).round() * res);
    let origin = center.map(|c| c - res * N as f64 / 2.0);
    out.center_world_m = center;
    out.resolution_m = res;
    out.known.fill(0);
    out.height_world_m.fill(0.0);
    out.foothold_score.fill(0.0);
    for i in map.live_cells() {
        let c = map.cell(i);
        if !c.normal_ok {
            continue;
        }
        let p = c.mean_world_m.cast::<f64>() + shift_m;
        let gx = ((p.x - origin[0]) / res).floor();
        let gy = ((p.y - origin[1]) / res).floor();
        if gx < 0.0 || gy < 0.0 || gx >= N as f64 || gy >= N as f64 {
            continue;
        }
        let k = gy as usize * N + gx as usize;
        if out.known[k] == 0 || p.z as f32 > out.height_world_m[k] {
            out.height_world_m[k] = p.z as f32;
            out.known[k] = 1;
        }
    }
    let edge_m = edge_distance_m(out, config);
    for (k, &e) in edge_m.iter().enumerate() {
        if out.known[k] != 0 {
            out.foothold_score[k] = score(out, k, e, config);
        }
    }
}

fn height(m: &HeightMap, x: isize, y: isize) -> Option<f64> {
    if x < 0 || y < 0 || x >= N as isize || y >= N as isize {
        return None;
    }
    let k = y as usize * N + x as usize;
    (m.known[k] != 0).then(|| f64::from(m.height_world_m[k]))
}

/// The score of known cell `k` (see the module doc).
fn score(m: &HeightMap, k: usize, edge_m: f64, config: &HeightMapConfig) -> f32 {
    let (x, y) = ((k % N) as isize, (k / N) as isize);
    let res = m.resolution_m;
    let h0 = f64::from(m.height_world_m[k]);
    let slope = |a: Option<f64>, b: Option<f64>, d: f64| match (a, b) {
        (Some(a), Some(b)) => (b - a) / (2.0 * d),
        (Some(a), None) => (h0 - a) / d,
        (None, Some(b)) => (b - h0) / d,
        (None, None) => 0.0,
    };
    let gx = slope(height(m, x - 1, y), height(m, x + 1, y), res);
    let gy = slope(height(m, x, y - 1), height(m, x, y + 1), res);
    let mut rough = 0.0f64;
    for dy in -1..=1 {
        for dx in -1..=1 {
            if let Some(h) = height(m, x + dx, y + dy) {
                rough = rough.max((h - (h0 + gx * dx as f64 * res + gy * dy as f64 * res)).abs());
            }
        }
    }
    let slope_deg = Vector3::new(-gx, -gy, 1.0).angle(&Vector3::z()).to_degrees();
    let term = |v: f64, max: f64| (1.0 - v / max).clamp(0.0, 1.0);
    let edge = if config.edge_clear_m > 0.0 { (edge_m / config.edge_clear_m).clamp(0.0, 1.0) } else { 1.0 };
    (term(slope_deg, config.max_slope_deg) * term(rough, config.max_roughness_m) * edge) as f32
}

/// Distance of every cell to the nearest edge (a known cell beside an unknown one or one more
/// than `edge_step_m` away in height), m: a two-pass chamfer transform (3-4 weights, within 8 %
/// of the Euclidean distance).
fn edge_distance_m(m: &HeightMap, config: &HeightMapConfig) -> Vec<f64> {
    const FAR: u32 = u32::MAX / 2;
    let mut d = vec![FAR; N * N];
    for (k, dk) in d.iter_mut().enumerate() {
        let (x, y) = ((k % N) as isize, (k / N) as isize);
        let edge = height(m, x, y).is_none_or(|h| [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().any(|(dx, dy)| height(m, x + dx, y + dy).is_none_or(|o| (o - h).abs() > config.edge_step_m)));
        if edge {
            *dk = 0;
        }
    }
    let pass = |d: &mut Vec<u32>, order: &mut dyn Iterator<Item = usize>, offsets: &[(isize, isize, u32)]| {
        for k in order {
            let (x, y) = ((k % N) as isize, (k / N) as isize);
            for &(dx, dy, w) in offsets {
                let (nx, ny) = (x + dx, y + dy);
                if nx >= 0 && ny >= 0 && nx < N as isize && ny < N as isize {
                    let v = d[ny as usize * N + nx as usize].saturating_add(w);
                    if v < d[k] {
                        d[k] = v;
                    }
                }
            }
        }
    };
    pass(&mut d, &mut (0..N * N), &[(-1, 0, 3), (-1, -1, 4), (0, -1, 3), (1, -1, 4)]);
    pass(&mut d, &mut (0..N * N).rev(), &[(1, 0, 3), (1, 1, 4), (0, 1, 3), (-1, 1, 4)]);
    d.into_iter().map(|v| f64::from(v) / 3.0 * m.resolution_m).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell_map::MapConfig;
    use crate::normals::{update_normals, NormalConfig};

    #[test]
    fn a_box_on_a_floor_scores_its_middle_high_and_its_edges_low() {
        let mut map = CellMap::new(&MapConfig::default());
        let mut pts = Vec::new();
        for i in 0..300 {
            for j in 0..300 {
                let (x, y) = (i as f32 * 0.01 - 1.5, j as f32 * 0.01 - 1.5);
                let z = if x.abs() < 0.4 && y.abs() < 0.4 { 0.2 } else { 0.0 };
                pts.push(Vector3::new(x, y, z));
            }
        }
        let s = Vector3::new(0.0, 0.0, 2.0);
        map.integrate(&pts, &s);
        let changed = map.take_changed();
        update_normals(&mut map, &changed, &s, &NormalConfig::default(), &mut Vec::new());
        let mut hm: Box<HeightMap> = bytemuck::zeroed_box();
        build_height_map(&map, [0.0, 0.0], &Vector3::zeros(), &HeightMapConfig::default(), &mut hm);
        let at = |x: f64, y: f64| {
            let gx = ((x - hm.center_world_m[0]) / hm.resolution_m + N as f64 / 2.0).floor() as usize;
            let gy = ((y - hm.center_world_m[1]) / hm.resolution_m + N as f64 / 2.0).floor() as usize;
            let k = gy * N + gx;
            (hm.known[k], hm.height_world_m[k], hm.foothold_score[k])
        };
        let (known, h, s_mid) = at(0.02, 0.02);
        assert_eq!(known, 1);
        assert!((h - 0.2).abs() < 0.005, "box top at {h}");
        assert!(s_mid > 0.95, "middle of the box scores {s_mid}");
        let (_, _, s_edge) = at(0.41, 0.0);
        assert!(s_edge < 0.3, "the edge scores {s_edge}");
        let (_, h_floor, s_floor) = at(1.0, 1.0);
        assert!(h_floor.abs() < 0.005 && s_floor > 0.95, "open floor {h_floor} {s_floor}");
        let (unknown, _, _) = at(2.4, 2.4);
        assert_eq!(unknown, 0, "nothing was seen there");
    }
}
