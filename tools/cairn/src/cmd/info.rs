//! `cairn info FILE.mcap`: channels, types, counts and duration of a recording, and whether the
//! file is complete.

use std::path::PathBuf;

use cairn_recorder::{ReadOptions, RecordingEnd};
use serde::Serialize;

/// Arguments of `cairn info`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// The recording.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct ChannelInfo<'a> {
    topic: &'a str,
    type_name: &'a str,
    messages: usize,
    duration_s: f64,
    rate_hz: f64,
    layout_matches: bool,
    /// `cairn-layout+json` for a raw channel; `protobuf` or `jsonschema` for the recorder's
    /// Foxglove viewer channels, which have no Cairn layout to match.
    schema_encoding: &'a str,
}

/// Runs `cairn info`.
pub fn run(args: InfoArgs) -> anyhow::Result<()> {
    let rec = cairn_recorder::read_recording_with(&args.file, ReadOptions { decode: false })?;
    let mut first = u64::MAX;
    let mut last = 0u64;
    let channels: Vec<ChannelInfo> = rec
        .channels
        .values()
        .map(|c| {
            let (a, b) = c.messages.iter().fold((u64::MAX, 0u64), |(a, b), m| (a.min(m.log_time_ns), b.max(m.log_time_ns)));
            if !c.messages.is_empty() {
                first = first.min(a);
                last = last.max(b);
            }
            let duration_s = if c.messages.len() > 1 { (b - a) as f64 * 1e-9 } else { 0.0 };
            let rate_hz = if duration_s > 0.0 { (c.messages.len() - 1) as f64 / duration_s } else { 0.0 };
            ChannelInfo { topic: &c.topic, type_name: &c.type_name, messages: c.messages.len(), duration_s, rate_hz, layout_matches: c.layout_matches, schema_encoding: &c.schema_encoding }
        })
        .collect();
    let duration_s = if last > first { (last - first) as f64 * 1e-9 } else { 0.0 };
    let end = match &rec.end {
        RecordingEnd::Complete => "complete".to_string(),
        RecordingEnd::SummaryDamaged { reason } => format!("summary damaged ({reason}); every message present"),
        RecordingEnd::Truncated { reason } => format!("truncated ({reason}); messages of complete chunks only"),
    };
    if args.json {
        let v = serde_json::json!({ "file": args.file, "duration_s": duration_s, "chunks": rec.chunks, "end": end, "channels": channels });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("file:      {}", args.file.display());
    println!("duration:  {duration_s:.3} s");
    println!("chunks:    {}", rec.chunks);
    println!("end:       {end}");
    println!("{:<30} {:<30} {:>10} {:>10}", "channel", "type", "messages", "rate Hz");
    for c in &channels {
        let raw = c.schema_encoding == cairn_recorder::format::SCHEMA_ENCODING;
        let note = if c.layout_matches || !raw { "" } else { "  (layout differs from this build)" };
        println!("{:<30} {:<30} {:>10} {:>10.1}{note}", c.topic, c.type_name, c.messages, c.rate_hz);
    }
    Ok(())
}
