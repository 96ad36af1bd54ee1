//! `cairn replay RUN.mcap [--config CONTROLLER.toml] [--json]`: the recorded inputs of a run
//! through this build's controller (`cairn_controller::replay`), and where its commands differ
//! from the recorded ones. Exits 1 when any differs, 2 when the recording cannot be replayed.

use std::path::PathBuf;

use cairn_controller::replay::{ReplayReport, TickDifference};

/// Arguments of `cairn replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The recording (of a controller of this build's status layout, `ControllerStatus/v2`).
    pub file: PathBuf,
    /// The controller config to replay with; its `clock` must be the recorded run's.
    #[arg(long, default_value = "deploy/demo-controller.toml")]
    pub config: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The replayed commands differ from the recorded ones: a failed regression check (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("replay differs from the recording: {identical} of {replayed} ticks identical")]
pub struct ReplayDiffersError {
    /// Ticks identical.
    pub identical: u64,
    /// Ticks replayed.
    pub replayed: u64,
}

/// Runs `cairn replay`.
pub fn run(args: ReplayArgs) -> anyhow::Result<()> {
    let report = cairn_controller::replay::replay_file(&args.file, &args.config)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report);
    }
    if report.identical() {
        Ok(())
    } else {
        Err(ReplayDiffersError { identical: report.ticks_identical, replayed: report.ticks_replayed }.into())
    }
}

fn place(d: &TickDifference) -> String {
    let joint = if d.joint_name.is_empty() { String::new() } else { format!(" joint {} ({})", d.value.joint, d.joint_name) };
    format!("segment {} tick {}{joint}", d.segment, d.tick)
}

fn print_report(r: &ReplayReport) {
    println!("ticks replayed:  {} ({} controller instance(s))", r.ticks_replayed, r.segments.len());
    println!("ticks identical: {}", r.ticks_identical);
    if r.ticks_without_command > 0 {
        println!("not compared:    {} (the recorded command was not published)", r.ticks_without_command);
    }
    if r.ticks_cut_at_end > 0 {
        println!("cut at the end:  {} (the recording stops before the tick's samples)", r.ticks_cut_at_end);
    }
    let f = &r.inputs_fed;
    println!("inputs fed:      {} mode request(s), {} plan(s), {} regions, {} health", f.modes, f.plans, f.regions, f.health);
    for (k, s) in r.segments.iter().enumerate() {
        println!("  segment {k}: writer {:#x}, {} ticks, {} identical", s.writer_id, s.ticks_replayed, s.ticks_identical);
    }
    let Some(first) = &r.first_difference else {
        println!("every command identical bit for bit");
        return;
    };
    println!("first difference: {}, {}: recorded {:e}, replayed {:e}", place(first), first.value.field.name(), first.value.recorded, first.value.replayed);
    println!("{:<16} {:>8} {:>14}  where", "field", "ticks", "max |diff|");
    for m in &r.max_abs_difference {
        match &m.largest {
            Some(d) => println!("{:<16} {:>8} {:>14.6e}  {}", m.field.name(), m.ticks_differing, d.abs_difference, place(d)),
            None => println!("{:<16} {:>8} {:>14}", m.field.name(), 0, "identical"),
        }
    }
}
