//! `cairn topics`: the publish-subscribe channels that exist in the deployment.

use serde::Serialize;

/// Arguments of `cairn topics`.
#[derive(clap::Args, Debug)]
pub struct TopicsArgs {
    /// Print JSON lines instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Topic {
    name: String,
    type_name: String,
    nominal_rate_hz: Option<f64>,
    publishers: Option<usize>,
    subscribers: Option<usize>,
    registered: bool,
}

/// Runs `cairn topics`.
pub fn run(args: TopicsArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let rt = super::join(deployment, "topics")?;
    let topics = cairn_runtime::discovery::list_services(rt.deployment().config())?;
    let rows: Vec<Topic> = topics
        .into_iter()
        .map(|t| {
            let (name, type_name) = (t.name, t.type_name);
            let spec = shared_types::channels::find(&name);
            let counts = spec.and_then(|s| rt.any_port_counts(s)).and_then(Result::ok);
            Topic {
                registered: spec.is_some(),
                nominal_rate_hz: spec.map(|s| s.rate_hz),
                publishers: counts.map(|c| c.0),
                subscribers: counts.map(|c| c.1),
                name,
                type_name,
            }
        })
        .collect();
    if args.json {
        for r in &rows {
            println!("{}", serde_json::to_string(r)?);
        }
        return Ok(());
    }
    println!("{:<30} {:<30} {:>10} {:>5} {:>5}", "channel", "type", "rate", "pubs", "subs");
    for r in &rows {
        let opt = |v: Option<usize>| v.map(|v| v.to_string()).unwrap_or_else(|| "?".into());
        let rate = match r.nominal_rate_hz {
            Some(hz) if hz > 0.0 => format!("{hz} Hz"),
            Some(_) => "on change".into(),
            None => "unregistered".into(),
        };
        // Our own CLI node's subscriber is not counted: `topics` opens none.
        println!("{:<30} {:<30} {:>10} {:>5} {:>5}", r.name, r.type_name, rate, opt(r.publishers), opt(r.subscribers));
    }
    Ok(())
}
