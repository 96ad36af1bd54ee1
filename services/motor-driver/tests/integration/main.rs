//! The integration tests of `cairn-motor-driver`, one module per topic, in one test binary: each
//! test binary links its own copy of the dependencies, so one binary builds much faster than one
//! per file. Run one topic with `cargo test -p cairn-motor-driver --test integration sim_bus::`.
//!
//! Tests that start processes take their own deployment (`cairn_tests::Scope`), so they may run
//! in parallel with the others in this process. `tests/zero_allocation.rs` stays a binary of its
//! own: its counting `#[global_allocator]` would apply to every test here.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod config;
mod core_safety;
mod sim_bus;
mod socketcan_vcan;
mod with_sim;
