//! Helpers shared by the test files of cairn-tests.
#![allow(dead_code)]

pub mod closed_loop;
pub mod gait;
pub mod trot;
