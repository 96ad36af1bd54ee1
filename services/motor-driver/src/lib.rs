//! # cairn-motor-driver
//!
//! The only process that talks to actuators. This crate holds the MIT-mode protocol codec
//! ([`mit`]), which the simulator's motors use too: one implementation on both ends of the bus.
#![warn(missing_docs)]

pub mod mit;
