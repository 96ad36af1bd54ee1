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
//!
//! [foxglove]                     # the viewer channels beside the raw ones (crate::viewer)
//! enabled = true                 # write them at all
//! robot_config = "../robots/llama/llama.toml"  # relative to this file; none: no link frames
//! rate_hz = 50.0                 # the 1 kHz sources are decimated to this rate
//! height_map_stride = 2          # the terrain mesh takes every 2nd height-map cell
//! ```

use std::path::{Path, PathBuf};

use cairn_runtime::config::{ConfigLoadError, ConfigValueError, ValidateConfig};
use serde::Deserialize;

/// Every tunable of the recorder. Defaults are given per field; [`Default`] uses them all.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecorderConfig {
    /// The MCAP file written. Default `recording.mcap` in the working directory; an existing
    /// file is kept, renamed to the first free `NAME.N.mcap` (`run::keep_existing`).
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
    /// Subscribe to every registry channel at start (but the tools' synthetic `test/` and
    /// `bench/` ones), creating those no process has opened yet, so that a process started
    /// after the recorder finds it listening and no sample of its first ticks is missed (as a
    /// replay needs); channels never published are in the file, empty. Default false: only
    /// the channels found by discovery, each from when it was found (up to
    /// `discovery_period_s` after its first publisher).
    pub subscribe_registry_at_start: bool,
    /// The Foxglove viewer channels (`[foxglove]`).
    pub foxglove: FoxgloveConfig,
}

/// `[foxglove]`: what the recorder writes, beside the raw channels, for the Foxglove app
/// ([`crate::viewer`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FoxgloveConfig {
    /// Write the viewer channels. Default true: they make a recording viewable as it is, for
    /// about 0.2 % of a core and a quarter more file in the demo deployment with perception
    /// (measured 2026-12-17; `viewer::tests::per_sample_conversion_cost_is_printed` gives the
    /// cost per sample).
    pub enabled: bool,
    /// The robot config (`robots/<name>/<name>.toml`), relative to the recorder's config file
    /// (or, given with `--robot`, to the working directory), as the controller's
    /// `robot_config` is. Default none: without a robot the link frames (`/tf`) and the robot
    /// skeleton (`/scene/robot`) are not written; every other viewer channel is.
    pub robot_config: Option<PathBuf>,
    /// Rate to which the 1 kHz sources (joint state, estimator state, controller status, ground
    /// truth) are decimated, by their sample stamps, Hz. Default 50: smooth playback in the app
    /// at 5 % of the samples. Slower channels (regions, height map, plans, LIDAR sweeps) are
    /// converted sample for sample.
    pub rate_hz: f64,
    /// The terrain mesh takes every `height_map_stride`-th cell of the height map in x and y.
    /// Default 2: a 64 x 64 mesh, about 0.3 MB a map before compression instead of 1.2 MB.
    pub height_map_stride: u32,
}

impl Default for FoxgloveConfig {
    fn default() -> Self {
        Self { enabled: true, robot_config: None, rate_hz: 50.0, height_map_stride: 2 }
    }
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
            subscribe_registry_at_start: false,
            foxglove: FoxgloveConfig::default(),
        }
    }
}

impl RecorderConfig {
    /// Loads and validates `path`; `foxglove.robot_config` is resolved against the file's
    /// directory.
    pub fn load(path: &Path) -> Result<Self, ConfigLoadError> {
        let mut c: Self = cairn_runtime::config::load(path)?;
        if let Some(robot) = c.foxglove.robot_config.take() {
            c.foxglove.robot_config = Some(path.parent().unwrap_or(Path::new(".")).join(robot));
        }
        Ok(c)
    }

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
        let fx = &self.foxglove;
        if !(fx.rate_hz.is_finite() && fx.rate_hz > 0.0 && fx.rate_hz <= 1000.0) {
            return Err(ConfigValueError::new("foxglove.rate_hz", format!("must be above 0 and at most 1000 Hz, not {}", fx.rate_hz)));
        }
        if !(1..=64).contains(&fx.height_map_stride) {
            return Err(ConfigValueError::new("foxglove.height_map_stride", format!("must be between 1 and 64, not {}", fx.height_map_stride)));
        }
        if fx.robot_config.as_ref().is_some_and(|p| p.as_os_str().is_empty()) {
            return Err(ConfigValueError::new("foxglove.robot_config", "must not be empty"));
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
        assert!(parse("[foxglove]\nrate_hz = 0.0\n").unwrap_err().contains("`foxglove.rate_hz`"));
        assert!(parse("[foxglove]\nheight_map_stride = 0\n").unwrap_err().contains("`foxglove.height_map_stride`"));
        assert!(parse("[foxglove]\nrobot = \"x.toml\"\n").unwrap_err().contains("unknown field `robot`"));
    }

    #[test]
    fn the_robot_config_is_resolved_against_the_config_file() {
        let dir = std::env::temp_dir().join(format!("rec-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("recorder.toml");
        std::fs::write(&path, "[foxglove]\nrobot_config = \"../robots/llama/llama.toml\"\nrate_hz = 25.0\n").unwrap();
        let c = RecorderConfig::load(&path);
        let _ = std::fs::remove_dir_all(&dir);
        let c = c.unwrap();
        assert_eq!(c.foxglove.robot_config, Some(dir.join("../robots/llama/llama.toml")));
        assert_eq!((c.foxglove.rate_hz, c.foxglove.enabled, c.foxglove.height_map_stride), (25.0, true, 2));
    }
}
