//! `cairn hz CHANNEL`: the rate of a channel and the spread of its periods, from the writers'
//! stamps, printed once a second.

use std::time::Duration;

use cairn_runtime::process::Shutdown;
use cairn_runtime::{monotonic_ns, Percentiles};

/// Arguments of `cairn hz`.
#[derive(clap::Args, Debug)]
pub struct HzArgs {
    /// Channel name.
    pub channel: String,
    /// Report period, s.
    #[arg(long, default_value_t = 1.0)]
    pub window_s: f64,
    /// Stop after this many reports.
    #[arg(short = 'n', long)]
    pub count: Option<u64>,
}

/// Runs `cairn hz`.
pub fn run(args: HzArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let spec = super::channel(&args.channel)?;
    let rt = super::join(deployment, "hz")?;
    let sub = rt.any_subscriber(*spec, spec.buffer)?;
    let shutdown = Shutdown::install()?;
    let window_ns = (args.window_s * 1e9) as u64;
    let mut periods: Vec<u64> = Vec::new();
    let mut last_stamp: Option<(u64, u64)> = None;
    let mut window_start = monotonic_ns();
    let mut reports = 0u64;
    while !shutdown.requested() && args.count.is_none_or(|n| reports < n) {
        while sub.receive_raw(&mut |h, _| {
            if let Some((writer, stamp)) = last_stamp {
                if writer == h.writer_id {
                    periods.push(h.stamp_ns.saturating_sub(stamp));
                }
            }
            last_stamp = Some((h.writer_id, h.stamp_ns));
        }) {}
        let now = monotonic_ns();
        if now - window_start >= window_ns {
            let n = periods.len();
            let p = Percentiles::of(&mut periods);
            let rate = n as f64 * 1e9 / (now - window_start) as f64;
            println!(
                "{}: {rate:.1} Hz  period median {:.3} ms  p99 {:.3} ms  max {:.3} ms  ({} gaps)",
                spec.name,
                p.median_ns as f64 / 1e6,
                p.p99_ns as f64 / 1e6,
                p.max_ns as f64 / 1e6,
                sub.stats().gaps
            );
            periods.clear();
            window_start = now;
            reports += 1;
        }
        sub.wait(Duration::from_millis(50));
    }
    Ok(())
}
