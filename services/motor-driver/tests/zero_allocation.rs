//! The 1 kHz core allocates nothing: a counting global allocator around `Driver::step` in every
//! safety state (armed, clamping, refusing, timing out, e-stopped, re-arming, motor lost).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use cairn_motor_driver::{Driver, DriverInput, DriverOutput, Frames};
use common::*;

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_driver_step_allocates_nothing_in_any_safety_state() {
    let mut driver = Driver::new(llama_setup().params).unwrap();
    let all = replies(&driver.params().actuators, stance);
    let none = Frames::default();
    let good = command(12, 0.3, 80.0);
    let mut clamped = good;
    clamped.tau_ff_nm[0] = 900.0;
    let mut nan = good;
    nan.q_des_rad[0] = f64::NAN;
    let mut out = DriverOutput::default();
    let script: Vec<DriverInput> = (0..60u32)
        .map(|k| DriverInput {
            now_ns: u64::from(k) * 1_000_000,
            command: match k {
                5..=8 => None,
                10 => Some(&nan),
                12..=14 => Some(&clamped),
                _ => Some(&good),
            },
            commands_refused_upstream: u64::from(k == 11),
            estop: match k {
                20 => Some(true),
                25 => Some(false),
                _ => None,
            },
            rearm: k == 9 || k == 24 || k == 50,
            replies: if (40..45).contains(&k) { none.as_slice() } else { all.as_slice() },
        })
        .collect();
    COUNTING.store(true, Ordering::SeqCst);
    for input in &script {
        driver.step(input, &mut out);
    }
    COUNTING.store(false, Ordering::SeqCst);
    let c = driver.counters();
    // The script did visit every state it claims to.
    assert!(c.clamps > 0 && c.commands_refused == 2 && c.dampings >= 3 && c.rearms >= 2, "{c:?}");
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 0);
}
