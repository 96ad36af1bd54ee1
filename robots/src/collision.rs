//! The URDF's `<collision>` geometry, placed on the model's bodies.
//!
//! Owns reading the primitive shapes (box, cylinder, sphere, capsule) of every link and
//! placing each in the frame of the body the link belongs to after the fixed-joint merge, as
//! the inertias are, so a simulator can give each body the shapes its description publishes.
//! Meshes are not loaded: each one is skipped with a warning naming its link. It does not
//! decide which shapes a simulator uses (`cairn-sim` does) and never touches dynamics.

use crate::inertia_check::{FindingKind, UrdfFinding};
use crate::model::{FrameKind, Model};
use crate::spatial::Se3;

/// A primitive collision shape, in its own frame (URDF conventions: a cylinder or capsule runs
/// along its z axis, every shape is centred on its origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CollisionGeometry {
    /// A box of full side lengths x, y, z, m.
    Box {
        /// Side lengths, m.
        size_m: [f64; 3],
    },
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// A capsule along z: a cylinder of `length_m` with hemispherical ends.
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Length of the cylindrical part, m.
        length_m: f64,
    },
}

/// One collision shape of the robot, placed on a model body.
#[derive(Clone, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct CollisionShape {
    /// The URDF link that declares it.
    pub link: String,
    /// The model body the link belongs to (after the fixed-joint merge).
    pub body: usize,
    /// Placement of the shape's frame in the body frame.
    pub body_X_shape: Se3,
    /// The shape.
    pub geometry: CollisionGeometry,
}

/// Why a link's collision geometry cannot be used. Each variant names the link;
/// [`crate::UrdfLoadError::Collision`] carries it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CollisionReadError {
    /// A size or an origin coordinate is NaN or infinite.
    #[error("link `{link}` collision {index}: non-finite {field} {value}")]
    NonFinite {
        /// Link name.
        link: String,
        /// Index of the `<collision>` element within the link, from 0.
        index: usize,
        /// `origin xyz`, `origin rpy`, `box size`, `radius` or `length`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A size is zero or negative.
    #[error("link `{link}` collision {index}: {field} must be positive, got {value} m")]
    NonPositive {
        /// Link name.
        link: String,
        /// Index of the `<collision>` element within the link, from 0.
        index: usize,
        /// `box size`, `radius` or `length`.
        field: &'static str,
        /// The value, m.
        value: f64,
    },
}

fn checked(link: &str, index: usize, field: &'static str, values: &[f64], positive: bool) -> Result<(), CollisionReadError> {
    for &value in values {
        if !value.is_finite() {
            return Err(CollisionReadError::NonFinite { link: link.to_string(), index, field, value });
        }
        if positive && value <= 0.0 {
            return Err(CollisionReadError::NonPositive { link: link.to_string(), index, field, value });
        }
    }
    Ok(())
}

/// The primitive geometry of one `<collision>` element, `None` for a mesh.
fn geometry(link: &str, index: usize, g: &urdf_rs::Geometry) -> Result<Option<CollisionGeometry>, CollisionReadError> {
    use urdf_rs::Geometry as G;
    Ok(Some(match *g {
        G::Box { ref size } => {
            checked(link, index, "box size", &size.0, true)?;
            CollisionGeometry::Box { size_m: size.0 }
        }
        G::Cylinder { radius, length } => {
            checked(link, index, "radius", &[radius], true)?;
            checked(link, index, "length", &[length], true)?;
            CollisionGeometry::Cylinder { radius_m: radius, length_m: length }
        }
        G::Sphere { radius } => {
            checked(link, index, "radius", &[radius], true)?;
            CollisionGeometry::Sphere { radius_m: radius }
        }
        G::Capsule { radius, length } => {
            checked(link, index, "radius", &[radius], true)?;
            // A capsule of zero length is a sphere: allowed.
            checked(link, index, "length", &[length], false)?;
            if length < 0.0 {
                return Err(CollisionReadError::NonPositive { link: link.to_string(), index, field: "length", value: length });
            }
            CollisionGeometry::Capsule { radius_m: radius, length_m: length }
        }
        G::Mesh { .. } => return Ok(None),
    }))
}

/// Every primitive collision shape of `links`, placed on the bodies of `model` (built from the
/// same URDF), in link and element order. A mesh adds a warning naming its link to `findings`.
pub fn collision_shapes(links: &[urdf_rs::Link], model: &Model, findings: &mut Vec<UrdfFinding>) -> Result<Vec<CollisionShape>, CollisionReadError> {
    let mut shapes = Vec::new();
    for link in links {
        // A link and a joint may share a name: look for the link's frame.
        let Some(frame) = model.frames.iter().find(|f| f.kind == FrameKind::Link && f.name == link.name) else { continue };
        for (index, c) in link.collision.iter().enumerate() {
            checked(&link.name, index, "origin xyz", &c.origin.xyz.0, false)?;
            checked(&link.name, index, "origin rpy", &c.origin.rpy.0, false)?;
            let Some(geometry) = geometry(&link.name, index, &c.geometry)? else {
                let message = format!("collision {index} is a mesh, which the simulator does not load: ignored (give the body's shapes as primitives, or in the robot TOML's [collision])");
                tracing::warn!(link = %link.name, "{message}");
                findings.push(UrdfFinding { kind: FindingKind::MeshCollisionIgnored, element: format!("link `{}`", link.name), message });
                continue;
            };
            let origin = Se3::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0);
            shapes.push(CollisionShape { link: link.name.clone(), body: frame.body, body_X_shape: frame.body_X_frame.compose(&origin), geometry });
        }
    }
    Ok(shapes)
}
