//! `cairn bench ipc`: round-trip latency between two processes for the joint-state type, through
//! raw iceoryx2 and through Cairn's runtime helpers, busy-polled and event-woken, in one run.
//!
//! The pong side is this same binary (`cairn bench ipc-pong`, hidden), started as a child. Each
//! variant runs in a deployment of its own, so raw services with iceoryx2's default QoS and
//! Cairn's with the registry's never meet. Ratios compare Cairn against raw for each wake-up mode.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use cairn_runtime::iceoryx2::port::listener::Listener;
use cairn_runtime::iceoryx2::port::notifier::Notifier;
use cairn_runtime::iceoryx2::port::publisher::Publisher as IoxPublisher;
use cairn_runtime::iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use cairn_runtime::iceoryx2::prelude::*;
use cairn_runtime::{monotonic_ns, Deployment, Percentiles, Publisher, Runtime, Subscriber, Wake};
use serde::Serialize;
use shared_types::channels::{BENCH_PING, BENCH_PONG};
use shared_types::JointState;

/// Arguments of `cairn bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// What to benchmark.
#[derive(clap::Subcommand, Debug)]
pub enum BenchWhat {
    /// Ping-pong latency between two processes: raw iceoryx2 vs Cairn, busy-polled and event-woken.
    Ipc(IpcArgs),
    /// The pong side of `ipc` (started by it).
    #[command(hide = true)]
    IpcPong(PongArgs),
}

/// Arguments of `cairn bench ipc`.
#[derive(clap::Args, Debug)]
pub struct IpcArgs {
    /// Round trips measured per variant.
    #[arg(long, default_value_t = 20_000)]
    pub samples: usize,
    /// Round trips run first and not measured, per variant and round.
    #[arg(long, default_value_t = 1_000)]
    pub warmup: usize,
    /// Rounds: every variant runs once per round, in turn, so a change in machine load between
    /// rounds affects all variants alike instead of skewing the ratios.
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of the pong side.
#[derive(clap::Args, Debug)]
pub struct PongArgs {
    #[arg(long)]
    variant: Variant,
    #[arg(long)]
    deployment: String,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
enum Variant {
    RawBusy,
    RawEvent,
    CairnBusy,
    CairnEvent,
}

impl Variant {
    const ALL: [Variant; 4] = [Variant::RawBusy, Variant::CairnBusy, Variant::RawEvent, Variant::CairnEvent];

    fn name(self) -> &'static str {
        match self {
            Variant::RawBusy => "raw-busy",
            Variant::RawEvent => "raw-event",
            Variant::CairnBusy => "cairn-busy",
            Variant::CairnEvent => "cairn-event",
        }
    }

    fn event(self) -> bool {
        matches!(self, Variant::RawEvent | Variant::CairnEvent)
    }
}

/// One side of a ping-pong: sends and receives a joint-state sample carrying a round-trip id
/// (in `status[0]`, which validation leaves alone).
trait Endpoint {
    fn send(&mut self, id: u64) -> anyhow::Result<()>;
    /// The id of the next sample received within `timeout`.
    fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<u64>>;
}

fn joint_state_with(id: u64) -> JointState {
    let mut js: JointState = bytemuck::Zeroable::zeroed();
    js.len = 12;
    js.status[0] = id as u32;
    js
}

/// Raw iceoryx2: the baseline.
struct Raw {
    _node: Node<ipc::Service>,
    publisher: IoxPublisher<ipc::Service, JointState, ()>,
    subscriber: IoxSubscriber<ipc::Service, JointState, ()>,
    wake: Option<(Notifier<ipc::Service>, Listener<ipc::Service>)>,
}

impl Raw {
    fn new(deployment: &Deployment, tx: &str, rx: &str, event: bool) -> anyhow::Result<Self> {
        let node = NodeBuilder::new().config(deployment.config()).signal_handling_mode(SignalHandlingMode::Disabled).create::<ipc::Service>()?;
        let service_name = |name: &str| ServiceName::new(name).with_context(|| format!("service name `{name}`"));
        let (tx_name, rx_name) = (service_name(tx)?, service_name(rx)?);
        let open = |name: &ServiceName| node.service_builder(name).publish_subscribe::<JointState>().open_or_create();
        let publisher = open(&tx_name)?.publisher_builder().create()?;
        let subscriber = open(&rx_name)?.subscriber_builder().create()?;
        let wake = if event {
            let ev = |name: &ServiceName| node.service_builder(name).event().open_or_create();
            let notifier = ev(&tx_name)?.notifier_builder().create()?;
            let listener = ev(&rx_name)?.listener_builder().create()?;
            Some((notifier, listener))
        } else {
            None
        };
        Ok(Self { _node: node, publisher, subscriber, wake })
    }
}

impl Endpoint for Raw {
    fn send(&mut self, id: u64) -> anyhow::Result<()> {
        let sample = self.publisher.loan_uninit()?;
        sample.write_payload(joint_state_with(id)).send()?;
        if let Some((n, _)) = &self.wake {
            n.notify()?;
        }
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<u64>> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.subscriber.receive()? {
                return Ok(Some(u64::from(s.payload().status[0])));
            }
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            if let Some((_, l)) = &self.wake {
                let _ = l.timed_wait(|_| {}, left);
            }
        }
    }
}

/// Through Cairn's runtime: loan zeroed, stamp, validate on both ends, notify.
struct Cairn {
    _rt: Runtime,
    publisher: Publisher<JointState>,
    subscriber: Subscriber<JointState>,
    event: bool,
}

impl Cairn {
    fn new(deployment: &Deployment, ping: bool, event: bool) -> anyhow::Result<Self> {
        let rt = Runtime::new(deployment.clone(), if ping { "bench-ping" } else { "bench-pong" })?;
        let (tx, rx) = if ping { (&BENCH_PING, &BENCH_PONG) } else { (&BENCH_PONG, &BENCH_PING) };
        let publisher = rt.publisher(tx)?;
        let wake = if event { Wake::OnPublish } else { Wake::Poll };
        let subscriber = rt.subscriber_with(rx, rx.spec.buffer, wake)?;
        Ok(Self { _rt: rt, publisher, subscriber, event })
    }
}

impl Endpoint for Cairn {
    fn send(&mut self, id: u64) -> anyhow::Result<()> {
        self.publisher.publish(|js| {
            js.len = 12;
            js.status[0] = id as u32;
        })?;
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<u64>> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.subscriber.receive() {
                return Ok(Some(u64::from(s.status[0])));
            }
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            if self.event {
                self.subscriber.wait(left);
            }
        }
    }
}

fn endpoint(variant: Variant, deployment: &Deployment, ping: bool) -> anyhow::Result<Box<dyn Endpoint>> {
    let (tx, rx) = if ping { (BENCH_PING.spec.name, BENCH_PONG.spec.name) } else { (BENCH_PONG.spec.name, BENCH_PING.spec.name) };
    Ok(match variant {
        Variant::RawBusy | Variant::RawEvent => Box::new(Raw::new(deployment, tx, rx, variant.event())?),
        Variant::CairnBusy | Variant::CairnEvent => Box::new(Cairn::new(deployment, ping, variant.event())?),
    })
}

#[derive(Serialize)]
struct VariantResult {
    variant: Variant,
    round_trips: usize,
    median_us: f64,
    p99_us: f64,
    max_us: f64,
}

/// Runs `cairn bench ...`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.what {
        BenchWhat::Ipc(a) => ipc(a),
        BenchWhat::IpcPong(a) => pong(a),
    }
}

fn ipc(args: IpcArgs) -> anyhow::Result<()> {
    let exe = std::env::current_exe()?;
    let rounds = args.rounds.max(1);
    let per_round = args.samples.div_ceil(rounds);
    let mut latencies: Vec<Vec<u64>> = Variant::ALL.iter().map(|_| Vec::with_capacity(per_round * rounds)).collect();
    for round in 0..rounds {
        for (k, variant) in Variant::ALL.into_iter().enumerate() {
            let deployment = Deployment::new(&format!("bench-{}-{}", variant.name(), std::process::id()))?;
            let _ = deployment.remove_all_files();
            let outcome = (|| -> anyhow::Result<Vec<u64>> {
                let mut ping = endpoint(variant, &deployment, true)?;
                let mut child = Command::new(&exe)
                    .args(["bench", "ipc-pong", "--variant", variant.name(), "--deployment", deployment.name()])
                    .stdin(Stdio::null())
                    .spawn()
                    .context("starting the pong process")?;
                let measured = measure(ping.as_mut(), args.warmup, per_round);
                let _ = child.kill();
                let _ = child.wait();
                measured
            })();
            let _ = deployment.remove_all_files();
            latencies[k].extend(outcome?);
        }
        eprintln!("round {}/{rounds} done", round + 1);
    }
    let results: Vec<VariantResult> = Variant::ALL
        .into_iter()
        .zip(latencies.iter_mut())
        .map(|(variant, lat)| {
            let p = Percentiles::of(lat);
            VariantResult { variant, round_trips: p.count, median_us: p.median_ns as f64 / 1e3, p99_us: p.p99_ns as f64 / 1e3, max_us: p.max_ns as f64 / 1e3 }
        })
        .collect();
    let find = |v: Variant| results.iter().find(|r| r.variant == v).expect("every variant ran");
    let ratio = |cairn: Variant, raw: Variant| (find(cairn).median_us / find(raw).median_us, find(cairn).p99_us / find(raw).p99_us);
    let (busy_med, busy_p99) = ratio(Variant::CairnBusy, Variant::RawBusy);
    let (event_med, event_p99) = ratio(Variant::CairnEvent, Variant::RawEvent);
    if args.json {
        let v = serde_json::json!({
            "payload": "cairn/JointState/v1",
            "payload_bytes": core::mem::size_of::<JointState>(),
            "variants": results,
            "ratio_cairn_over_raw": { "busy": { "median": busy_med, "p99": busy_p99 }, "event": { "median": event_med, "p99": event_p99 } },
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("IPC round trip, JointState ({} bytes), two processes, {rounds} interleaved rounds", core::mem::size_of::<JointState>());
        println!("{:<12} {:>10} {:>10} {:>10}", "variant", "median us", "p99 us", "max us");
        for r in &results {
            println!("{:<12} {:>10.2} {:>10.2} {:>10.2}", r.variant.name(), r.median_us, r.p99_us, r.max_us);
        }
        println!("cairn / raw, busy-polled:  median {busy_med:.2}x  p99 {busy_p99:.2}x");
        println!("cairn / raw, event-woken:  median {event_med:.2}x  p99 {event_p99:.2}x");
    }
    Ok(())
}

fn measure(ping: &mut dyn Endpoint, warmup: usize, samples: usize) -> anyhow::Result<Vec<u64>> {
    // Warm-up also waits for the pong to connect: resend until it answers.
    let mut id = 1u64;
    let mut answered = 0;
    let start = Instant::now();
    while answered < warmup.max(1) {
        ping.send(id)?;
        if ping.recv(Duration::from_millis(20))? == Some(id) {
            answered += 1;
        }
        id += 1;
        if start.elapsed() > Duration::from_secs(30) {
            bail!("the pong process did not answer within 30 s");
        }
    }
    let mut lat = Vec::with_capacity(samples);
    for _ in 0..samples {
        let t0 = monotonic_ns();
        ping.send(id)?;
        loop {
            match ping.recv(Duration::from_secs(1))? {
                Some(got) if got == id => break,
                Some(_) => continue, // a late answer from the warm-up
                None => bail!("round trip {id} lost"),
            }
        }
        lat.push(monotonic_ns() - t0);
        id += 1;
    }
    Ok(lat)
}

fn pong(args: PongArgs) -> anyhow::Result<()> {
    // SAFETY: plain prctl; the pong must not outlive the benchmark.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0);
    }
    let deployment = Deployment::new(&args.deployment)?;
    let mut ep = endpoint(args.variant, &deployment, false)?;
    // Answer until the pings stop (the benchmark kills us when done; this is the fallback).
    while let Some(id) = ep.recv(Duration::from_secs(5))? {
        ep.send(id)?;
    }
    Ok(())
}
