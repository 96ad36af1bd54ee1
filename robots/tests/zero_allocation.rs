//! After `Data::new`, no hot algorithm call allocates: a counting global allocator checks it.
//! Counting is per thread, so the test harness's other threads cannot disturb it.

mod common;

use cairn_alloc_counter::{allocations_in, CountingAllocator};

use cairn_robots::aba::aba;
use cairn_robots::centroidal::{ccrba, center_of_mass, centroidal_momentum_time_variation, jacobian_center_of_mass};
use cairn_robots::crba::crba;
use cairn_robots::forward_kinematics::{forward_kinematics_acceleration, update_frame_placements};
use cairn_robots::jacobian::{compute_joint_jacobians, frame_classical_acceleration, frame_jacobian};
use cairn_robots::rnea::{generalized_gravity, nonlinear_effects, rnea};
use cairn_robots::{Data, ReferenceFrame};
use common::*;
use nalgebra::DMatrix;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn hot_algorithms_allocate_nothing_after_data_new() {
    let model = llama();
    let mut data = Data::new(&model);
    let (q, v, a) = random_state(&model, 9);
    let foot = model.frame_id("fl_foot").unwrap();
    let mut jac = DMatrix::zeros(6, model.nv);
    type Check<'a> = (&'a str, Box<dyn Fn(&mut Data, &mut DMatrix<f64>) + 'a>);
    let checks: Vec<Check> = vec![
        ("forward kinematics", Box::new(|d, _| forward_kinematics_acceleration(&model, d, &q, &v, &a).unwrap())),
        ("frame placements", Box::new(|d, _| update_frame_placements(&model, d))),
        ("crba", Box::new(|d, _| crba(&model, d, &q).unwrap())),
        ("rnea", Box::new(|d, _| rnea(&model, d, &q, &v, &a).unwrap())),
        ("nonlinear effects", Box::new(|d, _| nonlinear_effects(&model, d, &q, &v).unwrap())),
        ("generalized gravity", Box::new(|d, _| generalized_gravity(&model, d, &q).unwrap())),
        ("aba", Box::new(|d, _| aba(&model, d, &q, &v, &a).unwrap())),
        ("center of mass", Box::new(|d, _| center_of_mass(&model, d, &q, &v).unwrap())),
        ("com jacobian", Box::new(|d, _| jacobian_center_of_mass(&model, d, &q).unwrap())),
        ("ccrba", Box::new(|d, _| ccrba(&model, d, &q, &v).unwrap())),
        ("dA_g v", Box::new(|d, _| centroidal_momentum_time_variation(&model, d, &q, &v, &a).unwrap())),
        ("joint jacobians", Box::new(|d, _| compute_joint_jacobians(&model, d, &q).unwrap())),
        (
            "frame jacobian",
            Box::new(|d, j| {
                compute_joint_jacobians(&model, d, &q).unwrap();
                frame_jacobian(&model, d, foot, ReferenceFrame::LocalWorldAligned, j).unwrap()
            }),
        ),
        (
            "frame drift",
            Box::new(|d, _| {
                forward_kinematics_acceleration(&model, d, &q, &v, &a).unwrap();
                std::hint::black_box(frame_classical_acceleration(&model, d, foot, ReferenceFrame::LocalWorldAligned).unwrap());
            }),
        ),
    ];
    // The counter itself must see allocations, or a zero below proves nothing.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);
    for (name, f) in &checks {
        let n = allocations_in(|| f(&mut data, &mut jac));
        assert_eq!(n, 0, "{name} allocated {n} times");
    }
}
