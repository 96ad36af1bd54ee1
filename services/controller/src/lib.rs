//! # cairn-controller: the control algorithms of the paper's section 5
//!
//! Pure library code, each module one algorithm with its equations cited:
//! [`contact`] (contact phases from a timed footstep plan), [`contact_detection`] (force and
//! kinematic switches, section 5.3), [`cop`] (reference CoP waypoints, eqs 3-4), [`dcm`]
//! (recursive DCM plan with spline smoothing, eqs 5-8), [`momentum`] (momentum-rate control,
//! eqs 9-14), [`step_adjustment`] (eqs 15-18 and swing speed-up), [`foothold_region`] (the
//! planar region a step may be adjusted within), [`swing`] (swing-foot
//! trajectories replanned every tick), [`estimator`] (IMU and leg-kinematics complementary
//! filter) and [`polygon`] (support polygons). Time comes in as
//! arguments; buffers are sized at construction so the 1 kHz loop allocates nothing.
//!
//! Whole-body control (section 5.2): [`inverse_dynamics_qp`] (the QP of eqs 19-27 and the joint
//! torques of eq 19), [`dense_qp`] (the dense active-set solver that solves it, clarabel the
//! fallback, and the owned copies of it that tests and benches solve), [`friction_cone`] (the
//! basis vectors of eq 23), [`privileged_configuration`] (eqs 25-26), [`leaky_integration`]
//! (eqs 28-29) and [`joint_impedance`] (impedance plus feed-forward joint command). Clarabel's
//! setup, when a tick falls back to it or is configured to use it, is the one allocating step of
//! a tick (see [`inverse_dynamics_qp`]).
//!
//! [`modes`] holds the mode state machine and its smooth posture transitions; [`plan_source`]
//! says whose footstep plans are executed (the active planner's).
//!
//! [`controller`] wires them into one tick (Figure 10) and [`config`] reads their TOML; the
//! balance part of the tick runs as stages: [`kinematics`] (the configuration and the virtual
//! foot forces), [`gait_schedule`] (the active plan and each leg's place in it), [`heading`] (the
//! body yaw the footholds turn to), [`ground_plane`] (the terrain's slope under the feet, which
//! the body's orientation and height follow), [`dcm_planner`]
//! (contact sequence, CoP waypoints and DCM plan from the steps ahead) and the functions of
//! [`balance`] between them. [`tick_core`] is what one tick does with the samples it is handed
//! (mode requests, regions, health, plans, the plans' clock), shared by the process (`main.rs`
//! and [`run`], which only connect it to the channels) and [`replay`] (which feeds it a
//! recording's inputs and compares the commands).
#![warn(missing_docs)]

pub mod balance;
pub mod config;
pub mod contact;
pub mod contact_detection;
pub mod controller;
pub mod cop;
pub mod dcm;
pub mod dcm_planner;
pub mod dense_qp;
pub mod estimator;
pub mod foothold_region;
pub mod friction_cone;
pub mod gait_schedule;
pub mod ground_plane;
pub mod heading;
pub mod inverse_dynamics_qp;
pub mod joint_impedance;
pub mod kinematics;
pub mod leaky_integration;
pub mod leg_reach;
pub mod modes;
pub mod plan_source;
pub mod momentum;
pub mod polygon;
pub mod privileged_configuration;
pub mod replay;
pub mod run;
pub mod step_adjustment;
pub mod swing;
pub mod tick_core;
