//! Benchmarks: physics real-time factor of the full robot standing (acceptance 6), and LIDAR
//! rays per second against an 80k-triangle terrain mesh.
//!
//! Real-time factor = simulated time per step (one 1 ms control period) / wall time per step,
//! single thread. Run: `cargo bench -p cairn-sim --bench sim` (add `--profile dev` to skip the
//! slow release build of rapier; dependencies are at opt-level 3 in dev too).

use std::time::Duration;

use cairn_bus_protocol::actuator::{Actuator, WireSide};
use cairn_bus_protocol::mit::{self, MitCommand, MitSpecial};
use cairn_robots::config::load_robot;
use cairn_sim::course::HeightField;
use cairn_sim::lidar::Lidar;
use cairn_sim::{Course, Sim, SimConfig, SimOutput};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::SeedableRng;
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::PhysicsWorld;
use shared_types::CanFrame;

fn standing_sim(config: &SimConfig) -> (Sim, Vec<CanFrame>) {
    let robot = load_robot(&config.robot_config, None).unwrap();
    let mut sim = Sim::new(config, &robot, &Course::flat(0.8)).unwrap();
    let wires = Actuator::from_robot(&robot.config, WireSide::Joint).unwrap();
    let enter: Vec<CanFrame> = wires.iter().map(|a| mit::encode_special(a.bus, u32::from(a.can_id), MitSpecial::EnterMotorMode).unwrap()).collect();
    let hold: Vec<CanFrame> = wires
        .iter()
        .zip(&robot.config.bus_joint_order)
        .map(|(a, j)| {
            let q = robot.config.nominal_stance.joint_positions_rad[j];
            let c = MitCommand { position_rad: q, velocity_rad_s: 0.0, kp_nm_per_rad: 500.0, kd_nms_per_rad: 5.0, torque_nm: 0.0 };
            mit::encode_command(&a.motor_scale, a.bus, u32::from(a.can_id), &c).unwrap()
        })
        .collect();
    let mut out = SimOutput::default();
    sim.step(&enter, &mut out);
    // Settle into the stance first: the benchmark is of standing, not of the drop.
    for _ in 0..2000 {
        sim.step(&hold, &mut out);
    }
    (sim, hold)
}

fn physics(c: &mut Criterion) {
    let mut g = c.benchmark_group("standing_control_period_1ms");
    // One element is one simulated millisecond: elements per second / 1000 is the real-time factor.
    g.throughput(Throughput::Elements(1));
    g.measurement_time(Duration::from_secs(5));
    for (steps, substeps) in [(1u32, 4u32), (1, 2), (2, 2)] {
        let mut config = SimConfig::default();
        config.lidar.enabled = false;
        config.physics.steps_per_control_period = steps;
        config.physics.substeps = substeps;
        let (mut sim, hold) = standing_sim(&config);
        let mut out = SimOutput::default();
        let label = format!("step_{}us_substeps_{substeps}", 1000 / steps);
        g.bench_function(BenchmarkId::from_parameter(label), |b| b.iter(|| sim.step(&hold, &mut out)));
        if (steps, substeps) == (1, 2) {
            // rapier alone on the same world: what the simulator adds (actuators, motors, ground
            // truth, IMU) is the difference.
            g.bench_function("rapier_step_only_1000us_substeps_2", |b| b.iter(|| sim.world.step()));
        }
    }
    g.finish();
}

fn rough_mesh() -> Course {
    // 200 x 200 heights at 5 cm: 2 * 199^2 = 79,202 triangles of broken ground.
    let n = 200;
    let heights_m = (0..n).map(|i| (0..n).map(|j| 0.05 * ((i as f64 * 0.37).sin() * (j as f64 * 0.23).cos()) + 0.02 * ((i * 7 + j * 13) % 5) as f64).collect()).collect();
    let mut course = Course::flat(0.8);
    course.ground = None;
    course.height_fields.push(HeightField { origin_m: [-5.0, -5.0, 0.0], cell_m: 0.05, heights_m, friction: 0.8, randomized: false });
    course
}

fn lidar(c: &mut Criterion) {
    let course = rough_mesh();
    let mut w = PhysicsWorld::new();
    cairn_sim::world::add_terrain(&mut w, &course).unwrap();
    w.integration_parameters.dt = 0.0;
    w.step();
    let config = SimConfig::default().lidar;
    let lidar = Lidar::new(&config, 1_000_000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // 1 m above the mesh, spin axis forward and tilted down so most beams hit it.
    let sensor = Pose::from_parts(Vector::new(0.0, 0.0, 1.0), Rotation::from_rotation_y(2.2));
    let mut hits = 0usize;
    lidar.scan_line(&w, &sensor, &mut rng, |_| hits += 1);
    println!("lidar line over the 79,202-triangle mesh: {hits} of {} beams return", lidar.beams_per_line());
    let mut g = c.benchmark_group("lidar");
    // Three rays per beam: the footprint's centre and edges.
    g.throughput(Throughput::Elements(3 * lidar.beams_per_line() as u64));
    g.bench_function("line_over_80k_triangles", |b| {
        b.iter(|| {
            let mut n = 0usize;
            lidar.scan_line(&w, &sensor, &mut rng, |_| n += 1);
            n
        })
    });
    g.finish();
}

criterion_group!(benches, physics, lidar);
criterion_main!(benches);
