//! The third stage: cells grouped into planar regions by region growing (IHMC REA: neighbours
//! within 0.05 m whose normals are within 10 deg of the region's and whose points lie within
//! 0.05 m of its plane; regions of fewer than 50 cells are dropped; our defaults are tighter,
//! 6 deg and 0.03 m, see [`SegmentConfig`]).
//!
//! Owns the regions (as cell lists with their least-squares plane) and their ids. Incremental:
//! a region survives a sweep untouched unless one of its cells was refitted or a refitted cell
//! with a normal lies next to it; the touched regions are dissolved and regrown from their cells and the refitted
//! ones. A region's plane is refitted without its cells that lie off it by over three
//! medians (edge cells holding a side face's returns). A region narrower than `min_width_std_m` (a lone scan line) is dropped like a small
//! one. A regrown region takes the id most of its cells had, so ids stay stable while a
//! region grows.

use std::collections::HashMap;

use nalgebra::Vector3;
use serde::Deserialize;

use crate::cell_map::{CellMap, NO_REGION};
use crate::config_check::{check_range, PerceptionConfigError};
use crate::normals::{fit_plane_weighted, median_band, Plane};


/// The segmentation's settings (`[segmentation]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentConfig {
    /// Cells within this of a region's cell are candidates to join it, m. Default 0.05 (IHMC
    /// REA's search radius).
    pub radius_m: f64,
    /// Largest angle between a candidate's normal and the region's, deg. Default 6, not IHMC's
    /// 10: faces that meet at 8 deg (a curb running into the 8 deg slope of the rock field)
    /// must stay two regions, each within 2 deg of its face.
    pub max_angle_deg: f64,
    /// Largest distance of a candidate from the region's plane, m. Default 0.03, not IHMC's
    /// 0.05: six times the noise of a cell's mean (about 5 mm), and it stops a region running
    /// on over a slope joining it before the slope rises 3 cm.
    pub max_distance_m: f64,
    /// Fewest cells of a region. Default 50 (IHMC): 200 cm^2 of 2 cm cells.
    pub min_cells: usize,
    /// Fewest neighbours within the radius with a normal like its own (itself included) for a
    /// cell to grow its region further. Default 6: a face's cell has about 20 neighbours
    /// within 5 cm when dense, a lone scan line's cells about 5, a chain of edge returns over
    /// a gap fewer.
    pub min_core_neighbours: usize,
    /// Smallest standard deviation of a region's cells across its narrower in-plane axis, m.
    /// Default 0.02 (a strip 7 cm wide): a lone scan line, a few millimetres wide, is no
    /// surface, and its plane is any plane through the line.
    pub min_width_std_m: f64,
}

impl Default for SegmentConfig {
    fn default() -> Self {
        Self { radius_m: 0.05, max_angle_deg: 6.0, max_distance_m: 0.03, min_cells: 50, min_core_neighbours: 6, min_width_std_m: 0.02 }
    }
}

impl SegmentConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), PerceptionConfigError> {
        check_range("segmentation.radius_m", self.radius_m, 0.005, 1.0)?;
        check_range("segmentation.max_angle_deg", self.max_angle_deg, 0.1, 90.0)?;
        check_range("segmentation.max_distance_m", self.max_distance_m, 0.001, 1.0)?;
        check_range("segmentation.min_cells", self.min_cells as f64, 3.0, 1.0e7)?;
        check_range("segmentation.min_core_neighbours", self.min_core_neighbours as f64, 1.0, 1000.0)?;
        check_range("segmentation.min_width_std_m", self.min_width_std_m, 0.0, 10.0)
    }
}

/// One planar region: its cells and plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Stable id.
    pub id: u32,
    /// Cell indices.
    pub cells: Vec<u32>,
    /// Least-squares plane of the cells' means, normal facing the sensor side.
    pub plane: Plane,
}

/// What one update changed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SegmentUpdate {
    /// Slots whose region is new or regrown (to polygonise again).
    pub regrown: Vec<u32>,
    /// Slots emptied (their regions were dissolved and not regrown there).
    pub removed: Vec<u32>,
}

/// The regions, by slot (a cell's `region` label is its region's slot).
#[derive(Debug, Default)]
pub struct Segmentation {
    slots: Vec<Option<Segment>>,
    free: Vec<u32>,
    next_id: u32,
    visit: Vec<u32>,
    epoch: u32,
}

impl Segmentation {
    /// No regions yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The live regions with their slots.
    pub fn regions(&self) -> impl Iterator<Item = (u32, &Segment)> {
        self.slots.iter().enumerate().filter_map(|(i, s)| s.as_ref().map(|s| (i as u32, s)))
    }

    /// The region in `slot`.
    pub fn region(&self, slot: u32) -> Option<&Segment> {
        self.slots.get(slot as usize).and_then(Option::as_ref)
    }

    /// Regions live.
    pub fn len(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// No region.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Regrows the regions touched by the `refitted` cells (see the module doc).
    pub fn update(&mut self, map: &mut CellMap, refitted: &[u32], config: &SegmentConfig) -> SegmentUpdate {
        let mut touched: Vec<u32> = refitted.iter().map(|&i| map.cell(i).region).filter(|&r| r != NO_REGION).collect();
        // A refitted cell outside every region may join the regions next to it.
        let mut around = Vec::new();
        for &i in refitted.iter().filter(|&&i| map.cell(i).region == NO_REGION && map.cell(i).normal_ok) {
            map.neighbours(&map.cell(i).mean_world_m, config.radius_m as f32, &mut around);
            touched.extend(around.iter().map(|&j| map.cell(j).region).filter(|&r| r != NO_REGION));
        }
        touched.sort_unstable();
        touched.dedup();
        let mut old_id: HashMap<u32, u32> = HashMap::new();
        let mut seeds: Vec<u32> = refitted.to_vec();
        let mut update = SegmentUpdate::default();
        for &slot in &touched {
            let Some(seg) = self.slots[slot as usize].take() else { continue };
            for &c in &seg.cells {
                if map.is_live(c) && map.cell(c).region == slot {
                    map.cell_mut(c).region = NO_REGION;
                    old_id.insert(c, seg.id);
                    seeds.push(c);
                }
            }
            self.free.push(slot);
            update.removed.push(slot);
        }
        seeds.sort_unstable();
        seeds.dedup();
        self.epoch = self.epoch.wrapping_add(1);
        let mut claimed: Vec<u32> = Vec::new();
        for &s in &seeds {
            let Some(cells) = self.grow(map, s, config) else { continue };
            let Some(plane) = region_plane(map, &cells).filter(|p| p.width_std_m >= config.min_width_std_m) else {
                continue;
            };
            let id = self.pick_id(&cells, &old_id, &mut claimed);
            let plane = orient_like(plane, &cells, map);
            let slot = self.free.pop().unwrap_or_else(|| {
                self.slots.push(None);
                (self.slots.len() - 1) as u32
            });
            for &c in &cells {
                map.cell_mut(c).region = slot;
            }
            self.slots[slot as usize] = Some(Segment { id, cells, plane });
            update.regrown.push(slot);
        }
        update.removed.retain(|s| !update.regrown.contains(s));
        update
    }

    /// Grows a region from `seed` over unlabelled cells; `None` if the seed is taken, has no
    /// normal, or the region stays under `min_cells` (its cells stay unlabelled).
    fn grow(&mut self, map: &CellMap, seed: u32, config: &SegmentConfig) -> Option<Vec<u32>> {
        if self.visit.len() < map.slots() {
            self.visit.resize(map.slots(), 0);
        }
        let usable = |c: u32| map.is_live(c) && map.cell(c).normal_ok && map.cell(c).region == NO_REGION;
        if !usable(seed) || self.visit[seed as usize] == self.epoch {
            return None;
        }
        let cos_max = config.max_angle_deg.to_radians().cos() as f32;
        let first = map.cell(seed);
        let (mut n_sum, mut p_sum) = (first.normal_world, first.mean_world_m);
        let mut cells = vec![seed];
        self.visit[seed as usize] = self.epoch;
        let mut around = Vec::new();
        let mut next = 0;
        while next < cells.len() {
            let here = map.cell(cells[next]);
            let p = here.mean_world_m;
            next += 1;
            map.neighbours(&p, config.radius_m as f32, &mut around);
            // Only a cell amid its own face grows the region (a core cell, as in DBSCAN): a
            // thin chain of edge returns across a gap joins a region but leads it nowhere.
            let alike = around.iter().filter(|&&j| map.cell(j).normal_ok && map.cell(j).normal_world.dot(&here.normal_world) >= cos_max).count();
            if alike < config.min_core_neighbours {
                continue;
            }
            let n = n_sum.normalize();
            let centroid = p_sum / cells.len() as f32;
            for &j in &around {
                if self.visit[j as usize] == self.epoch || !usable(j) {
                    continue;
                }
                let c = map.cell(j);
                if c.normal_world.dot(&n) >= cos_max && (c.mean_world_m - centroid).dot(&n).abs() <= config.max_distance_m as f32 {
                    self.visit[j as usize] = self.epoch;
                    n_sum += c.normal_world;
                    p_sum += c.mean_world_m;
                    cells.push(j);
                }
            }
        }
        (cells.len() >= config.min_cells).then_some(cells)
    }

    /// The id most of `cells` had before, unless another region took it this update.
    fn pick_id(&mut self, cells: &[u32], old_id: &HashMap<u32, u32>, claimed: &mut Vec<u32>) -> u32 {
        let mut votes: HashMap<u32, usize> = HashMap::new();
        for c in cells {
            if let Some(&id) = old_id.get(c) {
                *votes.entry(id).or_default() += 1;
            }
        }
        let mut ranked: Vec<(u32, usize)> = votes.into_iter().collect();
        ranked.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let id = ranked.into_iter().map(|(id, _)| id).find(|id| !claimed.contains(id)).unwrap_or_else(|| {
            self.next_id += 1;
            self.next_id
        });
        claimed.push(id);
        id
    }
}

/// Cells farther than this many medians of the cells' distances from a region's first plane
/// are left out of its final one (about two standard deviations of Gaussian noise).
const REGION_BAND_MEDIANS: f64 = 3.0;
/// The narrowest band of a region's final fit, m (averaged range noise).
const MIN_REGION_BAND_M: f64 = 0.004;

/// The least-squares plane of a region's cells, refitted without the cells off it by more than
/// `REGION_BAND_MEDIANS` medians: edge cells that caught a side face's returns, or a mixed
/// return, pull a small region's plane by a degree or two.
fn region_plane(map: &CellMap, cells: &[u32]) -> Option<Plane> {
    let points = || cells.iter().map(|&c| (map.cell(c).mean_world_m.cast::<f64>(), f64::from(map.cell(c).hits)));
    let first = fit_plane_weighted(points())?;
    let mut dist: Vec<f64> = points().map(|(p, _)| first.distance(&p).abs()).collect();
    let band = median_band(&mut dist, REGION_BAND_MEDIANS, MIN_REGION_BAND_M)?;
    let refit = fit_plane_weighted(points().filter(|(p, _)| first.distance(p).abs() <= band))?;
    // The width is the whole region's, not the inliers'.
    Some(Plane { width_std_m: first.width_std_m, ..refit })
}

/// `plane` with its normal on the side the cells' normals face.
fn orient_like(mut plane: Plane, cells: &[u32], map: &CellMap) -> Plane {
    let mean: Vector3<f64> = cells.iter().map(|&c| map.cell(c).normal_world.cast::<f64>()).sum();
    if plane.normal.dot(&mean) < 0.0 {
        plane.normal = -plane.normal;
    }
    plane
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell_map::MapConfig;
    use crate::normals::{update_normals, NormalConfig};

    fn grid(x0: f32, y0: f32, n: usize, z: f32) -> impl Iterator<Item = Vector3<f32>> {
        (0..n * n).map(move |k| Vector3::new(x0 + 0.005 + (k % n) as f32 * 0.01, y0 + 0.005 + (k / n) as f32 * 0.01, z))
    }

    fn run(map: &mut CellMap, seg: &mut Segmentation, pts: &[Vector3<f32>]) -> SegmentUpdate {
        let s = Vector3::new(0.0, 0.0, 3.0);
        map.integrate(pts, &s);
        let changed = map.take_changed();
        let mut refitted = Vec::new();
        update_normals(map, &changed, &s, &NormalConfig::default(), &mut refitted);
        seg.update(map, &refitted, &SegmentConfig::default())
    }

    #[test]
    fn separate_blocks_are_separate_regions_and_small_ones_are_dropped() {
        let mut map = CellMap::new(&MapConfig::default());
        let mut seg = Segmentation::new();
        let mut pts: Vec<_> = grid(0.0, 0.0, 40, 0.2).collect();
        pts.extend(grid(0.5, 0.0, 40, 0.2)); // 10 cm gap, same height
        pts.extend(grid(0.0, 0.6, 40, 0.24)); // 20 cm away, 4 cm higher
        pts.extend(grid(1.5, 1.5, 8, 0.0)); // 8 x 8 cm: 16 cells, under 50
        let u = run(&mut map, &mut seg, &pts);
        assert_eq!(u.regrown.len(), 3);
        assert_eq!(seg.len(), 3);
        for (_, r) in seg.regions() {
            assert!((r.cells.len() as i64 - 400).abs() <= 20, "{} cells", r.cells.len());
            assert!(r.plane.normal.z > 0.999);
        }
    }

    #[test]
    fn an_untouched_region_survives_and_a_grown_one_keeps_its_id() {
        let mut map = CellMap::new(&MapConfig::default());
        let mut seg = Segmentation::new();
        let mut pts: Vec<_> = grid(0.0, 0.0, 40, 0.0).collect();
        pts.extend(grid(2.0, 0.0, 40, 0.0));
        run(&mut map, &mut seg, &pts);
        let ids: Vec<u32> = seg.regions().map(|(_, r)| r.id).collect();
        // The second patch grows by a strip; the first is not touched.
        let u = run(&mut map, &mut seg, &grid(2.4, 0.0, 20, 0.0).collect::<Vec<_>>());
        assert_eq!(u.regrown.len(), 1, "only the grown patch is regrown");
        let after: Vec<u32> = seg.regions().map(|(_, r)| r.id).collect();
        let mut a = after.clone();
        a.sort_unstable();
        let mut b = ids.clone();
        b.sort_unstable();
        assert_eq!(a, b, "ids kept");
        assert!(seg.regions().any(|(_, r)| r.cells.len() > 480));
    }
}
