//! Inertial measurement.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Largest angular rate accepted, rad/s (a 2000 deg/s gyro saturates at about 35 rad/s).
pub const MAX_ANGULAR_RATE_RAD_S: f64 = 50.0;
/// Largest specific force accepted, m/s^2 (a 16 g accelerometer saturates at about 157 m/s^2).
pub const MAX_ACCELERATION_M_S2: f64 = 400.0;

/// One IMU reading, in the IMU frame.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/Imu/v1")]
pub struct Imu {
    /// Sample header.
    pub header: Header,
    /// Orientation of the IMU frame in the world frame (z-up), quaternion stored x, y, z, w.
    pub orientation_world_xyzw: [f64; 4],
    /// Angular velocity in the IMU frame, rad/s.
    pub angular_velocity_imu_rad_s: [f64; 3],
    /// Specific force (acceleration minus gravity) in the IMU frame, m/s^2.
    pub linear_acceleration_imu_m_s2: [f64; 3],
}
crate::describe_struct!(Imu { header, orientation_world_xyzw, angular_velocity_imu_rad_s, linear_acceleration_imu_m_s2 });
crate::impl_sample!(Imu, "cairn/Imu/v1");

impl Validate for Imu {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("Imu");
        c.unit_quaternion("orientation_world_xyzw", &self.orientation_world_xyzw)?;
        c.all_in_range("angular_velocity_imu_rad_s", &self.angular_velocity_imu_rad_s, -MAX_ANGULAR_RATE_RAD_S, MAX_ANGULAR_RATE_RAD_S)?;
        c.all_in_range("linear_acceleration_imu_m_s2", &self.linear_acceleration_imu_m_s2, -MAX_ACCELERATION_M_S2, MAX_ACCELERATION_M_S2)
    }
}
