//! Reading a recording back, including one cut short by `kill -9`.
//!
//! A crash leaves a file with no summary and no footer that ends inside a chunk (the writer had
//! started the next one). The reader walks the file record by record from the start, as the
//! MCAP streaming readers do, keeps every message of every complete chunk, and stops at the
//! first record it cannot read, saying why in [`RecordingEnd`]. It never needs the summary.
//!
//! Samples are decoded with the layout of this build (`shared_types::describe_type` of the
//! schema name), and only when the schema stored in the file is that very layout: a file
//! written by a build with another layout for the same type name keeps its raw bytes but is not
//! decoded ([`RecordedChannel::layout_matches`]). A tool in another language decodes with the
//! stored schema instead (see the crate docs).

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use mcap::records::Record;
use serde_json::Value;

use crate::format;

/// Reading a recording failed before any of it could be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingReadError {
    /// The file could not be read.
    #[error("cannot read recording {path}: {source}")]
    Open {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start like an MCAP file.
    #[error("{path}: {source}")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        source: RecordingParseError,
    },
}

impl cairn_runtime::process::ClassifyExit for RecordingReadError {
    fn exit_class(&self) -> cairn_runtime::process::ExitClass {
        // The file named is missing or is not a recording: the caller's argument is wrong.
        cairn_runtime::process::ExitClass::Config
    }
}

/// Bytes held in memory are not an MCAP recording: not even its header is readable.
#[derive(Debug, thiserror::Error)]
pub enum RecordingParseError {
    /// The MCAP reader refused the first bytes (no magic, a broken header record).
    #[error("not an MCAP file: {0}")]
    Mcap(#[from] mcap::McapError),
    /// The bytes hold no record at all.
    #[error("not an MCAP file: no MCAP header")]
    NoHeader,
}

/// How the file ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RecordingEnd {
    /// Summary, footer and closing magic read: the recorder finished the file.
    Complete,
    /// The data section ended properly but what follows it (summary, footer) is cut or damaged:
    /// every message is present.
    SummaryDamaged {
        /// What the MCAP reader reported.
        reason: String,
    },
    /// The file stops inside the data section (a crash): messages of complete chunks are
    /// present, the rest is lost.
    Truncated {
        /// What the MCAP reader reported at the point it stopped.
        reason: String,
    },
}

/// What to read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadOptions {
    /// Decode every sample to JSON ([`RecordedMessage::decoded`]). Costs about a kilobyte of
    /// memory per small sample; turn off to count or to replay raw bytes.
    pub decode: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self { decode: true }
    }
}

/// One message read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// When the recorder received it, `CLOCK_MONOTONIC` ns.
    pub log_time_ns: u64,
    /// The sample's header stamp, `CLOCK_MONOTONIC` ns.
    pub publish_time_ns: u64,
    /// Low 32 bits of the sample's header sequence number.
    pub sequence: u32,
    /// The sample's raw bytes.
    pub data: Vec<u8>,
    /// The sample as JSON, when decoding was asked for and the layout matches this build.
    pub decoded: Option<Value>,
}

/// One channel read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedChannel {
    /// Channel name.
    pub topic: String,
    /// Schema name: the iceoryx2 type name.
    pub type_name: String,
    /// Schema encoding (`cairn-layout+json` for files of this recorder).
    pub schema_encoding: String,
    /// Message encoding (`cairn-raw-le`).
    pub message_encoding: String,
    /// Channel metadata (rate, QoS, source; see [`mod@crate::format`]).
    pub metadata: BTreeMap<String, String>,
    /// Whether the stored schema is this build's layout of the type, so the samples decode.
    pub layout_matches: bool,
    /// Messages in file order.
    pub messages: Vec<RecordedMessage>,
}

/// A recording read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Channels by topic.
    pub channels: BTreeMap<String, RecordedChannel>,
    /// Metadata records (name, content) in file order: the clock, unrecorded services.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// Complete chunks read.
    pub chunks: u64,
    /// How the file ended.
    pub end: RecordingEnd,
}

impl Recording {
    /// Messages per topic.
    pub fn counts(&self) -> BTreeMap<String, usize> {
        self.channels.iter().map(|(k, c)| (k.clone(), c.messages.len())).collect()
    }
}

/// Reads the recording at `path` and decodes every sample.
pub fn read_recording(path: &Path) -> Result<Recording, RecordingReadError> {
    read_recording_with(path, ReadOptions::default())
}

/// Reads the recording at `path`.
pub fn read_recording_with(path: &Path, options: ReadOptions) -> Result<Recording, RecordingReadError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingReadError::Open { path: path.to_path_buf(), source })?;
    parse_recording(&bytes, options).map_err(|source| RecordingReadError::NotMcap { path: path.to_path_buf(), source })
}

struct Schema {
    name: String,
    encoding: String,
    layout: Option<shared_types::schema::TypeDesc>,
}

#[derive(Default)]
struct Linker {
    schemas: HashMap<u16, Schema>,
    /// MCAP channel id to topic and the layout its samples decode with.
    topics: HashMap<u16, (String, Option<shared_types::schema::TypeDesc>)>,
}

/// Reads a recording held in memory; `Err` only when not even the MCAP header is readable.
pub fn parse_recording(bytes: &[u8], options: ReadOptions) -> Result<Recording, RecordingParseError> {
    let mut out = Recording { channels: BTreeMap::new(), metadata: Vec::new(), chunks: 0, end: RecordingEnd::Complete };
    let mut linker = Linker::default();
    let mut records = mcap::read::LinearReader::new(bytes)?;
    let mut header_seen = false;
    let mut data_ended = false;
    loop {
        let record = match records.next() {
            None => break,
            Some(Ok(r)) => r,
            Some(Err(e)) if !header_seen => return Err(e.into()),
            Some(Err(e)) => {
                let reason = e.to_string();
                out.end = if data_ended { RecordingEnd::SummaryDamaged { reason } } else { RecordingEnd::Truncated { reason } };
                break;
            }
        };
        header_seen = true;
        match record {
            // The summary repeats schemas and channels already linked; nothing new there.
            _ if data_ended => {}
            Record::DataEnd(_) => data_ended = true,
            Record::Chunk { header, data } => {
                // A chunk is only yielded whole, so its records are all there; a bad one means
                // damage, not truncation.
                let inner = match mcap::read::ChunkReader::new(header, &data) {
                    Ok(r) => r,
                    Err(e) => {
                        out.end = RecordingEnd::Truncated { reason: format!("damaged chunk: {e}") };
                        break;
                    }
                };
                let mut damaged = None;
                for r in inner {
                    match r {
                        Ok(r) => take(r, &mut linker, &mut out, options),
                        Err(e) => {
                            damaged = Some(e.to_string());
                            break;
                        }
                    }
                }
                if let Some(reason) = damaged {
                    out.end = RecordingEnd::Truncated { reason: format!("damaged chunk: {reason}") };
                    break;
                }
                out.chunks += 1;
            }
            other => take(other, &mut linker, &mut out, options),
        }
    }
    if !header_seen {
        return Err(RecordingParseError::NoHeader);
    }
    Ok(out)
}

/// Links or stores one record of the data section.
fn take(record: Record<'_>, linker: &mut Linker, out: &mut Recording, options: ReadOptions) {
    match record {
        Record::Schema { header, data } => {
            let layout = (header.encoding == format::SCHEMA_ENCODING)
                .then(|| shared_types::describe_type(&header.name))
                .flatten()
                .filter(|_| format::schema_data(&header.name).is_some_and(|own| own == *data));
            linker.schemas.insert(header.id, Schema { name: header.name, encoding: header.encoding, layout });
        }
        Record::Channel(ch) => {
            let schema = linker.schemas.get(&ch.schema_id);
            let entry = out.channels.entry(ch.topic.clone()).or_insert_with(|| RecordedChannel {
                topic: ch.topic.clone(),
                type_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                message_encoding: ch.message_encoding.clone(),
                metadata: ch.metadata.clone(),
                layout_matches: schema.is_some_and(|s| s.layout.is_some()),
                messages: Vec::new(),
            });
            entry.metadata = ch.metadata;
            linker.topics.insert(ch.id, (ch.topic, schema.and_then(|s| s.layout.clone())));
        }
        Record::Message { header, data } => {
            let Some((topic, layout)) = linker.topics.get(&header.channel_id) else { return };
            let Some(channel) = out.channels.get_mut(topic) else { return };
            let decoded = match layout {
                Some(desc) if options.decode => shared_types::schema::decode_json(desc, &data).ok(),
                _ => None,
            };
            channel.messages.push(RecordedMessage {
                log_time_ns: header.log_time,
                publish_time_ns: header.publish_time,
                sequence: header.sequence,
                data: Cow::into_owned(data),
                decoded,
            });
        }
        Record::Metadata(m) => out.metadata.push((m.name, m.metadata)),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::format::ChannelSource;
    use crate::writer::{RecordingWriter, WriterSettings};
    use shared_types::channels::{PULSE_FAST, PULSE_SLOW};
    use shared_types::{Header, Pulse};
    use std::io::Cursor;

    const SETTINGS: WriterSettings = WriterSettings { flush_period_ns: 1_000_000_000, compression_level: 3, chunk_size_bytes: 1 << 20 };

    /// Three chunks: 10 fast and 1 slow sample, twice, then 5 fast samples.
    fn recording() -> Vec<u8> {
        let mut w = RecordingWriter::create(Cursor::new(Vec::new()), SETTINGS, 0, 0).unwrap();
        let fast = w.add_channel(&PULSE_FAST.spec, ChannelSource::Registry).unwrap();
        let slow = w.add_channel(&PULSE_SLOW.spec, ChannelSource::Registry).unwrap();
        let mut seq = 0;
        let mut write = |w: &mut RecordingWriter<Cursor<Vec<u8>>>, ch, n: u64| {
            for _ in 0..n {
                seq += 1;
                let mut p: Pulse = bytemuck::Zeroable::zeroed();
                p.header = Header { stamp_ns: seq * 10, seq, writer_id: 3 };
                p.counter = seq;
                p.values[0] = seq as f64 * 0.5;
                w.record(ch, &p.header, bytemuck::bytes_of(&p), seq * 10 + 1).unwrap();
            }
        };
        for t in 1..=2 {
            write(&mut w, fast, 10);
            write(&mut w, slow, 1);
            w.flush(t * 1_000_000_000).unwrap();
        }
        write(&mut w, fast, 5);
        w.finish().unwrap().into_inner()
    }

    fn counts(fast: usize, slow: usize) -> BTreeMap<String, usize> {
        BTreeMap::from([("test/pulse_fast".to_string(), fast), ("test/pulse_slow".to_string(), slow)])
    }

    #[test]
    fn a_finished_recording_reads_back_bit_exact_and_decoded() {
        let r = parse_recording(&recording(), ReadOptions::default()).unwrap();
        assert_eq!(r.end, RecordingEnd::Complete);
        assert_eq!((r.counts(), r.chunks), (counts(25, 2), 3));
        let fast = &r.channels["test/pulse_fast"];
        assert_eq!((fast.type_name.as_str(), fast.schema_encoding.as_str(), fast.message_encoding.as_str()), ("cairn/Pulse/v1", "cairn-layout+json", "cairn-raw-le"));
        assert!(fast.layout_matches);
        assert_eq!(fast.metadata["rate_hz"], "1000");
        let first = &fast.messages[0];
        assert_eq!((first.sequence, first.publish_time_ns, first.log_time_ns), (1, 10, 11));
        let p: Pulse = bytemuck::pod_read_unaligned(&first.data);
        assert_eq!((p.header.seq, p.counter, p.values[0]), (1, 1, 0.5));
        let json = first.decoded.as_ref().unwrap();
        assert_eq!((json["header"]["seq"].as_u64(), json["values"][0].as_f64()), (Some(1), Some(0.5)));
        assert_eq!(r.metadata[0].0, crate::format::CLOCK_METADATA);
    }

    #[test]
    fn a_file_cut_inside_a_chunk_keeps_every_complete_chunk_and_says_it_was_truncated() {
        let full = recording();
        let summary = mcap::read::Summary::read(&full).unwrap().unwrap();
        let last_chunk = summary.chunk_indexes[2].chunk_start_offset as usize;
        for cut in [last_chunk + 1, last_chunk + 60, summary.chunk_indexes[2].message_index_offsets.values().next().copied().unwrap() as usize - 3] {
            let r = parse_recording(&full[..cut], ReadOptions { decode: false }).unwrap();
            assert_eq!((r.counts(), r.chunks), (counts(20, 2), 2), "cut at {cut}");
            assert!(matches!(&r.end, RecordingEnd::Truncated { .. }), "cut at {cut}: {:?}", r.end);
        }
    }

    #[test]
    fn a_file_cut_in_its_summary_has_every_message() {
        let full = recording();
        let r = parse_recording(&full[..full.len() - 30], ReadOptions::default()).unwrap();
        assert_eq!(r.counts(), counts(25, 2));
        assert!(matches!(&r.end, RecordingEnd::SummaryDamaged { .. }), "{:?}", r.end);
    }

    #[test]
    fn a_file_that_is_not_mcap_is_refused() {
        assert!(parse_recording(b"not an mcap file at all", ReadOptions::default()).is_err());
        assert!(parse_recording(b"", ReadOptions::default()).is_err());
    }
}
