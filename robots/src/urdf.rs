//! URDF loading and validation into a floating-base [`Model`].
//!
//! Owns the translation from urdf-rs's parsed XML to the kinematic tree: finding the root,
//! rejecting malformed trees (missing links, cycles, several parents or roots), checking every
//! number, and merging links on fixed joints into their parent body with their inertias
//! combined (parallel-axis theorem). Inertias are judged by [`crate::inertia_check`]: each
//! link's as written (point masses, rods and round-off load with a warning naming the link; a
//! clearly negative moment is an error), then each merged body and the joint-space inertia the
//! dynamics need (a joint without inertia about its axis, or a robot without mass, is an
//! error). It does not compute dynamics.
//!
//! A link with no `<inertial>` (mass 0, inertia 0) is a plain massless frame and raises nothing.
//! The links' primitive `<collision>` shapes are placed on the merged bodies by
//! [`crate::collision`].

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Unit, Vector3};

use crate::collision::{collision_shapes, CollisionReadError, CollisionShape};
use crate::inertia_check::{check_bodies, judge_link, InertiaCheckError};
pub use crate::inertia_check::{FindingKind, UrdfFinding};
use crate::model::{FrameKind, JointKind, JointLimits, Model, ModelBuilder};
use crate::spatial::{Inertia, Se3};

/// Why a URDF could not be turned into a model. Every variant names the offending element.
#[derive(Debug, thiserror::Error)]
pub enum UrdfLoadError {
    /// The file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The XML is not a URDF urdf-rs can parse.
    #[error("cannot parse URDF: {message}")]
    Parse {
        /// Parser message.
        message: String,
    },
    /// The URDF has no links.
    #[error("URDF has no links")]
    NoLinks,
    /// Two links share a name.
    #[error("link `{link}` is defined twice")]
    DuplicateLink {
        /// Link name.
        link: String,
    },
    /// Two joints share a name.
    #[error("joint `{joint}` is defined twice")]
    DuplicateJoint {
        /// Joint name.
        joint: String,
    },
    /// A joint refers to a link that does not exist.
    #[error("joint `{joint}` names {role} link `{link}`, which does not exist")]
    MissingLink {
        /// Joint name.
        joint: String,
        /// Missing link name.
        link: String,
        /// `parent` or `child`.
        role: &'static str,
    },
    /// A link is the child of more than one joint.
    #[error("link `{link}` is the child of several joints: {joints:?}")]
    MultipleParents {
        /// Link name.
        link: String,
        /// Joint names.
        joints: Vec<String>,
    },
    /// The joints form a cycle.
    #[error("the joints form a cycle through links {links:?}")]
    Cycle {
        /// Links on the cycle, in parent order.
        links: Vec<String>,
    },
    /// More than one link has no parent.
    #[error("the URDF has several root links (links without a parent joint): {links:?}")]
    MultipleRoots {
        /// Root link names.
        links: Vec<String>,
    },
    /// A number is NaN or infinite.
    #[error("{element} has a non-finite {field}: {value}")]
    NonFinite {
        /// `link \`name\`` or `joint \`name\``.
        element: String,
        /// Field name (`mass`, `inertia.ixx`, `origin.xyz`, ...).
        field: String,
        /// The value.
        value: f64,
    },
    /// A link has negative mass.
    #[error("link `{link}` has negative mass {mass} kg")]
    NegativeMass {
        /// Link name.
        link: String,
        /// Mass, kg.
        mass: f64,
    },
    /// An inertia is unusable: a clearly negative moment, a joint without inertia about its
    /// axis, a robot without mass.
    #[error(transparent)]
    Inertia(#[from] InertiaCheckError),
    /// A `<collision>` element has a non-finite or non-positive size or origin.
    #[error(transparent)]
    Collision(#[from] CollisionReadError),
    /// A joint axis has zero length.
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis {
        /// Joint name.
        joint: String,
    },
    /// A joint's lower limit exceeds its upper limit, or effort/velocity limits are negative.
    #[error("joint `{joint}` has invalid limits: {message}")]
    InvalidLimits {
        /// Joint name.
        joint: String,
        /// What is wrong.
        message: String,
    },
    /// A joint type this model cannot represent below the root.
    #[error("joint `{joint}` has type `{joint_type}`, which is not supported (revolute, continuous, prismatic and fixed are)")]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// URDF type.
        joint_type: String,
    },
}

/// A loaded URDF: the model and every warning raised on the way.
#[derive(Clone, Debug)]
pub struct LoadedUrdf {
    /// The model.
    pub model: Model,
    /// Warnings, in link order.
    pub findings: Vec<UrdfFinding>,
    /// The primitive `<collision>` shapes, placed on the model's bodies (meshes are skipped
    /// with a warning in `findings`).
    pub collisions: Vec<CollisionShape>,
}

/// Loads a URDF file. See [`load_urdf_str`].
pub fn load_urdf_file(path: impl AsRef<Path>) -> Result<LoadedUrdf, UrdfLoadError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path)
        .map_err(|source| UrdfLoadError::Io { path: path.display().to_string(), source })?;
    load_urdf_str(&text)
}

/// Loads a URDF from text: the root link becomes the floating base, fixed joints are merged.
pub fn load_urdf_str(text: &str) -> Result<LoadedUrdf, UrdfLoadError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfLoadError::Parse { message: e.to_string() })?;
    build(&robot)
}

fn check_finite(element: &str, field: &str, values: &[f64]) -> Result<(), UrdfLoadError> {
    for &value in values {
        if !value.is_finite() {
            return Err(UrdfLoadError::NonFinite { element: element.to_string(), field: field.to_string(), value });
        }
    }
    Ok(())
}

/// Checks one link's inertial and returns its inertia in the link frame.
fn link_inertia(link: &urdf_rs::Link, findings: &mut Vec<UrdfFinding>) -> Result<Inertia, UrdfLoadError> {
    let el = format!("link `{}`", link.name);
    let inertial = &link.inertial;
    let m = inertial.mass.value;
    let i = &inertial.inertia;
    check_finite(&el, "mass", &[m])?;
    for (field, v) in [
        ("inertia.ixx", i.ixx),
        ("inertia.ixy", i.ixy),
        ("inertia.ixz", i.ixz),
        ("inertia.iyy", i.iyy),
        ("inertia.iyz", i.iyz),
        ("inertia.izz", i.izz),
    ] {
        check_finite(&el, field, &[v])?;
    }
    check_finite(&el, "inertial origin xyz", &inertial.origin.xyz.0)?;
    check_finite(&el, "inertial origin rpy", &inertial.origin.rpy.0)?;
    if m < 0.0 {
        return Err(UrdfLoadError::NegativeMass { link: link.name.clone(), mass: m });
    }
    let rot = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    if m == 0.0 && rot.iter().all(|&x| x == 0.0) {
        return Ok(Inertia::zero());
    }
    findings.extend(judge_link(&link.name, m, &rot)?);
    let x = Se3::from_xyz_rpy(inertial.origin.xyz.0, inertial.origin.rpy.0);
    Ok(Inertia::new(m, x.translation, x.rotation * rot * x.rotation.transpose()))
}

fn joint_kind(joint: &urdf_rs::Joint) -> Result<Option<(JointKind, Option<JointLimits>)>, UrdfLoadError> {
    use urdf_rs::JointType as T;
    let el = format!("joint `{}`", joint.name);
    check_finite(&el, "origin xyz", &joint.origin.xyz.0)?;
    check_finite(&el, "origin rpy", &joint.origin.rpy.0)?;
    let make_axis = || -> Result<Unit<Vector3<f64>>, UrdfLoadError> {
        check_finite(&el, "axis", &joint.axis.xyz.0)?;
        let a = Vector3::from(joint.axis.xyz.0);
        Unit::try_new(a, 1e-12).ok_or_else(|| UrdfLoadError::ZeroAxis { joint: joint.name.clone() })
    };
    let limits = |bounded: bool| -> Result<JointLimits, UrdfLoadError> {
        let l = &joint.limit;
        check_finite(&el, "limit effort/velocity", &[l.effort, l.velocity])?;
        if l.effort < 0.0 || l.velocity < 0.0 {
            return Err(UrdfLoadError::InvalidLimits {
                joint: joint.name.clone(),
                message: format!("effort {} and velocity {} must not be negative", l.effort, l.velocity),
            });
        }
        if !bounded {
            return Ok(JointLimits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, effort: l.effort, velocity: l.velocity });
        }
        check_finite(&el, "limit lower/upper", &[l.lower, l.upper])?;
        if l.lower > l.upper {
            return Err(UrdfLoadError::InvalidLimits {
                joint: joint.name.clone(),
                message: format!("lower {} exceeds upper {}", l.lower, l.upper),
            });
        }
        Ok(JointLimits { lower: l.lower, upper: l.upper, effort: l.effort, velocity: l.velocity })
    };
    Ok(match joint.joint_type {
        T::Fixed => None,
        T::Revolute => Some((JointKind::Revolute { axis: make_axis()?, bounded: true }, Some(limits(true)?))),
        T::Continuous => Some((JointKind::Revolute { axis: make_axis()?, bounded: false }, Some(limits(false)?))),
        T::Prismatic => Some((JointKind::Prismatic { axis: make_axis()? }, Some(limits(true)?))),
        ref other => {
            return Err(UrdfLoadError::UnsupportedJoint {
                joint: joint.name.clone(),
                joint_type: format!("{other:?}").to_lowercase(),
            })
        }
    })
}

fn build(robot: &urdf_rs::Robot) -> Result<LoadedUrdf, UrdfLoadError> {
    let link_index = index_links(robot)?;
    let Connections { parent_joint, children } = connect_links(robot, &link_index)?;
    let root = find_root(robot, &link_index, &parent_joint, &children)?;

    let mut findings = Vec::new();
    let mut inertias = Vec::with_capacity(robot.links.len());
    for link in &robot.links {
        inertias.push(link_inertia(link, &mut findings)?);
    }

    let mut builder = ModelBuilder::new(&robot.name, &robot.links[root].name, inertias[root]);
    let tree = Tree { robot, link_index: &link_index, children: &children, inertias: &inertias };
    tree.visit(&mut builder, root, 0, Se3::identity())?;
    let model = builder.build();
    check_bodies(&model, &mut findings)?;
    let collisions = collision_shapes(&robot.links, &model, &mut findings)?;
    Ok(LoadedUrdf { model, findings, collisions })
}

/// Each link's index by name; an empty robot or a repeated link name is an error.
fn index_links(robot: &urdf_rs::Robot) -> Result<HashMap<&str, usize>, UrdfLoadError> {
    if robot.links.is_empty() {
        return Err(UrdfLoadError::NoLinks);
    }
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (k, link) in robot.links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), k).is_some() {
            return Err(UrdfLoadError::DuplicateLink { link: link.name.clone() });
        }
    }
    Ok(link_index)
}

/// How the joints connect the links, by link index.
struct Connections {
    /// Each link's parent joint.
    parent_joint: Vec<Option<usize>>,
    /// Each link's child joints, in file order.
    children: Vec<Vec<usize>>,
}

/// The links' connections. A repeated joint name, a joint naming a missing link, or a link with
/// two parents is an error.
fn connect_links(robot: &urdf_rs::Robot, link_index: &HashMap<&str, usize>) -> Result<Connections, UrdfLoadError> {
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(UrdfLoadError::DuplicateJoint { joint: joint.name.clone() });
        }
        let p = *link_index.get(joint.parent.link.as_str()).ok_or_else(|| UrdfLoadError::MissingLink {
            joint: joint.name.clone(),
            link: joint.parent.link.clone(),
            role: "parent",
        })?;
        let c = *link_index.get(joint.child.link.as_str()).ok_or_else(|| UrdfLoadError::MissingLink {
            joint: joint.name.clone(),
            link: joint.child.link.clone(),
            role: "child",
        })?;
        if let Some(other) = parent_joint[c] {
            return Err(UrdfLoadError::MultipleParents {
                link: joint.child.link.clone(),
                joints: vec![robot.joints[other].name.clone(), joint.name.clone()],
            });
        }
        parent_joint[c] = Some(j);
        children[p].push(j);
    }
    Ok(Connections { parent_joint, children })
}

/// The one root link, from which every link is reached; several roots, or a link on a cycle,
/// is an error.
fn find_root(robot: &urdf_rs::Robot, link_index: &HashMap<&str, usize>, parent_joint: &[Option<usize>], children: &[Vec<usize>]) -> Result<usize, UrdfLoadError> {
    let parent_link = |l: usize| parent_joint[l].map(|j| link_index[robot.joints[j].parent.link.as_str()]);
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
    if roots.len() > 1 {
        // A disconnected cycle also leaves a link unreached, but several roots is the clearer error.
        return Err(UrdfLoadError::MultipleRoots { links: roots.iter().map(|&l| robot.links[l].name.clone()).collect() });
    }
    // Reachability from the root; with one parent per link, an unreached link lies on a cycle.
    let mut reached = vec![false; robot.links.len()];
    if let Some(&root) = roots.first() {
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            reached[l] = true;
            for &j in &children[l] {
                stack.push(link_index[robot.joints[j].child.link.as_str()]);
            }
        }
    }
    if let Some(start) = (0..robot.links.len()).find(|&l| !reached[l]) {
        // Walk parents until a link repeats: that stretch is the cycle.
        let mut seen = vec![usize::MAX; robot.links.len()];
        let mut path = Vec::new();
        let mut l = start;
        while seen[l] == usize::MAX {
            seen[l] = path.len();
            path.push(l);
            match parent_link(l) {
                Some(p) => l = p,
                None => break,
            }
        }
        let begin = if seen[l] != usize::MAX { seen[l] } else { 0 };
        let mut links: Vec<String> = path[begin..].iter().map(|&k| robot.links[k].name.clone()).collect();
        links.reverse();
        return Err(UrdfLoadError::Cycle { links });
    }
    Ok(roots[0])
}

struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    link_index: &'a HashMap<&'a str, usize>,
    children: &'a [Vec<usize>],
    inertias: &'a [Inertia],
}

impl Tree<'_> {
    /// Depth first, children in file order, so that a leg's joints get consecutive indices.
    /// `body_x_link` places `link` in the frame of the body it belongs to.
    fn visit(&self, builder: &mut ModelBuilder, link: usize, body: usize, body_x_link: Se3) -> Result<(), UrdfLoadError> {
        for &j in &self.children[link] {
            let joint = &self.robot.joints[j];
            let child = self.link_index[joint.child.link.as_str()];
            let child_name = &self.robot.links[child].name;
            let origin = Se3::from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0);
            let body_x_joint = body_x_link.compose(&origin);
            match joint_kind(joint)? {
                None => {
                    builder.add_frame(&joint.name, FrameKind::Joint, body, body_x_joint);
                    builder.add_frame(child_name, FrameKind::Link, body, body_x_joint);
                    builder.merge_link(body, child_name, &body_x_joint.act_inertia(&self.inertias[child]));
                    self.visit(builder, child, body, body_x_joint)?;
                }
                Some((kind, limits)) => {
                    let b = builder.add_body(body, child_name, &joint.name, kind, body_x_joint, self.inertias[child], limits);
                    self.visit(builder, child, b, Se3::identity())?;
                }
            }
        }
        Ok(())
    }
}
