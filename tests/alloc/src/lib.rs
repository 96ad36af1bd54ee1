//! # cairn-alloc-counter
//!
//! A counting global allocator for the zero-allocation tests of the hot paths (dynamics, driver
//! step, whole-body QP tick). Counting is per thread, so the test harness's other threads cannot
//! disturb a measurement. A test binary installs it with
//! `#[global_allocator] static GLOBAL: cairn_alloc_counter::CountingAllocator = cairn_alloc_counter::CountingAllocator;`
//! and measures with [`allocations_in`].
//!
//! The crate has no dependencies, so a crate low in the workspace (the robot model) can use it
//! without pulling in the process-level test helpers of `cairn-tests`.
#![warn(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting the calling thread's allocations and reallocations.
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to the system allocator; counting touches only a
// const-initialised thread-local, which never allocates.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations (and reallocations) the calling thread made while running `f`. Meaningful only
/// in a binary whose global allocator is [`CountingAllocator`].
pub fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|c| c.get());
    f();
    ALLOCATIONS.with(|c| c.get()) - before
}
