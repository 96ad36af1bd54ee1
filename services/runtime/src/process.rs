//! The process shell around a pure core: logging, shutdown signals and systemd notification.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Initialises `tracing` to stderr (filter from `CAIRN_LOG`, default `info`; colours only on
/// a terminal, so a log file or journal gets plain text) and quietens iceoryx2's own logger to
/// warnings (override with `CAIRN_IOX_LOG=trace|debug|info|warn|error`).
pub fn init_logging() {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_env("CAIRN_LOG").unwrap_or_else(|_| EnvFilter::new("info"));
    let ansi = std::io::stderr().is_terminal();
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_ansi(ansi).with_target(false).try_init();
    quieten_iceoryx2();
}

/// Sets iceoryx2's log level from `CAIRN_IOX_LOG`, default warnings and errors only.
pub fn quieten_iceoryx2() {
    use iceoryx2::prelude::LogLevel;
    let level = match std::env::var("CAIRN_IOX_LOG").as_deref() {
        Ok("trace") => LogLevel::Trace,
        Ok("debug") => LogLevel::Debug,
        Ok("info") => LogLevel::Info,
        Ok("error") => LogLevel::Error,
        _ => LogLevel::Warn,
    };
    iceoryx2::prelude::set_log_level(level);
}

/// Which kind of failure ended a process. Every Cairn process exits by one rule (the
/// workspace README): 0 on a clean stop, 2 on bad configuration or arguments (the message names
/// the key or the file), 1 on a failure while running.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitClass {
    /// The configuration or the arguments are wrong: restarting will not help, fixing them will.
    Config,
    /// Something failed while running: shared memory, a device, a peer that did not answer.
    Runtime,
}

impl ExitClass {
    /// The exit code of this class: 2 for [`Config`](Self::Config), 1 for
    /// [`Runtime`](Self::Runtime).
    pub fn code(self) -> u8 {
        match self {
            Self::Config => 2,
            Self::Runtime => 1,
        }
    }
}

/// An error that knows whether it is the configuration's fault or the run's.
pub trait ClassifyExit {
    /// The class of this failure, hence the process's exit code.
    fn exit_class(&self) -> ExitClass;
}

/// The exit code of a process whose `run` returned `result`: success, or the error logged and
/// the code of its [`ExitClass`]. What every process's `main` ends with.
pub fn exit_with<T, E: std::fmt::Display + ClassifyExit>(result: Result<T, E>) -> std::process::ExitCode {
    match result {
        Ok(_) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            std::process::ExitCode::from(e.exit_class().code())
        }
    }
}

/// Set when SIGTERM or SIGINT arrives; loops poll it and wind down cleanly.
#[derive(Debug, Clone)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
}

impl Shutdown {
    /// Installs handlers for SIGTERM and SIGINT.
    pub fn install() -> std::io::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&flag))?;
        signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&flag))?;
        Ok(Self { flag })
    }

    /// Whether a shutdown was requested.
    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    /// Requests shutdown from within the process.
    pub fn request(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }
}

/// systemd notification (`Type=notify`, `WatchdogSec=`); a no-op outside systemd.
#[derive(Debug, Clone, Copy)]
pub struct Systemd {
    watchdog_period_ns: Option<u64>,
    last_ping_ns: u64,
}

impl Systemd {
    /// Reads `NOTIFY_SOCKET` and `WATCHDOG_USEC` from the environment.
    pub fn from_env() -> Self {
        let watchdog_period_ns = sd_notify::watchdog_enabled().map(|d| d.as_nanos() as u64 / 2);
        Self { watchdog_period_ns, last_ping_ns: 0 }
    }

    /// Tells systemd the process is ready.
    pub fn ready(&self) {
        let _ = sd_notify::notify(&[sd_notify::NotifyState::Ready]);
    }

    /// Pings the watchdog at half its interval; call from the main loop with the current time.
    pub fn keep_alive(&mut self, now_ns: u64) {
        if let Some(period) = self.watchdog_period_ns {
            if now_ns.saturating_sub(self.last_ping_ns) >= period {
                let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
                self.last_ping_ns = now_ns;
            }
        }
    }

    /// Tells systemd the process is stopping.
    pub fn stopping(&self) {
        let _ = sd_notify::notify(&[sd_notify::NotifyState::Stopping]);
    }
}
