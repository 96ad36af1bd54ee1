//! The integration tests of `cairn-robots`, one module per topic, in one test binary: each test
//! binary links its own copy of the dependencies, so one binary builds much faster than one per
//! file. Run one topic with `cargo test -p cairn-robots --test integration urdf_loading::`.
//!
//! `tests/zero_allocation.rs` stays a binary of its own: its counting `#[global_allocator]`
//! would apply to every test here.

#[path = "../common/mod.rs"]
mod common;

mod collision_shapes;
mod dynamics_identities;
mod finite_differences;
mod inertia_judgement;
mod inverse_kinematics;
mod pinocchio_crosscheck;
mod report;
mod robot_config;
mod urdf_loading;
