//! The 1 kHz core allocates nothing: a counting global allocator around `Driver::step` in every
//! safety state (armed, clamping, refusing, timing out, e-stopped, re-arming, motor lost).

mod common;

use cairn_alloc_counter::{allocations_in, CountingAllocator};
use cairn_motor_driver::{Driver, DriverInput, DriverOutput, Frames};
use common::*;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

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
    let allocations = allocations_in(|| {
        for input in &script {
            driver.step(input, &mut out);
        }
    });
    let c = driver.counters();
    // The script did visit every state it claims to.
    assert!(c.clamps > 0 && c.commands_refused == 2 && c.dampings >= 3 && c.rearms >= 2, "{c:?}");
    assert_eq!(allocations, 0);
}
