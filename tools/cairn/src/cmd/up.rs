//! `cairn up [LAUNCH]`: the supervisor in the foreground, with a health view; Ctrl-C stops
//! every process cleanly.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use cairn_runtime::monotonic_ns;
use cairn_runtime::process::Shutdown;
use shared_types::{text, ProcessState, SupervisorHealth};

/// Arguments of `cairn up`.
#[derive(clap::Args, Debug)]
pub struct UpArgs {
    /// Launch file.
    #[arg(default_value = "deploy/launch/demo.toml")]
    pub launch: PathBuf,
    /// No health view; logs only.
    #[arg(long)]
    pub quiet: bool,
    /// Stop everything after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub duration_s: Option<f64>,
}

/// Runs `cairn up`.
pub fn run(args: UpArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let tty = std::io::stderr().is_terminal();
    let mut last_view_ns = 0u64;
    let mut view = |h: &SupervisorHealth| {
        let now = monotonic_ns();
        if args.quiet || now.saturating_sub(last_view_ns) < 1_000_000_000 {
            return;
        }
        last_view_ns = now;
        let mut out = String::new();
        if tty {
            out.push_str("\x1b[H\x1b[2J");
        }
        out.push_str(&render(h));
        let _ = std::io::stderr().write_all(out.as_bytes());
    };
    let shutdown = Shutdown::install()?;
    if let Some(d) = args.duration_s {
        let timer = shutdown.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_secs_f64(d.max(0.0)));
            timer.request();
        });
    }
    cairn_supervisor::main_with(&args.launch, deployment, &shutdown, &mut view)?;
    Ok(())
}

/// The health view: one line per process and per channel.
pub fn render(h: &SupervisorHealth) -> String {
    let mut s = format!("cairn up  e-stop: {}\n", if h.estop != 0 { "ENGAGED" } else { "off" });
    s.push_str(&format!("{:<20} {:<11} {:>7} {:>8} {:>7} {:>6}\n", "process", "state", "pid", "restarts", "misses", "active"));
    for p in &h.processes[..(h.process_len as usize).min(h.processes.len())] {
        let state = ProcessState::from_code(p.state).map(|s| format!("{s:?}")).unwrap_or_else(|| "?".into());
        s.push_str(&format!(
            "{:<20} {:<11} {:>7} {:>8} {:>7} {:>6}\n",
            text::as_str(&p.name).unwrap_or("?"),
            state,
            p.pid,
            p.restarts,
            p.deadline_misses,
            if p.active != 0 { "yes" } else { "" }
        ));
    }
    s.push_str(&format!("{:<28} {:>9} {:>10} {:>7} {:>7} {:>5}\n", "channel", "rate Hz", "samples", "gaps", "misses", "late"));
    for c in &h.channels[..(h.channel_len as usize).min(h.channels.len())] {
        s.push_str(&format!(
            "{:<28} {:>9.1} {:>10} {:>7} {:>7} {:>5}\n",
            text::as_str(&c.name).unwrap_or("?"),
            c.rate_hz,
            c.samples,
            c.gaps,
            c.deadline_misses,
            if c.late != 0 { "LATE" } else { "" }
        ));
    }
    s
}
