//! The integration tests of `cairn-sim`, one module per topic, in one test binary: each test
//! binary links its own copy of the dependencies (rapier, nalgebra, iceoryx2), so one binary
//! builds much faster than one per file. Run one topic with
//! `cargo test -p cairn-sim --test integration physics::`.
//!
//! Tests that start processes take their own deployment (`cairn_tests::Scope`), so they may run
//! in parallel with the others in this process.

mod common;

mod bus;
mod cli;
mod contact_forces;
mod courses;
mod physics;
mod public_robot;
mod sensors;
mod shell;
