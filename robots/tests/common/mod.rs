//! Shared test helpers: the models under test, random trees and states, tolerances.
#![allow(dead_code)]

use std::path::PathBuf;

use cairn_robots::model::{JointKind, JointLimits, Model, ModelBuilder};
use cairn_robots::spatial::{Inertia, Se3};
use nalgebra::{DMatrix, Matrix3, Rotation3, Unit, Vector3};

/// Relative tolerance for algebraic identities between algorithms.
pub const IDENTITY_TOL: f64 = 1e-9;
/// Central-difference step and the tolerance it supports (error ~ h^2 + eps/h, about 1e-10).
pub const FD_STEP: f64 = 1e-6;
/// Relative tolerance for finite-difference checks.
pub const FD_TOL: f64 = 1e-6;

pub fn robots_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn llama() -> Model {
    cairn_robots::load_urdf_file(robots_dir().join("llama/llama.urdf")).expect("llama loads").model
}

pub fn a1() -> Model {
    cairn_robots::load_urdf_file(robots_dir().join("fixtures/a1.urdf")).expect("a1 loads").model
}

/// splitmix64: a tiny deterministic generator so that failures reproduce from the seed.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    pub fn vec3(&mut self, s: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(-s, s), self.uniform(-s, s), self.uniform(-s, s))
    }
    pub fn rotation(&mut self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.uniform(-3.1, 3.1), self.uniform(-1.5, 1.5), self.uniform(-3.1, 3.1))
    }
    /// A physically consistent inertia: principal moments from a random ellipsoid-like body.
    pub fn inertia(&mut self) -> Inertia {
        let m = self.uniform(0.2, 5.0);
        let (a, b, c) = (self.uniform(0.02, 0.4), self.uniform(0.02, 0.4), self.uniform(0.02, 0.4));
        let d = Matrix3::from_diagonal(&Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b)) * (m / 5.0);
        let r = self.rotation();
        Inertia::new(m, self.vec3(0.2), r.matrix() * d * r.matrix().transpose())
    }
}

/// A random floating-base tree of `n` one-dof joints: random parents, axes, placements,
/// revolute or prismatic joints, physically consistent inertias.
pub fn random_tree(seed: u64, n: usize) -> Model {
    let mut rng = Rng(seed);
    let mut b = ModelBuilder::new("random", "base", rng.inertia());
    for i in 0..n {
        let parent = rng.below(b.nbodies());
        let axis = Unit::new_normalize(rng.vec3(1.0) + Vector3::new(0.0, 0.0, 1e-3));
        let joint = if rng.below(4) == 0 {
            JointKind::Prismatic { axis }
        } else {
            JointKind::Revolute { axis, bounded: true }
        };
        let placement = Se3::new(*rng.rotation().matrix(), rng.vec3(0.5));
        let limits = Some(JointLimits { lower: -1.0, upper: 1.0, effort: 10.0, velocity: 10.0 });
        b.add_body(parent, &format!("link{i}"), &format!("joint{i}"), joint, placement, rng.inertia(), limits);
    }
    b.build()
}

/// A random state (q, v, a) for `model`: unit quaternion, joints in [-1, 1].
pub fn random_state(model: &Model, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = Rng(seed ^ 0x5151);
    let mut q = vec![0.0; model.nq];
    for x in &mut q[..3] {
        *x = rng.uniform(-1.0, 1.0);
    }
    let quat = nalgebra::UnitQuaternion::from_rotation_matrix(&rng.rotation());
    q[3] = quat.i;
    q[4] = quat.j;
    q[5] = quat.k;
    q[6] = quat.w;
    for x in &mut q[7..] {
        *x = rng.uniform(-1.0, 1.0);
    }
    let v = (0..model.nv).map(|_| rng.uniform(-2.0, 2.0)).collect();
    let a = (0..model.nv).map(|_| rng.uniform(-3.0, 3.0)).collect();
    (q, v, a)
}

pub fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// `|a - b|_inf <= tol * max(|a|_inf, |b|_inf, 1)`, with a message naming `what`.
pub fn assert_close(what: &str, a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    let scale = max_abs(a).max(max_abs(b)).max(1.0);
    let err = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(err <= tol * scale, "{what}: max error {err:e} exceeds {tol:e} x scale {scale:e}\n a = {a:?}\n b = {b:?}");
}

pub fn mat_slice(m: &DMatrix<f64>) -> Vec<f64> {
    m.iter().copied().collect()
}

/// Path of an example binary of this crate. `cargo test` builds examples beside the test
/// binaries; when a filtered run (`--test NAME`) did not, build it now.
pub fn example_binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    let path = dir.join("examples").join(name);
    if !path.exists() {
        let profile_release = dir.file_name().is_some_and(|n| n == "release");
        let mut cmd = std::process::Command::new(env!("CARGO"));
        cmd.args(["build", "--quiet", "-p", "cairn-robots", "--example", name]);
        if profile_release {
            cmd.arg("--release");
        }
        let status = cmd.status().expect("cargo runs");
        assert!(status.success(), "building example {name} failed");
    }
    assert!(path.exists(), "example {name} not found at {}", path.display());
    path
}
