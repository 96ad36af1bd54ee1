//! The planner process's shell: opens the channels and runs a planner at `update_rate_hz`.
//!
//! `xgait` (the streaming planner): each update reads the newest estimator state (the feet,
//! the contacts, and the plans' clock: its stamp), the newest velocity command (taken as zero
//! once older than `command_timeout_s`, so a dead operator link stops the robot) and the newest
//! terrain sample (`terrain`: planar regions or the height map; steps go on it where it has
//! footholds near, else on the ground plane), replans, and
//! publishes the window when it changed ([`crate::stream::needs_resend`]). Times in the plan
//! count from the estimator state's stamp, `CLOCK_MONOTONIC`: the controller must run with
//! `clock = "stamp"` to execute them on time.

use std::path::Path;
use std::time::Duration;

use cairn_robots::config::load_robot;
use cairn_runtime::clock::monotonic_ns;
use cairn_runtime::process::{Shutdown, Systemd};
use cairn_runtime::{Publisher, Runtime, Subscriber, Wake};
use nalgebra::{Vector2, Vector3};
use shared_types::channels::{ESTIMATOR_STATE, FOOTSTEP_PLAN, VELOCITY_COMMAND};
use shared_types::{EstimatorState, FootstepPlan, Gait, VelocityCommand};
use tracing::{info, warn};

use crate::config::PlannerConfig;
use crate::process::{gait_of, PlannerRunError, Terrain, TerrainInput};
use crate::stream::{stance_yaw_rad, PlanOutbox, Stance, StreamCommand, StreamPlanner};
use crate::xgait::{XGaitRectangle, XGaitTiming};

/// What a run did, for the log.
#[derive(Debug, Clone, Copy, Default)]
pub struct StreamRunSummary {
    /// Updates run.
    pub updates: u64,
    /// Plans published.
    pub plans: u64,
    /// Plans that could not be published.
    pub publish_errors: u64,
}

/// Loads `config_path`, joins the deployment of `CAIRN_DEPLOYMENT` and streams steps until
/// SIGTERM.
pub fn run_xgait_process(config_path: &Path) -> Result<StreamRunSummary, PlannerRunError> {
    let config = PlannerConfig::load(config_path)?;
    let robot = load_robot(&config.robot_config, None)?;
    let rectangle = XGaitRectangle::for_robot(&config.xgait, &robot);
    let shutdown = Shutdown::install().map_err(PlannerRunError::Signals)?;
    let runtime = Runtime::from_env("planner-xgait")?;
    let planner = StreamPlanner::new(config.stream, XGaitTiming::of(&config.xgait), config.trot_timing, rectangle);
    info!("xgait planner ready: rectangle {:.3} x {:.3} m, {} Hz", rectangle.length_m, rectangle.width_m, config.update_rate_hz);
    run_xgait(&runtime, &config, planner, &shutdown)
}

/// The channels the streaming planner reads and writes.
struct StreamChannels {
    estimates: Subscriber<EstimatorState>,
    commands: Subscriber<VelocityCommand>,
    terrain_samples: TerrainInput,
    plans: Publisher<FootstepPlan>,
}

/// Runs `planner` on the channels of `runtime` until `shutdown`.
pub fn run_xgait(runtime: &Runtime, config: &PlannerConfig, mut planner: StreamPlanner, shutdown: &Shutdown) -> Result<StreamRunSummary, PlannerRunError> {
    let mut ch = StreamChannels {
        estimates: runtime.subscriber_with(&ESTIMATOR_STATE, ESTIMATOR_STATE.spec.buffer, Wake::Poll)?,
        commands: runtime.subscriber_with(&VELOCITY_COMMAND, VELOCITY_COMMAND.spec.buffer, Wake::Poll)?,
        terrain_samples: TerrainInput::open(runtime, config)?,
        plans: runtime.publisher(&FOOTSTEP_PLAN)?,
    };
    let mut systemd = Systemd::from_env();
    systemd.ready();
    let period = Duration::from_secs_f64(1.0 / config.update_rate_hz);
    let mut state = StreamLoop { command: None, terrain: Terrain::default(), outbox: PlanOutbox::default(), gait: gait_of(&config.xgait), summary: StreamRunSummary::default() };
    while !shutdown.requested() {
        std::thread::sleep(period);
        // Every turn of the loop, estimates or not: waiting for a restarting controller is not
        // a hang.
        systemd.keep_alive(monotonic_ns());
        // A planner started after this one (a hot-swap's replacement) gets the newest plan
        // from the channel's history.
        if let Err(e) = ch.plans.update_connections() {
            warn!("plan channel: {e}");
        }
        let Some(est) = ch.estimates.latest() else { continue };
        let est = *est;
        state.update(config, &mut planner, &mut ch, &est);
    }
    systemd.stopping();
    info!("xgait planner stopped: {:?}", state.summary);
    Ok(state.summary)
}

/// What the streaming loop carries between updates.
struct StreamLoop {
    command: Option<VelocityCommand>,
    terrain: Terrain,
    outbox: PlanOutbox,
    gait: Gait,
    summary: StreamRunSummary,
}

impl StreamLoop {
    fn update(&mut self, config: &PlannerConfig, planner: &mut StreamPlanner, ch: &mut StreamChannels, est: &EstimatorState) {
        let now_ns = est.header.stamp_ns;
        let now_s = now_ns as f64 * 1e-9;
        if let Some(c) = ch.commands.latest() {
            self.command = Some(*c);
        }
        if let Some(t) = ch.terrain_samples.poll() {
            self.terrain = t;
        }
        let command = self.command.filter(|c| now_ns.saturating_sub(c.header.stamp_ns) as f64 * 1e-9 <= config.command_timeout_s).map_or(StreamCommand::default(), |c| StreamCommand {
            linear_body_m_s: Vector2::from(c.linear_body_m_s),
            yaw_rate_rad_s: c.yaw_rate_rad_s,
        });
        let feet = est.foot_pos_world_m.map(Vector3::from);
        let stance = Stance { feet_world_m: feet, contacts: est.contact.map(|c| c != 0), heading_rad: stance_yaw_rad(&feet) };
        let stream = *planner.config();
        let window = self.terrain.with_surface(&stream, &config.height_map, |surface| planner.update(now_s, command, &stance, surface));
        self.summary.updates += 1;
        let Some(plan) = self.outbox.due(&window, now_s, planner.config().preview_steps, now_ns, self.gait as u8, config.step_adjustment) else { return };
        match ch.plans.publish(|p| *p = plan) {
            Ok(_) => self.summary.plans += 1,
            Err(e) => {
                self.outbox.undelivered();
                self.summary.publish_errors += 1;
                if self.summary.publish_errors.is_power_of_two() {
                    warn!("plan publish failed ({} so far): {e}", self.summary.publish_errors);
                }
            }
        }
    }
}
