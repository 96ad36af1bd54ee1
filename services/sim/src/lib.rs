//! # cairn-sim: the simulated robot
//!
//! Stands in for the robot and its sensors on a machine with no robot, and is the default of
//! the demo and of every closed-loop test. It publishes what hardware would: motor replies as
//! raw MIT-mode CAN frames (answering the motor-driver's command frames through the codec both
//! share, `cairn-bus-protocol`), IMU samples with noise and bias, LIDAR sweeps from ray casts; and, for tests and
//! evaluation only, ground truth, which no controller may read.
//!
//! - [`sim`]: the pure core, [`Sim::step`] (time injected, one seeded RNG, deterministic).
//! - [`world`]: rapier3d-f64 physics: the URDF robot as a multibody, terrain from a course;
//!   [`robot_shapes`]: which collision shapes it gets (the robot's own, else `[shapes]`).
//! - [`actuator`], [`motor`]: the actuator model and the simulated MIT motor controllers;
//!   [`bus_faults`]: frames dropped and corrupted at random on the bus (fault injection).
//! - [`imu`], [`lidar`]: sensors.
//! - [`course`], [`render`]: course files, their seeded variants, top-view pictures;
//!   [`rocks`]: the courses' irregular rocks (seeded convex hulls);
//!   [`scan`]: static LIDAR sweeps of a course's terrain (the clouds perception is measured on);
//!   [`course_regions`]: a course's walkable surfaces as planar regions (terrain truth).
//! - [`config`]: `sim.toml`; [`run`]: the process shell (channels and clocks).
#![warn(missing_docs)]

pub mod actuator;
pub mod bus_faults;
pub mod config;
pub mod course;
pub mod course_regions;
pub mod imu;
pub mod lidar;
pub mod motor;
pub mod render;
pub mod robot_shapes;
pub mod rocks;
pub mod scan;
pub mod run;
pub mod sim;
pub mod world;

pub use config::SimConfig;
pub use course::Course;
pub use course_regions::{course_planar_regions, CourseRegionsError};
pub use sim::{PushError, Sim, SimBuildError, SimOutput};
