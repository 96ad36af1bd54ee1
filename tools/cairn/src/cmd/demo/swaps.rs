//! `cairn demo --swap-every S`: hot-swaps the A* planner with its standby while the robot walks
//! (issue 17's take-over measurement). From the first plan on the plan channel, every S
//! seconds of wall time, the supervisor is asked what `cairn swap planner --to astar-standby`
//! asks, then back to `astar`, until the demo ends.

use std::time::{Duration, Instant};

use cairn_runtime::process::Shutdown;
use cairn_runtime::{Deployment, Runtime};
use serde::{Deserialize, Serialize};
use shared_types::channels::FOOTSTEP_PLAN;
use shared_types::SupervisorAction;

use crate::cmd::request::ask;

/// The members of the planner role alternated: the standby, then the A* planner again.
const MEMBERS: [&str; 2] = ["astar-standby", "astar"];

/// How long one swap may take to be answered, s: the supervisor's swap timeout (10 s) and a
/// margin.
const REPLY_TIMEOUT_S: f64 = 12.0;

/// What the swaps did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SwapTally {
    /// Swaps asked for.
    pub asked: u64,
    /// Swaps the supervisor completed.
    pub done: u64,
    /// Why the others did not, in order.
    pub refused: Vec<String>,
}

/// Swaps every `every_s` seconds on `deployment`, from its first plan until `shutdown`.
pub fn swap_loop(deployment: &str, every_s: f64, shutdown: &Shutdown) -> anyhow::Result<SwapTally> {
    let rt = Runtime::new(Deployment::new(deployment)?, "demo-swaps")?;
    let plans = rt.subscriber(&FOOTSTEP_PLAN)?;
    let mut tally = SwapTally::default();
    while plans.latest().is_none() {
        if shutdown.requested() {
            return Ok(tally);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let period = Duration::from_secs_f64(every_s);
    let mut next = Instant::now() + period;
    while !shutdown.requested() {
        if Instant::now() < next {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        // A refused swap left the active member as it was: the next one asks for the same.
        let to = MEMBERS[(tally.done % 2) as usize];
        let reply = ask(Some(deployment), SupervisorAction::Swap, "planner", to, REPLY_TIMEOUT_S);
        // A swap the demo's end cut short is not counted.
        if shutdown.requested() {
            break;
        }
        tally.asked += 1;
        match reply {
            Ok(_) => tally.done += 1,
            Err(e) => tally.refused.push(format!("{e:#}")),
        }
        next = Instant::now() + period;
    }
    Ok(tally)
}
