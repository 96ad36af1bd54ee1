//! # cairn-bus-protocol: what travels on the motor bus
//!
//! Both ends of the bus speak through this crate: the motor-driver, which encodes commands and
//! decodes replies, and the simulator's motors, which decode commands and encode replies. So a
//! frame the simulator accepts is one the driver sends, bit for bit.
//!
//! - [`mit`]: the MIT-mode CAN codec (command, reply and special frames, fixed-point fields over
//!   per-motor ranges).
//! - [`actuator`]: the wire map from joints to motors (bus, CAN id, gear ratio, direction, the
//!   ranges at the side the frames are at), built from the robot config.
//!
//! The EtherCAT backend's process-data layout (CiA 402 cyclic synchronous torque: control and
//! status words, target and actual torque, position and velocity, packed into
//! `shared_types::PdoImage`) belongs here too, as a module beside [`mit`], with the scaling it
//! needs added to the [`actuator`] map.
//!
//! This crate owns no I/O, no clock and no safety logic.
#![warn(missing_docs)]

pub mod actuator;
pub mod mit;
