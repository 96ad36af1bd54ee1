//! The in-process tests of the controller and the planners in the lockstep loop (`cairn_lockstep`: the
//! simulator, the motor-driver's core and the controller in one thread) and the README's
//! channel table, one module per topic in one test binary (each test binary links its own copy
//! of the dependencies). Run one topic with
//! `cargo test -p cairn-tests --test lockstep controller_closed_loop:: -- --nocapture`.

mod controller_closed_loop;
mod controller_terrain;
mod controller_whole_tick;
mod perception_courses;
mod planner_closed_loop;
mod planner_courses;
mod qp_solvers_agree;
mod readme;

/// Counts each thread's allocations, for `controller_whole_tick`; per thread, so tests running
/// in parallel do not see each other's.
#[global_allocator]
static GLOBAL: cairn_alloc_counter::CountingAllocator = cairn_alloc_counter::CountingAllocator;
