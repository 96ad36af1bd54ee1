//! The LIDAR sweep as a Foxglove point cloud: the points' bytes as they are (`[x, y, z,
//! intensity]` as four little-endian `f32`, 16 bytes a point) in the sensor frame, placed at
//! the sensor's world pose in the `world` frame, so no transform is needed to show it.

use foxglove::messages::packed_element_field::NumericType;
use foxglove::messages::{PackedElementField, PointCloud, Timestamp};

use super::tf::pose_from;
use super::WORLD_FRAME;

/// Bytes per point.
const POINT_STRIDE: u32 = 16;

/// The sweep `c` as a point cloud in `world` at the sensor's pose.
pub fn point_cloud(c: &shared_types::PointCloud, stamp: Timestamp) -> PointCloud {
    let points = &c.points_sensor[..c.len as usize];
    let field = |name: &str, offset: u32| PackedElementField { name: name.to_string(), offset, r#type: NumericType::Float32 as i32 };
    PointCloud {
        timestamp: Some(stamp),
        frame_id: WORLD_FRAME.to_string(),
        pose: Some(pose_from(&c.world_pose_sensor)),
        point_stride: POINT_STRIDE,
        fields: vec![field("x", 0), field("y", 4), field("z", 8), field("intensity", 12)],
        data: foxglove::bytes::Bytes::copy_from_slice(bytemuck::cast_slice(points)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cloud_carries_every_point_bit_exact_at_the_sensor_pose() {
        let mut c: Box<shared_types::PointCloud> = bytemuck::zeroed_box();
        c.len = 3;
        c.world_pose_sensor.position_m = [1.0, 2.0, 0.5];
        c.world_pose_sensor.orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
        c.points_sensor[..3].copy_from_slice(&[[1.0, 2.0, 3.0, 0.5], [-1.0, 0.0, 0.25, 1.0], [0.0, 7.5, -2.0, 0.0]]);
        let pc = point_cloud(&c, Timestamp::new(1, 2));
        assert_eq!(pc.data.len(), 3 * POINT_STRIDE as usize);
        let back: Vec<f32> = pc.data.chunks(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
        assert_eq!(back[4..8], [-1.0, 0.0, 0.25, 1.0]);
        assert_eq!(pc.pose.unwrap().position.unwrap().z, 0.5);
        assert_eq!(pc.fields.iter().map(|f| (f.name.as_str(), f.offset)).collect::<Vec<_>>(), [("x", 0), ("y", 4), ("z", 8), ("intensity", 12)]);
    }
}
