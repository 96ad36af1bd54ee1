//! Driver cycle time for LLAMA's 12 motors: the pure core's step, the shared-memory bus round
//! trip (`CAN_TX` out, `CAN_RX` back from a thread playing the motors, each woken on publish),
//! and the two together (one control cycle without the timer's sleep).
//!
//! Criterion gives the median with its confidence interval; the p99 comes from a separate run of
//! 20 000 timed cycles per case, printed first (`cargo bench -p cairn-motor-driver`).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use bytemuck::Zeroable;
use cairn_bus_protocol::actuator::{Actuator, JointReading};
use cairn_bus_protocol::mit::{decode_command, encode_reply, MitFrame};
use cairn_motor_driver::config::DriverSetup;
use cairn_motor_driver::sim_bus::SimBus;
use cairn_motor_driver::{Bus, Driver, DriverInput, DriverOutput, Frames};
use cairn_runtime::{monotonic_ns, Deployment, Percentiles, Runtime, Wake};
use criterion::{black_box, Criterion};
use shared_types::channels::{CAN_RX, CAN_TX};
use shared_types::{JointCommand, JointMode};

fn setup() -> DriverSetup {
    DriverSetup::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("driver.toml")).expect("driver.toml")
}

fn reading(i: usize) -> JointReading {
    JointReading { q_rad: [0.3, 0.6, -1.2][i % 3], qd_rad_s: 0.1, tau_nm: 5.0 }
}

fn replies(actuators: &[Actuator]) -> Frames {
    let mut f = Frames::default();
    for (i, a) in actuators.iter().enumerate() {
        f.push(encode_reply(&a.motor_scale, a.bus, 0, &a.reading_to_motor(&reading(i))).unwrap());
    }
    f
}

fn command(n: usize) -> JointCommand {
    let mut c = JointCommand::zeroed();
    c.len = n as u32;
    for i in 0..n {
        c.q_des_rad[i] = reading(i).q_rad + 0.01;
        c.kp_nm_per_rad[i] = 150.0;
        c.kd_nms_per_rad[i] = 2.0;
        c.tau_ff_nm[i] = 10.0;
        c.mode[i] = JointMode::Impedance.code();
    }
    c
}

/// Twelve simulated motors on the shared-memory bus, in their own thread and node.
struct Motors {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Motors {
    fn start(deployment: &Deployment, actuators: Vec<Actuator>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let d = deployment.clone();
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let rt = Runtime::new(d, "bench-motors").expect("motor node");
            let tx = rt.subscriber_with(&CAN_TX, CAN_TX.spec.buffer, Wake::OnPublish).expect("CAN_TX");
            let mut rx = rt.publisher(&CAN_RX).expect("CAN_RX");
            ready_tx.send(()).unwrap();
            while !flag.load(Ordering::Relaxed) {
                tx.wait(Duration::from_millis(10));
                while let Some(batch) = tx.receive() {
                    rx.publish(|out| {
                        for f in &batch.frames[..batch.len as usize] {
                            let Some(i) = actuators.iter().position(|a| a.bus == f.bus && u32::from(a.can_id) == f.id) else { continue };
                            let a = &actuators[i];
                            if let Ok(MitFrame::Command(c)) = decode_command(&a.motor_scale, f.id, f) {
                                let r = JointReading { q_rad: a.command_to_joint(&c).position_rad, ..reading(i) };
                                out.frames[out.len as usize] = encode_reply(&a.motor_scale, a.bus, 0, &a.reading_to_motor(&r)).unwrap();
                                out.len += 1;
                            }
                        }
                    })
                    .expect("reply");
                }
            }
        });
        ready_rx.recv().expect("motors ready");
        Self { stop, thread: Some(thread) }
    }
}

impl Drop for Motors {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn print_percentiles(name: &str, mut f: impl FnMut()) {
    let mut ns: Vec<u64> = (0..20_000)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_nanos() as u64
        })
        .collect();
    let p = Percentiles::of(&mut ns);
    println!("{name}: median {:.2} us, p99 {:.2} us, max {:.2} us ({} cycles)", p.median_ns as f64 / 1e3, p.p99_ns as f64 / 1e3, p.max_ns as f64 / 1e3, p.count);
}

fn main() {
    let setup = setup();
    let deployment = Deployment::new(&format!("bench-driver-{}", std::process::id())).expect("deployment");
    let _ = deployment.remove_all_files();
    {
        let motors = Motors::start(&deployment, setup.params.actuators.clone());
        let rt = Runtime::new(deployment.clone(), "bench-driver").expect("driver node");
        let mut bus = SimBus::open(&rt).expect("sim bus");
        let mut driver = Driver::new(setup.params.clone()).unwrap();
        let cmd = command(12);
        let fixed_replies = replies(&setup.params.actuators);
        let mut out = DriverOutput::default();
        let mut bus_replies = Frames::default();
        let deadline = || monotonic_ns() + 100_000_000;
        let step_input = DriverInput { command: Some(&cmd), replies: fixed_replies.as_slice(), ..Default::default() };
        driver.step(&step_input, &mut out);
        let frames = out.frames;

        print_percentiles("driver step, 12 motors", || driver.step(black_box(&step_input), &mut out));
        print_percentiles("sim bus round trip, 12 frames", || {
            bus.exchange(frames.as_slice(), 12, deadline(), &mut bus_replies).unwrap();
        });
        let mut cycle_replies = fixed_replies;
        print_percentiles("driver cycle (step + sim bus round trip), 12 motors", || {
            let input = DriverInput { command: Some(&cmd), replies: cycle_replies.as_slice(), ..Default::default() };
            driver.step(&input, &mut out);
            bus.exchange(out.frames.as_slice(), 12, deadline(), &mut cycle_replies).unwrap();
        });
        assert_eq!(cycle_replies.len(), 12, "every motor answered");

        let mut c = Criterion::default().configure_from_args().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
        c.bench_function("driver_step_12_motors", |b| b.iter(|| driver.step(black_box(&step_input), &mut out)));
        c.bench_function("sim_bus_round_trip_12_frames", |b| {
            b.iter(|| bus.exchange(frames.as_slice(), 12, deadline(), &mut bus_replies).unwrap())
        });
        c.bench_function("driver_cycle_12_motors_sim_bus", |b| {
            b.iter(|| {
                let input = DriverInput { command: Some(&cmd), replies: cycle_replies.as_slice(), ..Default::default() };
                driver.step(&input, &mut out);
                bus.exchange(out.frames.as_slice(), 12, deadline(), &mut cycle_replies).unwrap()
            })
        });
        c.final_summary();
        drop(bus);
        drop(motors);
    }
    let _ = deployment.remove_all_files();
}
