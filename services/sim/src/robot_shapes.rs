//! Which collision shapes the simulated robot gets: the robot's own where its description
//! gives them, the sim config's `[shapes]` where it does not.
//!
//! Owns the choice, per part, in this order: the robot TOML's `[collision]` key, then the
//! URDF's primitive `<collision>` shapes, then `[shapes]`:
//! - the body: `collision.body_size_m` (one box at `collision.body_center_m`), else every URDF
//!   shape on the base body (the base link and the links fixed to it), else the
//!   `shapes.body_size_m` box centred on the base frame;
//! - each foot: a sphere of `collision.foot_radius_m` whose lowest point is the foot frame,
//!   else the URDF sphere on the foot's body that holds the foot frame (as placed there), else
//!   a sphere of `shapes.foot_radius_m` placed as the first;
//! - thighs and shins: capsules of the `[shapes]` radii (the URDF's leg shapes are not used).
//!
//! It only decides; [`crate::world`] builds the rapier colliders.

use cairn_robots::collision::CollisionGeometry;
use cairn_robots::config::Robot;
use cairn_robots::spatial::Se3;
use nalgebra::Vector3;

use crate::config::ShapesConfig;

/// A body shape: its placement in the base frame and its geometry.
#[derive(Clone, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct BodyShape {
    /// Placement of the shape's frame in the base frame.
    pub base_X_shape: Se3,
    /// The shape (URDF conventions: cylinders and capsules along z).
    pub geometry: CollisionGeometry,
}

/// A foot sphere on its shin body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootSphere {
    /// Centre in the shin body frame, m.
    pub centre_shin_m: Vector3<f64>,
    /// Radius, m.
    pub radius_m: f64,
}

/// The shapes of the robot's body (the base), in the order the URDF lists them.
pub fn body_shapes(robot: &Robot, shapes: &ShapesConfig) -> Vec<BodyShape> {
    let c = &robot.config.collision;
    if let Some(size_m) = c.body_size_m {
        return vec![BodyShape { base_X_shape: translation(c.body_center_m), geometry: CollisionGeometry::Box { size_m } }];
    }
    let urdf: Vec<BodyShape> = robot.collisions.iter().filter(|s| s.body == 0).map(|s| BodyShape { base_X_shape: s.body_X_shape, geometry: s.geometry }).collect();
    if !urdf.is_empty() {
        return urdf;
    }
    vec![BodyShape { base_X_shape: Se3::identity(), geometry: CollisionGeometry::Box { size_m: shapes.body_size_m } }]
}

/// Relative slack on "the foot frame lies in the sphere": the frame is usually on its surface.
const ON_SURFACE_TOLERANCE: f64 = 1e-9;

/// The URDF sphere on `shin` that holds the point `foot_shin_m` (inside or on its surface),
/// the one with the nearest centre if several do.
fn urdf_foot_sphere(robot: &Robot, shin: usize, foot_shin_m: &Vector3<f64>) -> Option<FootSphere> {
    robot
        .collisions
        .iter()
        .filter(|s| s.body == shin)
        .filter_map(|s| match s.geometry {
            CollisionGeometry::Sphere { radius_m } => Some(FootSphere { centre_shin_m: s.body_X_shape.translation, radius_m }),
            _ => None,
        })
        .map(|f| ((f.centre_shin_m - foot_shin_m).norm(), f))
        .filter(|(d, f)| *d <= f.radius_m * (1.0 + ON_SURFACE_TOLERANCE))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, f)| f)
}

/// The foot sphere's radius when it is placed by the foot frame (its lowest point there),
/// or the URDF's sphere, for the foot at `foot_shin_m` on body `shin`.
pub fn foot_sphere(robot: &Robot, shapes: &ShapesConfig, shin: usize, foot_shin_m: &Vector3<f64>) -> FootPlacement {
    match robot.config.collision.foot_radius_m {
        Some(r) => FootPlacement::BelowFrame { radius_m: r },
        None => urdf_foot_sphere(robot, shin, foot_shin_m).map_or(FootPlacement::BelowFrame { radius_m: shapes.foot_radius_m }, FootPlacement::Urdf),
    }
}

/// How a foot sphere is placed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FootPlacement {
    /// Its lowest point, along the shin-to-foot direction, is the foot frame.
    BelowFrame {
        /// Radius, m.
        radius_m: f64,
    },
    /// Where the URDF puts it.
    Urdf(FootSphere),
}

impl FootPlacement {
    /// The sphere's radius, m.
    pub fn radius_m(&self) -> f64 {
        match self {
            FootPlacement::BelowFrame { radius_m } => *radius_m,
            FootPlacement::Urdf(f) => f.radius_m,
        }
    }
}

fn translation(xyz: [f64; 3]) -> Se3 {
    Se3::new(nalgebra::Matrix3::identity(), Vector3::from(xyz))
}
