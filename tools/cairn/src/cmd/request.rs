//! `cairn request start|stop|swap|rearm` and `cairn swap ROLE --to MEMBER`: ask the
//! supervisor to act, and print its reply.

use std::time::{Duration, Instant};

use anyhow::{bail, Context};

use super::SupervisorSilentError;
use shared_types::channels::{SUPERVISOR_REPLY, SUPERVISOR_REQUEST};
use shared_types::{text, SupervisorAction};

/// Arguments of `cairn request`.
#[derive(clap::Args, Debug)]
pub struct RequestArgs {
    #[command(subcommand)]
    pub action: Action,
    /// How long to wait for the supervisor's reply, s (a swap waits up to 10 s for the
    /// replacement to publish).
    #[arg(long, default_value_t = 15.0, global = true)]
    pub timeout_s: f64,
}

/// What to ask for.
#[derive(clap::Subcommand, Debug)]
pub enum Action {
    /// Start a process of the launch file.
    Start {
        /// Process name.
        process: String,
    },
    /// Stop a process (it is not restarted).
    Stop {
        /// Process name.
        process: String,
    },
    /// Hot-swap: start REPLACEMENT, wait until it publishes, make it active, stop PROCESS.
    Swap {
        /// The running process.
        process: String,
        /// The alternative of the same role that replaces it, or an executable's path (as
        /// `cairn swap --to`).
        replacement: String,
    },
    /// Release the e-stop.
    Rearm,
}

/// Arguments of `cairn swap`.
#[derive(clap::Args, Debug)]
pub struct SwapArgs {
    /// The role whose active process is replaced (`planner`), or a process name.
    pub role: String,
    /// The replacement: a member of the role by its name less the role's prefix (`astar`,
    /// `xgait` for `planner-astar`, `planner-xgait`), a process name, or the path of an
    /// executable (anything with a `/`: `./target/release/cairn-planner`), which the supervisor
    /// runs with the active member's arguments, environment and channels as the role's member
    /// `ROLE-binK`.
    #[arg(long)]
    pub to: String,
    /// How long to wait for the supervisor's reply, s (it waits up to its swap timeout for the
    /// replacement to publish).
    #[arg(long, default_value_t = 15.0)]
    pub timeout_s: f64,
}

/// Runs `cairn request`.
pub fn run(args: RequestArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let (action, process, replacement) = match &args.action {
        Action::Start { process } => (SupervisorAction::Start, process.as_str(), ""),
        Action::Stop { process } => (SupervisorAction::Stop, process.as_str(), ""),
        Action::Swap { process, replacement } => (SupervisorAction::Swap, process.as_str(), replacement.as_str()),
        Action::Rearm => (SupervisorAction::Rearm, "", ""),
    };
    println!("{}", ask(deployment, action, process, replacement, args.timeout_s)?);
    Ok(())
}

/// Runs `cairn swap`: the hot-swap of a role's active process while the robot walks (the
/// supervisor starts the replacement, waits until it publishes, makes it active, stops the old
/// one; the controller executes only the active planner's plans).
pub fn run_swap(args: SwapArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    println!("{}", ask(deployment, SupervisorAction::Swap, &args.role, &args.to, args.timeout_s)?);
    Ok(())
}

/// Sends one request to the supervisor of `deployment` and waits up to `timeout_s` for its
/// reply: the reply's message when it agreed, an error saying why when it refused. A
/// `replacement` with a `/` is an executable's path (made absolute here).
pub fn ask(deployment: Option<&str>, action: SupervisorAction, process: &str, replacement: &str, timeout_s: f64) -> anyhow::Result<String> {
    let (replacement, executable) = if replacement.contains('/') { ("", executable_path(replacement)?) } else { (replacement, String::new()) };
    for (what, name) in [("process", process), ("replacement", replacement)] {
        if name.len() >= shared_types::PROCESS_NAME_CAPACITY {
            bail!("{what} name `{name}` is longer than {} bytes", shared_types::PROCESS_NAME_CAPACITY - 1);
        }
    }
    let rt = super::join(deployment, "request")?;
    let replies = rt.subscriber(&SUPERVISOR_REPLY)?;
    let mut requests = rt.publisher(&SUPERVISOR_REQUEST)?;
    let request_id = rt.writer_id() ^ cairn_runtime::monotonic_ns();
    let end = Instant::now() + Duration::from_secs_f64(timeout_s);
    // The supervisor's subscriber may connect a moment after ours: wait until it is there.
    while rt.any_port_counts(&SUPERVISOR_REQUEST.spec).and_then(Result::ok).is_none_or(|(_, subs)| subs == 0) {
        if Instant::now() >= end {
            return Err(SupervisorSilentError::NotListening { deployment: rt.deployment().name().to_string() }.into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    requests.publish(|r| {
        r.request_id = request_id;
        r.action = action.code();
        text::set(&mut r.process, process);
        text::set(&mut r.replacement, replacement);
        text::set(&mut r.executable, &executable);
    })?;
    while Instant::now() < end {
        while let Some(r) = replies.receive() {
            if r.request_id == request_id {
                let msg = text::as_str(&r.message).unwrap_or("");
                if r.ok == 1 {
                    return Ok(msg.to_string());
                }
                bail!("the supervisor refused: {msg}");
            }
        }
        replies.wait(Duration::from_millis(100));
    }
    Err(SupervisorSilentError::NoReply { timeout_s }.into())
}

/// `path` made absolute, refused when it is no file or too long for a request.
fn executable_path(path: &str) -> anyhow::Result<String> {
    let absolute = std::path::absolute(path).with_context(|| format!("making `{path}` absolute"))?;
    if !absolute.is_file() {
        bail!("`{}` is not a file", absolute.display());
    }
    let text = absolute.to_str().with_context(|| format!("`{}` is not UTF-8", absolute.display()))?.to_string();
    if text.len() >= shared_types::EXECUTABLE_PATH_CAPACITY {
        bail!("the executable's path `{text}` is longer than {} bytes", shared_types::EXECUTABLE_PATH_CAPACITY - 1);
    }
    Ok(text)
}
