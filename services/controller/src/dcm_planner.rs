//! From the gait schedule to the DCM reference, rebuilt every balance tick: the contact
//! sequence of the steps ahead ([`crate::contact`]), closed by a standing phase of
//! `balance.final_stance_s` with every leg on its last touchdown; one CoP waypoint per phase
//! ([`crate::cop`], eqs 3-4; a phase without one keeps the previous phase's); the recursive DCM
//! plan through them ([`crate::dcm`], eqs 5-8), evaluated now. When the sequence or the plan
//! cannot be built, the last DCM plan is kept and evaluated.
//!
//! Buffers are sized at construction (`2 MAX_STEPS + 2` phases); nothing allocates afterwards.

use nalgebra::Vector3;
use shared_types::MAX_STEPS;

use crate::config::ControllerConfig;
use crate::contact::{contact_sequence, ContactPhase, ContactSequenceError, Step, LEGS};
use crate::cop::phase_cop;
use crate::dcm::{DcmPlan, DcmPlanError, DcmReference};
use crate::gait_schedule::{GaitSchedule, PlanStep};

/// Why a tick's DCM plan could not be rebuilt (the last one was kept).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DcmReplanError {
    /// The steps ahead do not form a contact sequence.
    #[error("the steps ahead make no contact sequence: {0}")]
    Sequence(#[from] ContactSequenceError),
    /// The CoP waypoints make no DCM plan.
    #[error("the CoP waypoints make no DCM plan: {0}")]
    Plan(#[from] DcmPlanError),
}

/// The contact sequence, the CoP waypoints and the DCM plan, with their buffers.
#[derive(Debug, Clone)]
pub struct DcmPlanner {
    sequence: Vec<Step>,
    phases: Vec<ContactPhase>,
    waypoints: Vec<(f64, f64, Vector3<f64>)>,
    dcm: DcmPlan,
}

impl Default for DcmPlanner {
    fn default() -> Self {
        let phase_capacity = 2 * MAX_STEPS + 2;
        Self {
            sequence: Vec::with_capacity(MAX_STEPS + LEGS),
            phases: Vec::with_capacity(phase_capacity),
            waypoints: Vec::with_capacity(phase_capacity),
            dcm: DcmPlan::with_capacity(phase_capacity),
        }
    }
}

impl DcmPlanner {
    /// The contact sequence's own checks (leg range, timing, overlap) on `steps` alone, from
    /// `now_s`: a plan that fails them is not taken.
    pub fn check_steps(&mut self, now_s: f64, steps: &[PlanStep]) -> Result<(), ContactSequenceError> {
        self.sequence.clear();
        self.sequence.extend(steps.iter().map(|p| p.step));
        contact_sequence(now_s, &[Vector3::zeros(); LEGS], &self.sequence, &mut self.phases)
    }

    /// Rebuilds the plan at `now_s` from the steps ahead in `schedule` (ticks of `dt_s`), the
    /// feet at `feet_world` and the heading `heading_rad`, and returns the reference at now with
    /// the reason the plan was kept, if it was.
    pub fn plan(
        &mut self,
        config: &ControllerConfig,
        schedule: &GaitSchedule,
        now_s: f64,
        dt_s: f64,
        heading_rad: f64,
        feet_world: &[Vector3<f64>; LEGS],
    ) -> (DcmReference, Option<DcmReplanError>) {
        schedule.upcoming_steps(now_s, dt_s, &mut self.sequence);
        if let Err(e) = contact_sequence(now_s, feet_world, &self.sequence, &mut self.phases) {
            return (self.dcm.evaluate(now_s), Some(e.into()));
        }
        // The final stance: every leg on its last touchdown.
        let mut last = *feet_world;
        for s in &self.sequence {
            last[s.leg] = s.touchdown_world;
        }
        let end = self.phases.last().map_or(now_s, |p| p.end_s);
        if self.phases.len() < self.phases.capacity() {
            self.phases.push(ContactPhase { start_s: end, end_s: end + config.balance.final_stance_s, feet_world: last.map(Some) });
        }
        self.waypoints.clear();
        let mut previous = None;
        for phase in &self.phases {
            let next_touchdown = self.sequence.iter().filter(|s| s.end_s >= phase.end_s).min_by(|a, b| a.end_s.total_cmp(&b.end_s)).map(|s| s.touchdown_world);
            let cop = phase_cop(&config.cop, phase, heading_rad, next_touchdown).or(previous);
            if let Some(c) = cop {
                self.waypoints.push((phase.start_s, phase.end_s, c));
                previous = Some(c);
            }
        }
        let error = self.dcm.compute(&config.dcm, &self.waypoints).err().map(DcmReplanError::from);
        (self.dcm.evaluate(now_s), error)
    }
}
