//! What a Cairn MCAP file contains: encodings, channel metadata keys and the clock record.
//! The writer and the reader both take their names from here, so they cannot drift apart.

use std::collections::BTreeMap;

use shared_types::ChannelSpec;

/// Schema encoding: the schema data is the `serde_json` of the type's
/// [`TypeDesc`](shared_types::schema::TypeDesc) (field names, byte offsets, little-endian
/// primitives, array capacities and their length fields).
pub const SCHEMA_ENCODING: &str = "cairn-layout+json";
/// Message encoding: the sample's `#[repr(C)]` bytes exactly as they crossed shared memory
/// (x86-64/aarch64, so little-endian), to be decoded with the channel's schema.
pub const MESSAGE_ENCODING: &str = "cairn-raw-le";
/// MCAP profile written in the file header.
pub const PROFILE: &str = "cairn";

/// Channel metadata: the iceoryx2 type name (also the schema name).
pub const META_TYPE_NAME: &str = "type_name";
/// Channel metadata: nominal rate, Hz (0 for channels written on change or unknown).
pub const META_RATE_HZ: &str = "rate_hz";
/// Channel metadata: deadline between samples, ns (0 for none).
pub const META_DEADLINE_NS: &str = "deadline_ns";
/// Channel metadata: history a late subscriber receives.
pub const META_HISTORY: &str = "history";
/// Channel metadata: queue depth the recorder subscribed with.
pub const META_BUFFER: &str = "buffer";
/// Channel metadata: size of one sample, bytes.
pub const META_SAMPLE_SIZE: &str = "sample_size_bytes";
/// Channel metadata: `registry` when the channel is in `shared_types::channels::ALL`,
/// `discovered` when only its type is known and its QoS was read from the service.
pub const META_SOURCE: &str = "source";
/// Channel metadata: the registry's description of the channel (empty when discovered).
pub const META_DESCRIPTION: &str = "description";

/// Name of the metadata record, written first, that ties log times to the wall clock.
pub const CLOCK_METADATA: &str = "cairn.clock";
/// Name of the metadata record written once for each service the recorder could not record.
pub const UNRECORDED_METADATA: &str = "cairn.unrecorded_service";

/// Where a channel's QoS came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelSource {
    /// The channel is in the registry.
    Registry,
    /// Only the type is known; QoS as found on the service.
    Discovered,
}

impl ChannelSource {
    /// The value stored under [`META_SOURCE`].
    pub fn as_str(self) -> &'static str {
        match self {
            ChannelSource::Registry => "registry",
            ChannelSource::Discovered => "discovered",
        }
    }
}

/// The metadata of the MCAP channel recording `spec`.
pub fn channel_metadata(spec: &ChannelSpec, source: ChannelSource, sample_size: usize) -> BTreeMap<String, String> {
    let description = match source {
        ChannelSource::Registry => spec.description,
        ChannelSource::Discovered => "",
    };
    [
        (META_TYPE_NAME, spec.type_name.to_string()),
        (META_RATE_HZ, spec.rate_hz.to_string()),
        (META_DEADLINE_NS, spec.deadline_ns.to_string()),
        (META_HISTORY, spec.history.to_string()),
        (META_BUFFER, spec.buffer.to_string()),
        (META_SAMPLE_SIZE, sample_size.to_string()),
        (META_SOURCE, source.as_str().to_string()),
        (META_DESCRIPTION, description.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// The schema data of `type_name`: its layout as JSON, or `None` for a type this build does not
/// know.
pub fn schema_data(type_name: &str) -> Option<Vec<u8>> {
    shared_types::describe_type(type_name).and_then(|desc| serde_json::to_vec(&desc).ok())
}

/// The [`CLOCK_METADATA`] record's content: message log and publish times are
/// `CLOCK_MONOTONIC` ns (the clock every sample stamp uses); this pair converts them to Unix
/// time (`unix = log_time - monotonic_ns + unix_ns`).
pub fn clock_metadata(monotonic_ns: u64, unix_ns: u128) -> BTreeMap<String, String> {
    [("clock", "CLOCK_MONOTONIC".to_string()), ("monotonic_ns", monotonic_ns.to_string()), ("unix_ns", unix_ns.to_string())]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}
