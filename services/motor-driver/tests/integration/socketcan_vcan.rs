//! The `socketcan` backend on real kernel CAN sockets: two virtual CAN interfaces (`vcan`), one
//! per LLAMA bus, with a simulated motor per id answering on the far side of each.
//!
//! Needs the kernel's `vcan` module and the right to create interfaces (root or
//! CAP_NET_ADMIN). Where either is missing the test says why it was skipped and passes; set
//! `CAIRN_REQUIRE_VCAN=1` to make a skip a failure (for a machine that must run it). The frame
//! layer itself is unit-tested through the `Bus` trait in `src/socketcan_bus.rs` everywhere.

use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use cairn_bus_protocol::actuator::JointReading;
use cairn_bus_protocol::mit::{decode_command, encode_reply, MitFrame};
use cairn_motor_driver::socketcan_bus::{from_socketcan, to_socketcan, SocketCanBus};
use cairn_motor_driver::{Bus, Driver, DriverInput, DriverOutput, Frames, Safety};
use crate::common::*;
use socketcan::{CanSocket, Socket};

/// A vcan interface that is deleted when dropped.
struct Vcan(String);

impl Vcan {
    fn create(name: &str) -> Result<Self, String> {
        let run = |args: &[&str]| -> Result<(), String> {
            let out = Command::new("ip").args(args).output().map_err(|e| format!("cannot run `ip`: {e}"))?;
            if out.status.success() {
                Ok(())
            } else {
                Err(format!("`ip {}` failed: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
            }
        };
        run(&["link", "add", "dev", name, "type", "vcan"])?;
        let v = Vcan(name.to_string());
        run(&["link", "set", "up", "dev", name])?;
        Ok(v)
    }
}

impl Drop for Vcan {
    fn drop(&mut self) {
        let _ = Command::new("ip").args(["link", "del", "dev", &self.0]).output();
    }
}

#[test]
fn the_socketcan_backend_exchanges_llama_frames_over_two_vcan_interfaces() {
    let pid = std::process::id() % 100_000;
    let names = [format!("cvcanA{pid}"), format!("cvcanB{pid}")];
    let ifaces = match names.iter().map(|n| Vcan::create(n)).collect::<Result<Vec<_>, _>>() {
        Ok(v) => v,
        Err(why) => {
            let msg = format!("SKIPPED: cannot create a vcan interface on this machine ({why}); the kernel needs the vcan module and the test CAP_NET_ADMIN");
            assert!(std::env::var("CAIRN_REQUIRE_VCAN").as_deref() != Ok("1"), "{msg}");
            eprintln!("{msg}");
            return;
        }
    };

    let setup = llama_setup();
    let actuators = setup.params.actuators.clone();
    let stop = Arc::new(AtomicBool::new(false));
    // One thread per interface plays the motors of that bus, through its own raw socket.
    let motors: Vec<_> = names
        .iter()
        .enumerate()
        .map(|(bus, name)| {
            let sock = CanSocket::open(name).expect("motor-side socket");
            let acts = actuators.clone();
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Ok(f) = sock.read_frame_timeout(Duration::from_millis(50)) else { continue };
                    let Some(f) = from_socketcan(&f, bus as u8) else { continue };
                    let Some(i) = acts.iter().position(|a| usize::from(a.bus) == bus && u32::from(a.can_id) == f.id) else { continue };
                    let a = &acts[i];
                    let q = match decode_command(&a.motor_scale, f.id, &f) {
                        Ok(MitFrame::Command(c)) => a.command_to_joint(&c).position_rad,
                        Ok(MitFrame::Special(_)) => stance(i).q_rad,
                        Err(_) => continue,
                    };
                    let r = JointReading { q_rad: q, qd_rad_s: 0.0, tau_nm: 1.0 };
                    let reply = encode_reply(&a.motor_scale, a.bus, 0, &a.reading_to_motor(&r)).unwrap();
                    let _ = sock.write_frame(&to_socketcan(&reply).unwrap());
                }
            })
        })
        .collect();

    let mut bus = SocketCanBus::open(&names).expect("driver-side sockets");
    let mut driver = Driver::new(setup.params).unwrap();
    let mut frames = Frames::default();
    let mut replies = Frames::default();
    driver.special_frames(cairn_bus_protocol::mit::MitSpecial::EnterMotorMode, &mut frames);
    let deadline = || cairn_runtime::monotonic_ns() + 2_000_000_000;
    let got = bus.exchange(frames.as_slice(), 12, deadline(), &mut replies).unwrap();
    assert_eq!(got, 12);
    assert!(driver.silent_motors(replies.as_slice()).is_empty());

    let mut target = command(12, 0.0, 100.0);
    for i in 0..12 {
        target.q_des_rad[i] = stance(i).q_rad;
    }
    let mut out = DriverOutput::default();
    for _ in 0..3 {
        let input = DriverInput { command: Some(&target), replies: replies.as_slice(), ..Default::default() };
        driver.step(&input, &mut out);
        assert_eq!(out.safety, Safety::Armed);
        bus.exchange(out.frames.as_slice(), 12, deadline(), &mut replies).unwrap();
    }
    driver.step(&DriverInput { command: Some(&target), replies: replies.as_slice(), ..Default::default() }, &mut out);
    // The motors echoed their set points: the joint state is the stance, no motor missing.
    for i in 0..12 {
        assert!((out.state.q_rad[i] - stance(i).q_rad).abs() < 1e-3, "joint {i}: {}", out.state.q_rad[i]);
        assert_eq!(out.state.status[i], 0, "joint {i}");
    }
    stop.store(true, Ordering::Relaxed);
    for m in motors {
        m.join().unwrap();
    }
    drop(ifaces);
}
