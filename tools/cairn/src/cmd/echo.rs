//! `cairn echo CHANNEL`: samples as JSON lines, decoded with the type's layout description (the
//! same schema the recorder writes, so what you see is what a replay tool reads).

use std::time::Duration;

use cairn_runtime::process::Shutdown;

/// Arguments of `cairn echo`.
#[derive(clap::Args, Debug)]
pub struct EchoArgs {
    /// Channel name (see `cairn topics`).
    pub channel: String,
    /// Stop after this many samples.
    #[arg(short = 'n', long)]
    pub count: Option<u64>,
}

/// Runs `cairn echo`.
pub fn run(args: EchoArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let spec = super::channel(&args.channel)?;
    let desc = shared_types::describe_type(spec.type_name).ok_or_else(|| anyhow::anyhow!("no layout for {}", spec.type_name))?;
    let rt = super::join(deployment, "echo")?;
    let sub = rt.any_subscriber(*spec, spec.buffer)?;
    let shutdown = Shutdown::install()?;
    let mut printed = 0u64;
    let mut failure = None;
    while !shutdown.requested() && args.count.is_none_or(|n| printed < n) {
        let got = sub.receive_raw(&mut |_, bytes| match shared_types::schema::decode_json(&desc, bytes) {
            Ok(v) => println!("{v}"),
            Err(e) => failure = Some(e),
        });
        if let Some(e) = failure.take() {
            return Err(e.into());
        }
        if got {
            printed += 1;
        } else {
            sub.wait(Duration::from_millis(100));
        }
    }
    let stats = sub.stats();
    if stats.invalid > 0 {
        eprintln!("cairn echo: {} invalid sample(s) refused; last: {}", stats.invalid, stats.last_invalid.map(|e| e.to_string()).unwrap_or_default());
    }
    Ok(())
}
