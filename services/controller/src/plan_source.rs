//! Which planner's plans the controller executes: during a hot-swap two planner processes run
//! side by side, and only the active one's plans may move the robot.
//!
//! A plan's header names its writer (`writer_id`, whose upper 32 bits are the writer's pid,
//! `cairn_runtime::writer_pid`); the supervisor's health lists every process it runs with its
//! pid and whether it is the active one of its role. A plan is executed unless the newest
//! health lists its writer as inactive; with no health sample (no supervisor: tests, a bench
//! setup) or a writer the supervisor does not run (a planner started by hand), the plan is
//! executed, since nothing says another planner is in charge.

use shared_types::SupervisorHealth;

/// Whether a plan written by `writer_id` may be executed under `health`.
pub fn plan_allowed(health: Option<&SupervisorHealth>, writer_id: u64) -> bool {
    let Some(h) = health else { return true };
    let pid = cairn_runtime::writer_pid(writer_id);
    let n = (h.process_len as usize).min(h.processes.len());
    !h.processes[..n].iter().any(|p| p.pid == pid && pid != 0 && p.active == 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn health(entries: &[(u32, u8)]) -> Box<SupervisorHealth> {
        let mut h: Box<SupervisorHealth> = bytemuck::zeroed_box();
        for (k, &(pid, active)) in entries.iter().enumerate() {
            h.processes[k].pid = pid;
            h.processes[k].active = active;
        }
        h.process_len = entries.len() as u32;
        h
    }

    #[test]
    fn only_the_active_planner_is_obeyed_during_a_swap() {
        let h = health(&[(100, 1), (200, 0), (300, 1)]);
        let id = |pid: u32| cairn_runtime::writer_id_for(pid, 12345);
        assert!(plan_allowed(Some(&h), id(100)));
        assert!(!plan_allowed(Some(&h), id(200)), "the standby planner's plan is ignored");
        assert!(plan_allowed(Some(&h), id(400)), "a planner the supervisor does not run");
        assert!(plan_allowed(None, id(200)), "no supervisor, no swap");
    }
}
