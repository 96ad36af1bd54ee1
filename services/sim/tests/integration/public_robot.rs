//! A public quadruped other than LLAMA simulates from its published URDF and a small robot
//! TOML: ANYmal C (robots/anymal_c), whose description carries a rank-one hatch with round-off
//! moments, cameras breaking the triangle inequality, an IMU and 1 g links on every movable
//! joint, stands under joint PD on the collision shapes its URDF publishes.

use cairn_robots::config::load_robot;
use cairn_sim::world::{self, RobotPhysics};
use cairn_sim::{Course, Sim, SimOutput};

use crate::common;

#[test]
fn anymal_c_held_in_its_nominal_stance_by_joint_pd_stands_for_five_seconds() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/anymal_c/anymal_c.toml");
    let robot = load_robot(&path, None).unwrap_or_else(|e| panic!("ANYmal C loads: {e}"));
    assert!(robot.findings.iter().any(|f| f.element == "link `hatch`"), "{:?}", robot.findings);
    let mut config = common::config();
    config.robot_config = path;
    let mut sim = Sim::new(&config, &robot, &Course::flat(0.8)).expect("sim builds");
    // It collides with its own published shapes, not the simulator's LLAMA-sized defaults: the
    // 13 primitives of its base body and a 0.03 m sphere on each foot.
    let parts = &sim.robot.parts;
    assert_eq!(parts.iter().filter(|(_, p)| *p == world::Part::Body).count(), 13);
    for (c, _) in parts.iter().filter(|(_, p)| matches!(p, world::Part::Foot(_))) {
        assert_eq!(sim.world.colliders[*c].shape().as_ball().map(|b| b.radius), Some(0.03));
    }
    // The simulated bodies carry the model's mass, merged links included.
    let mass = robot.model.total_mass();
    let rapier_mass: f64 = sim.robot.bodies.iter().map(|&h| sim.world.bodies[h].mass()).sum();
    assert!((rapier_mass - mass).abs() < 1e-9 * mass, "rapier {rapier_mass} kg vs model {mass} kg");
    let mut out = SimOutput::default();
    sim.step(&common::enter_frames(&robot), &mut out);
    let n = robot.config.bus_joint_order.len();
    let frames = common::hold_frames(&robot, &common::nominal_q(&robot), 500.0, 5.0, &vec![0.0; n]);
    let mg = mass * config.physics.gravity_m_s2;
    let (mut z_min, mut z_max, mut max_pen, mut fz_last_second) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0);
    let steps = 5000;
    for step in 1..=steps {
        sim.step(&frames, &mut out);
        let gt = &out.ground_truth;
        assert_eq!((gt.fallen, gt.body_contact), (0, 0), "fell or touched down at step {step}: {gt:?}");
        let finite = gt.world_pose_base.position_m.iter().chain(&gt.base_linear_velocity_world_m_s).chain(&gt.base_angular_velocity_world_rad_s).all(|x| x.is_finite());
        assert!(finite, "non-finite state at step {step}: {gt:?}");
        let z = gt.world_pose_base.position_m[2];
        (z_min, z_max) = (z_min.min(z), z_max.max(z));
        for &(c, part) in &sim.robot.parts {
            if matches!(part, world::Part::Foot(_)) {
                max_pen = max_pen.max(RobotPhysics::penetration(&sim.world, c));
            }
        }
        if step > steps - 1000 {
            fz_last_second += gt.foot_force_world_n.iter().map(|f| f[2]).sum::<f64>() / 1000.0;
        }
    }
    let gt = &out.ground_truth;
    let [qx, qy, _, _] = gt.world_pose_base.orientation_xyzw;
    let up_z = 1.0 - 2.0 * (qx * qx + qy * qy);
    let speed = gt.base_linear_velocity_world_m_s.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!(
        "ANYmal C, {mass:.3} kg: base z in [{z_min:.4}, {z_max:.4}] m over 5 s, up.z {up_z:.6}, final speed {speed:.2e} m/s, foot penetration <= {:.3} mm, mean vertical foot force over the last 1 s {fz_last_second:.1} N (m g {mg:.1} N)",
        max_pen * 1e3
    );
    // Standing: the base stays between the nominal 0.547 m less some PD sag and that height.
    assert!(z_min > 0.45 && z_max < 0.6, "base z in [{z_min}, {z_max}] m");
    assert!(up_z > 0.99, "base tilted: up.z {up_z}");
    assert!(speed < 0.01, "still moving at {speed} m/s after 5 s");
    assert!(max_pen < 5e-3, "foot penetration {max_pen} m");
    assert!((fz_last_second - mg).abs() < 0.02 * mg, "feet carry {fz_last_second} N, m g is {mg} N");
}
