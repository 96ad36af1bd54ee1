//! The pure core of the recorder: channels in, MCAP out, counts kept, time injected.
//!
//! [`RecordingWriter`] owns the MCAP writer and one [`ChannelCounts`] per channel. It never reads
//! the clock and opens no shared memory: the shell (`run`) hands it each sample's bytes and
//! header with the receive time, asks it when the open chunk is due to be closed, and publishes
//! the counts it fills into `RecorderStats`. Tests drive it over an in-memory buffer.

use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};
use shared_types::{ChannelSpec, Header, RecorderStats};

use crate::format::{self, ChannelSource};
use crate::viewer::{ViewerMessage, ViewerTopic};

/// How far ahead of its flush period the open chunk is closed, ns (at most a quarter of the
/// period): the margin for a late wake-up, so that a sample is on disk within the flush period
/// of its arrival and `kill -9` loses at most that much, not that much plus scheduling delay.
pub const FLUSH_HEADROOM_NS: u64 = 100_000_000;

/// Settings of the MCAP file, from [`RecorderConfig`](crate::RecorderConfig).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterSettings {
    /// Longest a sample stays in the open chunk, ns.
    pub flush_period_ns: u64,
    /// zstd level.
    pub compression_level: u32,
    /// Uncompressed chunk size that closes a chunk early, bytes.
    pub chunk_size_bytes: u64,
}

/// Writing the recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordingWriteError {
    /// The MCAP writer failed (I/O error, or the file was already broken by an earlier error).
    #[error("cannot write the MCAP {what}: {source}")]
    Mcap {
        /// What was being written (header, schema, channel, message, chunk, summary).
        what: &'static str,
        /// The writer's error.
        source: mcap::McapError,
    },
    /// A channel's type has no layout in this build, so it has no schema.
    #[error("channel `{channel}` carries `{type_name}`, which this build cannot describe")]
    UnknownType {
        /// Channel name.
        channel: String,
        /// iceoryx2 type name.
        type_name: String,
    },
}

fn mcap_err(what: &'static str) -> impl FnOnce(mcap::McapError) -> RecordingWriteError {
    move |source| RecordingWriteError::Mcap { what, source }
}

/// What happened to the samples of one channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ChannelCounts {
    /// Samples read from shared memory.
    pub received: u64,
    /// Samples handed to the MCAP writer (on disk at the next flush).
    pub written: u64,
    /// Samples the MCAP writer refused.
    pub write_failures: u64,
    /// Samples lost before the recorder read them, as its subscriber counted: sequence jumps of
    /// one writer (a queue that overflowed) plus samples refused by `validate()`.
    pub lost_before_receive: u64,
}

impl ChannelCounts {
    /// Samples that are not in the file although the recorder was subscribed when they were
    /// published: lost before receipt, or failed to write.
    pub fn dropped(&self) -> u64 {
        self.lost_before_receive + self.write_failures
    }

    /// The sum of several channels' counts.
    pub fn total<'a>(counts: impl IntoIterator<Item = &'a ChannelCounts>) -> ChannelCounts {
        counts.into_iter().fold(ChannelCounts::default(), |t, c| ChannelCounts {
            received: t.received + c.received,
            written: t.written + c.written,
            write_failures: t.write_failures + c.write_failures,
            lost_before_receive: t.lost_before_receive + c.lost_before_receive,
        })
    }
}

/// One recorded channel.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedChannelInfo {
    /// Channel name (the MCAP topic).
    pub name: String,
    /// iceoryx2 type name (the MCAP schema name).
    pub type_name: String,
    /// Where its QoS came from.
    pub source: ChannelSource,
    /// Its counts so far.
    pub counts: ChannelCounts,
    mcap_id: u16,
}

/// Writes samples to an MCAP file, one channel per recorded iceoryx2 service.
pub struct RecordingWriter<W: Write + Seek> {
    mcap: mcap::Writer<W>,
    settings: WriterSettings,
    channels: Vec<RecordedChannelInfo>,
    schema_ids: BTreeMap<String, u16>,
    /// Receive time of the oldest sample not yet on disk.
    oldest_unflushed_ns: Option<u64>,
    last_flush_ns: u64,
    flushes: u64,
    first_write_error: Option<String>,
    /// Viewer topics added so far: MCAP channel id and the next sequence number.
    viewer_channels: HashMap<&'static str, (u16, u32)>,
    viewer_counts: ViewerWriteCounts,
}

/// What happened to the viewer messages handed to the writer.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ViewerWriteCounts {
    /// Messages written.
    pub written: u64,
    /// Messages the MCAP writer refused (their topic could not be added, or the write failed).
    pub failed: u64,
    /// Bytes of the messages written (before compression).
    pub bytes: u64,
}

/// Index of a channel within a [`RecordingWriter`].
pub type ChannelIndex = usize;

impl<W: Write + Seek> RecordingWriter<W> {
    /// Starts a recording on `out`: MCAP header, then the clock record tying `now_ns`
    /// (`CLOCK_MONOTONIC`) to `unix_now_ns`, written outside any chunk so it survives a crash.
    pub fn create(out: W, settings: WriterSettings, now_ns: u64, unix_now_ns: u128) -> Result<Self, RecordingWriteError> {
        let options = WriteOptions::new()
            .profile(format::PROFILE)
            .library(concat!("cairn-recorder ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .compression_level(settings.compression_level)
            // One second of data is far too little for zstd's worker threads to pay for
            // themselves, and the recorder must not take a second core from the controller.
            .compression_threads(0)
            .chunk_size(Some(settings.chunk_size_bytes));
        let mut mcap = options.create(out).map_err(mcap_err("header"))?;
        mcap.write_metadata(&Metadata { name: format::CLOCK_METADATA.to_string(), metadata: format::clock_metadata(now_ns, unix_now_ns) })
            .map_err(mcap_err("clock metadata"))?;
        Ok(Self {
            mcap,
            settings,
            channels: Vec::new(),
            schema_ids: BTreeMap::new(),
            oldest_unflushed_ns: None,
            last_flush_ns: now_ns,
            flushes: 0,
            first_write_error: None,
            viewer_channels: HashMap::new(),
            viewer_counts: ViewerWriteCounts::default(),
        })
    }

    /// Writes one viewer message, adding its topic (schema and channel, with `metadata`) to the
    /// file before its first message. A failure is counted in [`Self::viewer_counts`] and
    /// returned; it never touches the raw channels' counts.
    pub fn record_viewer(&mut self, msg: &ViewerMessage<'_>, metadata: impl FnOnce(&ViewerTopic) -> BTreeMap<String, String>) -> Result<(), RecordingWriteError> {
        let result = self.write_viewer(msg, metadata);
        match &result {
            Ok(()) => {
                self.viewer_counts.written += 1;
                self.viewer_counts.bytes += msg.data.len() as u64;
                self.oldest_unflushed_ns.get_or_insert(msg.log_time_ns);
            }
            Err(e) => {
                self.viewer_counts.failed += 1;
                self.first_write_error.get_or_insert_with(|| e.to_string());
            }
        }
        result
    }

    fn write_viewer(&mut self, msg: &ViewerMessage<'_>, metadata: impl FnOnce(&ViewerTopic) -> BTreeMap<String, String>) -> Result<(), RecordingWriteError> {
        let topic = msg.topic;
        let (channel_id, sequence) = match self.viewer_channels.get_mut(topic.topic) {
            Some((id, seq)) => {
                *seq = seq.wrapping_add(1);
                (*id, *seq)
            }
            None => {
                let schema = topic.schema();
                let schema_id = match self.schema_ids.get(&schema.name) {
                    Some(&id) => id,
                    None => {
                        let id = self.mcap.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(mcap_err("schema"))?;
                        self.schema_ids.insert(schema.name.clone(), id);
                        id
                    }
                };
                let id = self.mcap.add_channel(schema_id, topic.topic, topic.message_encoding, &metadata(topic)).map_err(mcap_err("channel"))?;
                self.viewer_channels.insert(topic.topic, (id, 1));
                (id, 1)
            }
        };
        let header = MessageHeader { channel_id, sequence, log_time: msg.log_time_ns, publish_time: msg.publish_time_ns };
        self.mcap.write_to_known_channel(&header, msg.data).map_err(mcap_err("message"))
    }

    /// The viewer messages' counts so far.
    pub fn viewer_counts(&self) -> ViewerWriteCounts {
        self.viewer_counts
    }

    /// Adds the channel `spec` with its type's schema (written once per type).
    pub fn add_channel(&mut self, spec: &ChannelSpec, source: ChannelSource) -> Result<ChannelIndex, RecordingWriteError> {
        let unknown = || RecordingWriteError::UnknownType { channel: spec.name.to_string(), type_name: spec.type_name.to_string() };
        let desc = shared_types::describe_type(spec.type_name).ok_or_else(unknown)?;
        let schema_id = match self.schema_ids.get(spec.type_name) {
            Some(&id) => id,
            None => {
                let data = format::schema_data(spec.type_name).ok_or_else(unknown)?;
                let id = self.mcap.add_schema(spec.type_name, format::SCHEMA_ENCODING, &data).map_err(mcap_err("schema"))?;
                self.schema_ids.insert(spec.type_name.to_string(), id);
                id
            }
        };
        let metadata = format::channel_metadata(spec, source, desc.size());
        let mcap_id = self.mcap.add_channel(schema_id, spec.name, format::MESSAGE_ENCODING, &metadata).map_err(mcap_err("channel"))?;
        self.channels.push(RecordedChannelInfo {
            name: spec.name.to_string(),
            type_name: spec.type_name.to_string(),
            source,
            counts: ChannelCounts::default(),
            mcap_id,
        });
        Ok(self.channels.len() - 1)
    }

    /// Records one sample of `channel`, received at `receive_ns`: its raw bytes, with
    /// `publish_time` the header stamp and `sequence` the header's (low 32 bits; the full number
    /// is in the bytes). A write failure is counted as a drop, and returned.
    pub fn record(&mut self, channel: ChannelIndex, header: &Header, bytes: &[u8], receive_ns: u64) -> Result<(), RecordingWriteError> {
        let Some(entry) = self.channels.get_mut(channel) else {
            return Ok(());
        };
        entry.counts.received += 1;
        let message = MessageHeader { channel_id: entry.mcap_id, sequence: header.seq as u32, log_time: receive_ns, publish_time: header.stamp_ns };
        match self.mcap.write_to_known_channel(&message, bytes) {
            Ok(()) => {
                entry.counts.written += 1;
                self.oldest_unflushed_ns.get_or_insert(receive_ns);
                Ok(())
            }
            Err(source) => {
                entry.counts.write_failures += 1;
                self.first_write_error.get_or_insert_with(|| source.to_string());
                Err(RecordingWriteError::Mcap { what: "message", source })
            }
        }
    }

    /// Sets the samples of `channel` lost before receipt, as its subscriber counts them.
    pub fn set_lost_before_receive(&mut self, channel: ChannelIndex, lost: u64) {
        if let Some(entry) = self.channels.get_mut(channel) {
            entry.counts.lost_before_receive = lost;
        }
    }

    /// Notes, in the file, a service that is not recorded and why (unknown type, open failure).
    /// Written as a metadata record outside any chunk; this closes the open chunk early.
    pub fn note_unrecorded(&mut self, service: &str, type_name: &str, reason: &str, now_ns: u64) -> Result<(), RecordingWriteError> {
        let metadata = [("service", service), ("type_name", type_name), ("reason", reason)]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        self.mcap.write_metadata(&Metadata { name: format::UNRECORDED_METADATA.to_string(), metadata }).map_err(mcap_err("metadata"))?;
        self.flush(now_ns)
    }

    /// When the open chunk must be closed: its oldest sample's receive time plus the flush
    /// period, less the headroom. `None` when nothing waits.
    pub fn flush_deadline_ns(&self) -> Option<u64> {
        let headroom = FLUSH_HEADROOM_NS.min(self.settings.flush_period_ns / 4);
        self.oldest_unflushed_ns.map(|t| t + self.settings.flush_period_ns - headroom)
    }

    /// Whether the open chunk is due at `now_ns`.
    pub fn flush_due(&self, now_ns: u64) -> bool {
        self.flush_deadline_ns().is_some_and(|d| now_ns >= d)
    }

    /// Closes the open chunk (compressed, with its message indexes) and hands everything to the
    /// output, so a crash after this loses nothing written before it.
    pub fn flush(&mut self, now_ns: u64) -> Result<(), RecordingWriteError> {
        self.mcap.flush().map_err(mcap_err("chunk"))?;
        self.oldest_unflushed_ns = None;
        self.last_flush_ns = now_ns;
        self.flushes += 1;
        Ok(())
    }

    /// Time of the last flush, ns.
    pub fn last_flush_ns(&self) -> u64 {
        self.last_flush_ns
    }

    /// Flushes so far.
    pub fn flushes(&self) -> u64 {
        self.flushes
    }

    /// The first write failure, if any, for the final report.
    pub fn first_write_error(&self) -> Option<&str> {
        self.first_write_error.as_deref()
    }

    /// The recorded channels, in the order added.
    pub fn channels(&self) -> &[RecordedChannelInfo] {
        &self.channels
    }

    /// Fills `out` with the counts (the first `MAX_CHANNELS` channels, in the order added) and
    /// `bytes_written`, the size of the file on disk. Leaves the header to the publisher.
    pub fn fill_stats(&self, bytes_written: u64, out: &mut RecorderStats) {
        out.bytes_written = bytes_written;
        out.last_flush_ns = self.last_flush_ns;
        let n = self.channels.len().min(out.channels.len());
        out.channel_len = n as u32;
        for (slot, ch) in out.channels.iter_mut().zip(&self.channels) {
            shared_types::text::set(&mut slot.name, &ch.name);
            slot.received = ch.counts.received;
            slot.written = ch.counts.written;
            slot.dropped = ch.counts.dropped();
        }
    }

    /// Closes the last chunk and writes the summary (schemas, channels, statistics, indexes)
    /// and the footer; returns the output.
    pub fn finish(mut self) -> Result<W, RecordingWriteError> {
        self.mcap.finish().map_err(mcap_err("summary"))?;
        Ok(self.mcap.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::channels::{PULSE_FAST, PULSE_SLOW};
    use shared_types::Pulse;
    use std::io::Cursor;

    const SETTINGS: WriterSettings = WriterSettings { flush_period_ns: 1_000_000_000, compression_level: 3, chunk_size_bytes: 1 << 20 };

    fn pulse(seq: u64) -> Pulse {
        let mut p: Pulse = bytemuck::Zeroable::zeroed();
        p.header = Header { stamp_ns: seq * 1000, seq, writer_id: 7 };
        p.counter = seq;
        p
    }

    #[test]
    fn the_open_chunk_is_due_before_its_oldest_sample_has_waited_a_flush_period() {
        let mut w = RecordingWriter::create(Cursor::new(Vec::new()), SETTINGS, 0, 0).unwrap();
        let ch = w.add_channel(&PULSE_FAST.spec, ChannelSource::Registry).unwrap();
        assert_eq!(w.flush_deadline_ns(), None);
        let p = pulse(1);
        w.record(ch, &p.header, bytemuck::bytes_of(&p), 5_000_000_000).unwrap();
        let p = pulse(2);
        w.record(ch, &p.header, bytemuck::bytes_of(&p), 5_500_000_000).unwrap();
        assert_eq!(w.flush_deadline_ns(), Some(5_900_000_000));
        assert!(!w.flush_due(5_899_999_999) && w.flush_due(5_900_000_000));
        w.flush(5_900_000_000).unwrap();
        assert_eq!((w.flush_deadline_ns(), w.flushes(), w.last_flush_ns()), (None, 1, 5_900_000_000));
    }

    #[test]
    fn counts_reach_the_stats_sample_with_losses_as_drops() {
        let mut w = RecordingWriter::create(Cursor::new(Vec::new()), SETTINGS, 0, 0).unwrap();
        let fast = w.add_channel(&PULSE_FAST.spec, ChannelSource::Registry).unwrap();
        let slow = w.add_channel(&PULSE_SLOW.spec, ChannelSource::Registry).unwrap();
        for seq in 1..=3 {
            let p = pulse(seq);
            w.record(fast, &p.header, bytemuck::bytes_of(&p), seq).unwrap();
        }
        w.set_lost_before_receive(slow, 2);
        let mut stats: RecorderStats = bytemuck::Zeroable::zeroed();
        w.fill_stats(1234, &mut stats);
        assert_eq!((stats.channel_len, stats.bytes_written), (2, 1234));
        let f = stats.channel("test/pulse_fast").unwrap();
        assert_eq!((f.received, f.written, f.dropped), (3, 3, 0));
        let s = stats.channel("test/pulse_slow").unwrap();
        assert_eq!((s.received, s.written, s.dropped), (0, 0, 2));
    }

    #[test]
    fn a_viewer_topic_joins_the_file_with_its_first_message_and_reads_back_beside_the_raw_channels() {
        use crate::viewer::topics::{PLOT_JOINTS, TF_BASE};
        let mut w = RecordingWriter::create(Cursor::new(Vec::new()), SETTINGS, 0, 0).unwrap();
        let raw = w.add_channel(&PULSE_FAST.spec, ChannelSource::Registry).unwrap();
        let p = pulse(1);
        w.record(raw, &p.header, bytemuck::bytes_of(&p), 10).unwrap();
        for (topic, data, t) in [(&TF_BASE, &b"\x0a\x00"[..], 11), (&TF_BASE, &b"\x0a\x00"[..], 12), (&PLOT_JOINTS, &b"{}"[..], 13)] {
            let msg = ViewerMessage { topic, log_time_ns: t, publish_time_ns: t - 1, data };
            w.record_viewer(&msg, |t| BTreeMap::from([("source_channel".to_string(), t.source_channel.to_string())])).unwrap();
        }
        assert_eq!(w.viewer_counts(), ViewerWriteCounts { written: 3, failed: 0, bytes: 6 });
        assert_eq!(w.channels().len(), 1, "the raw channels' list and counts stay the raw ones");
        assert_eq!(w.channels()[0].counts.written, 1);
        let bytes = w.finish().unwrap().into_inner();
        let rec = crate::reader::parse_recording(&bytes, crate::ReadOptions::default()).unwrap();
        let tf = &rec.channels["/tf/base"];
        assert_eq!((tf.type_name.as_str(), tf.schema_encoding.as_str(), tf.message_encoding.as_str()), ("foxglove.FrameTransforms", "protobuf", "protobuf"));
        assert_eq!(tf.messages.iter().map(|m| (m.sequence, m.log_time_ns, m.publish_time_ns)).collect::<Vec<_>>(), [(1, 11, 10), (2, 12, 11)]);
        assert!(!tf.layout_matches && tf.messages[0].decoded.is_none());
        assert_eq!(tf.metadata["source_channel"], "controller/estimator_state");
        assert_eq!(rec.channels["/plot/joints"].schema_encoding, "jsonschema");
        assert_eq!(rec.channels["test/pulse_fast"].messages.len(), 1);
    }

    #[test]
    fn the_same_samples_and_times_give_the_same_bytes() {
        let record = || {
            let mut w = RecordingWriter::create(Cursor::new(Vec::new()), SETTINGS, 10, 20).unwrap();
            let ch = w.add_channel(&PULSE_FAST.spec, ChannelSource::Registry).unwrap();
            for seq in 1..=100 {
                let p = pulse(seq);
                w.record(ch, &p.header, bytemuck::bytes_of(&p), seq * 1_000_000).unwrap();
                if seq % 40 == 0 {
                    w.flush(seq * 1_000_000).unwrap();
                }
            }
            w.finish().unwrap().into_inner()
        };
        assert_eq!(record(), record());
    }
}
