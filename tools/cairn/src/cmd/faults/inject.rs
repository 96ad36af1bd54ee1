//! How the faults are done: a signal to a supervised process (found by the supervisor's
//! health, as an operator's `kill -9 $(pidof ...)` would), and broken samples on every channel
//! a process reads (the injector joins as one more writer of each).

use anyhow::{bail, Context};
use cairn_runtime::{Publisher, Runtime};
use shared_types::channels::{CAN_RX, CAN_TX, ESTIMATOR_STATE, ESTOP, FOOTSTEP_PLAN, GOAL_POSE, HEIGHT_MAP, IMU, JOINT_COMMAND, JOINT_STATE, OPERATOR_MODE, PLANAR_REGIONS, POINT_CLOUD, SIM_IMU, SUPERVISOR_REQUEST, VELOCITY_COMMAND};
use shared_types::{text, Channel, ProcessState, Sample, SupervisorHealth};

/// The pid of the running process `name` (or of the active member of the role `name`) in
/// `health`.
pub fn pid_of(health: &SupervisorHealth, name: &str) -> Option<u32> {
    let running = |p: &&shared_types::ProcessHealth| p.pid != 0 && p.state == ProcessState::Running as u8;
    // A role: its active member (`planner-xgait` for `planner`).
    let member = || {
        let n = (health.process_len as usize).min(health.processes.len());
        health.processes[..n].iter().filter(running).find(|p| p.active != 0 && text::as_str(&p.name).is_some_and(|s| s.starts_with(&format!("{name}-"))))
    };
    health.process(name).filter(running).or_else(member).map(|p| p.pid)
}

/// Sends `signal` to `pid`.
pub fn signal(pid: u32, signal: i32) -> anyhow::Result<()> {
    // SAFETY: plain system call.
    if unsafe { libc::kill(pid as i32, signal) } != 0 {
        return Err(std::io::Error::last_os_error()).with_context(|| format!("signal {signal} to pid {pid}"));
    }
    Ok(())
}

/// One writer of broken samples.
struct Broken {
    channel: &'static str,
    send: Box<dyn FnMut() -> anyhow::Result<()>>,
}

/// A writer on `channel` of the samples `fills` make, each checked to fail `validate()` before
/// it is sent (an injector that sent a valid sample would test nothing).
fn broken<T: Sample>(rt: &Runtime, channel: &'static Channel<T>, fills: Vec<fn(&mut T)>) -> anyhow::Result<Broken> {
    let mut publisher: Publisher<T> = rt.publisher(channel).with_context(|| format!("joining {} as a writer", channel.spec.name))?;
    let mut i = 0usize;
    let name = channel.spec.name;
    let send = Box::new(move || {
        let fill = fills[i % fills.len()];
        i += 1;
        let mut probe = bytemuck::allocation::zeroed_box::<T>();
        fill(&mut probe);
        if probe.validate().is_ok() {
            bail!("the injector's sample for {name} is valid: it would test nothing");
        }
        publisher.publish_unvalidated(fill).with_context(|| format!("sending a broken sample on {name}"))?;
        Ok(())
    });
    Ok(Broken { channel: name, send })
}

/// Writers of NaN and out-of-range samples on every channel a process of the stack reads.
pub struct NanInjector {
    writers: Vec<Broken>,
    /// Samples sent per channel.
    pub sent: Vec<(&'static str, u64)>,
}

impl NanInjector {
    /// Joins every input channel as a writer.
    pub fn open(rt: &Runtime) -> anyhow::Result<Self> {
        let writers = vec![
            broken(rt, &JOINT_STATE, vec![|s| s.len = u32::MAX, |s| (s.len, s.q_rad[0]) = (12, f64::NAN)])?,
            broken(rt, &IMU, vec![|s| s.orientation_world_xyzw = [f64::NAN; 4], |s| s.angular_velocity_imu_rad_s[0] = f64::INFINITY])?,
            broken(rt, &SIM_IMU, vec![|s| s.linear_acceleration_imu_m_s2[2] = f64::NAN])?,
            broken(rt, &JOINT_COMMAND, vec![|s| s.len = u32::MAX, |s| (s.len, s.q_des_rad[0]) = (12, f64::NAN)])?,
            broken(rt, &ESTIMATOR_STATE, vec![|s| s.world_pose_base.position_m[0] = f64::NAN])?,
            broken(rt, &CAN_TX, vec![|s| s.len = u32::MAX])?,
            broken(rt, &CAN_RX, vec![|s| s.len = u32::MAX])?,
            broken(rt, &POINT_CLOUD, vec![|s| s.len = u32::MAX, |s| (s.len, s.world_pose_sensor.position_m[2]) = (1, f64::NAN)])?,
            broken(rt, &PLANAR_REGIONS, vec![|s| s.len = u32::MAX])?,
            broken(rt, &HEIGHT_MAP, vec![|s| s.resolution_m = f64::NAN])?,
            broken(rt, &FOOTSTEP_PLAN, vec![|s| s.len = u32::MAX])?,
            broken(rt, &VELOCITY_COMMAND, vec![|s| s.linear_body_m_s[0] = f64::NAN, |s| s.gait = u8::MAX])?,
            broken(rt, &GOAL_POSE, vec![|s| s.position_world_m[0] = f64::NAN])?,
            broken(rt, &OPERATOR_MODE, vec![|s| s.mode = u8::MAX])?,
            broken(rt, &ESTOP, vec![|s| s.engaged = u8::MAX])?,
            broken(rt, &SUPERVISOR_REQUEST, vec![|s| s.action = u8::MAX])?,
        ];
        let sent = writers.iter().map(|w| (w.channel, 0)).collect();
        Ok(Self { writers, sent })
    }

    /// Sends one broken sample on every channel.
    pub fn send_all(&mut self) -> anyhow::Result<()> {
        for (w, (_, n)) in self.writers.iter_mut().zip(&mut self.sent) {
            (w.send)()?;
            *n += 1;
        }
        Ok(())
    }
}
