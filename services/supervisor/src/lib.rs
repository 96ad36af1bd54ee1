//! # cairn-supervisor: launch, liveness, deadlines, restart, hot-swap, e-stop
//!
//! The supervisor starts the processes of a launch file as its children, reaps them when they
//! die, cleans the shared memory a dead process left behind, restarts it with back-off, and
//! watches the channels each must publish: a channel past its deadline is reported in
//! `supervisor/health` at once, and a critical one engages the e-stop on `supervisor/estop`,
//! which the motor-driver obeys. Requests on `supervisor/request` start, stop or hot-swap a
//! process, or re-arm.
//!
//! With `spawn = false` in the launch file (the systemd deployment, `deploy/systemd/`) the
//! supervisor only watches: systemd starts and restarts the processes, the supervisor adopts
//! each as it starts, holds its channels to their deadlines and escalates to the e-stop as
//! before, and refuses start, stop and swap requests.
//!
//! The rules (states, back-off, deadlines, swap readiness) are the pure [`table`]; this module is
//! the shell that carries them out: one thread, waking on samples of the watched channels and
//! requests (iceoryx2 WaitSet) or at the earliest deadline or housekeeping time.
#![warn(missing_docs)]

pub mod launch;
pub mod spawn;
pub mod table;
pub mod taps;

use std::collections::VecDeque;
use std::process::Child;
use std::time::Duration;

use cairn_runtime::iceoryx2::prelude::*;
use cairn_runtime::iceoryx2::waitset::{WaitSetAttachmentError, WaitSetCreateError};
use cairn_runtime::process::{ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{monotonic_ns, AnySubscriber, PublishError, Publisher, PublisherOpenError, Runtime, Subscriber, SubscriberOpenError};
use shared_types::channels::{ESTOP, SUPERVISOR_HEALTH, SUPERVISOR_REPLY, SUPERVISOR_REQUEST};
use shared_types::{text, EStop, SupervisorAction, SupervisorHealth, SupervisorReply, SupervisorRequest};
use tracing::{error, info, warn};

use crate::launch::Launch;
use crate::table::{ExitDecision, Table, WatchEvent};


/// Running the supervisor failed.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorRunError {
    /// A health, e-stop or reply publisher could not be opened.
    #[error(transparent)]
    Publisher(#[from] PublisherOpenError),
    /// The request subscriber could not be opened.
    #[error(transparent)]
    Subscriber(#[from] SubscriberOpenError),
    /// A watched channel could not be tapped.
    #[error(transparent)]
    Tap(#[from] cairn_runtime::AnySubscriberOpenError),
    /// iceoryx2 could not create the WaitSet.
    #[error("cannot create the wait set: {0}")]
    WaitSetCreate(WaitSetCreateError),
    /// A listener could not be attached to the WaitSet.
    #[error("cannot attach `{channel}` to the wait set: {source}")]
    WaitSetAttach {
        /// The channel whose listener was refused.
        channel: &'static str,
        /// iceoryx2's reason.
        source: WaitSetAttachmentError,
    },
    /// A watched channel was opened without a listener, so it could never wake the supervisor.
    #[error("`{channel}` was opened without a listener")]
    NoListener {
        /// The channel.
        channel: &'static str,
    },
    /// Publishing health or e-stop failed.
    #[error(transparent)]
    Publish(#[from] PublishError),
}

struct Swap {
    request_id: u64,
    old: usize,
    new: usize,
    since_ns: u64,
    old_writers: Vec<(usize, u64)>,
}

struct Shell<'a> {
    runtime: &'a Runtime,
    table: Table,
    children: Vec<Option<Child>>,
    estop: Option<String>,
    health: Publisher<SupervisorHealth>,
    estop_pub: Publisher<EStop>,
    replies: Publisher<SupervisorReply>,
    swaps: Vec<Swap>,
    swap_timeout_ns: u64,
    /// The supervisor starts and stops the processes (false: systemd does).
    spawn: bool,
    /// Where the children's output goes (`log_dir` of the launch file).
    log_dir: Option<std::path::PathBuf>,
    dirty: bool,
    observed: Box<SupervisorHealth>,
}

impl Shell<'_> {
    fn start(&mut self, i: usize, now: u64) -> bool {
        let is_restart = self.table.processes[i].state == shared_types::ProcessState::BackingOff;
        let spec = &self.table.processes[i].spec;
        match spawn::spawn(spec, self.runtime.deployment().name(), self.log_dir.as_deref()) {
            Ok(child) => {
                info!(process = %spec.entry.name, pid = child.id(), restart = is_restart, "started");
                self.table.on_spawned(i, child.id(), now, is_restart);
                self.children[i] = Some(child);
                self.dirty = true;
                true
            }
            Err(e) => {
                error!(process = %spec.entry.name, "cannot start {}: {e}", spec.executable.as_deref().map(|p| p.display().to_string()).unwrap_or_default());
                // A spawn failure is handled like a death: back off and try again.
                self.table.on_spawned(i, 0, now, is_restart);
                self.table.processes[i].pid = None;
                self.on_death(i, table::ExitKind::Code(127), now);
                false
            }
        }
    }

    fn stop(&mut self, i: usize, now: u64) {
        if let Some(pid) = self.table.begin_stop(i, now) {
            info!(process = %self.table.processes[i].spec.entry.name, pid, "stopping");
            spawn::signal_group(pid, libc::SIGTERM);
        }
        self.dirty = true;
    }

    fn on_death(&mut self, i: usize, exit: table::ExitKind, now: u64) {
        let name = self.table.processes[i].spec.entry.name.clone();
        let critical = self.table.processes[i].spec.entry.critical;
        match self.table.on_exit(i, exit, now) {
            ExitDecision::Stopped => info!(process = %name, ?exit, "stopped"),
            ExitDecision::RestartAt(t) => warn!(process = %name, ?exit, "died; restarting in {} ms", (t - now) / 1_000_000),
            ExitDecision::GiveUp => error!(process = %name, ?exit, "died; not restarting"),
        }
        if critical && !matches!(self.table.processes[i].state, shared_types::ProcessState::Stopped) {
            self.engage_estop(format!("critical process {name} died"));
        }
        self.dirty = true;
    }

    fn engage_estop(&mut self, reason: String) {
        if self.estop.is_none() {
            error!("E-STOP: {reason}");
            self.estop = Some(reason);
            self.dirty = true;
        }
    }

    fn reap(&mut self, now: u64) -> bool {
        let mut any = false;
        for i in 0..self.children.len() {
            let exit = self.children[i].as_mut().and_then(spawn::try_reap);
            if let Some(exit) = exit {
                self.children[i] = None;
                self.on_death(i, exit, now);
                any = true;
            }
        }
        any
    }

    fn housekeeping(&mut self, now: u64) {
        if self.reap(now) {
            // The dead child's node and ports are stale now: remove them before its restart
            // opens the same services again.
            let (found, cleaned) = self.runtime.clean_dead_nodes();
            if found > 0 {
                info!("removed stale resources of {cleaned} of {found} dead node(s)");
            }
        }
        let due: Vec<usize> = self.table.due_restarts(now).collect();
        for i in due {
            self.start(i, now);
        }
        let kills: Vec<u32> = self.table.due_kills(now).collect();
        for pid in kills {
            warn!(pid, "did not stop in time: SIGKILL");
            spawn::signal_group(pid, libc::SIGKILL);
        }
        self.progress_swaps(now);
    }

    fn reply(&mut self, request_id: u64, ok: bool, message: &str) {
        if ok {
            info!(request_id, "{message}");
        } else {
            warn!(request_id, "{message}");
        }
        let r = self.replies.publish(|r| {
            r.request_id = request_id;
            r.ok = u8::from(ok);
            text::set(&mut r.message, message);
        });
        if let Err(e) = r {
            error!("cannot reply: {e}");
        }
    }

    fn handle_request(&mut self, req: &shared_types::SupervisorRequest, now: u64) {
        let id = req.request_id;
        let name = text::as_str(&req.process).unwrap_or("");
        let action = SupervisorAction::from_code(req.action);
        if action == Some(SupervisorAction::Rearm) {
            let was = self.estop.take();
            self.dirty = true;
            return self.reply(id, true, if was.is_some() { "e-stop released" } else { "e-stop was not engaged" });
        }
        let new_name = text::as_str(&req.replacement).unwrap_or("");
        let (old, new) = match action {
            Some(SupervisorAction::Swap) => self.table.swap_ends(name, new_name),
            _ => (self.table.process_index(name), None),
        };
        let Some(i) = old else {
            return self.reply(id, false, &format!("no process `{name}` in the launch file (nor a role with an active process)"));
        };
        let name = self.table.processes[i].spec.entry.name.clone();
        if !self.spawn {
            return self.reply(id, false, &format!("the launch file says spawn = false: systemd owns `{name}` (systemctl start, stop or restart cairn-{name})"));
        }
        let running = self.table.processes[i].pid.is_some();
        match action {
            Some(SupervisorAction::Start) if running => self.reply(id, true, &format!("{name} already runs")),
            Some(SupervisorAction::Start) => {
                let ok = self.start(i, now);
                self.reply(id, ok, &format!("{} {name}", if ok { "started" } else { "could not start" }));
            }
            Some(SupervisorAction::Stop) => {
                self.stop(i, now);
                self.reply(id, true, &format!("stopping {name}"));
            }
            Some(SupervisorAction::Swap) => {
                let executable = text::as_str(&req.executable).unwrap_or("");
                let new = if executable.is_empty() { new } else {
                    match self.member_running(i, executable) {
                        Ok(j) => Some(j),
                        Err(why) => return self.reply(id, false, &why),
                    }
                };
                let Some(j) = new else {
                    return self.reply(id, false, &format!("no replacement `{new_name}` in the launch file"));
                };
                self.begin_swap(id, i, j, now);
            }
            _ => self.reply(id, false, &format!("unknown action code {}", req.action)),
        }
    }

    /// Starts the swap of `i` by `j` (request `id`): `j` starts, and is made active once it
    /// publishes ([`Self::progress_swaps`]).
    fn begin_swap(&mut self, id: u64, i: usize, j: usize, now: u64) {
        let (name, new_name) = (self.table.processes[i].spec.entry.name.clone(), self.table.processes[j].spec.entry.name.clone());
        if i == j || self.table.processes[i].spec.entry.role != self.table.processes[j].spec.entry.role {
            return self.reply(id, false, &format!("`{new_name}` is not an alternative to `{name}` (roles differ)"));
        }
        let old_writers = self.table.writers_of(i);
        if self.table.processes[j].pid.is_none() && !self.start(j, now) {
            return self.reply(id, false, &format!("could not start {new_name}"));
        }
        info!("swap {name} -> {new_name}: waiting for {new_name} to publish");
        self.swaps.push(Swap { request_id: id, old: i, new: j, since_ns: now, old_writers });
    }

    /// The member of `i`'s role that runs `executable` (a swap to a binary), added to the table
    /// when there is none yet; the reason when it cannot be.
    fn member_running(&mut self, i: usize, executable: &str) -> Result<usize, String> {
        let path = std::path::Path::new(executable);
        if !path.is_absolute() || !launch::is_executable(path) {
            return Err(format!("`{executable}` is not an executable file (give an absolute path)"));
        }
        let j = self.table.member_running(i, path).map_err(|e| e.to_string())?;
        if j == self.children.len() {
            self.children.push(None);
            info!(process = %self.table.processes[j].spec.entry.name, executable, "added for a swap to a binary");
        }
        Ok(j)
    }

    fn progress_swaps(&mut self, now: u64) {
        let mut k = 0;
        while k < self.swaps.len() {
            let s = &self.swaps[k];
            let (old, new, id) = (s.old, s.new, s.request_id);
            if self.table.publishes_as_new_writer(new, s.since_ns, &s.old_writers) {
                self.table.processes[new].active = true;
                self.table.processes[old].active = false;
                self.stop(old, now);
                let msg = format!("swapped {} -> {}", self.table.processes[old].spec.entry.name, self.table.processes[new].spec.entry.name);
                self.swaps.remove(k);
                self.reply(id, true, &msg);
            } else if now.saturating_sub(s.since_ns) > self.swap_timeout_ns || self.table.processes[new].pid.is_none() {
                self.swaps.remove(k);
                self.stop(new, now);
                let msg = format!("swap abandoned: {} did not publish every channel within {} s", self.table.processes[new].spec.entry.name, self.swap_timeout_ns as f64 * 1e-9);
                self.reply(id, false, &msg);
            } else {
                k += 1;
            }
        }
    }

    fn publish_health(&mut self, observer: &mut dyn FnMut(&SupervisorHealth)) -> Result<(), PublishError> {
        let table = &self.table;
        let estop = self.estop.is_some();
        let mut header = self.health.publish(|h| table.fill_health(estop, h))?;
        // The sent sample belongs to shared memory now; the observer gets the same content.
        table.fill_health(estop, &mut self.observed);
        std::mem::swap(&mut self.observed.header, &mut header);
        observer(&self.observed);
        self.dirty = false;
        Ok(())
    }

    fn publish_estop(&mut self) -> Result<(), PublishError> {
        let reason = self.estop.clone();
        self.estop_pub.publish(|e| {
            e.engaged = u8::from(reason.is_some());
            text::set(&mut e.reason, reason.as_deref().unwrap_or(""));
        })?;
        Ok(())
    }
}

/// Runs the deployment of `launch` until `shutdown` is requested, then stops every child (in
/// reverse launch order) and cleans up. `observer` sees every health sample published (for
/// `cairn up`'s view); pass `&mut |_| {}` for none.
pub fn run(launch: &Launch, runtime: &Runtime, shutdown: &Shutdown, observer: &mut dyn FnMut(&SupervisorHealth)) -> Result<(), SupervisorRunError> {
    let (found, cleaned) = runtime.clean_dead_nodes();
    if found > 0 {
        info!("removed stale resources of {cleaned} of {found} dead node(s) from an earlier run");
    }
    let mut shell = Shell::new(launch, runtime)?;
    let requests = runtime.subscriber(&SUPERVISOR_REQUEST)?;
    let taps = shell.table.channels.iter().map(|c| taps::open(runtime, c.spec)).collect::<Result<Vec<_>, _>>()?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(SupervisorRunError::WaitSetCreate)?;
    let listeners = taps.iter().map(|t| (t.spec().name, t.listener())).chain([(requests.spec().name, requests.listener())]);
    let mut guards = Vec::with_capacity(taps.len() + 1);
    for (channel, l) in listeners {
        let l = l.ok_or(SupervisorRunError::NoListener { channel })?;
        guards.push(waitset.attach_notification(l).map_err(|source| SupervisorRunError::WaitSetAttach { channel, source })?);
    }

    let mut systemd = Systemd::from_env();
    let now = monotonic_ns();
    let mut starter = Starter::new(launch);
    starter.start_due(&mut shell, launch, now);
    if !launch.spawn {
        for i in 0..launch.processes.len() {
            shell.table.on_adopted(i, now);
        }
        info!("spawn = false: watching {} process(es) that systemd runs", launch.processes.len());
    }
    systemd.ready();
    let mut timers = Timers::new(launch, now);
    let mut events = Vec::new();
    shell.table.roll_rates(now);

    while !shutdown.requested() {
        let now = monotonic_ns();
        let wake_at = timers.wake_at(&shell.table, now);
        if wake_at > now {
            // A failed or interrupted wait only means we look around earlier.
            let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_nanos(wake_at - now));
        }
        let now = monotonic_ns();
        shell.read_inputs(&taps, &requests, now, &mut events);
        shell.on_watch_events(&mut events, now);
        timers.run_due(&mut shell, launch, &mut starter, &mut systemd, observer, now)?;
    }

    systemd.stopping();
    if launch.spawn {
        info!("shutting down: stopping every process");
        shell.stop_all_and_reap();
    } else {
        info!("shutting down; the processes are systemd's and keep running");
    }
    drop(guards);
    // Best effort: the supervisor is leaving, and a failed last sample changes nothing.
    let _ = shell.publish_health(observer);
    let (found, _) = runtime.clean_dead_nodes();
    if found > 0 {
        info!("removed stale resources of {found} dead node(s)");
    }
    Ok(())
}

impl<'a> Shell<'a> {
    /// The shell of `launch`'s processes, none started yet, with its publishers open.
    fn new(launch: &Launch, runtime: &'a Runtime) -> Result<Self, SupervisorRunError> {
        Ok(Shell {
            runtime,
            table: Table::new(launch),
            children: (0..launch.processes.len()).map(|_| None).collect(),
            estop: None,
            health: runtime.publisher(&SUPERVISOR_HEALTH)?,
            estop_pub: runtime.publisher(&ESTOP)?,
            replies: runtime.publisher(&SUPERVISOR_REPLY)?,
            swaps: Vec::new(),
            swap_timeout_ns: launch.swap_timeout_ns,
            spawn: launch.spawn,
            log_dir: launch.log_dir.clone(),
            dirty: true,
            observed: bytemuck::allocation::zeroed_box(),
        })
    }

    /// Reads what woke the loop at `now`: every tap's headers (into the table), every request,
    /// then checks the deadlines; the table's reports are appended to `events`.
    fn read_inputs(&mut self, taps: &[Box<dyn AnySubscriber>], requests: &Subscriber<SupervisorRequest>, now: u64, events: &mut Vec<WatchEvent>) {
        for (c, tap) in taps.iter().enumerate() {
            let table = &mut self.table;
            taps::drain(tap.as_ref(), &mut |h| {
                if let Some(ev) = table.on_sample(c, h, now) {
                    events.push(ev);
                }
            });
        }
        while let Some(req) = requests.receive() {
            self.handle_request(&req, now);
        }
        requests.drain_wakeups();
        self.table.check_deadlines(now, events);
    }

    /// Logs each of `events` (emptying it); a missed deadline on a critical channel engages the
    /// e-stop.
    fn on_watch_events(&mut self, events: &mut Vec<WatchEvent>, now: u64) {
        for ev in events.drain(..) {
            self.dirty = true;
            match ev {
                WatchEvent::Missed { channel, due_ns, critical } => {
                    let name = self.table.channels[channel].spec.name;
                    warn!(channel = name, late_us = (now - due_ns) / 1000, "deadline missed");
                    if critical {
                        self.engage_estop(format!("deadline missed on {name}"));
                    }
                }
                WatchEvent::Recovered { channel } => info!(channel = self.table.channels[channel].spec.name, "samples again"),
            }
        }
    }

    /// Stops every child in reverse launch order and waits until each has been reaped.
    fn stop_all_and_reap(&mut self) {
        let now = monotonic_ns();
        for i in (0..self.children.len()).rev() {
            self.stop(i, now);
        }
        while self.children.iter().any(Option::is_some) {
            std::thread::sleep(Duration::from_millis(5));
            self.housekeeping(monotonic_ns());
        }
    }
}

/// Starts the autostart processes in launch order; with ordered start, each once the one
/// before runs or its start timeout has passed.
struct Starter {
    /// Autostart processes yet to start, in launch order.
    pending: VecDeque<usize>,
    /// The process an ordered start waits for, and when it was started.
    waiting_for: Option<(usize, u64)>,
}

impl Starter {
    fn new(launch: &Launch) -> Self {
        let spawned = |i: &usize| launch.spawn && launch.processes[*i].entry.autostart;
        Self { pending: (0..launch.processes.len()).filter(spawned).collect(), waiting_for: None }
    }

    /// Starts every pending process that may start at `now`.
    fn start_due(&mut self, shell: &mut Shell, launch: &Launch, now: u64) {
        loop {
            if let Some((i, since)) = self.waiting_for {
                let running = shell.table.processes[i].state == shared_types::ProcessState::Running;
                if !running && now.saturating_sub(since) < launch.start_timeout_ns {
                    return;
                }
                if !running {
                    warn!(process = %launch.processes[i].entry.name, "not running after the start timeout; starting the next process anyway");
                }
                self.waiting_for = None;
            }
            let Some(i) = self.pending.pop_front() else { return };
            shell.start(i, now);
            if launch.ordered_start {
                self.waiting_for = Some((i, now));
            }
        }
    }
}

/// When the loop's periodic tasks are next due, ns.
struct Timers {
    housekeeping: u64,
    health: u64,
    estop: u64,
    dead_scan: u64,
}

impl Timers {
    fn new(launch: &Launch, now: u64) -> Self {
        Self { housekeeping: now, health: now, estop: now, dead_scan: now + launch.dead_node_scan_period_ns }
    }

    /// When the loop must wake at the latest, seen at `now`: the next periodic task or just
    /// after the table's next deadline.
    fn wake_at(&self, table: &Table, now: u64) -> u64 {
        [Some(self.housekeeping), Some(self.health), Some(self.estop), table.next_deadline_ns().map(|d| d + 1)]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(now)
    }

    /// Runs what is due at `now`: housekeeping (reaping, restarts, kills, swaps, the next
    /// autostarts, the watchdog), the scan for foreign dead nodes, and the health and e-stop
    /// samples (also whenever the shell's state changed).
    fn run_due(&mut self, shell: &mut Shell, launch: &Launch, starter: &mut Starter, systemd: &mut Systemd, observer: &mut dyn FnMut(&SupervisorHealth), now: u64) -> Result<(), SupervisorRunError> {
        if now >= self.housekeeping {
            shell.housekeeping(now);
            starter.start_due(shell, launch, now);
            self.housekeeping = now + launch.housekeeping_period_ns;
            systemd.keep_alive(now);
        }
        if now >= self.dead_scan {
            let (found, cleaned) = shell.runtime.clean_dead_nodes();
            if found > 0 {
                warn!("found {found} dead node(s) not started by this supervisor; removed the resources of {cleaned}");
            }
            self.dead_scan = now + launch.dead_node_scan_period_ns;
        }
        let periodic = now >= self.health;
        if periodic {
            shell.table.roll_rates(now);
            self.health = now + launch.health_period_ns;
        }
        if periodic || shell.dirty {
            shell.publish_health(observer)?;
        }
        if now >= self.estop || shell.dirty {
            shell.publish_estop()?;
            self.estop = now + launch.estop_period_ns;
        }
        Ok(())
    }
}

/// Starting the supervisor failed.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorStartError {
    /// The launch file is unusable.
    #[error(transparent)]
    Launch(#[from] launch::LaunchLoadError),
    /// The deployment or node could not be set up.
    #[error(transparent)]
    Runtime(#[from] cairn_runtime::RuntimeInitError),
    /// Signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(std::io::Error),
    /// Running failed.
    #[error(transparent)]
    Run(#[from] SupervisorRunError),
}

impl ClassifyExit for SupervisorStartError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::Launch(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Signals(_) | Self::Run(_) => ExitClass::Runtime,
        }
    }
}

/// Loads `launch_path` (commands found beside the running executable first), joins the
/// deployment (`deployment`, else `CAIRN_DEPLOYMENT`, else the launch file's) and runs it until
/// `shutdown` is requested (SIGTERM, SIGINT, or the caller). What `cairn-supervisor` and
/// `cairn up` both do.
pub fn main_with(launch_path: &std::path::Path, deployment: Option<&str>, shutdown: &Shutdown, observer: &mut dyn FnMut(&SupervisorHealth)) -> Result<(), SupervisorStartError> {
    let search: Vec<std::path::PathBuf> = std::env::current_exe().ok().and_then(|p| p.parent().map(|d| d.to_path_buf())).into_iter().collect();
    let mut launch = Launch::load(launch_path, &search)?;
    if let Some(name) = deployment.map(str::to_string).or_else(|| std::env::var(cairn_runtime::deployment::DEPLOYMENT_ENV).ok()) {
        launch.deployment = name;
    }
    let deployment = cairn_runtime::Deployment::new(&launch.deployment).map_err(cairn_runtime::RuntimeInitError::from)?;
    let runtime = Runtime::new(deployment, "supervisor")?;
    cairn_runtime::rt::apply(&launch.realtime).log();
    info!(launch = %launch_path.display(), deployment = %launch.deployment, processes = launch.processes.len(), "supervisor up");
    run(&launch, &runtime, shutdown, observer)?;
    Ok(())
}
