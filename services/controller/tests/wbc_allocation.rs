//! Allocation count of one whole-body QP tick (`InverseDynamicsQp::solve`), by a counting global
//! allocator (per thread, so the harness's other threads cannot disturb it). It pins down what
//! the module docs say: the dense solver's tick allocates nothing; with clarabel kept between
//! ticks (`solver_reuse_setup`), a tick whose sparsity pattern is unchanged allocates once,
//! inside clarabel's `solve` (its timer bookkeeping, `timers.rs` of clarabel 0.11.1, which a
//! caller cannot switch off), and nothing in Cairn's formulation; a fresh clarabel setup
//! allocates about a hundred times.

use std::path::Path;

use cairn_alloc_counter::{allocations_in, CountingAllocator};
use cairn_controller::inverse_dynamics_qp::{
    BodyOrientationTarget, FootInput, InverseDynamicsQp, InverseDynamicsQpConfig, InverseDynamicsQpInput, QpSolver,
};
use cairn_robots::config::load_robot;
use nalgebra::{UnitQuaternion, Vector3};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_dense_tick_allocates_nothing_a_kept_clarabel_tick_only_in_its_timers_and_a_fresh_setup_allocates() {
    let robot = load_robot(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/llama/llama.toml"), None).expect("LLAMA loads");
    let model = &robot.model;
    let mut q = model.neutral();
    q[2] = robot.config.nominal_stance.base_height_m;
    for (name, &value) in &robot.config.nominal_stance.joint_positions_rad {
        q[model.bodies[model.body_of_joint(name).expect("stance joint")].idx_q] = value;
    }
    let mut v = vec![0.0; model.nv];
    let feet = vec![FootInput::in_contact_flat(); robot.foot_frames.len()];
    let privileged = q[7..].to_vec();
    let weight = model.total_mass() * 9.81;
    for (solver, reuse) in [(QpSolver::DenseActiveSet, true), (QpSolver::Clarabel, true), (QpSolver::Clarabel, false)] {
        let config = InverseDynamicsQpConfig { solver, solver_reuse_setup: reuse, ..Default::default() };
        let mut qp = InverseDynamicsQp::new(model, &robot.foot_frames, config).expect("qp");
        let mut out = qp.new_output();
        let mut counts = Vec::new();
        for tick in 0..3 {
            // A different moving state each tick, same contacts.
            for (k, x) in v.iter_mut().enumerate() {
                *x = 0.1 * ((k + tick) as f64).sin();
            }
            let input = InverseDynamicsQpInput {
                q: &q,
                v: &v,
                feet: &feet,
                linear_momentum_rate_world_n: Vector3::new(0.0, 0.0, weight),
                body_orientation: BodyOrientationTarget {
                    world_R_base: UnitQuaternion::identity(),
                    angular_velocity_world: Vector3::zeros(),
                    angular_acceleration_world: Vector3::zeros(),
                },
                privileged_joint_positions_rad: &privileged,
            };
            counts.push(allocations_in(|| qp.solve(model, &input, &mut out).expect("solved")));
            assert_eq!(out.solver_used, solver, "{:?}", out.dense_error);
        }
        eprintln!("{solver:?}, solver_reuse_setup {reuse}: allocations per tick {counts:?}");
        if solver == QpSolver::DenseActiveSet {
            assert_eq!(counts, vec![0; 3], "the dense solver allocates nothing after construction");
            continue;
        }
        assert!(counts[0] > 0, "the first tick sets clarabel up");
        if reuse {
            assert!(counts[1..].iter().all(|&c| c <= 1), "kept solver, unchanged pattern: at most clarabel's timer allocation");
        } else {
            assert!(counts[1..].iter().all(|&c| c > 10), "fresh setup every tick allocates");
        }
    }
}
