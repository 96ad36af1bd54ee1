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

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_robots::config::load_robot;

    fn load(name: &str) -> Robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../robots/{name}/{name}.toml"));
        load_robot(&path, None).unwrap_or_else(|e| panic!("{name} loads: {e}"))
    }

    /// The foot frame of foot `k`: its shin body and its position there.
    fn foot(robot: &Robot, k: usize) -> (usize, Vector3<f64>) {
        let f = &robot.model.frames[robot.foot_frames[k]];
        (f.body, f.body_X_frame.translation)
    }

    #[test]
    fn llama_describes_no_shapes_so_it_gets_the_sim_configs() {
        let (robot, shapes) = (load("llama"), ShapesConfig::default());
        assert!(robot.collisions.is_empty());
        assert_eq!(body_shapes(&robot, &shapes), [BodyShape { base_X_shape: Se3::identity(), geometry: CollisionGeometry::Box { size_m: shapes.body_size_m } }]);
        let (shin, at) = foot(&robot, 0);
        assert_eq!(foot_sphere(&robot, &shapes, shin, &at), FootPlacement::BelowFrame { radius_m: shapes.foot_radius_m });
    }

    #[test]
    fn anymal_gets_its_urdf_body_shapes_and_foot_spheres() {
        let (robot, shapes) = (load("anymal_c"), ShapesConfig::default());
        let body = body_shapes(&robot, &shapes);
        // Base box and four drive-housing cylinders, two faces of three shapes, IMU, LIDAR cage.
        assert_eq!(body.len(), 13);
        assert_eq!(body[0].geometry, CollisionGeometry::Box { size_m: [0.58, 0.14, 0.18] });
        for k in 0..4 {
            let (shin, at) = foot(&robot, k);
            let FootPlacement::Urdf(s) = foot_sphere(&robot, &shapes, shin, &at) else { panic!("foot {k} not the URDF's sphere") };
            assert_eq!(s.radius_m, 0.03);
            // The sole is the sphere's lowest point along the FOOT link's z.
            assert!(((s.centre_shin_m - at).norm() - 0.03).abs() < 1e-12, "foot {k}: {} from the sole", (s.centre_shin_m - at).norm());
        }
    }

    #[test]
    fn the_robot_tomls_collision_keys_replace_the_urdfs_shapes() {
        let (mut robot, shapes) = (load("anymal_c"), ShapesConfig::default());
        robot.config.collision.body_size_m = Some([0.7, 0.3, 0.2]);
        robot.config.collision.body_center_m = [0.0, 0.0, 0.02];
        robot.config.collision.foot_radius_m = Some(0.025);
        let body = body_shapes(&robot, &shapes);
        assert_eq!(body.len(), 1);
        assert_eq!(body[0].geometry, CollisionGeometry::Box { size_m: [0.7, 0.3, 0.2] });
        assert_eq!(body[0].base_X_shape.translation, Vector3::new(0.0, 0.0, 0.02));
        let (shin, at) = foot(&robot, 0);
        assert_eq!(foot_sphere(&robot, &shapes, shin, &at), FootPlacement::BelowFrame { radius_m: 0.025 });
    }

    #[test]
    fn a_urdf_sphere_that_does_not_hold_the_foot_frame_is_not_the_foot() {
        let (robot, shapes) = (load("anymal_c"), ShapesConfig::default());
        let (shin, at) = foot(&robot, 0);
        let below = at - Vector3::new(0.0, 0.0, 0.1);
        assert_eq!(foot_sphere(&robot, &shapes, shin, &below), FootPlacement::BelowFrame { radius_m: shapes.foot_radius_m });
    }
}
