//! What the planners ask of a terrain model, whichever perception output it comes from: the
//! vertical projection of a foothold (with the inward shift away from edges), the height field
//! and an upper bound on the height over a box (the collision pre-checks).
//!
//! Owns the [`TerrainModel`] trait. Two models implement it: [`crate::regions::RegionMap`]
//! (planar regions) and [`crate::height_map::HeightMapTerrain`] (the foothold height map). The
//! A* planner takes a `&dyn TerrainModel`, so that it runs unchanged on either. Making A*
//! generic over this trait was chosen over turning a height map into planar regions: A* only
//! ever asks these four questions, each has a direct answer on a grid (a cell's height, a
//! search among the neighbouring cells, a maximum over the cells under a box), while one region
//! per good-cell cluster would have to invent polygons and planes for shapes the grid already
//! describes exactly, and pay for a polygon index per sample.

use nalgebra::Vector2;

use crate::regions::{Projection, RegionMap};

/// A terrain the planners can place footholds on (module docs).
pub trait TerrainModel {
    /// The vertical projection of `xy_world` onto a foothold surface; None where there is
    /// none (or for a non-finite point). `distance_inside_m` is the x-y distance to the edge
    /// of the foothold surface containing the point.
    fn project(&self, xy_world: Vector2<f64>) -> Option<Projection>;

    /// As [`Self::project`], but a point nearer the edge than `min_inside_m`, or off every
    /// foothold surface, is moved by at most `max_shift_m` to a point at least `min_inside_m`
    /// inside; None when no such point exists.
    fn project_inside(&self, xy_world: Vector2<f64>, min_inside_m: f64, max_shift_m: f64) -> Option<Projection>;

    /// The terrain's height at `xy`, m, footholds or not (the height field the leg-clearance
    /// rule samples); None where nothing is known.
    fn height_at(&self, xy: Vector2<f64>) -> Option<f64>;

    /// An upper bound on the terrain height over the x-y box `min`..`max`; None when nothing
    /// known touches it.
    fn max_height_in_box(&self, min: Vector2<f64>, max: Vector2<f64>) -> Option<f64>;
}

impl TerrainModel for RegionMap {
    fn project(&self, xy_world: Vector2<f64>) -> Option<Projection> {
        RegionMap::project(self, xy_world)
    }

    fn project_inside(&self, xy_world: Vector2<f64>, min_inside_m: f64, max_shift_m: f64) -> Option<Projection> {
        RegionMap::project_inside(self, xy_world, min_inside_m, max_shift_m)
    }

    fn height_at(&self, xy: Vector2<f64>) -> Option<f64> {
        RegionMap::height_at(self, xy)
    }

    fn max_height_in_box(&self, min: Vector2<f64>, max: Vector2<f64>) -> Option<f64> {
        RegionMap::max_height_in_box(self, min, max)
    }
}
