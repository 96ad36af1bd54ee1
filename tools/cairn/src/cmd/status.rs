//! `cairn status`: the supervisor's last health sample.

use std::time::Duration;

use shared_types::channels::SUPERVISOR_HEALTH;
use shared_types::schema::Describe;

/// Arguments of `cairn status`.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// Print the health sample as JSON.
    #[arg(long)]
    pub json: bool,
    /// How long to wait for a health sample, s.
    #[arg(long, default_value_t = 2.0)]
    pub timeout_s: f64,
}

/// Runs `cairn status`.
pub fn run(args: StatusArgs, deployment: Option<&str>) -> anyhow::Result<()> {
    let rt = super::join(deployment, "status")?;
    let sub = rt.subscriber(&SUPERVISOR_HEALTH)?;
    let end = std::time::Instant::now() + Duration::from_secs_f64(args.timeout_s);
    loop {
        if let Some(h) = sub.latest() {
            if args.json {
                let v = shared_types::schema::decode_json(&shared_types::SupervisorHealth::describe(), h.bytes())?;
                println!("{v}");
            } else {
                print!("{}", super::up::render(&h));
            }
            return Ok(());
        }
        if std::time::Instant::now() >= end {
            return Err(super::SupervisorSilentError::NoHealth { deployment: rt.deployment().name().to_string(), timeout_s: args.timeout_s }.into());
        }
        sub.wait(Duration::from_millis(100));
    }
}
