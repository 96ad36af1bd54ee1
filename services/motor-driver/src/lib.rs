//! # cairn-motor-driver
//!
//! The only process that talks to actuators, and the last line of defence.
//!
//! - [`core`]: the pure core, [`Driver::step`]: safety layer (limits, refused commands, command
//!   timeout, e-stop, lost motors, re-arm) and cycle logic, without I/O or clock.
//! - [`bus`]: the [`Bus`] trait and its backends [`sim_bus`] (the simulator's shared-memory
//!   channels) and [`socketcan_bus`] (SocketCAN interfaces).
//! - [`config`]: `driver.toml`, resolved against the robot config.
//! - [`run`]: the process shell (start-up, loop, shutdown).
//!
//! What the frames carry (the MIT-mode codec and the joint-to-motor wire map) is
//! `cairn-bus-protocol`'s, which the simulator's motors speak too.
#![warn(missing_docs)]

pub mod bus;
pub mod config;
pub mod core;
pub mod run;
pub mod sim_bus;
pub mod socketcan_bus;

pub use bus::{Bus, Frames};
pub use core::{DampReason, Driver, DriverCreateError, DriverInput, DriverOutput, DriverParams, JointLimits, Safety};
