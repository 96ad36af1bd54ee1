//! The IMU model: true orientation, angular rate and specific force at the IMU (the base frame),
//! with white noise and a bias random walk per axis, drawn from the simulator's seeded RNG.
//!
//! Owns the biases and the last velocity (specific force is the finite difference of the IMU
//! point's velocity over one control period, minus gravity, in the IMU frame). It never reads
//! the clock: the period comes in.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::math::{Rotation, Vector};

use crate::config::ImuConfig;

/// A standard normal draw (Box-Muller; two uniforms per draw, so the stream stays aligned).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn gaussian3(rng: &mut ChaCha8Rng, std: f64) -> Vector {
    Vector::new(gaussian(rng), gaussian(rng), gaussian(rng)) * std
}

/// Clamps each axis to the sensor's full scale, as a saturated MEMS sensor reads.
fn saturate(v: Vector, range: f64) -> Vector {
    Vector::new(v.x.clamp(-range, range), v.y.clamp(-range, range), v.z.clamp(-range, range))
}

/// The IMU's state.
#[derive(Clone, Debug)]
pub struct ImuModel {
    config: ImuConfig,
    gyro_bias: Vector,
    accel_bias: Vector,
    last_velocity_world: Option<Vector>,
}

/// One IMU reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuReading {
    /// Orientation of the IMU in the world.
    pub orientation: Rotation,
    /// Angular velocity, IMU frame, rad/s.
    pub angular_velocity: Vector,
    /// Specific force, IMU frame, m/s^2.
    pub specific_force: Vector,
}

impl ImuModel {
    /// An IMU with zero initial biases.
    pub fn new(config: &ImuConfig) -> Self {
        Self { config: config.clone(), gyro_bias: Vector::ZERO, accel_bias: Vector::ZERO, last_velocity_world: None }
    }

    /// The reading after a period of `dt_s`, given the true orientation, angular velocity (world)
    /// and velocity of the IMU point (world), and gravity (world). The first reading uses zero
    /// acceleration.
    pub fn read(&mut self, rng: &mut ChaCha8Rng, dt_s: f64, orientation: Rotation, angvel_world: Vector, velocity_world: Vector, gravity_world: Vector) -> ImuReading {
        let c = &self.config;
        let accel_world = self.last_velocity_world.map_or(Vector::ZERO, |v0| (velocity_world - v0) / dt_s);
        self.last_velocity_world = Some(velocity_world);
        self.gyro_bias += gaussian3(rng, c.gyro_bias_walk_rad_s_sqrt_s * dt_s.sqrt());
        self.accel_bias += gaussian3(rng, c.accel_bias_walk_m_s2_sqrt_s * dt_s.sqrt());
        let inv = orientation.inverse();
        let angular_velocity = inv * angvel_world + self.gyro_bias + gaussian3(rng, c.gyro_noise_rad_s);
        let specific_force = inv * (accel_world - gravity_world) + self.accel_bias + gaussian3(rng, c.accel_noise_m_s2);
        let angular_velocity = saturate(angular_velocity, c.gyro_range_rad_s);
        let specific_force = saturate(specific_force, c.accel_range_m_s2);
        let tilt = gaussian3(rng, c.orientation_noise_rad);
        let orientation = (orientation * Rotation::from_scaled_axis(tilt)).normalize();
        ImuReading { orientation, angular_velocity, specific_force }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn an_impact_saturates_the_accelerometer_at_its_full_scale() {
        // Regression (found running the stack): a body hitting the floor in the rigid simulation
        // gave 74 g, which the IMU sample's validation refuses; a real 16 g sensor clips.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let config = ImuConfig { accel_noise_m_s2: 0.0, accel_bias_walk_m_s2_sqrt_s: 0.0, gyro_noise_rad_s: 0.0, gyro_bias_walk_rad_s_sqrt_s: 0.0, ..Default::default() };
        let mut imu = ImuModel::new(&config);
        let g = Vector::new(0.0, 0.0, -9.81);
        imu.read(&mut rng, 0.001, Rotation::IDENTITY, Vector::ZERO, Vector::new(0.0, 0.0, -2.0), g);
        let hit = imu.read(&mut rng, 0.001, Rotation::IDENTITY, Vector::new(0.0, 100.0, 0.0), Vector::ZERO, g);
        assert_eq!(hit.specific_force.z, config.accel_range_m_s2);
        assert_eq!(hit.angular_velocity.y, config.gyro_range_rad_s);
        let calm = imu.read(&mut rng, 0.001, Rotation::IDENTITY, Vector::ZERO, Vector::ZERO, g);
        assert!((calm.specific_force.z - 9.81).abs() < 1e-9);
    }
}
