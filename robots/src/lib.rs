//! # cairn-robots: robot models and rigid-body dynamics for Cairn
//!
//! Loads a floating-base robot from URDF (with validation that names the offending link or
//! joint), reads the per-robot TOML beside it, and runs the rigid-body algorithms the
//! controller needs: forward kinematics, frame Jacobians and their drift `dJ v`, CRBA, RNEA,
//! ABA, centre of mass and its Jacobian, the centroidal momentum matrix and `dA_g v`, and leg
//! inverse kinematics.
//!
//! ## Conventions (Pinocchio's free flyer, so results compare with it directly)
//!
//! - **Configuration** `q` (length `nq = 7 + n`): `[base position in world (m, 3),
//!   base orientation quaternion x y z w (4), joint positions (rad or m, n)]`. The quaternion
//!   is normalised before use; `w` is last.
//! - **Velocity** `v` (length `nv = 6 + n`): `[base linear velocity in the base frame (m/s, 3),
//!   base angular velocity in the base frame (rad/s, 3), joint velocities (n)]`. The base part
//!   is the base's spatial velocity expressed in the base frame at its origin.
//! - **Acceleration** `a` is the time derivative of `v` (same layout). Generalised forces `tau`
//!   have the same layout: the first six are the wrench `[force; torque]` applied to the base,
//!   expressed in the base frame.
//! - Joints are ordered depth first from the base, children in URDF file order; map by name
//!   ([`Model::body_of_joint`]) rather than assuming an order. URDF `continuous` joints use one
//!   angle coordinate here (Pinocchio uses cos/sin, nq 2).
//! - Spatial vectors are `[linear; angular]` (motions) and `[force; torque]` (forces), as in
//!   Pinocchio. Placements are named `a_X_b`: frame b expressed in frame a.
//! - Gravity is `[0, 0, -9.81]` m/s^2 in world. SI units throughout.
//!
//! ## Model / Data
//!
//! [`Model`] is built once and never changes. [`Data::new`] sizes every buffer; algorithms take
//! `(&Model, &mut Data, q, v, ...)`, write into `Data` and allocate nothing (a counting-allocator
//! test checks this). Each algorithm's docs say which `Data` fields it reads and writes.
//!
//! ## Why hand-written
//!
//! No maintained Rust crate runs Featherstone's algorithms on a URDF with Pinocchio's
//! conventions (free flyer with a local-frame base velocity, quaternion x y z w, centroidal
//! quantities); the controller's numbers must match Pinocchio to 1e-9, and the cross-check
//! `tools/pinocchio_crosscheck.py` holds us to it. The algorithms follow Featherstone,
//! *Rigid Body Dynamics Algorithms* (2008), and Orin, Goswami and Lee (2013) for centroidal
//! dynamics; each file cites its table. nalgebra supplies the fixed-size linear algebra.
//!
//! ## Also here
//!
//! - [`config`]: the robot TOML beside the URDF (feet, bus joint order, actuator parameters,
//!   nominal stance), validated against the URDF with errors naming the key.
//! - [`collision`]: the URDF's primitive collision shapes, placed on the merged bodies.
//! - [`ik`]: leg inverse kinematics that reports unreachable targets.
//! - [`leg_clearance`]: where a leg's thigh and shin are for a foothold and a body pose, and
//!   how far they stay above the terrain (the rule a footstep planner queries).
//! - [`report`]: the pure functions behind `cairn dyn` and `cairn check-urdf`.
//! - [`nominal`]: the nominal stance as a configuration and as foot positions.
//! - [`ground_fit`]: the least-squares ground plane through footholds.

#![warn(missing_docs)]

pub mod aba;
pub mod centroidal;
pub mod collision;
pub mod config;
pub mod crba;
pub mod data;
pub mod foot_sphere;
pub mod forward_kinematics;
pub mod ground_fit;
pub mod ik;
pub mod inertia_check;
pub mod leg_clearance;
pub mod input;
pub mod model;
pub mod nominal;
pub mod report;
pub mod rnea;
pub mod spatial;
pub mod urdf;
pub mod jacobian;

pub use data::Data;
pub use input::DynamicsInputError;
pub use model::{Model, ReferenceFrame};
pub use urdf::{load_urdf_file, load_urdf_str, LoadedUrdf, UrdfFinding, UrdfLoadError};
pub use inertia_check::InertiaCheckError;
