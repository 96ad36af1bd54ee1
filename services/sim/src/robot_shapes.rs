//! Which collision shapes the simulated robot gets: the robot's own where its description
//! gives them, the sim config's `[shapes]` where it does not.
//!
//! Owns the choice, per part, in this order: the robot TOML's `[collision]` key, then the
//! URDF's primitive `<collision>` shapes, then `[shapes]`:
//! - the body: `collision.body_size_m` (one box at `collision.body_center_m`), else every URDF
//!   shape on the base body (the base link and the links fixed to it), else the
//!   `shapes.body_size_m` box centred on the base frame;
//! - each foot: the robot's sphere ([`cairn_robots::foot_sphere`]: `collision.foot_radius_m`,
//!   else the URDF's), else a sphere of `shapes.foot_radius_m` whose lowest point is the foot
//!   frame;
//! - thighs and shins: capsules of the `[shapes]` radii (the URDF's leg shapes are not used).
//!
//! It only decides; [`crate::world`] builds the rapier colliders.

use cairn_robots::collision::CollisionGeometry;
use cairn_robots::config::Robot;
use cairn_robots::foot_sphere::{foot_sphere as robot_foot_sphere, sphere_below_frame, FootSphere};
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

/// The sphere of foot `k`: the robot's own ([`cairn_robots::foot_sphere`]), else one of
/// `shapes.foot_radius_m` whose lowest point is the foot frame.
pub fn foot_sphere(robot: &Robot, shapes: &ShapesConfig, k: usize) -> FootSphere {
    robot_foot_sphere(robot, k).unwrap_or_else(|| {
        let frame = &robot.model.frames[robot.foot_frames[k]];
        sphere_below_frame(&frame.body_X_frame.translation, shapes.foot_radius_m)
    })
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

    /// The foot frame of foot `k`'s position on its body.
    fn foot(robot: &Robot, k: usize) -> Vector3<f64> {
        robot.model.frames[robot.foot_frames[k]].body_X_frame.translation
    }

    #[test]
    fn llama_describes_no_body_shapes_so_it_gets_the_sim_configs_box_and_its_own_feet() {
        let (robot, shapes) = (load("llama"), ShapesConfig::default());
        assert!(robot.collisions.is_empty());
        assert_eq!(body_shapes(&robot, &shapes), [BodyShape { base_X_shape: Se3::identity(), geometry: CollisionGeometry::Box { size_m: shapes.body_size_m } }]);
        assert_eq!(foot_sphere(&robot, &shapes, 0), sphere_below_frame(&foot(&robot, 0), 0.025));
    }

    #[test]
    fn a_robot_without_foot_spheres_gets_the_sim_configs() {
        let (mut robot, mut shapes) = (load("llama"), ShapesConfig::default());
        robot.config.collision.foot_radius_m = None;
        shapes.foot_radius_m = 0.04;
        assert_eq!(foot_sphere(&robot, &shapes, 1), sphere_below_frame(&foot(&robot, 1), 0.04));
    }

    #[test]
    fn anymal_gets_its_urdf_body_shapes_and_foot_spheres() {
        let (robot, shapes) = (load("anymal_c"), ShapesConfig::default());
        let body = body_shapes(&robot, &shapes);
        // Base box and four drive-housing cylinders, two faces of three shapes, IMU, LIDAR cage.
        assert_eq!(body.len(), 13);
        assert_eq!(body[0].geometry, CollisionGeometry::Box { size_m: [0.58, 0.14, 0.18] });
        for k in 0..4 {
            let s = foot_sphere(&robot, &shapes, k);
            assert_eq!(s.radius_m, 0.03);
            // The sole is the sphere's lowest point along the FOOT link's z.
            assert!(((s.centre_body_m - foot(&robot, k)).norm() - 0.03).abs() < 1e-12, "foot {k}: {} from the sole", (s.centre_body_m - foot(&robot, k)).norm());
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
        assert_eq!(foot_sphere(&robot, &shapes, 0), sphere_below_frame(&foot(&robot, 0), 0.025));
    }
}
