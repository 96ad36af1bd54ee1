//! `cairn-pulse --channel test/pulse_fast`: publishes synthetic `Pulse` samples at a fixed
//! rate on the absolute clock, for supervisor, recorder and IPC tests. Stops on SIGTERM/SIGINT
//! or after `--count` samples. Exits 2 on bad arguments, 1 on a failure while running.
//! `--stall-after N` makes its loop hang after N samples (alive, silent, no watchdog ping), for
//! the tests of systemd's watchdog.

use std::process::ExitCode;

use cairn_runtime::process::{exit_with, init_logging, ClassifyExit, ExitClass, Shutdown, Systemd};
use cairn_runtime::{PeriodicTimer, PublishError, PublisherOpenError, Runtime, RuntimeInitError};
use clap::Parser;
use shared_types::channels::{PULSE_FAST, PULSE_MEDIUM, PULSE_SLOW};

/// Publishes synthetic pulses on one of the test channels.
#[derive(Parser, Debug)]
struct Args {
    /// Channel: test/pulse_fast, test/pulse_medium or test/pulse_slow.
    #[arg(long)]
    channel: String,
    /// Rate, Hz; defaults to the channel's registry rate.
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Stop after this many samples (0: run until signalled).
    #[arg(long, default_value_t = 0)]
    count: u64,
    /// After this many samples the loop stalls, as one stuck on a device would: it stays alive
    /// until signalled but publishes nothing and stops pinging the watchdog (0: never).
    #[arg(long, default_value_t = 0)]
    stall_after: u64,
}

/// Why `cairn-pulse` stopped with an error.
#[derive(Debug)]
enum PulseError {
    /// `--channel` names no pulse channel.
    NotAPulseChannel(String),
    /// `--rate-hz` is not a positive number.
    BadRate(f64),
    /// Signal handlers could not be installed.
    Signals(std::io::Error),
    /// The deployment could not be joined.
    Runtime(RuntimeInitError),
    /// The channel could not be opened.
    Open(PublisherOpenError),
    /// A pulse could not be published.
    Publish(PublishError),
}

impl std::fmt::Display for PulseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotAPulseChannel(c) => write!(f, "`--channel {c}` is not a pulse channel (test/pulse_fast, test/pulse_medium, test/pulse_slow)"),
            Self::BadRate(r) => write!(f, "`--rate-hz {r}` must be a positive number"),
            Self::Signals(e) => write!(f, "cannot install signal handlers: {e}"),
            Self::Runtime(e) => e.fmt(f),
            Self::Open(e) => e.fmt(f),
            Self::Publish(e) => e.fmt(f),
        }
    }
}

impl ClassifyExit for PulseError {
    fn exit_class(&self) -> ExitClass {
        match self {
            Self::NotAPulseChannel(_) | Self::BadRate(_) => ExitClass::Config,
            Self::Runtime(e) => e.exit_class(),
            Self::Signals(_) | Self::Open(_) | Self::Publish(_) => ExitClass::Runtime,
        }
    }
}

fn main() -> ExitCode {
    init_logging();
    exit_with(run(&Args::parse()))
}

fn run(args: &Args) -> Result<(), PulseError> {
    let channel = [&PULSE_FAST, &PULSE_MEDIUM, &PULSE_SLOW]
        .into_iter()
        .find(|c| c.spec.name == args.channel)
        .ok_or_else(|| PulseError::NotAPulseChannel(args.channel.clone()))?;
    let rate = args.rate_hz.unwrap_or(channel.spec.rate_hz);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(PulseError::BadRate(rate));
    }
    let name = std::env::var("CAIRN_PROCESS_NAME").unwrap_or_else(|_| "pulse".into());
    let shutdown = Shutdown::install().map_err(PulseError::Signals)?;
    let runtime = Runtime::from_env(&name).map_err(PulseError::Runtime)?;
    let mut publisher = runtime.publisher(channel).map_err(PulseError::Open)?;
    let mut systemd = Systemd::from_env();
    systemd.ready();
    let mut timer = PeriodicTimer::from_rate_hz(rate);
    while !shutdown.requested() && (args.count == 0 || publisher.sent() < args.count) {
        if args.stall_after > 0 && publisher.sent() >= args.stall_after {
            std::thread::sleep(std::time::Duration::from_millis(10));
            continue;
        }
        let tick = timer.wait();
        let n = publisher.sent() + 1;
        publisher
            .publish(|p| {
                p.counter = n;
                p.values[0] = tick.scheduled_ns as f64 * 1e-9;
            })
            .map_err(PulseError::Publish)?;
        systemd.keep_alive(tick.woke_ns);
    }
    systemd.stopping();
    println!("published {}", publisher.sent());
    Ok(())
}
