//! `cairn-pulse --channel test/pulse_fast`: publishes synthetic `Pulse` samples at a fixed
//! rate on the absolute clock, for supervisor, recorder and IPC tests. Stops on SIGTERM/SIGINT
//! or after `--count` samples.

use std::process::ExitCode;

use cairn_runtime::process::{init_logging, Shutdown, Systemd};
use cairn_runtime::{PeriodicTimer, Runtime};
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
}

fn main() -> ExitCode {
    init_logging();
    let args = Args::parse();
    let Some(channel) = [&PULSE_FAST, &PULSE_MEDIUM, &PULSE_SLOW].into_iter().find(|c| c.spec.name == args.channel) else {
        eprintln!("cairn-pulse: `--channel {}` is not a pulse channel (test/pulse_fast, test/pulse_medium, test/pulse_slow)", args.channel);
        return ExitCode::from(2);
    };
    let rate = args.rate_hz.unwrap_or(channel.spec.rate_hz);
    if !(rate.is_finite() && rate > 0.0) {
        eprintln!("cairn-pulse: `--rate-hz {rate}` must be a positive number");
        return ExitCode::from(2);
    }
    let name = std::env::var("CAIRN_PROCESS_NAME").unwrap_or_else(|_| "pulse".into());
    let run = || -> Result<u64, Box<dyn std::error::Error>> {
        let shutdown = Shutdown::install()?;
        let runtime = Runtime::from_env(&name)?;
        let mut publisher = runtime.publisher(channel)?;
        let mut systemd = Systemd::from_env();
        systemd.ready();
        let mut timer = PeriodicTimer::from_rate_hz(rate);
        while !shutdown.requested() && (args.count == 0 || publisher.sent() < args.count) {
            let tick = timer.wait();
            let n = publisher.sent() + 1;
            publisher.publish(|p| {
                p.counter = n;
                p.values[0] = tick.scheduled_ns as f64 * 1e-9;
            })?;
            systemd.keep_alive(tick.woke_ns);
        }
        Ok(publisher.sent())
    };
    match run() {
        Ok(sent) => {
            println!("published {sent}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cairn-pulse: {e}");
            ExitCode::FAILURE
        }
    }
}
