//! Terrain truth: a course's walkable surfaces as the planar regions perception will publish,
//! so planners and closed-loop tests run before perception exists.
//!
//! Owns the conversion from course geometry ([`crate::course`]) to [`PlanarRegions`]; it
//! builds no physics and reads no channel. The regions are in the course's frame, which is
//! the simulator's world frame.
//!
//! **What becomes a region**, each with one convex polygon whose vertices are also the hull
//! (counter-clockwise seen from the region's +z), region frames as quaternions stored
//! x, y, z, w:
//! - the ground (id 0, when the course has one): a level rectangle at the ground height over
//!   the course's extent ([`Course::extent_xy`]) plus [`CourseRegionsConfig::ground_margin_m`]
//!   on every side. The ground runs under the boxes too (a hull has no holes): where regions
//!   overlap in x-y the highest one is the surface, as a planner projecting down finds it;
//! - every box's top face (ids 1.. in file order): the face whose outward normal points most
//!   upward, so a tilted box gives its tilted face and a box rolled past 45 degrees the side
//!   now on top; frame on the face's centre, z along its normal, x and y along the box's
//!   in-face edges;
//! - every ramp's top face (after the boxes, file order), the sloped face the simulator
//!   builds (its yaw, then the rise about the new y);
//! - height fields (after the ramps): the simulator triangulates each grid cell. Each cell
//!   becomes a region on the least-squares plane of its four corners; neighbouring cells whose
//!   corners all lie within [`CourseRegionsConfig::height_field_tolerance_m`] of a seed cell's
//!   plane merge with it into one rectangle (greedy: grow along the row, then whole rows), so
//!   a flat or planar field costs one region and broken concrete one per cell. Within a cell
//!   the plane is off the triangulated surface by at most a quarter of its corners' twist
//!   `|h00 - h10 - h01 + h11|`; a twisted cell (that quarter over the tolerance) never merges.
//!
//! - every rock's upward faces (after the height fields; fields in file order, rocks in their
//!   field's order, faces in hull order): each planar hull face ([`crate::rocks::RockFace`])
//!   whose outward normal is within [`CourseRegionsConfig::rock_face_max_tilt_deg`] of +z and
//!   whose area is at least [`CourseRegionsConfig::rock_face_min_area_m2`], its polygon the
//!   face itself; frame on the face's centroid, z along its normal, x along world x laid into
//!   the face. As for a tilted box, the planners judge the steepness they stand on; the steep
//!   bevels are left out as a box's sides are (the rocks' flat tops reach within a few cm of
//!   their feet, `top_fraction`).
//!
//! A course with more surfaces than [`MAX_REGIONS`] is refused with the count
//! ([`CourseRegionsError::TooManyRegions`]). The header is left zeroed for the caller to stamp.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use shared_types::{PlanarRegion, PlanarRegions, Pose, SampleValidateError, Validate, MAX_POLYGON_VERTICES, MAX_REGIONS};

use crate::course::{BoxElement, Course, HeightField, Ramp};
use crate::rocks::{RockFace, RockFieldError};

/// How course geometry becomes regions (`[course_regions]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CourseRegionsConfig {
    /// Ground region beyond the course's extent on each side, m. Default 3: more than a
    /// stance length (about 1 m) plus the planner's reach (0.5 m) around the start and goal.
    pub ground_margin_m: f64,
    /// Largest distance of a height-field corner from the plane of the region it merges into,
    /// m. Default 0.002: well under the 1 cm the courses treat as level (stone heights).
    pub height_field_tolerance_m: f64,
    /// Steepest rock face that becomes a region, deg from level. Default 45: IHMC's walkable
    /// limit, the tilt the perception evaluation keeps (`WALKABLE_TILT_DEG` in the lockstep
    /// crate); the A* planner stands on 26 deg at most (`astar.max_surface_incline_rad`).
    /// Measured on the rock field at 84 (about the planners' limit for a usable region, a
    /// normal z of 0.1, the bevels in the terrain the riser, cliff and leg checks see): the A*
    /// search ended every plan at its 5 s limit short of the goal (768-3664 expansions, cliff
    /// rejections first), against 33 expansions at 45.
    pub rock_face_max_tilt_deg: f64,
    /// Smallest rock face that becomes a region, m^2. Default 1e-4 (1 x 1 cm): slivers where
    /// two faces nearly meet, far under a 5 cm foot.
    pub rock_face_min_area_m2: f64,
}

impl Default for CourseRegionsConfig {
    fn default() -> Self {
        Self { ground_margin_m: 3.0, height_field_tolerance_m: 0.002, rock_face_max_tilt_deg: 45.0, rock_face_min_area_m2: 1e-4 }
    }
}

/// Why a [`CourseRegionsConfig`] was refused (the key named).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CourseRegionsConfigError {
    /// A value that must be zero or positive is not.
    #[error("course_regions.{0} must be a finite number, zero or positive")]
    Negative(&'static str),
    /// The rock faces' tilt limit is not an angle from level to vertical.
    #[error("course_regions.rock_face_max_tilt_deg must be 0 to 90")]
    RockTilt,
}

impl CourseRegionsConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), CourseRegionsConfigError> {
        for (key, v) in [("ground_margin_m", self.ground_margin_m), ("height_field_tolerance_m", self.height_field_tolerance_m), ("rock_face_min_area_m2", self.rock_face_min_area_m2)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CourseRegionsConfigError::Negative(key));
            }
        }
        if !(0.0..=90.0).contains(&self.rock_face_max_tilt_deg) {
            return Err(CourseRegionsConfigError::RockTilt);
        }
        Ok(())
    }
}

/// Why a course's regions could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CourseRegionsError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] CourseRegionsConfigError),
    /// More surfaces than a sample carries.
    #[error("course {course}: {count} planar regions, a sample carries at most {max}")]
    TooManyRegions {
        /// The course.
        course: String,
        /// Regions the course needs.
        count: usize,
        /// [`MAX_REGIONS`].
        max: usize,
    },
    /// A height field that is not a grid (a course built in code, past the file's checks).
    #[error("course {course}: height_fields[{index}] needs at least 2 x 2 heights in equal rows and a positive cell")]
    BadHeightField {
        /// The course.
        course: String,
        /// Index in the course.
        index: usize,
    },
    /// A rock field whose rocks could not be made (a course built in code, past the file's
    /// checks).
    #[error("course {course}: rock_fields[{index}]: {source}")]
    BadRockField {
        /// The course.
        course: String,
        /// Index in the course.
        index: usize,
        /// Why.
        source: RockFieldError,
    },
    /// A rock face with more corners than a region polygon carries.
    #[error("course {course}: rock_fields[{index}]: a face with {corners} corners, a region polygon carries at most {max}")]
    RockFaceTooLarge {
        /// The course.
        course: String,
        /// The field's index in the course.
        index: usize,
        /// The face's corners.
        corners: usize,
        /// [`MAX_POLYGON_VERTICES`].
        max: usize,
    },
    /// The regions fail the sample's own checks (non-finite or out-of-world geometry).
    #[error("course {course}: {source}")]
    Invalid {
        /// The course.
        course: String,
        /// The failed check.
        source: SampleValidateError,
    },
}

/// `course`'s walkable surfaces with the default [`CourseRegionsConfig`] (module docs).
pub fn course_planar_regions(course: &Course) -> Result<Box<PlanarRegions>, CourseRegionsError> {
    course_planar_regions_with(course, &CourseRegionsConfig::default())
}

/// `course`'s walkable surfaces as planar regions in the course's frame (module docs).
pub fn course_planar_regions_with(course: &Course, config: &CourseRegionsConfig) -> Result<Box<PlanarRegions>, CourseRegionsError> {
    config.validate()?;
    let mut patches = Vec::new();
    for (index, h) in course.height_fields.iter().enumerate() {
        if !is_grid(h) {
            return Err(CourseRegionsError::BadHeightField { course: course.name.clone(), index });
        }
        patches.extend(height_field_patches(h, config.height_field_tolerance_m));
    }
    let rock_faces = rock_surfaces(course, config)?;
    let count = usize::from(course.ground.is_some()) + course.boxes.len() + course.ramps.len() + patches.len() + rock_faces.len();
    if count > MAX_REGIONS {
        return Err(CourseRegionsError::TooManyRegions { course: course.name.clone(), count, max: MAX_REGIONS });
    }
    let mut out: Box<PlanarRegions> = bytemuck::zeroed_box();
    let mut push = |surface: Surface| {
        out.regions[out.len as usize] = surface.region();
        out.len += 1;
    };
    if let Some(g) = &course.ground {
        push(ground_surface(course.extent_xy(), g.height_m, config.ground_margin_m));
    }
    // Ids: 0 is the ground's even when there is none, so a box keeps its id across courses
    // that differ only in the floor.
    let mut id = 1;
    for b in &course.boxes {
        push(Surface { id, ..box_top(b) });
        id += 1;
    }
    for r in &course.ramps {
        push(Surface { id, ..ramp_top(r) });
        id += 1;
    }
    for p in &patches {
        push(Surface { id, ..p.surface() });
        id += 1;
    }
    for f in rock_faces {
        push(Surface { id, ..f });
        id += 1;
    }
    out.validate().map_err(|source| CourseRegionsError::Invalid { course: course.name.clone(), source })?;
    Ok(out)
}

/// A planar convex polygon in the world: its frame (columns: in-plane x, in-plane y, normal)
/// and its corners (3 to [`MAX_POLYGON_VERTICES`]), counter-clockwise about the normal.
#[derive(Debug, Clone)]
struct Surface {
    id: u32,
    origin_world: Vector3<f64>,
    rotation_world: Rotation3<f64>,
    corners_world: Vec<Vector3<f64>>,
}

impl Surface {
    /// The surface with its frame `[x, y, normal]` at `origin` and corners `origin + x_i x +
    /// y_i y` for the rectangle of half sides `hx`, `hy`.
    fn rectangle(origin: Vector3<f64>, axes: [Vector3<f64>; 3], hx: f64, hy: f64) -> Self {
        let [x, y, _] = axes;
        let corners_world = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| origin + x * (sx * hx) + y * (sy * hy)).to_vec();
        Self { id: 0, origin_world: origin, rotation_world: Rotation3::from_matrix_unchecked(Matrix3::from_columns(&axes)), corners_world }
    }

    fn region(&self) -> PlanarRegion {
        let mut r: PlanarRegion = bytemuck::Zeroable::zeroed();
        r.id = self.id;
        let q = UnitQuaternion::from_rotation_matrix(&self.rotation_world);
        let o = self.origin_world;
        r.world_pose_region = Pose { position_m: [o.x, o.y, o.z], orientation_xyzw: [q.i, q.j, q.k, q.w] };
        let inverse = self.rotation_world.inverse();
        // At most a polygon's vertices (the rock faces are checked when they are made).
        let mut points: Vec<[f32; 2]> = self
            .corners_world
            .iter()
            .take(MAX_POLYGON_VERTICES)
            .map(|c| {
                let p = inverse * (c - o);
                [p.x as f32, p.y as f32]
            })
            .collect();
        // Counter-clockwise by construction; a degenerate frame (NaN) is caught by validate.
        if signed_area(&points) < 0.0 {
            points.reverse();
        }
        let n = points.len();
        r.hull_len = n as u32;
        r.hull_region_m[..n].copy_from_slice(&points);
        r.polygon_count = 1;
        r.polygons[0].len = n as u32;
        r.polygons[0].vertices_region_m[..n].copy_from_slice(&points);
        r
    }
}

fn signed_area(p: &[[f32; 2]]) -> f64 {
    let n = p.len();
    (0..n).map(|i| f64::from(p[i][0]) * f64::from(p[(i + 1) % n][1]) - f64::from(p[(i + 1) % n][0]) * f64::from(p[i][1])).sum::<f64>() * 0.5
}

fn ground_surface(extent: [f64; 4], height_m: f64, margin_m: f64) -> Surface {
    let [x0, y0, x1, y1] = extent;
    let origin = Vector3::new(0.5 * (x0 + x1), 0.5 * (y0 + y1), height_m);
    Surface::rectangle(origin, [Vector3::x(), Vector3::y(), Vector3::z()], 0.5 * (x1 - x0) + margin_m, 0.5 * (y1 - y0) + margin_m)
}

/// Roll-pitch-yaw (fixed axes x, y, z) as the simulator reads it ([`crate::world::rpy`]).
fn rpy(r: [f64; 3]) -> Rotation3<f64> {
    Rotation3::from_euler_angles(r[0], r[1], r[2])
}

fn box_top(b: &BoxElement) -> Surface {
    let rotation = rpy(b.rpy_rad);
    let axis = |k: usize| rotation * Vector3::ith(k, 1.0);
    // The face whose outward normal (+-axis k) points most upward.
    let mut best = (0, 1.0, f64::NEG_INFINITY);
    for k in 0..3 {
        for sign in [1.0, -1.0] {
            let up = sign * axis(k).z;
            if up > best.2 {
                best = (k, sign, up);
            }
        }
    }
    let (k, sign, _) = best;
    let (a, c) = ((k + 1) % 3, (k + 2) % 3);
    // axis(a) x axis(c) = axis(k): swap the in-face axes on the -k face to keep x, y, normal
    // right-handed.
    let (u, v) = if sign > 0.0 { (a, c) } else { (c, a) };
    let normal = axis(k) * sign;
    let origin = Vector3::from(b.center_m) + normal * (0.5 * b.size_m[k]);
    Surface::rectangle(origin, [axis(u), axis(v), normal], 0.5 * b.size_m[u], 0.5 * b.size_m[v])
}

fn ramp_top(r: &Ramp) -> Surface {
    // As the simulator's slab: its yaw, then the rise, a rotation of -angle about the new y.
    let a = r.angle_deg.to_radians();
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), r.yaw_rad) * Rotation3::from_axis_angle(&Vector3::y_axis(), -a);
    let slope_len = r.length_m / a.cos();
    let origin = Vector3::from(r.bottom_center_m) + rotation * Vector3::new(0.5 * slope_len, 0.0, 0.0);
    let axes = [0, 1, 2].map(|k| rotation * Vector3::ith(k, 1.0));
    Surface::rectangle(origin, axes, 0.5 * slope_len, 0.5 * r.width_m)
}

/// The rocks' upward faces as surfaces (module docs), in order.
fn rock_surfaces(course: &Course, config: &CourseRegionsConfig) -> Result<Vec<Surface>, CourseRegionsError> {
    let min_up = config.rock_face_max_tilt_deg.to_radians().cos();
    let mut out = Vec::new();
    for (index, field) in course.rock_fields.iter().enumerate() {
        let rocks = field.rocks().map_err(|source| CourseRegionsError::BadRockField { course: course.name.clone(), index, source })?;
        for face in rocks.iter().flat_map(|r| &r.faces) {
            if face.normal.z < min_up || face.area_m2 < config.rock_face_min_area_m2 {
                continue;
            }
            if face.vertices_m.len() > MAX_POLYGON_VERTICES {
                return Err(CourseRegionsError::RockFaceTooLarge { course: course.name.clone(), index, corners: face.vertices_m.len(), max: MAX_POLYGON_VERTICES });
            }
            out.push(rock_face(face));
        }
    }
    Ok(out)
}

/// A rock face as a surface: frame on its centroid, z its normal, x world x laid into it.
fn rock_face(face: &RockFace) -> Surface {
    let n = face.normal;
    let origin = face.vertices_m.iter().sum::<Vector3<f64>>() / face.vertices_m.len() as f64;
    // World y for a face turned nearly to x (a tilt limit near 90 deg).
    let along = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let x = (along - n * n.dot(&along)).normalize();
    let y = n.cross(&x);
    Surface { id: 0, origin_world: origin, rotation_world: Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, n])), corners_world: face.vertices_m.clone() }
}

fn is_grid(h: &HeightField) -> bool {
    let cols = h.heights_m.first().map_or(0, Vec::len);
    h.heights_m.len() >= 2 && cols >= 2 && h.heights_m.iter().all(|r| r.len() == cols) && h.cell_m.is_finite() && h.cell_m > 0.0
}

/// A plane `z = z0 + sx (x - x0) + sy (y - y0)`, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HeightPlane {
    point: Vector3<f64>,
    slope_x: f64,
    slope_y: f64,
}

impl HeightPlane {
    fn z_at(&self, x: f64, y: f64) -> f64 {
        self.point.z + self.slope_x * (x - self.point.x) + self.slope_y * (y - self.point.y)
    }
}

/// A rectangle of height-field cells `[i0, i1) x [j0, j1)` on one plane.
#[derive(Debug, Clone, Copy, PartialEq)]
struct HeightPatch {
    plane: HeightPlane,
    /// World x-y corners `[x0, y0, x1, y1]`.
    rect_xy: [f64; 4],
}

impl HeightPatch {
    fn surface(&self) -> Surface {
        let [x0, y0, x1, y1] = self.rect_xy;
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let p = &self.plane;
        let origin = Vector3::new(cx, cy, p.z_at(cx, cy));
        let x = Vector3::new(1.0, 0.0, p.slope_x).normalize();
        let normal = Vector3::new(-p.slope_x, -p.slope_y, 1.0).normalize();
        let y = normal.cross(&x);
        let corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)].map(|(a, b)| Vector3::new(a, b, p.z_at(a, b))).to_vec();
        Surface { id: 0, origin_world: origin, rotation_world: Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, normal])), corners_world: corners }
    }
}

/// The height field's corner `(i, j)`, world frame.
fn grid_point(h: &HeightField, i: usize, j: usize) -> Vector3<f64> {
    Vector3::new(h.origin_m[0] + i as f64 * h.cell_m, h.origin_m[1] + j as f64 * h.cell_m, h.origin_m[2] + h.heights_m[i][j])
}

/// The least-squares plane of cell `(i, j)`'s four corners and the distance of each corner
/// from it (a quarter of the twist).
fn cell_plane(h: &HeightField, i: usize, j: usize) -> (HeightPlane, f64) {
    let [p00, p10, p01, p11] = [grid_point(h, i, j), grid_point(h, i + 1, j), grid_point(h, i, j + 1), grid_point(h, i + 1, j + 1)];
    let centre = (p00 + p10 + p01 + p11) / 4.0;
    let slope_x = ((p10.z + p11.z) - (p00.z + p01.z)) / (2.0 * h.cell_m);
    let slope_y = ((p01.z + p11.z) - (p00.z + p10.z)) / (2.0 * h.cell_m);
    let residual = 0.25 * (p00.z - p10.z - p01.z + p11.z).abs();
    (HeightPlane { point: centre, slope_x, slope_y }, residual)
}

fn cell_fits(h: &HeightField, plane: &HeightPlane, i: usize, j: usize, tolerance_m: f64) -> bool {
    [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)].iter().all(|&(a, b)| {
        let p = grid_point(h, a, b);
        (p.z - plane.z_at(p.x, p.y)).abs() <= tolerance_m
    })
}

/// The height field's cells merged greedily into planar rectangles (module docs).
fn height_field_patches(h: &HeightField, tolerance_m: f64) -> Vec<HeightPatch> {
    let (ni, nj) = (h.heights_m.len() - 1, h.heights_m[0].len() - 1);
    let mut taken = vec![false; ni * nj];
    let mut out = Vec::new();
    for i0 in 0..ni {
        for j0 in 0..nj {
            if taken[i0 * nj + j0] {
                continue;
            }
            let (plane, residual) = cell_plane(h, i0, j0);
            let (mut i1, mut j1) = (i0 + 1, j0 + 1);
            if residual <= tolerance_m {
                let free_fit = |i: usize, j: usize, taken: &[bool]| !taken[i * nj + j] && cell_fits(h, &plane, i, j, tolerance_m);
                while j1 < nj && free_fit(i0, j1, &taken) {
                    j1 += 1;
                }
                while i1 < ni && (j0..j1).all(|j| free_fit(i1, j, &taken)) {
                    i1 += 1;
                }
            }
            for i in i0..i1 {
                taken[i * nj + j0..i * nj + j1].fill(true);
            }
            let (a, b) = (grid_point(h, i0, j0), grid_point(h, i1, j1));
            out.push(HeightPatch { plane, rect_xy: [a.x, a.y, b.x, b.y] });
        }
    }
    out
}

#[cfg(test)]
#[path = "course_regions_tests.rs"]
mod tests;
