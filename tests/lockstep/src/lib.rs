//! # cairn-lockstep: the closed loop in one process, for tests, benches and trials
//!
//! [`closed_loop`] steps the simulator, the motor-driver's core and the controller one control
//! period at a time, deterministically for a seed; [`drive`] walks it with the planner's
//! streaming X-Gait (a velocity command held for a distance, a turn or a time); [`goal`] walks it
//! to a goal with the A* planner over planar regions; [`walk`] walks
//! a drive and measures it; [`trot`] is the trot the benches and the QP tests record; [`steps`]
//! is the steps course and its leg-clearance probe; [`trial`] names the trials of the
//! controller on terrain that `cairn trial` sweeps over seeds; [`perceive`] runs the perception
//! pipeline on the simulated LIDAR's sweeps, and [`perception_eval`] measures perceived planar
//! regions against a course's terrain truth (issue 15).
//!
//! The controller sees only what the driver and the IMU give; ground truth is for measuring.
#![warn(missing_docs)]

pub mod closed_loop;
pub mod drive;
pub mod goal;
pub mod perceive;
pub mod perception_eval;
pub mod source;
pub mod steps;
pub mod trial;
pub mod trot;
pub mod walk;
