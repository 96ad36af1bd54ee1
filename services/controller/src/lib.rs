//! # cairn-controller: the control algorithms of the paper's section 5
//!
//! Pure library code, each module one algorithm with its equations cited:
//! [`contact`] (contact phases from a timed footstep plan), [`cop`] (reference CoP waypoints,
//! eqs 3-4), [`dcm`] (recursive DCM plan with spline smoothing, eqs 5-8), [`momentum`]
//! (momentum-rate control, eqs 9-14), [`step_adjustment`] (eqs 15-18 and swing speed-up), and
//! [`polygon`] (support polygons). Time comes in as arguments; buffers are sized at
//! construction so the 1 kHz loop allocates nothing.
//!
//! Not here yet (issue 6, open): the state estimator, contact detection, swing trajectories,
//! the whole-body QP, leaky integration, modes, and the 1 kHz process around them.
#![warn(missing_docs)]

pub mod contact;
pub mod cop;
pub mod dcm;
pub mod momentum;
pub mod polygon;
pub mod step_adjustment;
