//! The process-level tests of Cairn: real `cairn-*` binaries over real shared memory (the
//! shell every process shares, the supervisor's restarts, deadlines and hot-swaps, the
//! controller's restart under the motor-driver, the fault-injection suite's CI cases, the planner
//! processes, `cairn replay` of a recorded
//! stand-up, the systemd units and a unit-like start under a fake notification socket), one
//! module per topic in one test binary (each
//! test binary links its own copy of the dependencies). Run one topic with
//! `cargo test -p cairn-tests --test processes supervisor::`.

mod controller_restart;
mod faults;
mod perception_process;
mod planner_process;
mod process_shell;
mod replay;
mod supervisor;
mod systemd;

/// The tests that pace real processes by the wall clock share two cores: they take this lock
/// and run one at a time, so each measures its processes, not the others.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
