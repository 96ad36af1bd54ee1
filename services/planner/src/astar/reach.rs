//! A necessary condition for a plan, checked before the search: on the foothold lattice, the
//! cells a foot can stand on (a projection inside a region not steeper than the incline
//! limit) connected by single steps within reach must link some start foot to a cell near each
//! of the goal's X-Gait vertices. Cheap (a flood fill over a box around start and goal); it
//! turns a gap wider than the reach into an immediate error rather than a search that ends
//! at the time limit.

use std::collections::VecDeque;

use nalgebra::Vector2;

use super::config::AstarConfig;
use crate::terrain_model::TerrainModel;

/// How far beyond the start and goal the flood fill may wander, m.
const MARGIN_M: f64 = 2.0;
/// Most cells the flood fill considers; beyond it the check passes (it is only a shortcut).
const MAX_CELLS: usize = 400_000;

/// Whether every one of `goal_vertices` has a standable cell within `radius_m` that steps
/// within reach connect to one of `start_xy` (None: all connected; Some(k): goal vertex k is
/// not).
pub fn disconnected_goal_vertex(config: &AstarConfig, map: &dyn TerrainModel, start_xy: &[Vector2<f64>], goal_vertices: &[Vector2<f64>], radius_m: f64) -> Option<usize> {
    let h = config.lattice_m;
    let (mut lo, mut hi) = (start_xy[0], start_xy[0]);
    for p in start_xy.iter().chain(goal_vertices) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    lo -= Vector2::repeat(MARGIN_M);
    hi += Vector2::repeat(MARGIN_M);
    let nx = ((hi.x - lo.x) / h).ceil() as usize + 1;
    let ny = ((hi.y - lo.y) / h).ceil() as usize + 1;
    if nx.saturating_mul(ny) > MAX_CELLS {
        return None;
    }
    let centre = |i: usize, j: usize| lo + Vector2::new(i as f64, j as f64) * h;
    let cos_incline = config.max_surface_incline_rad.cos();
    // 0 unknown, 1 standable, 2 not, 3 reached.
    let mut state = vec![0u8; nx * ny];
    let standable = |state: &mut [u8], i: usize, j: usize| {
        let s = &mut state[j * nx + i];
        if *s == 0 {
            let ok = map.project_inside(centre(i, j), config.min_inside_m, config.max_wiggle_m + 0.5 * h).is_some_and(|p| p.normal_world.z >= cos_incline);
            *s = if ok { 1 } else { 2 };
        }
        *s == 1
    };
    let cell_of = |p: &Vector2<f64>| (((p.x - lo.x) / h).round() as usize, ((p.y - lo.y) / h).round() as usize);
    let mut queue = VecDeque::new();
    for p in start_xy {
        let (i, j) = cell_of(p);
        state[j * nx + i] = 3;
        queue.push_back((i, j));
    }
    let r = (config.max_step_reach_m / h).floor() as i64;
    while let Some((i, j)) = queue.pop_front() {
        for dj in -r..=r {
            for di in -r..=r {
                if di * di + dj * dj > r * r {
                    continue;
                }
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                    continue;
                }
                let (a, b) = (a as usize, b as usize);
                if standable(&mut state, a, b) {
                    state[b * nx + a] = 3;
                    queue.push_back((a, b));
                }
            }
        }
    }
    let rc = (radius_m / h).ceil() as i64;
    goal_vertices.iter().position(|g| {
        let (gi, gj) = cell_of(g);
        let reached = (-rc..=rc).any(|dj| {
            (-rc..=rc).any(|di| {
                let (a, b) = (gi as i64 + di, gj as i64 + dj);
                a >= 0 && b >= 0 && a < nx as i64 && b < ny as i64 && state[b as usize * nx + a as usize] == 3 && (centre(a as usize, b as usize) - g).norm() <= radius_m
            })
        });
        !reached
    })
}
