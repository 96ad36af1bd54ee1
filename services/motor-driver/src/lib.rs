//! # cairn-motor-driver
//!
//! The only process that talks to actuators, and the last line of defence.
//!
//! - [`mit`]: the MIT-mode CAN protocol codec, which the simulator's motors use too.
//! - [`actuator`]: joints to motors (bus, id, gear ratio, direction, motor-side ranges), used by
//!   both ends of the bus.
//! - [`core`]: the pure core, [`Driver::step`]: safety layer (limits, refused commands, command
//!   timeout, e-stop, lost motors, re-arm) and cycle logic, without I/O or clock.
//! - [`bus`]: the [`Bus`] trait and its backends [`sim_bus`] (the simulator's shared-memory
//!   channels) and [`socketcan_bus`] (SocketCAN interfaces).
//! - [`config`]: `driver.toml`, resolved against the robot config.
//! - [`run`]: the process shell (start-up, loop, shutdown).
#![warn(missing_docs)]

pub mod actuator;
pub mod bus;
pub mod config;
pub mod core;
pub mod mit;
pub mod run;
pub mod sim_bus;
pub mod socketcan_bus;

pub use bus::{Bus, Frames};
pub use core::{DampReason, Driver, DriverCreateError, DriverInput, DriverOutput, DriverParams, JointLimits, Safety};
