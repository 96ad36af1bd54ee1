//! The recorder's configuration: a TOML file, every key optional, loaded with
//! `cairn_runtime::config::load`.
//!
//! ```toml
//! output_path = "run.mcap"      # where the MCAP file is written (overridden by --output)
//! flush_period_s = 1.0          # longest a received sample stays in memory before it is on disk
//! discovery_period_s = 0.2      # how often the deployment's services are listed again
//! stats_period_s = 1.0          # how often `recorder/stats` is published
//! compression_level = 3         # zstd level of each chunk
//! chunk_size_bytes = 4194304    # a chunk is also closed when it holds this many bytes
//! ```

use std::path::PathBuf;

use cairn_runtime::config::{ConfigValueError, ValidateConfig};
use serde::Deserialize;

/// Every tunable of the recorder. Defaults are given per field; [`Default`] uses them all.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecorderConfig {
    /// The MCAP file written. Default `recording.mcap` in the working directory; an existing
    /// file is replaced.
    pub output_path: PathBuf,
    /// Longest a received sample may stay in memory before its chunk is closed, compressed and
    /// written to disk, s. Default 1.0, the design's bound on what a crash (`kill -9`) may lose.
    /// The recorder closes the open chunk a little before the period ends
    /// ([`FLUSH_HEADROOM_NS`](crate::FLUSH_HEADROOM_NS)), so scheduling delay does not break the
    /// bound.
    pub flush_period_s: f64,
    /// Period of the service listing that picks up channels created after start, s. Default 0.2:
    /// a new channel is recorded within a fifth of a second of its first publisher.
    pub discovery_period_s: f64,
    /// Period of the `recorder/stats` sample, s. Default 1.0, the channel's registered rate.
    pub stats_period_s: f64,
    /// zstd compression level of the chunks, 1 (fastest) to 19. Default 3, zstd's own default:
    /// about 1 ms per second of a 1 kHz channel on this class of machine, far below the budget.
    pub compression_level: u32,
    /// Uncompressed size at which a chunk is closed before its flush period ends, bytes. Default
    /// 4 MiB: large enough that only bulky channels (point clouds, maps) reach it.
    pub chunk_size_bytes: u64,
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            output_path: PathBuf::from("recording.mcap"),
            flush_period_s: 1.0,
            discovery_period_s: 0.2,
            stats_period_s: 1.0,
            compression_level: 3,
            chunk_size_bytes: 4 * 1024 * 1024,
        }
    }
}

impl RecorderConfig {
    /// [`flush_period_s`](Self::flush_period_s) in ns.
    pub fn flush_period_ns(&self) -> u64 {
        seconds_to_ns(self.flush_period_s)
    }

    /// [`discovery_period_s`](Self::discovery_period_s) in ns.
    pub fn discovery_period_ns(&self) -> u64 {
        seconds_to_ns(self.discovery_period_s)
    }

    /// [`stats_period_s`](Self::stats_period_s) in ns.
    pub fn stats_period_ns(&self) -> u64 {
        seconds_to_ns(self.stats_period_s)
    }
}

fn seconds_to_ns(s: f64) -> u64 {
    (s * 1e9).round() as u64
}

impl ValidateConfig for RecorderConfig {
    fn validate(&self) -> Result<(), ConfigValueError> {
        let period = |key: &str, v: f64, max: f64| {
            if v.is_finite() && v >= 0.05 && v <= max {
                Ok(())
            } else {
                Err(ConfigValueError::new(key, format!("must be between 0.05 and {max} s, not {v}")))
            }
        };
        period("flush_period_s", self.flush_period_s, 60.0)?;
        period("discovery_period_s", self.discovery_period_s, 10.0)?;
        period("stats_period_s", self.stats_period_s, 60.0)?;
        if !(1..=19).contains(&self.compression_level) {
            return Err(ConfigValueError::new("compression_level", format!("must be between 1 and 19, not {}", self.compression_level)));
        }
        if self.chunk_size_bytes < 4096 {
            return Err(ConfigValueError::new("chunk_size_bytes", format!("must be at least 4096, not {}", self.chunk_size_bytes)));
        }
        if self.output_path.as_os_str().is_empty() {
            return Err(ConfigValueError::new("output_path", "must not be empty"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn parse(text: &str) -> Result<RecorderConfig, String> {
        cairn_runtime::config::parse::<RecorderConfig>(text, Path::new("recorder.toml")).map_err(|e| e.to_string())
    }

    #[test]
    fn an_empty_file_gives_the_documented_defaults() {
        let c = parse("").unwrap();
        assert_eq!(c, RecorderConfig::default());
        assert_eq!((c.flush_period_ns(), c.discovery_period_ns(), c.stats_period_ns()), (1_000_000_000, 200_000_000, 1_000_000_000));
    }

    #[test]
    fn an_unknown_key_is_refused_with_its_name() {
        let e = parse("flush_period = 1.0\n").unwrap_err();
        assert!(e.contains("unknown field `flush_period`"), "{e}");
    }

    #[test]
    fn an_out_of_range_value_names_its_key() {
        assert_eq!(parse("compression_level = 40\n").unwrap_err(), "config recorder.toml: `compression_level`: must be between 1 and 19, not 40");
        assert!(parse("flush_period_s = 0.0\n").unwrap_err().contains("`flush_period_s`"));
    }
}
