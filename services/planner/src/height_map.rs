//! The perception height map (`perception/height_map`) as the planners query it: the simpler
//! terrain model the paper's section 7 suggests would do for point feet.
//!
//! Owns [`HeightMapTerrain`], built once per [`HeightMap`] sample, and [`OnHeightMap`], the
//! streaming planner's [`StepSurface`] over it. A cell is a *foothold cell* when it is known
//! and its foothold score (perception's product of slope, roughness and distance-to-edge terms)
//! is at least `height_map.min_score`; the foothold cells play the part of the regions'
//! polygons:
//! - [`TerrainModel::project`] gives, for a point over a foothold cell, the point at the cell's
//!   height, the normal of the local slope (central differences over the known neighbours)
//!   and the distance from the cell to the nearest cell that is not a foothold (a chamfer
//!   distance transform, 3-4 weights, within 8 % of the Euclidean distance; cells beyond the
//!   grid count as not footholds), less half a cell; `region_id` is [`NO_REGION`];
//! - [`TerrainModel::project_inside`] keeps a point whose own cell is deep enough inside, else
//!   moves it to the centre of the nearest foothold cell (centre within `max_shift_m`) that
//!   is deep enough;
//! - the height field and the box maximum use every known cell, footholds or not (a box's
//!   edge scores low but is still in the way of a shin).
//!
//! A sample with a non-finite centre or a resolution outside perception's range is refused;
//! known cells with a non-finite height are taken as unknown (counted in
//! [`HeightMapTerrain::skipped`]), and a non-finite score as no foothold.

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;
use shared_types::{HeightMap, HEIGHT_MAP_CELLS, NO_REGION};

use crate::regions::Projection;
use crate::stream::{StepSurface, SurfacePoint};
use crate::terrain_model::TerrainModel;

const N: usize = HEIGHT_MAP_CELLS;

/// The height-map terrain's settings (`[height_map]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HeightMapConfig {
    /// Cells scoring at least this are footholds, in (0, 1]. Default 0.5: on a clean level
    /// surface perception's edge term alone sets the score, reaching 1 at 0.10 m from an edge,
    /// so 0.5 keeps footholds 5 cm from an edge (LLAMA's foot is 6 cm across); alone, a 15 deg
    /// slope or 1.5 cm of roughness also halves the score.
    pub min_score: f64,
    /// Streaming planner: how far a step may be moved to a foothold cell, m. Default 0.20:
    /// half a 20 cm gap (the stepping-stone course's) plus the cells beside each edge that
    /// score under 0.5 (with perception's 0.10 m edge term on 4 cm cells, the edge cell scores
    /// 0 and the next 0.4: the first foothold cell's centre is about 0.1 m in), so a nominal
    /// foothold in the middle of such a gap still finds a side.
    pub search_radius_m: f64,
    /// Streaming planner: how far inside the foothold cells' area a step must land, m.
    /// Default 0.02 (the regions' `stream.region_margin_m`; a foothold cell beside a cell that
    /// is not one is half a 4 cm cell inside).
    pub margin_m: f64,
}

impl Default for HeightMapConfig {
    fn default() -> Self {
        Self { min_score: 0.5, search_radius_m: 0.20, margin_m: 0.02 }
    }
}

/// Why a [`HeightMapConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum HeightMapConfigError {
    /// The score threshold is not in (0, 1].
    #[error("height_map.min_score must lie in (0, 1]")]
    MinScore,
    /// A distance is negative, not a number, or over its bound (the search looks at every
    /// cell within it).
    #[error("height_map.{key} must lie in [0, {max}] m")]
    Distance {
        /// The key.
        key: &'static str,
        /// The largest value, m.
        max: f64,
    },
}

impl HeightMapConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), HeightMapConfigError> {
        if !(self.min_score > 0.0 && self.min_score <= 1.0) {
            return Err(HeightMapConfigError::MinScore);
        }
        for (key, v, max) in [("search_radius_m", self.search_radius_m, 1.0), ("margin_m", self.margin_m, 0.5)] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err(HeightMapConfigError::Distance { key, max });
            }
        }
        Ok(())
    }
}

/// Why a height-map sample could not be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum HeightMapTerrainError {
    /// The grid centre is not finite.
    #[error("height map centre is not finite")]
    Centre,
    /// The cell size is not a number in [1e-3, 10] m.
    #[error("height map resolution {0} m is not in [1e-3, 10] m")]
    Resolution(f64),
    /// The score threshold is not in (0, 1].
    #[error("foothold score threshold {0} is not in (0, 1]")]
    MinScore(f64),
}

/// A height-map sample ready for the planners' queries (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMapTerrain {
    /// World x-y of cell (0, 0)'s low corner, m.
    origin_world_m: Vector2<f64>,
    resolution_m: f64,
    /// Cell heights, world, m; NaN where unknown.
    heights_m: Vec<f32>,
    /// Per cell, the distance inside the foothold cells' area, m; negative for a cell that is
    /// not a foothold.
    inside_m: Vec<f32>,
    skipped: usize,
}

impl HeightMapTerrain {
    /// The terrain of `map` with foothold cells scoring at least `min_score`.
    pub fn new(map: &HeightMap, min_score: f64) -> Result<Self, HeightMapTerrainError> {
        if !map.center_world_m.iter().all(|c| c.is_finite()) {
            return Err(HeightMapTerrainError::Centre);
        }
        if !(1e-3..=10.0).contains(&map.resolution_m) {
            return Err(HeightMapTerrainError::Resolution(map.resolution_m));
        }
        if !(min_score > 0.0 && min_score <= 1.0) {
            return Err(HeightMapTerrainError::MinScore(min_score));
        }
        let res = map.resolution_m;
        let origin_world_m = Vector2::from(map.center_world_m) - Vector2::repeat(res * N as f64 / 2.0);
        let mut heights_m = vec![f32::NAN; N * N];
        let mut foothold = vec![false; N * N];
        let mut skipped = 0;
        for k in 0..N * N {
            if map.known[k] == 0 {
                continue;
            }
            let h = map.height_world_m[k];
            if !h.is_finite() {
                skipped += 1;
                continue;
            }
            heights_m[k] = h;
            let s = f64::from(map.foothold_score[k]);
            foothold[k] = s.is_finite() && s >= min_score;
        }
        let inside_m = inside_distance_m(&foothold, res);
        Ok(Self { origin_world_m, resolution_m: res, heights_m, inside_m, skipped })
    }

    /// Known cells whose height was not finite (taken as unknown).
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// The cell edge, m.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// Whether `xy` lies over a foothold cell.
    pub fn is_foothold(&self, xy: Vector2<f64>) -> bool {
        self.cell_of(xy).is_some_and(|k| self.inside_m[k] >= 0.0)
    }

    /// The grid indices (x, y) of the cell under `xy`, unchecked against the grid.
    fn grid_of(&self, xy: Vector2<f64>) -> (i64, i64) {
        let c = (xy - self.origin_world_m) / self.resolution_m;
        (c.x.floor() as i64, c.y.floor() as i64)
    }

    /// The cell under `xy`, None off the grid or for a non-finite point.
    fn cell_of(&self, xy: Vector2<f64>) -> Option<usize> {
        if !(xy.x.is_finite() && xy.y.is_finite()) {
            return None;
        }
        let (x, y) = self.grid_of(xy);
        (x >= 0 && y >= 0 && x < N as i64 && y < N as i64).then(|| y as usize * N + x as usize)
    }

    fn height(&self, x: i64, y: i64) -> Option<f64> {
        if x < 0 || y < 0 || x >= N as i64 || y >= N as i64 {
            return None;
        }
        let h = self.heights_m[y as usize * N + x as usize];
        h.is_finite().then_some(f64::from(h))
    }

    fn centre_of(&self, k: usize) -> Vector2<f64> {
        self.origin_world_m + Vector2::new((k % N) as f64 + 0.5, (k / N) as f64 + 0.5) * self.resolution_m
    }

    /// The upward unit normal of known cell `k`'s local slope (central differences, one-sided
    /// beside an unknown cell, level with no known neighbour).
    fn normal_of(&self, k: usize, h0: f64) -> Vector3<f64> {
        let (x, y) = ((k % N) as i64, (k / N) as i64);
        let d = self.resolution_m;
        let slope = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => (b - a) / (2.0 * d),
            (Some(a), None) => (h0 - a) / d,
            (None, Some(b)) => (b - h0) / d,
            (None, None) => 0.0,
        };
        let gx = slope(self.height(x - 1, y), self.height(x + 1, y));
        let gy = slope(self.height(x, y - 1), self.height(x, y + 1));
        Vector3::new(-gx, -gy, 1.0).normalize()
    }

    /// The projection of `xy` onto foothold cell `k`.
    fn projection(&self, k: usize, xy: Vector2<f64>) -> Projection {
        let h = f64::from(self.heights_m[k]);
        Projection { point_world_m: Vector3::new(xy.x, xy.y, h), normal_world: self.normal_of(k, h), region_id: NO_REGION, distance_inside_m: f64::from(self.inside_m[k]) }
    }
}

impl TerrainModel for HeightMapTerrain {
    fn project(&self, xy_world: Vector2<f64>) -> Option<Projection> {
        let k = self.cell_of(xy_world)?;
        (self.inside_m[k] >= 0.0).then(|| self.projection(k, xy_world))
    }

    fn project_inside(&self, xy_world: Vector2<f64>, min_inside_m: f64, max_shift_m: f64) -> Option<Projection> {
        if let Some(p) = self.project(xy_world).filter(|p| p.distance_inside_m >= min_inside_m - 1e-6) {
            return Some(p);
        }
        if !(xy_world.x.is_finite() && xy_world.y.is_finite() && min_inside_m.is_finite() && max_shift_m.is_finite() && max_shift_m >= 0.0) {
            return None;
        }
        let r = (max_shift_m / self.resolution_m).ceil() as i64 + 1;
        let (cx, cy) = self.grid_of(xy_world);
        let mut best: Option<(f64, usize)> = None;
        for y in (cy - r).max(0)..=(cy + r).min(N as i64 - 1) {
            for x in (cx - r).max(0)..=(cx + r).min(N as i64 - 1) {
                let k = y as usize * N + x as usize;
                if f64::from(self.inside_m[k]) < min_inside_m - 1e-6 {
                    continue;
                }
                let d = (self.centre_of(k) - xy_world).norm();
                if d <= max_shift_m + 1e-9 && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, k));
                }
            }
        }
        best.map(|(_, k)| self.projection(k, self.centre_of(k)))
    }

    fn height_at(&self, xy: Vector2<f64>) -> Option<f64> {
        let k = self.cell_of(xy)?;
        let h = self.heights_m[k];
        h.is_finite().then_some(f64::from(h))
    }

    fn max_height_in_box(&self, min: Vector2<f64>, max: Vector2<f64>) -> Option<f64> {
        if !(min.iter().chain(max.iter()).all(|v| v.is_finite()) && min.x <= max.x && min.y <= max.y) {
            return None;
        }
        let (x0, y0) = self.grid_of(min);
        let (x1, y1) = self.grid_of(max);
        let last = N as i64 - 1;
        if x1 < 0 || y1 < 0 || x0 > last || y0 > last {
            return None;
        }
        let mut best: Option<f32> = None;
        for y in y0.max(0)..=y1.min(last) {
            let row = &self.heights_m[y as usize * N..(y as usize + 1) * N];
            for &h in &row[x0.max(0) as usize..=x1.min(last) as usize] {
                if h.is_finite() && best.is_none_or(|b| h > b) {
                    best = Some(h);
                }
            }
        }
        best.map(f64::from)
    }
}

/// Per cell, the distance from its centre to the edge of the foothold cells' area, m (module
/// docs); -1 for a cell that is not a foothold.
fn inside_distance_m(foothold: &[bool], res: f64) -> Vec<f32> {
    const FAR: u32 = u32::MAX / 2;
    let mut d: Vec<u32> = foothold.iter().map(|&f| if f { FAR } else { 0 }).collect();
    // Cells beyond the grid are not footholds: a neighbour off the grid is at distance 0.
    let pass = |d: &mut Vec<u32>, order: &mut dyn Iterator<Item = usize>, offsets: &[(i64, i64, u32)]| {
        for k in order {
            if d[k] == 0 {
                continue;
            }
            let (x, y) = ((k % N) as i64, (k / N) as i64);
            for &(dx, dy, w) in offsets {
                let (nx, ny) = (x + dx, y + dy);
                let other = if nx >= 0 && ny >= 0 && nx < N as i64 && ny < N as i64 { d[ny as usize * N + nx as usize] } else { 0 };
                d[k] = d[k].min(other.saturating_add(w));
            }
        }
    };
    pass(&mut d, &mut (0..N * N), &[(-1, 0, 3), (-1, -1, 4), (0, -1, 3), (1, -1, 4)]);
    pass(&mut d, &mut (0..N * N).rev(), &[(1, 0, 3), (1, 1, 4), (0, 1, 3), (-1, 1, 4)]);
    d.into_iter().map(|v| if v == 0 { -1.0 } else { (f64::from(v) / 3.0 * res - 0.5 * res) as f32 }).collect()
}

/// The height map as the streaming planner's step surface: a step lands `margin_m` inside the
/// foothold cells, moved by at most `search_radius_m` to the nearest foothold cell deep enough;
/// with none that near it falls back to the ground plane, as on planar regions.
#[derive(Debug, Clone, Copy)]
pub struct OnHeightMap<'a> {
    /// The terrain.
    pub map: &'a HeightMapTerrain,
    /// Margin inside the foothold cells, m.
    pub margin_m: f64,
    /// Largest move, m.
    pub search_radius_m: f64,
}

impl<'a> OnHeightMap<'a> {
    /// `map` with the distances of `config`.
    pub fn new(map: &'a HeightMapTerrain, config: &HeightMapConfig) -> Self {
        Self { map, margin_m: config.margin_m, search_radius_m: config.search_radius_m }
    }
}

impl StepSurface for OnHeightMap<'_> {
    fn project(&self, xy_world_m: Vector2<f64>) -> Option<SurfacePoint> {
        let p = self.map.project_inside(xy_world_m, self.margin_m, self.search_radius_m)?;
        Some(SurfacePoint { point_world_m: p.point_world_m, normal_world: p.normal_world, region_id: p.region_id })
    }
}

#[cfg(test)]
#[path = "height_map_tests.rs"]
mod tests;
