//! # cairn-controller: the control algorithms of the paper's section 5
//!
//! Pure library code, each module one algorithm with its equations cited:
//! [`contact`] (contact phases from a timed footstep plan), [`contact_detection`] (force and
//! kinematic switches, section 5.3), [`cop`] (reference CoP waypoints, eqs 3-4), [`dcm`]
//! (recursive DCM plan with spline smoothing, eqs 5-8), [`momentum`] (momentum-rate control,
//! eqs 9-14), [`step_adjustment`] (eqs 15-18 and swing speed-up), [`swing`] (swing-foot
//! trajectories replanned every tick) and [`polygon`] (support polygons). Time comes in as
//! arguments; buffers are sized at construction so the 1 kHz loop allocates nothing.
//!
//! Not here yet (issue 6, open): the state estimator, modes and transitions, and the 1 kHz
//! process that wires them to the channels.
#![warn(missing_docs)]

pub mod contact;
pub mod contact_detection;
pub mod cop;
pub mod dcm;
pub mod momentum;
pub mod polygon;
pub mod step_adjustment;
pub mod swing;
