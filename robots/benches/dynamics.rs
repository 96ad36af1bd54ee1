//! Criterion benchmarks on the LLAMA model (nq 19, nv 18): FK, CRBA, RNEA, ABA, A_g (ccrba)
//! and all four foot Jacobians. Reference (same machine, Pinocchio 4.1 C++, 12-joint
//! quadruped): crba 0.9 us, rnea 1.9 us, aba 4.3 us, ccrba 1.1 us.

use std::hint::black_box;
use std::time::Duration;

use cairn_robots::aba::aba;
use cairn_robots::centroidal::ccrba;
use cairn_robots::crba::crba;
use cairn_robots::forward_kinematics::{forward_kinematics, forward_kinematics_velocity, update_frame_placements};
use cairn_robots::jacobian::{compute_joint_jacobians, frame_jacobian};
use cairn_robots::rnea::rnea;
use cairn_robots::{Data, Model, ReferenceFrame};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;

fn state(model: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    // A fixed, generic state: tilted base, bent legs, non-zero velocities and accelerations.
    let mut q = model.neutral();
    let quat = nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    q[0..3].copy_from_slice(&[0.1, -0.05, 0.6]);
    q[3..7].copy_from_slice(&[quat.i, quat.j, quat.k, quat.w]);
    for (k, x) in q[7..].iter_mut().enumerate() {
        *x = [0.1, 0.6, -1.2][k % 3];
    }
    let v = (0..model.nv).map(|k| 0.3 * ((k as f64) * 0.7).sin()).collect();
    let a = (0..model.nv).map(|k| 0.5 * ((k as f64) * 1.3).cos()).collect();
    (q, v, a)
}

fn benches(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/llama/llama.urdf");
    let model = cairn_robots::load_urdf_file(path).expect("llama loads").model;
    let mut data = Data::new(&model);
    let (q, v, a) = state(&model);
    let feet: Vec<usize> = ["fl_foot", "fr_foot", "hl_foot", "hr_foot"].iter().map(|f| model.frame_id(f).unwrap()).collect();
    let mut jac = DMatrix::zeros(6, model.nv);

    c.bench_function("fk_placements", |b| b.iter(|| forward_kinematics(&model, &mut data, black_box(&q)).unwrap()));
    c.bench_function("fk_placements_velocities_frames", |b| {
        b.iter(|| {
            forward_kinematics_velocity(&model, &mut data, black_box(&q), black_box(&v)).unwrap();
            update_frame_placements(&model, &mut data);
        })
    });
    c.bench_function("crba", |b| b.iter(|| crba(&model, &mut data, black_box(&q)).unwrap()));
    c.bench_function("rnea", |b| b.iter(|| rnea(&model, &mut data, black_box(&q), black_box(&v), black_box(&a)).unwrap()));
    c.bench_function("aba", |b| b.iter(|| aba(&model, &mut data, black_box(&q), black_box(&v), black_box(&a)).unwrap()));
    c.bench_function("ccrba", |b| b.iter(|| ccrba(&model, &mut data, black_box(&q), black_box(&v)).unwrap()));
    c.bench_function("foot_jacobians_x4", |b| {
        b.iter(|| {
            compute_joint_jacobians(&model, &mut data, black_box(&q)).unwrap();
            for &f in &feet {
                frame_jacobian(&model, &data, f, ReferenceFrame::LocalWorldAligned, &mut jac).unwrap();
                black_box(&jac);
            }
        })
    });
}

criterion_group! {
    name = dynamics;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3)).sample_size(60);
    targets = benches
}
criterion_main!(dynamics);
