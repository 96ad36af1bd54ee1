//! The integration tests of `cairn-recorder`, one module per topic, in one test binary: each
//! test binary links its own copy of the dependencies, so one binary builds faster than one per
//! file. Run one topic with `cargo test -p cairn-recorder --test integration recording::`.
//!
//! Every test takes its own deployment and files (named by test and process id), so they may run
//! in parallel in this process.

mod cli;
mod viewer;
mod recording;
