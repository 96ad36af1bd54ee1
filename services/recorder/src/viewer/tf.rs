//! Frame transforms: the robot's links from forward kinematics of a joint state, and a base pose
//! from the estimator or the simulator; and the robot's skeleton, drawn once in its link frames.
//!
//! Owns [`RobotFrames`], built once from a `cairn_robots` robot: which link hangs from which,
//! and where each bus joint's angle goes in the configuration. Each joint state then gives one
//! transform per link but the base (the base's own pose comes from the estimator, `/tf/base`):
//! a link that is a model body gets its `parent_X_body` from forward kinematics, a link merged
//! into a body through a fixed joint its constant placement on that body.

use cairn_robots::config::Robot;
use cairn_robots::forward_kinematics::forward_kinematics;
use cairn_robots::model::FrameKind;
use cairn_robots::spatial::Se3;
use cairn_robots::{Data, Model};
use foxglove::messages::{Color, FrameTransform, FrameTransforms, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3};
use nalgebra::{Rotation3, UnitQuaternion};
use shared_types::{JointState, Pose as CairnPose};

use super::sample::ViewerSkip;
use super::WORLD_FRAME;

/// Foot sphere diameter of the skeleton, m.
const FOOT_DIAMETER_M: f64 = 0.04;
/// Line width of the skeleton, m.
const BONE_THICKNESS_M: f64 = 0.02;

/// The robot's model could not be used for frames.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RobotFramesError {
    /// A joint of the bus order is not a movable joint of the model (config and URDF disagree).
    #[error("bus joint `{joint}` is not a joint of robot `{robot}`")]
    UnknownJoint {
        /// The robot.
        robot: String,
        /// The joint.
        joint: String,
    },
}

/// Where a link's transform comes from.
#[derive(Debug, Clone)]
enum LinkSource {
    /// A model body: `parent_X_body` of forward kinematics.
    Body(usize),
    /// A link merged into its parent body: fixed.
    Fixed(Se3),
}

#[derive(Debug, Clone)]
struct Link {
    name: String,
    parent: String,
    source: LinkSource,
}

/// A robot's link tree and the scratch memory for its forward kinematics.
pub struct RobotFrames {
    robot_name: String,
    model: Model,
    data: Data,
    q: Vec<f64>,
    /// Configuration index of each bus joint, in bus order.
    q_of_bus: Vec<usize>,
    links: Vec<Link>,
    /// Each foot frame's body link and placement on it.
    feet: Vec<(String, Se3)>,
}

impl RobotFrames {
    /// The link tree of `robot`.
    pub fn new(robot: &Robot) -> Result<Self, RobotFramesError> {
        let model = robot.model.clone();
        let q_of_bus = robot
            .config
            .bus_joint_order
            .iter()
            .map(|j| {
                let body = model.body_of_joint(j).filter(|&b| b > 0);
                body.map(|b| model.bodies[b].idx_q).ok_or_else(|| RobotFramesError::UnknownJoint { robot: model.name.clone(), joint: j.clone() })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let body_name = |b: usize| model.bodies[b].name.clone();
        let mut links = Vec::new();
        for f in model.frames.iter().filter(|f| f.kind == FrameKind::Link) {
            if f.name == model.bodies[f.body].name {
                if let Some(parent) = model.bodies[f.body].parent {
                    links.push(Link { name: f.name.clone(), parent: body_name(parent), source: LinkSource::Body(f.body) });
                }
            } else {
                links.push(Link { name: f.name.clone(), parent: body_name(f.body), source: LinkSource::Fixed(f.body_X_frame) });
            }
        }
        let feet = robot.foot_frames.iter().map(|&k| (body_name(model.frames[k].body), model.frames[k].body_X_frame)).collect();
        let data = Data::new(&model);
        let q = model.neutral();
        Ok(Self { robot_name: model.name.clone(), model, data, q, q_of_bus, links, feet })
    }

    /// The robot's name.
    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }

    /// The base link, the child frame of `/tf/base`.
    pub fn base_link(&self) -> &str {
        &self.model.bodies[0].name
    }

    /// The child frame of each transform of [`Self::transforms`], in order.
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.links.iter().map(|l| l.name.as_str())
    }

    /// Movable joints: the `len` a joint state of this robot has.
    pub fn joint_count(&self) -> usize {
        self.q_of_bus.len()
    }

    /// Fills `out` with one transform per link but the base, for the angles of `js`.
    pub fn transforms(&mut self, js: &JointState, out: &mut FrameTransforms) -> Result<(), ViewerSkip> {
        let n = js.len as usize;
        if n != self.q_of_bus.len() {
            return Err(ViewerSkip::JointCount { expected: self.q_of_bus.len(), got: n });
        }
        for (&iq, &angle) in self.q_of_bus.iter().zip(&js.q_rad[..n]) {
            self.q[iq] = angle;
        }
        // q has the model's length by construction; a refusal would still only skip the sample.
        forward_kinematics(&self.model, &mut self.data, &self.q).map_err(|e| ViewerSkip::Kinematics(e.to_string()))?;
        let stamp = super::timestamp(js.header.stamp_ns);
        out.transforms.clear();
        for l in &self.links {
            let x = match &l.source {
                LinkSource::Body(b) => &self.data.parent_X_body[*b],
                LinkSource::Fixed(x) => x,
            };
            out.transforms.push(transform(stamp, &l.parent, &l.name, x));
        }
        Ok(())
    }

    /// The skeleton: per body link an entity locked to it with a line to each child link's
    /// origin, and a sphere at each foot.
    pub fn skeleton(&self, stamp: Timestamp) -> SceneUpdate {
        let mut entities: Vec<SceneEntity> = Vec::new();
        for (b, body) in self.model.bodies.iter().enumerate() {
            let mut points = Vec::new();
            for child in self.links.iter().filter(|l| l.parent == body.name) {
                let to = match &child.source {
                    LinkSource::Body(c) => self.model.bodies[*c].parent_X_joint.translation,
                    LinkSource::Fixed(x) => x.translation,
                };
                points.extend([Point3 { x: 0.0, y: 0.0, z: 0.0 }, Point3 { x: to.x, y: to.y, z: to.z }]);
            }
            let spheres: Vec<SpherePrimitive> = self
                .feet
                .iter()
                .filter(|(link, _)| *link == body.name)
                .map(|(_, x)| SpherePrimitive { pose: Some(pose_of(x)), size: Some(Vector3 { x: FOOT_DIAMETER_M, y: FOOT_DIAMETER_M, z: FOOT_DIAMETER_M }), color: Some(BONE) })
                .collect();
            if points.is_empty() && spheres.is_empty() {
                continue;
            }
            let lines = if points.is_empty() {
                Vec::new()
            } else {
                vec![LinePrimitive { r#type: foxglove::messages::line_primitive::Type::LineList as i32, pose: Some(IDENTITY), thickness: BONE_THICKNESS_M, points, color: Some(if b == 0 { BODY } else { BONE }), ..Default::default() }]
            };
            entities.push(SceneEntity { timestamp: Some(stamp), frame_id: body.name.clone(), id: format!("robot/{}", body.name), frame_locked: true, lines, spheres, ..Default::default() });
        }
        SceneUpdate { deletions: Vec::new(), entities }
    }
}

const BONE: Color = Color { r: 0.75, g: 0.75, b: 0.8, a: 1.0 };
const BODY: Color = Color { r: 0.3, g: 0.5, b: 0.9, a: 1.0 };
const IDENTITY: Pose = Pose { position: Some(Vector3 { x: 0.0, y: 0.0, z: 0.0 }), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) };

/// A Foxglove pose from a placement.
pub(crate) fn pose_of(x: &Se3) -> Pose {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(x.rotation));
    Pose { position: Some(Vector3 { x: x.translation.x, y: x.translation.y, z: x.translation.z }), orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }) }
}

/// A Foxglove pose from a Cairn pose (quaternion x, y, z, w, already checked unit).
pub(crate) fn pose_from(p: &CairnPose) -> Pose {
    let [x, y, z] = p.position_m;
    let [qx, qy, qz, qw] = p.orientation_xyzw;
    Pose { position: Some(Vector3 { x, y, z }), orientation: Some(Quaternion { x: qx, y: qy, z: qz, w: qw }) }
}

fn transform(stamp: Timestamp, parent: &str, child: &str, x: &Se3) -> FrameTransform {
    let p = pose_of(x);
    FrameTransform { timestamp: Some(stamp), parent_frame_id: parent.to_string(), child_frame_id: child.to_string(), translation: p.position, rotation: p.orientation }
}

/// `world` to `child` at `pose`.
pub fn world_transform(stamp: Timestamp, child: &str, pose: &CairnPose) -> FrameTransforms {
    let p = pose_from(pose);
    FrameTransforms { transforms: vec![FrameTransform { timestamp: Some(stamp), parent_frame_id: WORLD_FRAME.to_string(), child_frame_id: child.to_string(), translation: p.position, rotation: p.orientation }] }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::path::Path;

    pub(crate) fn llama() -> Robot {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml");
        cairn_robots::config::load_robot(&path, None).expect("the llama robot loads")
    }

    pub(crate) fn joint_state(angles: &[f64], stamp_ns: u64) -> Box<JointState> {
        let mut js: Box<JointState> = bytemuck::zeroed_box();
        js.header.stamp_ns = stamp_ns;
        js.len = angles.len() as u32;
        js.q_rad[..angles.len()].copy_from_slice(angles);
        js
    }

    /// `a_X_b` of a transform message.
    fn se3(t: &FrameTransform) -> Se3 {
        let (v, r) = (t.translation.unwrap(), t.rotation.unwrap());
        let q = cairn_robots::model::quaternion_xyzw([r.x, r.y, r.z, r.w]);
        Se3::from_quaternion(&q, nalgebra::Vector3::new(v.x, v.y, v.z))
    }

    #[test]
    fn composing_the_link_transforms_gives_the_forward_kinematics_of_every_link() {
        let robot = llama();
        let mut frames = RobotFrames::new(&robot).unwrap();
        let n = frames.joint_count();
        let angles: Vec<f64> = (0..n).map(|i| 0.1 + 0.05 * i as f64 * if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let mut out = FrameTransforms::default();
        frames.transforms(&joint_state(&angles, 5_000_000_123), &mut out).unwrap();
        let links = robot.model.frames.iter().filter(|f| f.kind == FrameKind::Link).count();
        assert_eq!(out.transforms.len(), links - 1, "every link but the base");
        assert_eq!(out.transforms[0].timestamp, Some(Timestamp::new(5, 123)));

        // The reference: the crate's own forward kinematics at the same q, base at the origin.
        let mut q = robot.model.neutral();
        for (j, name) in robot.config.bus_joint_order.iter().enumerate() {
            q[robot.model.bodies[robot.model.body_of_joint(name).unwrap()].idx_q] = angles[j];
        }
        let mut data = Data::new(&robot.model);
        forward_kinematics(&robot.model, &mut data, &q).unwrap();
        cairn_robots::forward_kinematics::update_frame_placements(&robot.model, &mut data);
        let base = frames.base_link().to_string();
        for t in &out.transforms {
            // Walk up to the base, composing parent-to-child transforms.
            let mut x = se3(t);
            let mut parent = t.parent_frame_id.clone();
            while parent != base {
                let up = out.transforms.iter().find(|u| u.child_frame_id == parent).expect("a parent transform");
                x = se3(up).compose(&x);
                parent = up.parent_frame_id.clone();
            }
            let want = &data.world_X_frame[robot.model.frame_id(&t.child_frame_id).unwrap()];
            assert!((x.translation - want.translation).norm() < 1e-9, "{}", t.child_frame_id);
            assert!((x.rotation - want.rotation).norm() < 1e-9, "{}", t.child_frame_id);
        }
    }

    #[test]
    fn a_joint_state_of_another_joint_count_is_skipped() {
        let mut frames = RobotFrames::new(&llama()).unwrap();
        let mut out = FrameTransforms::default();
        assert_eq!(frames.transforms(&joint_state(&[0.0; 3], 1), &mut out), Err(ViewerSkip::JointCount { expected: 12, got: 3 }));
    }

    #[test]
    fn the_skeleton_joins_every_link_and_marks_every_foot() {
        let robot = llama();
        let frames = RobotFrames::new(&robot).unwrap();
        let s = frames.skeleton(Timestamp::new(1, 0));
        let segments: usize = s.entities.iter().flat_map(|e| &e.lines).map(|l| l.points.len() / 2).sum();
        assert_eq!(segments, frames.link_names().count(), "one segment per link but the base");
        assert_eq!(s.entities.iter().map(|e| e.spheres.len()).sum::<usize>(), robot.foot_frames.len());
        assert!(s.entities.iter().all(|e| e.frame_locked && robot.model.frame_id(&e.frame_id).is_some()));
    }
}
