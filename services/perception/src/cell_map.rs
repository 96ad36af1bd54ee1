//! The map every sweep is integrated into: cubic cells of `resolution_m` (IHMC's octree leaves,
//! 2 cm) in the world frame, each holding the running mean of the points that fell in it, and a
//! coarse index of bricks (`BRICK_CELLS` cells a side) for radius queries.
//!
//! Owns the cells, their hit counts and the per-cell results of the later stages (normal,
//! region label), and what a sweep changed. A cell's mean weighs what it had as at most
//! `max_hits` points against each sweep's points in it, so a surface that moved is relearnt
//! within that many hits, and the same sweep again moves nothing. The map stays within
//! `capacity_cells`: cells beyond `max_distance_m` of the sensor (horizontally) or unseen for
//! `max_age_sweeps` go first, then the farthest.
//!
//! Written here rather than taken from a k-d tree crate: the cells sit on a lattice, so
//! thousands share a coordinate on an axis (a floor), and cells come and go every sweep; a hash
//! of bricks answers a 8 cm radius query by visiting at most 27 bricks, with O(1) insertion and
//! removal, where a tree would be rebuilt per sweep.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use nalgebra::Vector3;
use serde::Deserialize;

use crate::config_check::{check_range, PerceptionConfigError};

/// Cells per brick side: 4 cells of 2 cm, so an 8 cm query spans at most 3 bricks an axis.
const BRICK_CELLS: i64 = 4;
/// Bias that makes lattice coordinates non-negative before packing (21 bits each).
const KEY_BIAS: i64 = 1 << 20;

/// The map's settings (`[map]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Cell edge, m. Default 0.02 (IHMC REA's octree resolution).
    pub resolution_m: f64,
    /// Most cells kept. Default 300 000 (about 40 MB with the index): some 15 full sweeps of
    /// terrain in view.
    pub capacity_cells: usize,
    /// Hits a cell's mean averages over at most. Default 20: noise averages down by about 4.5
    /// and a moved surface is relearnt within a few sweeps.
    pub max_hits: u32,
    /// Cells farther than this from the sensor, horizontally, are dropped, m. Default 8 (the
    /// filter's range: what lies beyond was seen from elsewhere and is no longer in view).
    pub max_distance_m: f64,
    /// Cells not hit for this many sweeps are dropped. Default 120 (two minutes at 1 Hz).
    pub max_age_sweeps: u32,
    /// A cell's mean moving farther than this since its normal was fitted marks it changed,
    /// m. Default 0.003 (a sixth of the 2 cm normal consensus band).
    pub change_m: f64,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self { resolution_m: 0.02, capacity_cells: 300_000, max_hits: 20, max_distance_m: 8.0, max_age_sweeps: 120, change_m: 0.003 }
    }
}

impl MapConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("map.resolution_m", self.resolution_m, 0.005, 0.5)?;
        check_range("map.capacity_cells", self.capacity_cells as f64, 1000.0, 2.0e7)?;
        check_range("map.max_hits", f64::from(self.max_hits), 1.0, 1.0e6)?;
        check_range("map.max_distance_m", self.max_distance_m, 0.5, 1000.0)?;
        check_range("map.max_age_sweeps", f64::from(self.max_age_sweeps), 1.0, 1.0e9)?;
        check_range("map.change_m", self.change_m, 0.0, 0.1)
    }
}

/// No region.
pub const NO_REGION: u32 = u32::MAX;

/// One occupied cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Mean of the points that fell in the cell, world frame, m.
    pub mean_world_m: Vector3<f32>,
    /// Points averaged (at most `max_hits`).
    pub hits: u32,
    /// Sweep that last hit the cell.
    pub last_sweep: u32,
    /// Unit normal of the local plane, world frame, pointing to the sensor side; meaningful
    /// when `normal_ok`.
    pub normal_world: Vector3<f32>,
    /// The local neighbourhood is a plane (enough neighbours agree within the consensus band).
    pub normal_ok: bool,
    /// The mean where the normal was last fitted.
    pub fitted_at_m: Vector3<f32>,
    /// Region label (index into the segmentation's regions), or [`NO_REGION`].
    pub region: u32,
    key: u64,
    live: bool,
    queued: bool,
    sweep_sum: Vector3<f32>,
    sweep_n: u32,
}

/// What integrating one sweep did to the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IntegrateCounts {
    /// Cells created.
    pub new_cells: usize,
    /// Cells evicted (distance, age, capacity).
    pub evicted: usize,
}

/// A cell as its brick lists it: index and lattice coordinates, so a radius query reads one
/// contiguous list a brick and touches only the cells it returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct BrickEntry {
    cell: u32,
    lattice: [i32; 3],
}

/// Multiplicative hash of a packed lattice key: the keys are well mixed integers already, and
/// SipHash would be the map's largest cost.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(b)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, k: u64) {
        self.0 = (k ^ (k >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

type KeyMap<V> = HashMap<u64, V, BuildHasherDefault<KeyHasher>>;

fn pack(i: [i64; 3]) -> u64 {
    let b = |v: i64| ((v + KEY_BIAS).clamp(0, (1 << 21) - 1)) as u64;
    b(i[0]) | (b(i[1]) << 21) | (b(i[2]) << 42)
}

/// The cell map.
pub struct CellMap {
    config: MapConfig,
    inv_res: f64,
    cells: Vec<Cell>,
    free: Vec<u32>,
    index: KeyMap<u32>,
    bricks: KeyMap<Vec<BrickEntry>>,
    sweep: u32,
    changed: Vec<u32>,
    swept: Vec<u32>,
    live: usize,
}

impl CellMap {
    /// An empty map (the config is validated by the caller).
    pub fn new(config: &MapConfig) -> Self {
        Self {
            config: config.clone(),
            inv_res: 1.0 / config.resolution_m,
            cells: Vec::new(),
            free: Vec::new(),
            index: KeyMap::default(),
            bricks: KeyMap::default(),
            sweep: 0,
            changed: Vec::new(),
            swept: Vec::new(),
            live: 0,
        }
    }

    /// The map's settings.
    pub fn config(&self) -> &MapConfig {
        &self.config
    }

    /// Occupied cells.
    pub fn len(&self) -> usize {
        self.live
    }

    /// No cell occupied.
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// Sweeps integrated.
    pub fn sweeps(&self) -> u32 {
        self.sweep
    }

    /// Cell `i` (an index from [`CellMap::neighbours`], [`CellMap::changed`] or
    /// [`CellMap::live_cells`]).
    pub fn cell(&self, i: u32) -> &Cell {
        &self.cells[i as usize]
    }

    /// Cell `i`, to write a later stage's result.
    pub fn cell_mut(&mut self, i: u32) -> &mut Cell {
        &mut self.cells[i as usize]
    }

    /// Whether `i` is an occupied cell.
    pub fn is_live(&self, i: u32) -> bool {
        self.cells.get(i as usize).is_some_and(|c| c.live)
    }

    /// Cell slots allocated (every index is below this).
    pub fn slots(&self) -> usize {
        self.cells.len()
    }

    /// Indices of the occupied cells.
    pub fn live_cells(&self) -> impl Iterator<Item = u32> + '_ {
        self.cells.iter().enumerate().filter(|(_, c)| c.live).map(|(i, _)| i as u32)
    }

    /// Cells created or moved by more than `change_m` since their normal was fitted, and the
    /// neighbours of evicted cells, since the last [`CellMap::take_changed`].
    pub fn changed(&self) -> &[u32] {
        &self.changed
    }

    /// Hands over the changed list (cleared in the map); evicted cells are left out.
    pub fn take_changed(&mut self) -> Vec<u32> {
        let mut list = std::mem::take(&mut self.changed);
        for &i in &list {
            self.cells[i as usize].queued = false;
        }
        list.retain(|&i| self.cells[i as usize].live);
        list
    }

    fn mark(&mut self, i: u32) {
        let c = &mut self.cells[i as usize];
        if !c.queued {
            c.queued = true;
            self.changed.push(i);
        }
    }

    /// Lattice coordinates of `p`, in cells of `per` lattice cells a side.
    fn lattice(&self, p: &Vector3<f32>, per: i64) -> [i64; 3] {
        let s = self.inv_res / per as f64;
        [(f64::from(p.x) * s).floor() as i64, (f64::from(p.y) * s).floor() as i64, (f64::from(p.z) * s).floor() as i64]
    }

    /// Adds one sweep's points (world frame, already filtered and finite) seen from
    /// `sensor_world_m`, then evicts what the limits require.
    pub fn integrate(&mut self, points_world_m: &[Vector3<f32>], sensor_world_m: &Vector3<f64>) -> IntegrateCounts {
        self.sweep += 1;
        let mut counts = IntegrateCounts::default();
        let max_hits = self.config.max_hits;
        let change2 = (self.config.change_m * self.config.change_m) as f32;
        // The sweep's points are summed per cell first, then each cell's mean moves to the
        // weighted mean of what it had (at most `max_hits` points' worth) and the sweep's: the
        // same sweep again leaves every mean where it was.
        let mut hit: Vec<u32> = std::mem::take(&mut self.swept);
        for p in points_world_m {
            let key = pack(self.lattice(p, 1));
            let i = match self.index.get(&key) {
                Some(&i) => i,
                None => {
                    counts.new_cells += 1;
                    self.insert(key, p)
                }
            };
            let c = &mut self.cells[i as usize];
            if c.sweep_n == 0 {
                hit.push(i);
                c.sweep_sum = Vector3::zeros();
            }
            c.sweep_sum += p;
            c.sweep_n += 1;
        }
        for &i in &hit {
            let c = &mut self.cells[i as usize];
            let was_new = c.hits == 0;
            let (old, n) = (c.hits.min(max_hits) as f32, c.sweep_n as f32);
            c.mean_world_m = (c.mean_world_m * old + c.sweep_sum) / (old + n);
            c.hits = (c.hits + c.sweep_n).min(max_hits);
            c.sweep_n = 0;
            c.last_sweep = self.sweep;
            let moved = (c.mean_world_m - c.fitted_at_m).norm_squared() > change2;
            if was_new || moved {
                self.mark(i);
            }
        }
        hit.clear();
        self.swept = hit;
        counts.evicted = self.evict(sensor_world_m);
        counts
    }

    fn insert(&mut self, key: u64, p: &Vector3<f32>) -> u32 {
        let cell = Cell { mean_world_m: *p, hits: 0, last_sweep: 0, normal_world: Vector3::z(), normal_ok: false, fitted_at_m: *p, region: NO_REGION, key, live: true, queued: false, sweep_sum: Vector3::zeros(), sweep_n: 0 };
        let i = match self.free.pop() {
            Some(i) => {
                self.cells[i as usize] = cell;
                i
            }
            None => {
                self.cells.push(cell);
                (self.cells.len() - 1) as u32
            }
        };
        self.index.insert(key, i);
        let lattice = self.lattice(p, 1);
        let brick = pack(lattice.map(|v| v.div_euclid(BRICK_CELLS)));
        self.bricks.entry(brick).or_default().push(BrickEntry { cell: i, lattice: lattice.map(|v| v as i32) });
        self.live += 1;
        i
    }

    fn remove(&mut self, i: u32) {
        let c = self.cells[i as usize];
        self.index.remove(&c.key);
        let brick = pack(self.brick_of_key(c.key));
        if let Some(list) = self.bricks.get_mut(&brick) {
            list.retain(|e| e.cell != i);
            if list.is_empty() {
                self.bricks.remove(&brick);
            }
        }
        self.cells[i as usize].live = false;
        self.cells[i as usize].region = NO_REGION;
        self.free.push(i);
        self.live -= 1;
    }

    fn brick_of_key(&self, key: u64) -> [i64; 3] {
        let unb = |s: u32| (((key >> s) & ((1 << 21) - 1)) as i64 - KEY_BIAS).div_euclid(BRICK_CELLS);
        [unb(0), unb(21), unb(42)]
    }

    /// Drops cells too far or too old, then the farthest while over capacity; their
    /// neighbours are marked changed (their neighbourhood shrank).
    fn evict(&mut self, sensor_world_m: &Vector3<f64>) -> usize {
        let s = sensor_world_m.xy().cast::<f32>();
        let max_d2 = (self.config.max_distance_m * self.config.max_distance_m) as f32;
        let min_sweep = self.sweep.saturating_sub(self.config.max_age_sweeps);
        let mut gone: Vec<u32> = Vec::new();
        let mut kept: Vec<(f32, u32)> = Vec::new();
        for (i, c) in self.cells.iter().enumerate().filter(|(_, c)| c.live) {
            let d2 = (c.mean_world_m.xy() - s).norm_squared();
            if d2 > max_d2 || c.last_sweep < min_sweep {
                gone.push(i as u32);
            } else if self.live > self.config.capacity_cells {
                kept.push((d2, i as u32));
            }
        }
        let over = (self.live - gone.len()).saturating_sub(self.config.capacity_cells);
        if over > 0 {
            let cut = kept.len() - over;
            kept.select_nth_unstable_by(cut, |a, b| a.0.total_cmp(&b.0));
            gone.extend(kept[cut..].iter().map(|&(_, i)| i));
        }
        let mut around = Vec::new();
        for &i in &gone {
            self.remove(i);
        }
        for &i in &gone {
            let p = self.cells[i as usize].mean_world_m;
            self.neighbours(&p, self.config.resolution_m as f32 * 4.0, &mut around);
            for &j in &around {
                self.mark(j);
            }
        }
        gone.len()
    }

    /// Indices of the occupied cells whose lattice cell lies within `radius_m` of the lattice
    /// cell of `p`, centre to centre, into `out` (cleared first). Lattice distances, not the
    /// means': exact to half a cell, and a query never reads a cell it does not return.
    pub fn neighbours(&self, p: &Vector3<f32>, radius_m: f32, out: &mut Vec<u32>) {
        out.clear();
        let c = self.lattice(p, 1);
        let r_cells = f64::from(radius_m) * self.inv_res;
        // With a little slack: 0.08 m (an f32) over 2 cm cells is 4 cells less a few ulps.
        let r2 = (r_cells * r_cells + 1e-3).floor() as i64;
        let reach = (r_cells + 1e-3).floor() as i64;
        let (lo, hi) = (c.map(|v| (v - reach).div_euclid(BRICK_CELLS)), c.map(|v| (v + reach).div_euclid(BRICK_CELLS)));
        for bx in lo[0]..=hi[0] {
            for by in lo[1]..=hi[1] {
                for bz in lo[2]..=hi[2] {
                    let Some(list) = self.bricks.get(&pack([bx, by, bz])) else { continue };
                    out.extend(list.iter().filter(|e| (0..3).map(|k| (i64::from(e.lattice[k]) - c[k]).pow(2)).sum::<i64>() <= r2).map(|e| e.cell));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_points(n: usize, z: f32) -> Vec<Vector3<f32>> {
        (0..n * n).map(|k| Vector3::new(0.005 + (k % n) as f32 * 0.01, 0.005 + (k / n) as f32 * 0.01, z)).collect()
    }

    #[test]
    fn points_fall_in_cells_and_means_average() {
        let mut m = CellMap::new(&MapConfig::default());
        let pts = plane_points(20, 0.005);
        let c = m.integrate(&pts, &Vector3::zeros());
        assert_eq!(c.new_cells, 100, "20 x 20 points 1 cm apart fill 10 x 10 cells of 2 cm");
        assert_eq!(m.len(), 100);
        for i in m.live_cells() {
            let cell = m.cell(i);
            assert_eq!(cell.hits, 4);
            assert!((cell.mean_world_m.z - 0.005).abs() < 1e-6);
        }
        assert_eq!(m.changed().len(), 100);
        for i in m.take_changed() {
            let c = m.cell_mut(i);
            c.fitted_at_m = c.mean_world_m;
        }
        // The same points again: nothing moved, nothing changed.
        m.integrate(&pts, &Vector3::zeros());
        assert!(m.changed().is_empty());
    }

    #[test]
    fn neighbours_match_a_brute_force_search() {
        let mut m = CellMap::new(&MapConfig::default());
        let mut pts = plane_points(40, 0.0);
        pts.extend(plane_points(40, 0.05));
        m.integrate(&pts, &Vector3::zeros());
        let mut out = Vec::new();
        for q in [Vector3::new(0.21, 0.21, 0.01), Vector3::new(0.01, 0.01, 0.03), Vector3::new(0.39, 0.11, 0.05)] {
            m.neighbours(&q, 0.08, &mut out);
            let cell_of = |v: &Vector3<f32>| v.map(|x| (x / 0.02).floor());
            let mut brute: Vec<u32> = m.live_cells().filter(|&i| (cell_of(&m.cell(i).mean_world_m) - cell_of(&q)).norm() <= 4.0 + 1e-4).collect();
            out.sort_unstable();
            brute.sort_unstable();
            assert_eq!(out, brute);
            assert!(!out.is_empty());
        }
    }

    #[test]
    fn far_old_and_excess_cells_are_evicted() {
        let cfg = MapConfig { capacity_cells: 1000, max_distance_m: 2.0, max_age_sweeps: 2, ..MapConfig::default() };
        let mut m = CellMap::new(&cfg);
        m.integrate(&plane_points(100, 0.0), &Vector3::zeros());
        assert_eq!(m.len(), 1000, "2500 cells cut to capacity");
        let far = (m.live_cells().map(|i| m.cell(i).mean_world_m.xy().norm()).fold(0.0f32, f32::max) * 100.0).round();
        assert!(far <= 72.0, "the nearest kept: farthest at {far} cm");
        // Sweeps elsewhere age the first cells out and the distance limit drops them.
        let away: Vec<_> = plane_points(10, 0.0).into_iter().map(|p| p + Vector3::new(10.0, 0.0, 0.0)).collect();
        for _ in 0..3 {
            m.integrate(&away, &Vector3::new(10.0, 0.0, 0.0));
        }
        assert_eq!(m.len(), 25);
    }

    #[test]
    fn a_moved_surface_is_relearnt_and_marked_changed() {
        let cfg = MapConfig { max_hits: 4, ..MapConfig::default() };
        let mut m = CellMap::new(&cfg);
        m.integrate(&plane_points(10, 0.002), &Vector3::zeros());
        for i in m.take_changed() {
            let c = m.cell_mut(i);
            c.fitted_at_m = c.mean_world_m;
        }
        // Each sweep halves the distance left (4 points against 4 points' worth).
        for _ in 0..5 {
            m.integrate(&plane_points(10, 0.018), &Vector3::zeros());
        }
        assert!(!m.changed().is_empty());
        let z = m.cell(m.live_cells().next().unwrap()).mean_world_m.z;
        assert!((z - 0.018).abs() < 0.002, "mean at {z}");
    }
}
