//! The robot model: kinematic tree, joint placements, body inertias, frames and limits.
//!
//! Owns [`Model`], which is built once (by the URDF loader or by [`ModelBuilder`]) and never
//! changes afterwards, and the configuration-space operations that only need the model
//! (neutral configuration, integration on the free-flyer Lie group). It owns no scratch memory:
//! that lives in [`crate::Data`].
//!
//! Body 0 is always the floating base, attached to the world by a free-flyer joint. Every other
//! body has exactly one one-degree-of-freedom joint to its parent, and parents come before
//! children, so a forward loop over bodies is a root-to-leaf sweep.

use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};

use crate::spatial::{Inertia, Motion, OriginInertia, Se3};

/// Standard gravity used by default, m/s^2, along world -z (Pinocchio's default too).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

/// In which frame a Jacobian, velocity or acceleration is expressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// The frame itself: linear part is the velocity of the frame origin, both parts in the
    /// frame's own axes.
    Local,
    /// The world frame at the world origin: the linear part is the velocity of the (fictitious)
    /// body point currently at the world origin; axes are world axes.
    World,
    /// The frame origin with world axes: linear part is the velocity of the frame origin in
    /// world axes, angular part the angular velocity in world axes. This is what contact and
    /// foot tasks want.
    LocalWorldAligned,
}

/// The joint connecting a body to its parent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Six degrees of freedom: position in world and orientation quaternion (nq 7, nv 6).
    FreeFlyer,
    /// Rotation about a unit axis of the joint frame (nq 1, nv 1).
    Revolute {
        /// Unit axis in the joint frame.
        axis: Unit<Vector3<f64>>,
        /// False for URDF `continuous` joints, which have no position limits.
        bounded: bool,
    },
    /// Translation along a unit axis of the joint frame (nq 1, nv 1).
    Prismatic {
        /// Unit axis in the joint frame.
        axis: Unit<Vector3<f64>>,
    },
}

impl JointKind {
    /// Number of configuration coordinates.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 7,
            _ => 1,
        }
    }

    /// Number of velocity coordinates.
    pub fn nv(&self) -> usize {
        match self {
            JointKind::FreeFlyer => 6,
            _ => 1,
        }
    }

    /// The motion subspace column of a one-dof joint, in the joint (child body) frame.
    /// The free flyer's subspace is the identity and has no single column: returns zero.
    #[inline]
    pub fn subspace(&self) -> Motion {
        match self {
            JointKind::FreeFlyer => Motion::zero(),
            JointKind::Revolute { axis, .. } => Motion::new(Vector3::zeros(), axis.into_inner()),
            JointKind::Prismatic { axis } => Motion::new(axis.into_inner(), Vector3::zeros()),
        }
    }

    /// The transform `joint_X_body` across a one-dof joint at coordinate `q`.
    #[inline]
    pub fn transform(&self, q: f64) -> Se3 {
        match self {
            JointKind::FreeFlyer => Se3::identity(),
            JointKind::Revolute { axis, .. } => Se3::new(rotation_about(axis, q), Vector3::zeros()),
            JointKind::Prismatic { axis } => Se3::new(nalgebra::Matrix3::identity(), axis.into_inner() * q),
        }
    }

    /// `parent_X_body` of a one-dof joint at coordinate `q`, given the joint placement: the
    /// same as `parent_X_joint.compose(&self.transform(q))`, with the zero parts skipped.
    #[inline]
    #[allow(non_snake_case)]
    pub fn placement(&self, parent_X_joint: &Se3, placement_is_translation: bool, q: f64) -> Se3 {
        match self {
            JointKind::Revolute { axis, .. } => {
                let r = rotation_about(axis, q);
                let rotation = if placement_is_translation { r } else { parent_X_joint.rotation * r };
                Se3::new(rotation, parent_X_joint.translation)
            }
            JointKind::Prismatic { axis } => Se3::new(
                parent_X_joint.rotation,
                parent_X_joint.translation + parent_X_joint.rotation * (axis.into_inner() * q),
            ),
            JointKind::FreeFlyer => *parent_X_joint,
        }
    }

    /// A short name for reports.
    pub fn type_name(&self) -> &'static str {
        match self {
            JointKind::FreeFlyer => "free-flyer",
            JointKind::Revolute { bounded: true, .. } => "revolute",
            JointKind::Revolute { bounded: false, .. } => "continuous",
            JointKind::Prismatic { .. } => "prismatic",
        }
    }
}

/// Limits of a one-dof joint, from the URDF `<limit>` element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit, rad or m (`-inf` for continuous joints).
    pub lower: f64,
    /// Upper position limit, rad or m (`+inf` for continuous joints).
    pub upper: f64,
    /// Effort limit, N m or N (0 when the URDF gives none).
    pub effort: f64,
    /// Velocity limit, rad/s or m/s (0 when the URDF gives none).
    pub velocity: f64,
}

/// One rigid body of the tree (links joined by fixed joints are merged into one body).
#[derive(Clone, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct Body {
    /// Name of the URDF link that defines the body frame.
    pub name: String,
    /// Name of the joint to the parent (`root_joint` for the free flyer, as in Pinocchio).
    pub joint_name: String,
    /// Parent body, `None` for the floating base.
    pub parent: Option<usize>,
    /// The joint to the parent.
    pub joint: JointKind,
    /// Placement of the joint frame in the parent body frame (identity for the base).
    pub parent_X_joint: Se3,
    /// True when `parent_X_joint` has no rotation (most URDF joints): lets the kinematic sweep
    /// skip a 3x3 product. Set by the builder.
    pub placement_is_translation: bool,
    /// Inertia of the body (all merged links), in the body frame.
    pub inertia: Inertia,
    /// The same inertia about the body origin, precomputed for composite-inertia sweeps; kept
    /// equal to `inertia` by the builder (a model is not edited after loading).
    pub origin_inertia: OriginInertia,
    /// First configuration coordinate of the joint.
    pub idx_q: usize,
    /// First velocity coordinate of the joint.
    pub idx_v: usize,
    /// Limits of a one-dof joint.
    pub limits: Option<JointLimits>,
    /// Names of the URDF links merged into this body through fixed joints (not the body link).
    pub merged_links: Vec<String>,
}

/// What a frame marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// The frame of a URDF link (a body frame, or a link merged into a body).
    Link,
    /// The frame of a URDF joint (movable or fixed).
    Joint,
    /// A frame added by a robot config (a foot with an offset).
    Operational,
}

/// A named frame rigidly attached to a body.
#[derive(Clone, Debug, PartialEq)]
#[allow(non_snake_case)]
pub struct Frame {
    /// Unique name (link, joint or config name).
    pub name: String,
    /// What the frame marks.
    pub kind: FrameKind,
    /// Body the frame is attached to.
    pub body: usize,
    /// Placement of the frame in the body frame.
    pub body_X_frame: Se3,
}

/// The immutable robot model. See the crate docs for the q and v conventions.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Robot name from the URDF.
    pub name: String,
    /// Bodies, parents before children; body 0 is the floating base.
    pub bodies: Vec<Body>,
    /// Named frames.
    pub frames: Vec<Frame>,
    /// Configuration dimension (7 + number of one-dof joints).
    pub nq: usize,
    /// Velocity dimension (6 + number of one-dof joints).
    pub nv: usize,
    /// Gravity in world, m/s^2.
    pub gravity: Vector3<f64>,
}

impl Model {
    /// Number of bodies.
    pub fn nbodies(&self) -> usize {
        self.bodies.len()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// Names of the one-dof joints in model (velocity) order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.bodies[1..].iter().map(|b| b.joint_name.as_str()).collect()
    }

    /// Body index of the one-dof joint called `name`.
    pub fn body_of_joint(&self, name: &str) -> Option<usize> {
        self.bodies.iter().skip(1).position(|b| b.joint_name == name).map(|i| i + 1)
    }

    /// Index of the frame called `name`.
    pub fn frame_id(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// True when body `ancestor` is `body` or lies on its path to the base.
    pub fn supports(&self, ancestor: usize, mut body: usize) -> bool {
        loop {
            if body == ancestor {
                return true;
            }
            match self.bodies[body].parent {
                Some(p) => body = p,
                None => return false,
            }
        }
    }

    /// The neutral configuration: base at the origin, identity orientation, joints at zero.
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        q[6] = 1.0;
        q
    }

    /// `q (+) v*dt`: integrates a velocity over `dt` seconds on the configuration manifold.
    /// The base moves along the SE(3) exponential of its body-frame twist, as in Pinocchio.
    /// Writes into `out` (length nq); allocates nothing.
    pub fn integrate(&self, q: &[f64], v: &[f64], dt: f64, out: &mut [f64]) {
        let (m, _) = base_placement(q);
        let twist = Motion::new(
            Vector3::new(v[0], v[1], v[2]) * dt,
            Vector3::new(v[3], v[4], v[5]) * dt,
        );
        let m_new = m.compose(&exp6(&twist));
        let rot = nalgebra::Rotation3::from_matrix_unchecked(m_new.rotation);
        let quat = UnitQuaternion::from_rotation_matrix(&rot);
        out[0..3].copy_from_slice(m_new.translation.as_slice());
        out[3] = quat.i;
        out[4] = quat.j;
        out[5] = quat.k;
        out[6] = quat.w;
        for b in &self.bodies[1..] {
            out[b.idx_q] = q[b.idx_q] + v[b.idx_v] * dt;
        }
    }
}

/// Rotation by `angle` about a unit `axis`. Axis-aligned joints (nearly all URDF joints) skip
/// the general Rodrigues formula: this is the innermost call of every sweep.
#[inline]
fn rotation_about(axis: &Unit<Vector3<f64>>, angle: f64) -> nalgebra::Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let a = axis.as_ref();
    if a.x == 1.0 {
        nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    } else if a.y == 1.0 {
        nalgebra::Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    } else if a.z == 1.0 {
        nalgebra::Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    } else {
        // Rodrigues: R = c I + s [a]x + (1 - c) a a^T.
        nalgebra::Matrix3::identity() * c + crate::spatial::skew(a) * s + a * a.transpose() * (1.0 - c)
    }
}

/// The rotation of a quaternion stored x, y, z, w (Cairn's samples and Pinocchio's q),
/// normalised so that a slightly drifted quaternion still gives a rotation.
#[inline]
pub fn quaternion_xyzw(xyzw: [f64; 4]) -> UnitQuaternion<f64> {
    let [x, y, z, w] = xyzw;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// The base placement `world_X_base` from q, and the unit quaternion (x y z w in q[3..7]; see
/// [`quaternion_xyzw`]).
#[inline]
pub fn base_placement(q: &[f64]) -> (Se3, UnitQuaternion<f64>) {
    let quat = quaternion_xyzw([q[3], q[4], q[5], q[6]]);
    (Se3::from_quaternion(&quat, Vector3::new(q[0], q[1], q[2])), quat)
}

/// The SE(3) exponential of a twist `[v; w]` (body frame), closed form.
pub fn exp6(xi: &Motion) -> Se3 {
    let w = xi.angular;
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let wx = crate::spatial::skew(&w);
    let wx2 = wx * wx;
    // Taylor branches for small angles, and 1 - cos written as 2 sin^2(theta/2), avoid the
    // cancellation that would otherwise cost up to 1e-12 near theta = 1e-4.
    let (a, b, c) = if theta < 1e-2 {
        let t4 = theta2 * theta2;
        (1.0 - theta2 / 6.0 + t4 / 120.0, 0.5 - theta2 / 24.0 + t4 / 720.0, 1.0 / 6.0 - theta2 / 120.0 + t4 / 5040.0)
    } else {
        let h = (0.5 * theta).sin();
        (theta.sin() / theta, 2.0 * h * h / theta2, (theta - theta.sin()) / (theta2 * theta))
    };
    let i3 = nalgebra::Matrix3::identity();
    let r = i3 + wx * a + wx2 * b;
    let vmat = i3 + wx * b + wx2 * c;
    Se3::new(r, vmat * xi.linear)
}

/// Builds a [`Model`] body by body; the URDF loader and the random-tree tests use it.
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    model: Model,
}

impl ModelBuilder {
    /// Starts a model whose floating base is the link `base_link` with inertia `inertia`.
    pub fn new(robot_name: &str, base_link: &str, inertia: Inertia) -> Self {
        let base = Body {
            name: base_link.to_string(),
            joint_name: "root_joint".to_string(),
            parent: None,
            joint: JointKind::FreeFlyer,
            parent_X_joint: Se3::identity(),
            placement_is_translation: true,
            inertia,
            origin_inertia: OriginInertia::from(&inertia),
            idx_q: 0,
            idx_v: 0,
            limits: None,
            merged_links: Vec::new(),
        };
        let frames = vec![Frame {
            name: base_link.to_string(),
            kind: FrameKind::Link,
            body: 0,
            body_X_frame: Se3::identity(),
        }];
        Self {
            model: Model {
                name: robot_name.to_string(),
                bodies: vec![base],
                frames,
                nq: 7,
                nv: 6,
                gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_M_S2),
            },
        }
    }

    /// Adds a body on a one-dof joint; returns its index. `parent` must already exist and
    /// `joint` must not be a free flyer (checked by the caller: the URDF loader reports it).
    #[allow(non_snake_case, clippy::too_many_arguments)]
    pub fn add_body(
        &mut self,
        parent: usize,
        link_name: &str,
        joint_name: &str,
        joint: JointKind,
        parent_X_joint: Se3,
        inertia: Inertia,
        limits: Option<JointLimits>,
    ) -> usize {
        debug_assert!(parent < self.model.bodies.len());
        debug_assert!(joint != JointKind::FreeFlyer);
        let idx = self.model.bodies.len();
        self.model.bodies.push(Body {
            name: link_name.to_string(),
            joint_name: joint_name.to_string(),
            parent: Some(parent),
            joint,
            parent_X_joint,
            placement_is_translation: parent_X_joint.rotation == nalgebra::Matrix3::identity(),
            inertia,
            origin_inertia: OriginInertia::from(&inertia),
            idx_q: self.model.nq,
            idx_v: self.model.nv,
            limits,
            merged_links: Vec::new(),
        });
        self.model.nq += 1;
        self.model.nv += 1;
        self.add_frame(joint_name, FrameKind::Joint, idx, Se3::identity());
        self.add_frame(link_name, FrameKind::Link, idx, Se3::identity());
        idx
    }

    /// Adds a named frame on `body` at `body_X_frame`.
    #[allow(non_snake_case)]
    pub fn add_frame(&mut self, name: &str, kind: FrameKind, body: usize, body_X_frame: Se3) -> usize {
        self.model.frames.push(Frame { name: name.to_string(), kind, body, body_X_frame });
        self.model.frames.len() - 1
    }

    /// Adds inertia (already expressed in the body frame) to a body: a merged fixed link.
    pub fn merge_link(&mut self, body: usize, link_name: &str, inertia_in_body: &Inertia) {
        let b = &mut self.model.bodies[body];
        b.inertia = b.inertia.add(inertia_in_body);
        b.origin_inertia = OriginInertia::from(&b.inertia);
        b.merged_links.push(link_name.to_string());
    }

    /// Sets gravity in world, m/s^2.
    pub fn gravity(&mut self, g: Vector3<f64>) -> &mut Self {
        self.model.gravity = g;
        self
    }

    /// Number of bodies so far.
    pub fn nbodies(&self) -> usize {
        self.model.bodies.len()
    }

    /// Finishes the model.
    pub fn build(self) -> Model {
        self.model
    }
}

impl Model {
    /// Returns this model with extra operational frames (e.g. feet with offsets from a robot
    /// config). Used during loading, before the model is handed out.
    #[allow(non_snake_case)]
    pub fn with_frames(mut self, frames: impl IntoIterator<Item = (String, usize, Se3)>) -> Model {
        for (name, body, body_X_frame) in frames {
            self.frames.push(Frame { name, kind: FrameKind::Operational, body, body_X_frame });
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp6_of_a_pure_rotation_about_z_rotates_by_the_angle() {
        let m = exp6(&Motion::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 0.5)));
        let expected = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5);
        assert!((m.rotation - expected.matrix()).norm() < 1e-15);
        assert!(m.translation.norm() < 1e-15);
    }

    #[test]
    fn exp6_matches_the_matrix_exponential_on_both_sides_of_the_small_angle_branch() {
        for theta in [1e-7, 1e-4, 0.99e-2, 1.01e-2, 0.3, 2.5] {
            let w = Vector3::new(0.36, -0.48, 0.8) * theta;
            let lin = Vector3::new(0.3, -0.1, 0.2);
            let m = exp6(&Motion::new(lin, w));
            // The twist as a 4x4 matrix [[w]x v; 0 0], exponentiated by nalgebra.
            let mut t = nalgebra::Matrix4::zeros();
            t.fixed_view_mut::<3, 3>(0, 0).copy_from(&crate::spatial::skew(&w));
            t.fixed_view_mut::<3, 1>(0, 3).copy_from(&lin);
            let e = t.exp();
            assert!((m.rotation - e.fixed_view::<3, 3>(0, 0)).amax() < 1e-14, "rotation at {theta}");
            assert!((m.translation - e.fixed_view::<3, 1>(0, 3)).amax() < 1e-14, "translation at {theta}");
        }
    }

    #[test]
    fn joint_rotation_matches_nalgebra_for_aligned_and_general_axes() {
        for axis in [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis(), Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8))] {
            for angle in [-2.0, 0.0, 0.7] {
                let expected = nalgebra::Rotation3::from_axis_angle(&axis, angle);
                assert!((rotation_about(&axis, angle) - expected.matrix()).amax() < 1e-15);
            }
        }
    }

    #[test]
    fn joint_placement_equals_the_composed_transforms() {
        let rotated = Se3::from_xyz_rpy([0.1, -0.2, 0.3], [0.3, 0.2, -0.1]);
        let shifted = Se3::from_xyz_rpy([0.1, -0.2, 0.3], [0.0, 0.0, 0.0]);
        let axis = Unit::new_normalize(Vector3::new(0.2, 0.9, -0.1));
        for joint in [JointKind::Revolute { axis, bounded: true }, JointKind::Prismatic { axis }, JointKind::Revolute { axis: Vector3::y_axis(), bounded: true }] {
            for (p, pure) in [(rotated, false), (shifted, true)] {
                let fast = joint.placement(&p, pure, 0.7);
                let slow = p.compose(&joint.transform(0.7));
                assert!((fast.rotation - slow.rotation).amax() < 1e-15 && (fast.translation - slow.translation).amax() < 1e-15);
            }
        }
    }
}
