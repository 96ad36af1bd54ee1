//! The viewer channels: topic, schema and message encoding of each, and the source channel it
//! is made from. The writer registers a topic from here the first time a message is written on
//! it, so a recording only lists topics that carry data.

use std::borrow::Cow;

use foxglove::messages::{FrameTransforms, PointCloud, SceneUpdate};
use foxglove::Encode;

use super::plot;

/// Message encoding of the protobuf channels (MCAP's well-known name).
pub const PROTOBUF: &str = "protobuf";
/// Message encoding of the plot channels.
pub const JSON: &str = "json";
/// Schema encoding of the plot channels.
pub const JSON_SCHEMA: &str = "jsonschema";

/// Channel metadata: the Cairn channel a viewer topic is made from.
pub const META_SOURCE_CHANNEL: &str = "source_channel";
/// Channel metadata: what the topic shows.
pub const META_DESCRIPTION: &str = "description";
/// Channel metadata of `/tf`: the child frames of every message, comma-separated, in order.
pub const META_LINKS: &str = "links";
/// Channel metadata of `/tf` and `/scene/robot`: the robot's name.
pub const META_ROBOT: &str = "robot";

/// One viewer topic.
#[derive(Debug)]
pub struct ViewerTopic {
    /// MCAP topic, e.g. `/tf`.
    pub topic: &'static str,
    /// The Cairn channel it is made from.
    pub source_channel: &'static str,
    /// MCAP message encoding ([`PROTOBUF`] or [`JSON`]).
    pub message_encoding: &'static str,
    /// What a person sees in it.
    pub description: &'static str,
    schema: fn() -> SchemaParts,
}

/// A schema as the MCAP writer takes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaParts {
    /// Schema name, e.g. `foxglove.FrameTransforms`.
    pub name: String,
    /// Schema encoding, `protobuf` or `jsonschema`.
    pub encoding: String,
    /// Schema data: a serialized `FileDescriptorSet`, or a JSON Schema.
    pub data: Cow<'static, [u8]>,
}

impl ViewerTopic {
    const fn new(topic: &'static str, source_channel: &'static str, message_encoding: &'static str, description: &'static str, schema: fn() -> SchemaParts) -> Self {
        Self { topic, source_channel, message_encoding, description, schema }
    }

    /// The schema written for this topic.
    pub fn schema(&self) -> SchemaParts {
        (self.schema)()
    }
}

/// The published Foxglove schema of `T` (its protobuf `FileDescriptorSet`, as the SDK ships it).
fn proto<T: Encode>() -> SchemaParts {
    // Every foxglove message type has a schema; an empty one would only mean an SDK change
    // that the unit test below catches.
    match T::get_schema() {
        Some(s) => SchemaParts { name: s.name, encoding: s.encoding, data: s.data },
        None => SchemaParts { name: String::new(), encoding: String::new(), data: Cow::Borrowed(&[]) },
    }
}

fn json(name: &'static str, schema: &'static str) -> SchemaParts {
    SchemaParts { name: name.to_string(), encoding: JSON_SCHEMA.to_string(), data: Cow::Borrowed(schema.as_bytes()) }
}

/// `/tf`: parent link to child link for every link of the robot but the base, from forward
/// kinematics of the joint angles (needs the robot).
pub static TF_LINKS: ViewerTopic = ViewerTopic::new("/tf", "driver/joint_state", PROTOBUF, "parent link to child link, every link but the base, from forward kinematics of the joint angles", proto::<FrameTransforms>);
/// `/tf/base`: `world` to the base link, the estimator's pose.
pub static TF_BASE: ViewerTopic = ViewerTopic::new("/tf/base", "controller/estimator_state", PROTOBUF, "world to the base link: the state estimator's base pose", proto::<FrameTransforms>);
/// `/tf/truth`: `world` to `base_truth`, the simulator's true base pose.
pub static TF_TRUTH: ViewerTopic = ViewerTopic::new("/tf/truth", "sim/ground_truth", PROTOBUF, "world to base_truth: the simulator's true base pose", proto::<FrameTransforms>);
/// `/scene/robot`: the robot as lines between joints and spheres at the feet, each entity
/// locked to its link frame (needs the robot).
pub static SCENE_ROBOT: ViewerTopic = ViewerTopic::new("/scene/robot", "driver/joint_state", PROTOBUF, "the robot's skeleton: a line from each link to its children, a sphere per foot, locked to the link frames", proto::<SceneUpdate>);
/// `/scene/regions`: the planar regions.
pub static SCENE_REGIONS: ViewerTopic = ViewerTopic::new("/scene/regions", "perception/planar_regions", PROTOBUF, "planar regions: convex polygons as triangles, the concave hull as a line loop, in each region's frame", proto::<SceneUpdate>);
/// `/scene/terrain`: the height map as a mesh coloured by foothold score.
pub static SCENE_TERRAIN: ViewerTopic = ViewerTopic::new("/scene/terrain", "perception/height_map", PROTOBUF, "the height map as a triangle mesh over the known cells, red (unusable) to green (ideal foothold)", proto::<SceneUpdate>);
/// `/scene/footsteps`: the planned footsteps.
pub static SCENE_FOOTSTEPS: ViewerTopic = ViewerTopic::new("/scene/footsteps", "planner/footstep_plan", PROTOBUF, "the footstep plan: a sphere per touchdown coloured by leg, and each leg's steps joined in order", proto::<SceneUpdate>);
/// `/scene/controller`: planned and adjusted footholds, DCM reference and estimate, CoM, VRP.
pub static SCENE_CONTROLLER: ViewerTopic = ViewerTopic::new("/scene/controller", "controller/status", PROTOBUF, "planned (white) and adjusted (orange) footholds, DCM reference (blue) and estimate (cyan), CoM (yellow), VRP (magenta)", proto::<SceneUpdate>);
/// `/lidar`: the LIDAR sweep, points in the sensor frame placed at the sensor's world pose.
pub static LIDAR: ViewerTopic = ViewerTopic::new("/lidar", "sensors/point_cloud", PROTOBUF, "the LIDAR sweep: x, y, z, intensity per point, in the sensor frame at the sensor's world pose", proto::<PointCloud>);
/// `/plot/controller`: the controller's numbers for the Plot panel.
pub static PLOT_CONTROLLER: ViewerTopic = ViewerTopic::new("/plot/controller", "controller/status", JSON, "DCM, CoM, VRP, tick compute time and period, QP, contacts", || json("cairn.plot.Controller", plot::CONTROLLER_SCHEMA));
/// `/plot/estimator`: the estimator's numbers for the Plot panel.
pub static PLOT_ESTIMATOR: ViewerTopic = ViewerTopic::new("/plot/estimator", "controller/estimator_state", JSON, "base position and height, base velocities, contacts", || json("cairn.plot.Estimator", plot::ESTIMATOR_SCHEMA));
/// `/plot/joints`: joint angles, speeds and torques by joint name.
pub static PLOT_JOINTS: ViewerTopic = ViewerTopic::new("/plot/joints", "driver/joint_state", JSON, "joint angles, speeds and sensed torques by joint name (j0, j1, ... without a robot)", || json("cairn.plot.Joints", plot::JOINTS_SCHEMA));

/// Every viewer topic, in the order the crate docs list them.
pub static ALL: [&ViewerTopic; 12] = [
    &TF_LINKS,
    &TF_BASE,
    &TF_TRUTH,
    &SCENE_ROBOT,
    &SCENE_REGIONS,
    &SCENE_TERRAIN,
    &SCENE_FOOTSTEPS,
    &SCENE_CONTROLLER,
    &LIDAR,
    &PLOT_CONTROLLER,
    &PLOT_ESTIMATOR,
    &PLOT_JOINTS,
];

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn every_topic_has_a_published_schema_and_a_registry_source() {
        let topics: BTreeSet<&str> = ALL.iter().map(|t| t.topic).collect();
        assert_eq!(topics.len(), ALL.len(), "topics are unique");
        for t in ALL {
            let s = t.schema();
            assert!(shared_types::channels::find(t.source_channel).is_some(), "{}: source {}", t.topic, t.source_channel);
            match t.message_encoding {
                PROTOBUF => {
                    assert!(s.name.starts_with("foxglove.") && s.encoding == "protobuf" && !s.data.is_empty(), "{}: {s:?}", t.topic);
                }
                _ => {
                    assert_eq!((t.message_encoding, s.encoding.as_str()), (JSON, JSON_SCHEMA), "{}", t.topic);
                    let v: serde_json::Value = serde_json::from_slice(&s.data).expect("a JSON schema");
                    assert_eq!(v["type"], "object", "{}", t.topic);
                }
            }
        }
    }
}
